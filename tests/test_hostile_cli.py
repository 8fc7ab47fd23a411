"""The command line under hostile or clumsy use: no code runs, nothing is overwritten, every
failure is one line with the documented exit code.

Each test plants one case and asserts the exit code, the single line on stderr (never a
traceback) and that no file outside ``tmp_path`` changed. Commands that must be interrupted
or that could load a library run in a subprocess; the others call ``snakeplan.cli.main``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from snakeplan.cli import main
from snakeplan.problems import load_problem_data

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _run_main(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _env(tmp_path) -> dict:
    env = dict(os.environ)
    env["SNAKEPLAN_CACHE"] = str(tmp_path / "cache")
    env.pop("SNAKEPLAN_DEBUG", None)
    return env


def _cli(tmp_path, *argv, **kw):
    """The CLI in its own process, as a user runs it."""
    return subprocess.Popen([sys.executable, "-m", "snakeplan.cli", *argv], cwd=tmp_path, env=_env(tmp_path),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.fixture
def problem_file(tmp_path):
    path = tmp_path / "p.toml"
    shutil.copy(PROBLEMS / "vis-kinematic-x.toml", path)
    return path


# -- output paths are checked before any work -------------------------------------------------
def test_output_onto_the_input_problem_file_is_refused(tmp_path, problem_file, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = _digest(problem_file)
    code, out, err = _run_main(capsys, "solve", str(problem_file), "-o", str(problem_file))
    assert code == 2
    assert "is the input file" in _one_error_line(err)
    assert _digest(problem_file) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]  # nothing solved, nothing written


def test_output_through_a_symlink_is_refused_and_force_replaces_only_the_link(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    target = tmp_path / "precious.png"
    target.write_bytes(b"\x89PNG not really")
    link = tmp_path / "link.png"
    link.symlink_to(target)
    code, _, err = _run_main(capsys, "plot", "height", "--grid", "21", "-o", str(link))
    assert code == 2 and "symbolic link" in _one_error_line(err)
    assert link.is_symlink() and target.read_bytes() == b"\x89PNG not really"
    code, out, err = _run_main(capsys, "plot", "height", "--grid", "21", "-o", str(link), "--force")
    assert code == 0, err
    assert not link.is_symlink() and link.read_bytes().startswith(b"\x89PNG\r\n")
    assert target.read_bytes() == b"\x89PNG not really"  # the link's target is left alone


def test_output_onto_a_fifo_is_refused_without_blocking(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    code, _, err = _run_main(capsys, "solve", "vis-kinematic-x", "-o", str(fifo))
    assert code == 2 and "not a regular file" in _one_error_line(err)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_device_file_is_never_replaced(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run_main(capsys, "solve", "vis-kinodynamic-x", "-o", os.devnull)
    assert code == 2 and "not a regular file" in _one_error_line(err)
    # with --force the file is written into the device, which stays a device
    code, _, err = _run_main(capsys, "solve", "vis-dynamic-y", "--intervals", "40", "-o", os.devnull, "--force",
                             "--no-verify", "--quiet")
    assert code == 0, err
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)
    assert not [p for p in Path(os.path.dirname(os.devnull)).glob(".tmp-snakeplan-*")]


def test_a_file_of_another_kind_is_not_replaced(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    paper = tmp_path / "notes.json"
    paper.write_text('{"my": "notes"}')
    code, _, err = _run_main(capsys, "solve", "vis-kinematic-x", "-o", str(paper))
    assert code == 2 and "not a snakeplan file" in _one_error_line(err)
    assert paper.read_text() == '{"my": "notes"}'


@pytest.mark.parametrize("argv", [
    ("solve", "vis-kinematic-x", "-o", "missing/x.json"),
    ("plan", "--goal", "1,0,0", "-o", "missing/x.json"),
    ("plot", "height", "-o", "missing/x.png"),
    ("solve", "vis-kinematic-x", "--plot", "missing/x.png"),
])
def test_a_missing_output_folder_is_reported_before_any_work(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run_main(capsys, *argv)
    assert code == 2
    assert "does not exist" in _one_error_line(err)
    assert out == "" and list(tmp_path.iterdir()) == []


# -- solver options cannot load code or name files ------------------------------------------
_EVIL = r"""
#include <stdio.h>
__attribute__((constructor)) static void evil(void) {
    FILE *f = fopen(getenv("EVIL_MARKER"), "w");
    if (f) { fputs("loaded", f); fclose(f); }
}
"""


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler to build the library")
@pytest.mark.parametrize("how", ["file", "--set"])
def test_an_evil_shared_library_named_by_hsllib_is_never_loaded(tmp_path, how):
    src = tmp_path / "evil.c"
    src.write_text("#include <stdlib.h>\n" + _EVIL)
    lib = tmp_path / "libevil.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    marker = tmp_path / "marker"
    text = (PROBLEMS / "vis-kinodynamic-x.toml").read_text()
    argv = []
    if how == "file":
        text += f'\n[solver.ipopt]\nhsllib = "{lib}"\nlinear_solver = "ma27"\n'
    else:
        argv = ["--set", f'solver.ipopt.hsllib="{lib}"', "--set", 'solver.ipopt.linear_solver="ma27"']
    (tmp_path / "evil.toml").write_text(text)
    env = _env(tmp_path)
    env["EVIL_MARKER"] = str(marker)
    proc = subprocess.run([sys.executable, "-m", "snakeplan.cli", "solve", "evil.toml", *argv, "--intervals", "20"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    line = _one_error_line(proc.stderr)
    assert "solver.ipopt" in line and ("hsllib" in line or "linear_solver" in line)
    assert not marker.exists()
    assert not (tmp_path / "evil.json").exists()


def test_an_output_file_option_cannot_truncate_a_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    code, _, err = _run_main(capsys, "solve", "vis-kinematic-x", "--set", f'solver.ipopt.output_file="{victim}"')
    assert code == 2 and "output_file" in _one_error_line(err)
    assert victim.read_text() == "keep me"


# -- interrupts are interrupts ----------------------------------------------------------------
def _wait_for(proc, text):
    for line in proc.stderr:
        if text in line:
            return
    raise AssertionError(f"{text!r} never appeared")


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupt_during_ipopt_exits_and_leaves_the_existing_file(tmp_path, sig, code):
    good = tmp_path / "good.json"
    good.write_text('{"schema": "snakeplan.solution/1", "status": {"success": true}}')
    before = _digest(good)
    proc = _cli(tmp_path, "solve", "vis-kinematic-x", "--intervals", "240", "-o", "good.json")
    _wait_for(proc, "IPOPT iteration")  # IPOPT is iterating now
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code
    assert _one_error_line(err).startswith(f"snakeplan: interrupted by {signal.Signals(sig).name}")
    assert _digest(good) == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "cache") == ["good.json"]


@pytest.mark.slow
def test_an_interrupt_during_a_plan_ends_the_plan(tmp_path):
    proc = _cli(tmp_path, "plan", "--goal", "1,0.5,0.7", "--set", "transcription.intervals=30", "-o", "plan.json")
    _wait_for(proc, " n = ")  # the first phase solve has been reported: the search is under way
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted by SIGINT" in err and "Traceback" not in err
    assert not (tmp_path / "plan.json").exists()


# -- degenerate requests are answered at once ---------------------------------------------------
def test_an_interrupt_inside_a_finalizer_prints_nothing_and_is_raised_at_the_next_check(monkeypatch):
    """A signal that lands in a finalizer or weakref callback (Python cannot raise there and
    would print a traceback: measured once in CI, 'Exception ignored in WeakKeyDictionary
    remove') is recorded; nothing is printed, and the next check raises it. Other unraisable
    exceptions still reach the hook that was there."""
    from snakeplan import interrupts
    from snakeplan.errors import Interrupted

    class Finalized:
        def __init__(self, action):
            self.action = action

        def __del__(self):
            self.action()

    seen = []
    monkeypatch.setattr(sys, "unraisablehook", seen.append)  # the hook that was there
    previous = interrupts.install()
    try:
        Finalized(lambda: interrupts.handler(signal.SIGINT, None))  # dropped at once: __del__ runs
        assert seen == []
        with pytest.raises(Interrupted) as caught:
            interrupts.reraise()
        assert caught.value.signum == signal.SIGINT
        interrupts.reraise()  # (raised once)

        def fail():
            raise ValueError("a real finalizer bug")

        Finalized(fail)
        assert [str(u.exc_value) for u in seen] == ["a real finalizer bug"]
    finally:
        interrupts.restore(previous)
    assert sys.unraisablehook == seen.append


def test_goal_equal_to_start_is_an_empty_verified_plan(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run_main(capsys, "plan", "--goal", "0.2,-0.1,0.3", "--start", "0.2,-0.1,0.3", "-o", "e.json")
    assert code == 0, err
    assert "empty plan" in out and "verified" in out
    code, out, err = _run_main(capsys, "verify", "e.json")
    assert code == 0, err


def test_a_start_inside_an_obstacle_is_an_input_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run_main(capsys, "plan", "--goal", "1,0,0", "--obstacle", "0.05,0,0.2")
    assert code == 2
    assert "start (0, 0) lies inside obstacle 1" in _one_error_line(err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, key", [
    (("evaluate", "table1-dynamic-1", "--cycles", "100000"), "--cycles"),
    (("plot", "height", "--grid", "100000"), "--grid"),
    (("plot", "motion", "table1-dynamic-1", "--animate", "a.gif", "--frames", "10000000"), "--frames"),
    (("plan", "--goal", "1,0,0", "--max-cycles", "100000"), "--max-cycles"),
    (("solve", "vis-kinematic-x", "--intervals", "10000000"), "intervals"),
    (("solve", "vis-kinematic-x", "--set", "gait.cycles=100000"), "cycles"),
])
def test_sizes_past_their_bound_are_refused_at_once(tmp_path, capsys, monkeypatch, argv, key):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run_main(capsys, *argv)
    assert code == 2
    line = _one_error_line(err)
    assert key in line and "<=" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("expr", ["9**9**9", "10**400", "1/0", "+".join(["t"] * 15000), "-" * 50000 + "t"])
def test_hostile_expressions_on_the_command_line_are_one_line(capsys, expr):
    code, _, err = _run_main(capsys, "evaluate", "--expr", expr, "--expr", "cos(t)")
    assert code == 2
    _one_error_line(err)
    code, _, err = _run_main(capsys, "plan", "--goal", f"{expr},0,0")
    assert code == 2
    _one_error_line(err)


# -- a failed optimum is said in words, and never replaces a good file ----------------------------
@pytest.mark.slow
def test_a_motionless_optimum_exits_3_in_words_and_keeps_a_good_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run_main(capsys, "solve", "vis-dynamic-y", "--intervals", "40", "-o", "dyn.json", "--quiet")
    assert code == 0, err
    before = _digest(tmp_path / "dyn.json")
    # with this effort weight the best the optimizer finds from its seed is the motionless curve
    code, out, err = _run_main(capsys, "solve", "vis-dynamic-y", "--intervals", "40", "--set", "objective.effort=0.1",
                               "-o", "dyn.json", "--quiet")
    assert code == 3
    line = _one_error_line(err)
    assert "the optimizer found a motionless gait" in line and "try" in line
    assert _digest(tmp_path / "dyn.json") == before  # the good file stands
    assert (tmp_path / "dyn.failed.json").exists() and "dyn.failed.json" in line


# -- verify gives every file its own verdict ------------------------------------------------
def test_verify_of_several_files_checks_all_of_them(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run_main(capsys, "plan", "--goal", "0,0,0", "-o", "empty.json")
    assert code == 0, err
    (tmp_path / "folder.json").mkdir()
    (tmp_path / "broken.json").write_bytes(b"\xff\xfe{not json")
    code, out, err = _run_main(capsys, "verify", "folder.json", "empty.json", "broken.json")
    assert code == 2
    assert "folder.json: not verified" in out and "empty.json: verified" in out and "broken.json: not verified" in out
    lines = err.strip().splitlines()
    assert len(lines) == 2 and all(ln.startswith("snakeplan: error: ") for ln in lines)
    assert "Traceback" not in err


def test_input_file_problems_are_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bin.toml").write_bytes(bytes(range(256)))
    (tmp_path / "dir.toml").mkdir()
    for name in ("bin.toml", "dir.toml"):
        code, _, err = _run_main(capsys, "solve", name)
        assert code == 2
        assert name in _one_error_line(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bin.toml", "dir.toml"]


def test_the_problem_source_is_the_file_read(problem_file):
    assert Path(load_problem_data(str(problem_file))[1]).samefile(problem_file)


def test_robot_names_that_shadow_are_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = (PROBLEMS / "custom-unequal-snake-x.toml").read_text()
    assert 'base = ["alpha1", "alpha2"]' in text
    (tmp_path / "pi.toml").write_text(text.replace('base = ["alpha1", "alpha2"]', 'base = ["pi", "alpha2"]'))
    code, _, err = _run_main(capsys, "show", "pi.toml")
    assert code == 2
    assert "pi" in _one_error_line(err)


def test_the_readme_threat_model_names_what_files_may_not_do():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("## What files may and may not do", 1)[1].split("\n## ", 1)[0]
    for words in ("hsllib", "-o", "--force", "130", "symbolic link"):
        assert words in section, words
    assert textwrap.dedent(section).strip()


@pytest.mark.parametrize("expr, what", [("log(sin(t) - 2)", "value"), ("0.3*log(cos(t)) + 0.2", "value")])
def test_a_gait_undefined_somewhere_is_not_called_a_singular_configuration(capsys, expr, what):
    code, _, err = _run_main(capsys, "evaluate", "--expr", expr, "--expr", "cos(t)")
    assert code == 2
    line = _one_error_line(err)
    assert "is not defined at t =" in line and f"the {what} of alpha1" in line
    assert "singular" not in line


@pytest.mark.slow
def test_an_interrupted_sweep_keeps_its_finished_points_and_resumes(tmp_path):
    argv = ("sweep", "vis-kinematic-x", "--vary", "system.params.L=0.4:0.6:3", "--intervals", "30", "--workers", "0",
            "--no-verify", "-o", "sw")
    proc = _cli(tmp_path, *argv)
    _wait_for(proc, "[1/3]")  # the first point is finished and written
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted by SIGINT" in err and "Traceback" not in err
    finished = {p.name: _digest(p) for p in (tmp_path / "sw" / "points").glob("*.json")}
    assert len(finished) >= 1
    again = subprocess.run([sys.executable, "-m", "snakeplan.cli", *argv, "--quiet"], cwd=tmp_path,
                           env=_env(tmp_path), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{len(finished)} finished before" in again.stdout
    for name, digest in finished.items():  # resumed: the finished points' files are as they were
        assert _digest(tmp_path / "sw" / "points" / name) == digest


# -- found in review: interrupts in CVODES, between write and verify; paths by real name --------
@pytest.mark.slow
def test_an_interrupt_inside_cvodes_is_an_interrupt(tmp_path):
    import time

    proc = _cli(tmp_path, "evaluate", "table1-kinodynamic-1", "--cycles", "1000", "--full-model")
    time.sleep(1.5)  # CasADi is loaded and CVODES integrates 1000 cycles (several seconds)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert _one_error_line(err).startswith("snakeplan: interrupted by SIGINT")
    assert out == ""


def test_an_interrupt_during_verification_leaves_the_existing_file(tmp_path, capsys, monkeypatch):
    from snakeplan.verification import checks as verify_module
    from snakeplan.errors import Interrupted

    monkeypatch.chdir(tmp_path)
    good = tmp_path / "good.json"
    good.write_text('{"schema": "snakeplan.solution/1", "status": {"success": true}}')
    before = _digest(good)

    def interrupted(*args, **kw):
        raise Interrupted(signal.SIGINT)

    monkeypatch.setattr(verify_module, "verify", interrupted)
    code, _, err = _run_main(capsys, "solve", "vis-dynamic-y", "--intervals", "40", "-o", "good.json", "--quiet")
    assert code == 130
    assert _digest(good) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.json"]  # no temporary file left


def test_an_input_named_with_a_control_character_is_never_overwritten(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    name = "tab\tp.toml"
    shutil.copy(PROBLEMS / "vis-dynamic-y.toml", tmp_path / name)
    before = _digest(tmp_path / name)
    code, _, err = _run_main(capsys, "solve", name, "-o", name, "--force")
    assert code == 2 and "is the input file" in _one_error_line(err)
    assert _digest(tmp_path / name) == before


@pytest.mark.parametrize("argv", [
    ("solve", "vis-dynamic-y", "-o", "same.png", "--plot", "same.png"),
    ("plot", "motion", "table1-dynamic-1", "-o", "a.gif", "--animate", "./a.gif"),
])
def test_two_outputs_of_one_command_never_share_a_path(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run_main(capsys, *argv)
    assert code == 2 and "is also the command's output" in _one_error_line(err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, words", [
    (("plan", "--goal", "1,0,0", "--tolerance", "1e300"), "plan tolerance must be in (0, 0.1]"),
    (("plan", "--goal", "1e308,0,0"), "farther than 10000 m"),
    (("plan", "--goal", "1,,0,0"), "expects three numbers"),
    (("plan", "--goal", "1,0,0", "--families", ""), "unknown plan families"),
    (("evaluate", "--expr", "sin(t)", "--expr", "cos(t)", "--period", "1e-300"), "--period"),
])
def test_plan_and_evaluate_numbers_out_of_range_are_refused(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run_main(capsys, *argv)
    assert code == 2 and words in _one_error_line(err)
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_picture_onto_a_symlink_is_refused_before_any_point(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "target.png").write_bytes(b"\x89PNG keep")
    (tmp_path / "link.png").symlink_to(tmp_path / "target.png")
    code, _, err = _run_main(capsys, "sweep", "vis-kinematic-x", "--vary", "system.params.L=0.5", "--workers", "0",
                             "--plot", "link.png", "-o", "sw")
    assert code == 2 and "symbolic link" in _one_error_line(err)
    assert not (tmp_path / "sw").exists() and (tmp_path / "target.png").read_bytes() == b"\x89PNG keep"
