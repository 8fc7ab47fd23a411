"""Every named problem solves, and its solution file verifies (the CI certificate check)."""

import json

import pytest

import snakeplan as sp
from snakeplan import problems
from snakeplan.cli import main


@pytest.mark.parametrize("name", problems.names())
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
