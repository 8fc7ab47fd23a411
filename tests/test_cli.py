"""The command line: outputs carry the numbers of the API; errors are one line, exit 2 or 1."""

import json
import subprocess
import sys

import numpy as np
import pytest

import snakeplan as sp
from snakeplan.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_systems_lists_every_builtin_with_kind(capsys):
    code, out, _ = run(capsys, "systems")
    assert code == 0
    for name in sp.systems.names():
        assert name in out
    assert "principally kinematic" in out and "purely mechanical" in out
    code, out, _ = run(capsys, "systems", "--json")
    data = {d["name"]: d for d in json.loads(out)}
    assert data["variable_inertia_snakeboard"]["params"]["L"]["default"] == 0.5
    assert data["snakeboard"]["base"] == ["psi", "phi"]


def test_evaluate_json_matches_the_api(capsys, vis):
    code, out, err = run(capsys, "evaluate", "table1-dynamic-2", "--cycles", "2", "--json")
    assert code == 0 and err == ""
    got = json.loads(out)
    ref = sp.evaluate(vis, sp.gaits.get("table1-dynamic-2"), cycles=2)
    assert got["family"] == "dynamic" == ref.family
    assert np.allclose([got["displacement"][k] for k in ("x", "y", "theta")], ref.displacement.as_array(), atol=1e-12)
    assert np.allclose(got["phases"]["I_dyn"], ref.I_dyn, atol=1e-12)
    assert got["rho_max_abs"] == pytest.approx(ref.rho_max_abs, abs=1e-12)


def test_evaluate_full_model_agrees_with_reduced(capsys):
    _, a, _ = run(capsys, "evaluate", "table1-kinodynamic-2", "--json")
    _, b, _ = run(capsys, "evaluate", "table1-kinodynamic-2", "--json", "--full-model")
    a, b = json.loads(a), json.loads(b)
    assert b["model"] == "full"
    for k in ("x", "y", "theta"):
        assert abs(a["displacement"][k] - b["displacement"][k]) <= 1e-8


def test_evaluate_human_output_and_params(capsys):
    code, out, _ = run(capsys, "evaluate", "table1-kinodynamic-1", "--param", "L=0.8", "--param", "m=2")
    assert code == 0
    assert "L=0.8" in out and "m=2" in out and "family         kinodynamic" in out


def test_evaluate_expression_gait_on_snakeboard(capsys):
    code, out, _ = run(capsys, "evaluate", "--system", "snakeboard", "--expr", "sin(t)", "--expr", "0.6*sin(t)", "--json")
    assert code == 0
    assert json.loads(out)["displacement"]["x"] != 0.0


@pytest.mark.parametrize("argv,code,needle", [
    (["evaluate", "table1-nope"], 2, "valid: table1-dynamic-1"),
    (["evaluate", "table1-dynamic-1", "--system", "skateboard"], 2, "unknown system 'skateboard'"),
    (["evaluate", "table1-dynamic-1", "--param", "m=-1"], 2, "parameter m"),
    (["evaluate", "table1-dynamic-1", "--param", "mass=1"], 2, "valid: m, R, L"),
    (["evaluate", "table1-dynamic-1", "--param", "m"], 2, "KEY=VALUE"),
    (["evaluate", "--expr", "t", "--expr", "0"], 2, "does not close"),
    (["evaluate", "--expr", "sin(t)", "--expr", "import os"], 2, "not a valid expression"),
    (["evaluate", "table1-dynamic-1", "--cycles", "x"], 2, "invalid int value"),
    (["frobnicate"], 2, "invalid choice"),
    (["evaluate", "--expr", "pi/2*sin(t)", "--expr", "-pi/2*sin(t)"], 2, "expected one argument"),
    (["evaluate", "--expr=pi/2*sin(t)", "--expr=-pi/2*sin(t)"], 1, "singular configuration"),
    (["evaluate", "table1-dynamic-1", "--system", "snakeboard"], 1, "phi = -1.5708"),
])
def test_errors_are_one_line_with_exit_code(capsys, argv, code, needle):
    got, out, err = run(capsys, *argv)
    assert got == code
    assert needle in err
    assert err.count("\n") == 1 and err.startswith("snakeplan: error: ")
    assert "Traceback" not in err


def test_console_entry_point_has_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "snakeplan", "evaluate", "table1-dynamic-1", "--param", "R=0"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


def test_list_and_show_named_problems(capsys):
    code, out, _ = run(capsys, "list")
    assert code == 0 and "vis-kinematic-x" in out and "snakeboard-turn" in out
    code, out, _ = run(capsys, "show", "vis-dynamic-y", "--set", "gait.period=5.0", "--intervals", "24")
    assert code == 0
    assert 'family = "dynamic"' in out and "period = 5.0" in out and "intervals = 24" in out


def test_solve_writes_a_solution_file_and_summary(capsys, tmp_path):
    out_file = tmp_path / "kd.json"
    code, out, err = run(capsys, "solve", "vis-kinodynamic-x", "--intervals", "40", "--quiet", "-o", str(out_file),
                         "--set", "objective.effort=0.1")
    assert code == 0, err
    data = json.loads(out_file.read_text())
    assert data["status"]["success"] is True and data["family"] == "kinodynamic"
    assert "re-simulation  agrees" in out and "family         kinodynamic" in out
    assert "verification   verified" in out
    assert data["verification"]["verified"] is True
    assert {c["name"] for c in data["verification"]["checks"]} >= {"models", "family", "limits"}
    assert data["verification"]["tolerances"]["models"] == 1e-6
    assert data["problem"]["transcription"]["intervals"] == 40


def test_solve_that_does_not_converge_still_writes_its_file(capsys, tmp_path):
    out_file = tmp_path / "fail.json"
    code, out, err = run(capsys, "solve", "vis-kinodynamic-x", "--intervals", "12", "--quiet", "-o", str(out_file),
                         "--set", "solver.ipopt={ max_iter = 2 }", "--no-verify")
    assert code == 3
    assert "did not converge (Maximum_Iterations_Exceeded)" in err and err.count("\n") == 1
    assert json.loads(out_file.read_text())["status"]["success"] is False


@pytest.mark.parametrize("argv,needle", [
    (["solve", "vis-x"], "unknown problem 'vis-x'"),
    (["solve", "vis-kinematic-x", "--set", "gait.colour=1"], "unknown key 'gait.colour'"),
    (["solve", "vis-kinematic-x", "--set", "limits.alpha=[1.0, -1.0]"], "low < high"),
    (["show", "vis-kinematic-x", "--set", "noequals"], "--set expects KEY=VALUE"),
])
def test_problem_errors_are_one_line_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and needle in err and err.count("\n") == 1
