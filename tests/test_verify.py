"""Verification: a solved file verifies; each planted defect is caught by the right check."""

import json

import pytest

import snakeplan as sp
from snakeplan.cli import main
from snakeplan.verify import verify


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    problem = sp.load_problem("vis-kinodynamic-x", {"transcription.intervals": 24, "objective.effort": 0.1})
    path = tmp_path_factory.mktemp("sol") / "kd.json"
    sp.solve(problem).save(path)
    return path, problem


def edited(solved, tmp_path, edit):
    data = json.loads(solved[0].read_text())
    edit(data)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    return path


def failed(report):
    return {c.name for c in report.checks if not c.passed}


def test_a_solved_file_verifies_including_the_full_model(solved):
    report = verify(solved[0], against=solved[1])
    assert report.verified and report.converged, "\n".join(report.lines())
    names = {c.name for c in report.checks}
    assert {"finite", "closure", "limits", "singularity margin", "family", "displacement", "phases", "samples",
            "models", "problem"} <= names
    models = next(c for c in report.checks if c.name == "models")
    assert models.worst <= 1e-7


def test_perturbed_node_is_caught(solved, tmp_path):
    def edit(d):
        d["collocation"]["r"][5][0] += 0.05
    assert {"displacement", "samples"} & failed(verify(edited(solved, tmp_path, edit)))


def test_broken_closure_is_caught(solved, tmp_path):
    def edit(d):
        d["samples"]["alpha1"][-1] += 0.01
    assert "closure" in failed(verify(edited(solved, tmp_path, edit)))


def test_edited_displacement_is_caught(solved, tmp_path):
    def edit(d):
        d["displacement"]["x"] += 0.01
    assert failed(verify(edited(solved, tmp_path, edit))) == {"displacement"}


def test_wrong_family_label_is_caught(solved, tmp_path):
    def edit(d):
        d["family"] = "dynamic"
    assert failed(verify(edited(solved, tmp_path, edit))) == {"family"}


def test_limit_violated_only_between_nodes_is_caught(solved, tmp_path):
    """Knot values stay inside the box, the cubic between them does not."""
    def edit(d):
        hi = d["problem"]["limits"]["alpha"][1]
        d["collocation"]["r"][3][0] = hi - 1e-3
        d["collocation"]["r"][4][0] = hi - 1e-3
        d["collocation"]["rdot"][3][0] = 1.9
        d["collocation"]["rdot"][4][0] = -1.9
    path = edited(solved, tmp_path, edit)
    data = json.loads(path.read_text())
    assert max(r[0] for r in data["collocation"]["r"]) < data["problem"]["limits"]["alpha"][1]
    assert "limits" in failed(verify(path))


def test_stale_file_is_caught_against_a_changed_problem(solved):
    changed = solved[1].replace(limits=sp.Limits(alpha=(-1.1, 1.1), alpha_dot=(-2, 2)))
    assert failed(verify(solved[0], against=changed)) == {"problem"}


def test_truncated_and_newer_schema_files_are_input_errors(solved, tmp_path):
    text = solved[0].read_text()
    cut = tmp_path / "cut.json"
    cut.write_text(text[: len(text) // 3])
    with pytest.raises(sp.InputError, match="cut.json: not valid JSON"):
        verify(cut)
    newer = edited(solved, tmp_path, lambda d: d.update(schema="snakeplan.solution/2"))
    with pytest.raises(sp.InputError, match="schema"):
        verify(newer)


def test_verify_exit_codes(solved, tmp_path, capsys):
    assert main(["verify", str(solved[0])]) == 0
    bad = edited(solved, tmp_path, lambda d: d["displacement"].update(x=d["displacement"]["x"] + 1))
    assert main(["verify", str(bad)]) == 1
    assert "FAIL  displacement" in capsys.readouterr().out
    unconverged = tmp_path / "unconverged.json"
    data = json.loads(solved[0].read_text())
    data["status"]["success"] = False
    unconverged.write_text(json.dumps(data))
    assert main(["verify", str(unconverged)]) == 3
    assert main(["verify", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such file" in err
