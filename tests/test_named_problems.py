"""Every named problem solves, and its solution file verifies (the CI certificate check)."""

import json

import pytest

import snakeplan as sp
from snakeplan import problems
from snakeplan.cli import main
from snakeplan.planning import load_plan_problem

GAIT_PROBLEMS = [n for n in problems.names() if not problems.is_plan(n)]
PLAN_PROBLEMS = [n for n in problems.names() if problems.is_plan(n)]


@pytest.mark.slow
@pytest.mark.parametrize("name", GAIT_PROBLEMS)
def test_named_problem_solves_and_verifies(name, tmp_path, capsys):
    out = tmp_path / f"{name}.json"
    code = main(["solve", name, "--quiet", "-o", str(out)])
    summary = capsys.readouterr()
    assert code == 0, summary.out + summary.err
    data = json.loads(out.read_text())
    assert data["status"]["success"] and data["verification"]["verified"]
    problem = sp.load_problem(name)
    if problem.family != "free":
        assert data["family"] == problem.family
    assert main(["verify", str(out), "--against", name]) == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", PLAN_PROBLEMS)
def test_named_plan_problem_reaches_its_goal_and_verifies(name, tmp_path, capsys):
    out = tmp_path / f"{name}.json"
    # at N = 40, as tests/test_planning.py (a plan builds a 9-solve gait library first)
    code = main(["plan", name, "--quiet", "-o", str(out), "--set", "transcription.intervals=40"])
    summary = capsys.readouterr()
    assert code == 0, summary.out + summary.err
    data = json.loads(out.read_text())
    assert data["status"]["success"] and data["verification"]["verified"]
    pp = load_plan_problem(name, {"transcription.intervals": 40})
    goal_checks = {c["name"]: c["worst"] for c in data["verification"]["checks"] if c["name"].startswith("goal")}
    assert set(goal_checks) == {"goal (reduced model)", "goal (full model)"}
    assert max(goal_checks.values()) <= pp.tolerance
    assert main(["verify", str(out)]) == 0
