"""Every named problem solves, and its solution file verifies (the CI certificate check)."""

import json

import pytest

import snakeplan as sp
from snakeplan import problems
from snakeplan.cli import main


GAIT_PROBLEMS = [n for n in problems.names() if not problems.is_plan(n)]
PLAN_PROBLEMS = [n for n in problems.names() if problems.is_plan(n)]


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


@pytest.mark.parametrize("name", PLAN_PROBLEMS)
def test_named_plan_problem_reaches_its_goal_and_verifies(name, tmp_path, capsys):
    out = tmp_path / f"{name}.json"
    code = main(["plan", name, "--quiet", "-o", str(out)])
    summary = capsys.readouterr()
    assert code == 0, summary.out + summary.err
    data = json.loads(out.read_text())
    assert data["status"]["success"] and data["verification"]["verified"]
    pp = problems.load_plan_problem(name)
    goal_checks = {c["name"]: c["worst"] for c in data["verification"]["checks"] if c["name"].startswith("goal")}
    assert set(goal_checks) == {"goal (reduced model)", "goal (full model)"}
    assert max(goal_checks.values()) <= pp.tolerance
    assert main(["verify", str(out)]) == 0
