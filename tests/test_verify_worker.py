"""The verification worker: the report of a file verified in a process of its own is the one
verify() makes in this process, malformed files fail the same way, and a worker that dies
leaves the verification to this process."""

import json
import subprocess
import sys

import pytest

from snakeplan.errors import InputError
from snakeplan.ocp import Objective, Problem, solve
from snakeplan.verification import verify
from snakeplan.verification.worker import Verifier


@pytest.fixture(scope="module")
def solution_file(tmp_path_factory):
    sol = solve(Problem(family="kinodynamic", objective=Objective(maximize="x", effort=0.1), intervals=40))
    path = tmp_path_factory.mktemp("worker") / "kd.json"
    sol.save(path)
    return path


def test_the_worker_reports_what_verify_reports(solution_file):
    with Verifier(always=True) as v:
        assert v.started
        theirs = v.verify(solution_file)
    ours = verify(solution_file)
    assert theirs.as_dict() == ours.as_dict()
    assert theirs.verified and ours.verified and len(theirs.checks) >= 10
    assert theirs.lines() == ours.lines()


def test_a_malformed_file_is_the_same_input_error(tmp_path, solution_file):
    data = json.loads(solution_file.read_text())
    del data["collocation"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(InputError) as here:
        verify(bad)
    with Verifier(always=True) as v, pytest.raises(InputError) as there:
        v.verify(bad)
    assert str(there.value) == str(here.value)


def test_a_dead_worker_leaves_the_verification_to_this_process(solution_file):
    with Verifier(always=True) as v:
        v._proc.kill()
        v._proc.wait()
        rep = v.verify(solution_file)
        assert not v.started
    assert rep.as_dict() == verify(solution_file).as_dict()


def test_no_worker_where_there_is_nothing_to_hide(monkeypatch):
    assert "scipy.integrate" in sys.modules  # imported by this test module (verify)
    assert not Verifier().started
    monkeypatch.setenv("SNAKEPLAN_VERIFY_WORKER", "0")
    assert not Verifier(always=True).started


def test_the_worker_answers_one_file_and_exits(solution_file):
    """The protocol: one JSON path in, one JSON line out."""
    proc = subprocess.run([sys.executable, "-m", "snakeplan.verification.worker"], input=json.dumps(str(solution_file)) + "\n",
                          capture_output=True, text=True, timeout=120, check=True)
    answer = json.loads(proc.stdout)
    assert answer["report"]["verified"] is True


def test_the_worker_imports_this_snakeplan_not_one_in_the_current_folder(tmp_path, monkeypatch, solution_file):
    """A folder named snakeplan where the command runs is not what the worker imports: this
    decoy would answer every request with an input error."""
    decoy = tmp_path / "snakeplan"
    decoy.mkdir()
    (decoy / "__init__.py").write_text("")
    (decoy / "verification").mkdir()
    (decoy / "verification" / "__init__.py").write_text("")
    (decoy / "verification" / "worker.py").write_text(
        "import sys\n"
        "def main():\n"
        "    sys.stdin.readline()\n"
        "    print('{\"input_error\": \"the decoy answered\"}', flush=True)\n"
        "    return 0\n"
        "if __name__ == '__main__':\n"
        "    main()\n")
    monkeypatch.chdir(tmp_path)
    with Verifier(always=True) as v:
        rep = v.verify(solution_file)  # the decoy's answer would raise InputError here
    assert rep.verified
