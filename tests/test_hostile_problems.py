"""Untrusted problem files and hostile input: no code runs, nothing is overwritten, and every
refusal is one line naming the file, the key and the reason (files only under tmp_path)."""

import json
import math
import os
import re
import signal
import tomllib
from pathlib import Path

import casadi as ca
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeplan as sp
from snakeplan import problems
from snakeplan.bounds import MAX_FILE_BYTES, MAX_PROBLEM_BYTES
from snakeplan.cli import main
from snakeplan.planning import load_plan_problem
from snakeplan.schema.ipopt import OPTIONS, check_ipopt_options, markdown_table
from snakeplan.schema.keys import _BOX, _NUMBER
from snakeplan.schema.problem import Problem

GOOD = '''schema = "snakeplan.problem/1"
description = "test"
[system]
name = "variable_inertia_snakeboard"
[gait]
family = "kinematic"
period = 6.0
[transcription]
intervals = 12
'''


def write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(fn, *args, **kwargs) -> str:
    """The message of the InputError ``fn`` raises; it must be one line."""
    with pytest.raises(sp.InputError) as exc:
        fn(*args, **kwargs)
    message = str(exc.value)
    assert "\n" not in message, message
    return message


# ---- the [solver] ipopt allowlist -----------------------------------------------------------

#: (option, TOML value, pattern of the reason); each refused from a file and from --set.
REFUSED = [
    ("hsllib", '"/nonexistent/evil.so"', r"refused: names a shared library"),
    ("pardisolib", '"/nonexistent/evil.so"', r"refused: names a shared library"),
    ("output_file", '"OUT"', r"refused: names a file IPOPT truncates"),
    ("option_file_name", '"OUT"', r"refused: names a file IPOPT reads"),
    ("print_options_documentation", '"yes"', r"refused: prints IPOPT's whole option documentation"),
    ("derivative_test", '"second-order"', r"refused: runs IPOPT's derivative checker"),
    ("derivative_test_tol", "1e-4", r"refused: runs IPOPT's derivative checker"),
    ("ma57_pivtol", "1e-8", r"refused: an option of an HSL linear solver"),
    ("linear_solver", '"ma27"', r"refused value 'ma27': an HSL solver.*allowed: mumps, spral"),
    ("linear_solver", '"pardiso"', r"refused value 'pardiso'"),
    ("nlp_scaling_method", '"equilibration-based"', r"refused value .*HSL's MC19"),
    ("max_iters", "10", (r"not an IPOPT option snakeplan allows \(did you mean 'max_iter'\?\); allowed: "
                        r"accept_every_trial_step, acceptable_compl_inf_tol, .*, tol, ")),
    ("colour", "1", r"not an IPOPT option snakeplan allows; allowed: "),
    ("max_iter", '"many"', r"must be an integer in \[0, 100000\], got 'many'"),
    ("max_iter", "2.5", r"must be an integer in \[0, 100000\], got 2.5"),
    ("tol", '"small"', r"must be a number in \(0, inf\), got 'small'"),
    ("tol", "true", r"must be a number in \(0, inf\), got True"),
    ("tol", "nan", r"must be a number in \(0, inf\), got nan"),
    ("sb", "1", r"must be one of yes, no \(or true, false\), got 1"),
    ("mu_strategy", '"fast"', r"must be one of monotone, adaptive, got 'fast'"),
    ("print_level", "13", r"must be an integer in \[0, 12\], got 13"),
    ("max_iter", "1000000", r"must be an integer in \[0, 100000\]"),
    ("tol", "-1.0", r"must be a number in \(0, inf\), got -1.0"),
    ("tol", "0", r"must be a number in \(0, inf\), got 0"),
    ("bound_frac", "0.9", r"must be a number in \(0, 0.5\], got 0.9"),
    ("mumps_mem_percent", "1000000000", r"must be an integer in \[0, 10000\]"),
    ("limited_memory_max_history", "100000", r"must be an integer in \[0, 100\]"),
    ("max_wall_time", "inf", r"must be a number in \(0, 1e\+20\], got inf"),
    ("min_refinement_steps", "20", r"min_refinement_steps \(20\) must be <= max_refinement_steps \(10\)"),
]


@pytest.mark.parametrize("name,value,reason", REFUSED, ids=[f"{n}={v}" for n, v, _ in REFUSED])
def test_a_refused_ipopt_option_in_a_file_names_the_key_and_the_reason(tmp_path, name, value, reason):
    victim = tmp_path / "OUT"
    victim.write_text("precious")
    value = value.replace("OUT", str(victim))
    path = write(tmp_path, GOOD + f'[solver]\nipopt = {{ linear_solver = "mumps", {name} = {value} }}\n'
                 if name != "linear_solver" else GOOD + f"[solver]\nipopt = {{ {name} = {value} }}\n")
    message = refused(sp.load_problem, path)
    assert re.search(rf"bad.toml: key solver.ipopt.{name}: {reason}", message), message
    assert victim.read_text() == "precious"


@pytest.mark.parametrize("name,value,reason", REFUSED, ids=[f"{n}={v}" for n, v, _ in REFUSED])
def test_a_refused_ipopt_option_from_set_names_the_key_and_the_reason(tmp_path, name, value, reason):
    victim = tmp_path / "OUT"
    victim.write_text("precious")
    parsed = problems.parse_value(value.replace("OUT", str(victim)))
    path = write(tmp_path, GOOD)
    for overrides in ({f"solver.ipopt.{name}": parsed}, {"solver.ipopt": {name: parsed}}):
        message = refused(sp.load_problem, path, overrides)
        assert re.search(rf"bad.toml: key solver.ipopt.{name}: {reason}", message), message
    message = refused(sp.load_problem, "vis-kinematic-x", {f"solver.ipopt.{name}": parsed})
    assert re.search(rf"key solver.ipopt.{name}: {reason}", message), message
    assert victim.read_text() == "precious"


def test_allowed_ipopt_options_load_from_a_file_and_from_set_as_ipopt_takes_them(tmp_path):
    path = write(tmp_path, GOOD + '[solver]\nipopt = { tol = 1, sb = true, mu_strategy = "monotone" }\n')
    p = sp.load_problem(path, {"solver.ipopt.max_iter": 300, "solver.ipopt.acceptable_tol": 1e-6})
    assert p.solver == {"tol": 1.0, "sb": "yes", "mu_strategy": "monotone", "max_iter": 300, "acceptable_tol": 1e-6}
    assert isinstance(p.solver["tol"], float)
    again = write(tmp_path, problems.problem_to_toml(p), "again.toml")
    assert sp.load_problem(again) == p


def _samples(option):
    """Values of an option to try on IPOPT: every choice, or its closed ends and a middle."""
    if option.kind == "choice":
        return list(option.choices)
    out = [v for v, is_open in ((option.low, option.open_low), (option.high, option.open_high))
           if v is not None and not is_open]
    lo, hi = option.low, option.high
    out.append((lo + hi) / 2 if lo is not None and hi is not None else lo + 1 if lo is not None
               else hi - 1 if hi is not None else 1.0)
    return [int(v) if option.kind == "int" else float(v) for v in out]


def test_every_allowed_option_and_value_is_accepted_by_this_ipopt():
    """The table names real options with valid values of this CasADi build (a typo in it would
    only show as Invalid_Option at solve time)."""
    x = ca.SX.sym("x", 2)
    nlp = {"x": x, "f": (x[0] - 1) ** 2 + (x[1] - 2) ** 2, "g": x[0] + x[1]}
    bad = []
    for name, option in OPTIONS.items():
        for value in _samples(option):
            opts = {name: value, **({"linear_solver": "spral"} if name.startswith("spral") else {})}
            try:
                opts = check_ipopt_options(opts)
            except sp.InputError:  # an order IPOPT requires between two options (ORDERED)
                continue
            S = ca.nlpsol("s", "ipopt", nlp, {"ipopt": {"print_level": 0, "sb": "yes", "max_iter": 50, **opts},
                                              "print_time": False})
            S(x0=[0, 0], lbg=-10, ubg=1)
            if S.stats()["return_status"] in ("Invalid_Option", "Unrecoverable_Exception"):
                bad.append((name, value))
    assert not bad


def test_the_readme_lists_exactly_the_allowed_options():
    readme = (Path(problems.__file__).parents[2] / "problems" / "README.md").read_text()
    section = readme.split("<!-- ipopt-options:begin -->\n")[1].split("<!-- ipopt-options:end -->")[0]
    assert section == markdown_table()
    assert set(re.findall(r"^\| `(\w+)` \|", section, re.MULTILINE)) == set(OPTIONS)


# ---- sizes ----------------------------------------------------------------------------------

SIZES = [
    ("intervals = 12", "intervals = 2001", r"key transcription.intervals: must be <= 2000"),
    ("intervals = 12", "intervals = 3", r"key transcription.intervals: must be >= 4, got 3"),
    ("intervals = 12", "intervals = 12\ndegree = 10", r"key transcription.degree: must be <= 9"),
    ("intervals = 12", "intervals = 12\ndegree = 0", r"key transcription.degree: must be >= 1"),
    ("period = 6.0", "period = 6.0\ncycles = 1001", r"key gait.cycles: must be <= 1000"),
    ("period = 6.0", "period = 6.0\ncycles = 0", r"key gait.cycles: must be >= 1"),
    ("intervals = 12", "intervals = 2000", None),  # with cycles = 11 below
    ("period = 6.0", "period = 1e-9", r"key gait.period: must be finite and in \[0.001, 10000\] s, got 1e-09"),
    ("period = 6.0", "period = 1e5", r"key gait.period: must be finite and in \[0.001, 10000\] s"),
    ("period = 6.0", "period = inf", r"key gait.period: must be finite and in \[0.001, 10000\] s, got inf"),
    ("intervals = 12", "intervals = 12\n[solver]\nstarts = 101", r"key solver.starts: must be <= 100"),
    ("intervals = 12", "intervals = 12\n[solver]\nstarts = -1", r"key solver.starts: must be >= 0"),
    ("intervals = 12", "intervals = 12\n[solver]\nseed = -1", r"key solver.seed: must be >= 0"),
]


@pytest.mark.parametrize("old,new,pattern", SIZES)
def test_a_size_past_its_bound_is_refused_before_anything_is_built(tmp_path, old, new, pattern):
    text = GOOD.replace(old, new, 1)
    if pattern is None:  # 2000 intervals x 11 cycles: over MAX_TRANSCRIBED_INTERVALS
        text = text.replace("period = 6.0", "period = 6.0\ncycles = 11")
        pattern = (r"key transcription.intervals: 2000 intervals x 11 cycles = 22000 transcribed intervals "
                   r"\(about 1,320,000 NLP variables\) is more than snakeplan's bound of 20000")
    message = refused(sp.load_problem, write(tmp_path, text))
    assert re.search(r"bad.toml: " + pattern, message), message


def test_sizes_past_their_bounds_are_refused_by_set_and_by_the_python_api(tmp_path):
    path = write(tmp_path, GOOD)
    assert "must be <= 2000" in refused(sp.load_problem, path, {"transcription.intervals": 10**6})
    assert "must be <= 1000" in refused(sp.load_problem, path, {"gait.cycles": 10**9})
    for kwargs, pattern in [({"intervals": 2001}, "key intervals: must be <= 2000"),
                            ({"degree": 10}, "key degree: must be <= 9"),
                            ({"cycles": 1001}, "key cycles: must be <= 1000"),
                            ({"intervals": 2000, "cycles": 11}, "22000 transcribed intervals"),
                            ({"starts": 101}, "key starts: must be <= 100"),
                            ({"period": 1e-9}, r"key period: must be finite and in \[0.001, 10000\]"),
                            ({"period": math.nan}, "key period"),
                            ({"seed": -1}, "key seed: must be an integer >= 0"),
                            ({"rho0": math.inf}, "rho0 must be finite"),
                            ({"name": "a\ud800"}, "key name: must be Unicode text")]:
        assert re.search(pattern, refused(Problem, **kwargs))
    assert "effort must be finite" in refused(sp.Objective, effort=math.inf)
    assert "target_weights must be three finite" in refused(sp.Objective, target_weights=(1.0, math.nan, 1.0))
    assert "singularity_margin must be finite" in refused(sp.Limits, singularity_margin=math.inf)
    assert "rho_max must be finite" in refused(sp.Limits, rho_max=math.inf)
    with pytest.raises(sp.InputError, match="limits.alpha must be finite"):
        sp.Limits(alpha=(-math.inf, 1.0))
    assert Problem(intervals=40.0).intervals == 40 and isinstance(Problem(intervals=40.0).intervals, int)


def test_a_plan_goal_max_cycles_is_bounded(tmp_path):
    path = write(tmp_path, GOOD + "[goal]\npose = [1.0, 0.0, 0.0]\nmax_cycles = 1001\n")
    assert "bad.toml: key goal.max_cycles: must be <= 1000" in refused(load_plan_problem, path)
    assert "key goal.max_cycles: must be >= 1" in refused(load_plan_problem, path, {"goal.max_cycles": 0})


# ---- the file itself ------------------------------------------------------------------------

@pytest.fixture
def alarm():
    """Fail instead of hanging if a read blocks (opening a FIFO would)."""
    def hang(signum, frame):
        raise AssertionError("reading the problem file blocked")
    previous = signal.signal(signal.SIGALRM, hang)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def test_a_directory_is_not_a_problem_file(tmp_path):
    (tmp_path / "dir.toml").mkdir()
    assert refused(sp.load_problem, tmp_path / "dir.toml").endswith("dir.toml: is a directory, not a problem file")
    assert refused(sp.load_problem, tmp_path).endswith(": is a directory, not a problem file")
    assert "no such problem file" in refused(sp.load_problem, tmp_path / "missing.toml")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_refused_without_opening_it(tmp_path, alarm):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    assert "fifo.toml: not a regular file (a FIFO, device or socket): refused without opening it" in \
        refused(sp.load_problem, fifo)


@pytest.mark.parametrize("content,pattern", [
    (b'schema = "snakeplan.problem/1"\x00\x01\x02', r"bad.toml: a binary file, not TOML text \(a NUL byte at offset 30\)"),
    (b'name = "caf\xe9"\n', r"bad.toml: not UTF-8 text \(byte 0xe9 at offset 11\)"),
    (b"\xff\xfe\x00s\x00c", r"bad.toml: a binary file"),
    (b"a = " + b"[" * 5000 + b"]" * 5000, r"bad.toml: not valid TOML \(arrays or tables nested too deeply\)"),
    (b'a = "unterminated\n', r"bad.toml: not valid TOML \(.*\(at line 1, column \d+\)\)"),
    (b"a = " + b"1" * 5000, r"bad.toml: an integer of more than 4300 digits \(far beyond any number a key takes\)$"),
    (b'schema = "snakeplan.problem/1"\n[transcripton]\nintervals = 4\n',
     r"bad.toml: unknown key 'transcripton' \(did you mean 'transcription'\?\); valid keys: schema"),
    (b'schema = "snakeplan.problem/1"\n[gait]\nperiodd = 4\n',
     r"bad.toml: unknown key 'gait.periodd' \(did you mean 'period'\?\); valid keys of \[gait\]"),
])
def test_binary_non_utf8_deep_and_malformed_files_are_one_line_errors(tmp_path, content, pattern):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    message = refused(sp.load_problem, path)
    assert re.search(pattern, message), message


def test_a_huge_file_is_refused_from_its_size_before_reading(tmp_path):
    """A problem file is read up to MAX_PROBLEM_BYTES (1 MiB), not the 256 MiB of a solution
    file: a 40 MB rest_at of 10^7 entries took 27 s and 1.3 GB to be refused."""
    assert MAX_PROBLEM_BYTES == 2**20 < MAX_FILE_BYTES
    for size in (MAX_PROBLEM_BYTES + 1, MAX_FILE_BYTES + 1):
        path = tmp_path / "huge.toml"
        with open(path, "wb") as f:
            f.truncate(size)  # sparse: no disk used
        assert f"huge.toml: {size} bytes is more than snakeplan reads ({MAX_PROBLEM_BYTES} bytes)" in \
            refused(sp.load_problem, path)


def test_a_path_with_a_line_break_stays_one_line(tmp_path):
    path = write(tmp_path, GOOD.replace("period = 6.0", "period = -6.0"), "evil\nname.toml")
    assert "evil\\nname.toml" in refused(sp.load_problem, path)


def test_unknown_set_keys_suggest_the_key_meant():
    assert "unknown key 'intervals' (did you mean 'transcription.intervals'?)" in \
        refused(sp.load_problem, "vis-kinematic-x", {"intervals": 40})
    assert "unknown key 'transcription.interval' (did you mean 'transcription.intervals'?)" in \
        refused(sp.load_problem, "vis-kinematic-x", {"transcription.interval": 40})


# ---- writing files back -----------------------------------------------------------------------

HOSTILE = ['a\nb', '"""', "'''", "\\", "\\u0041", "\x00", "\x1b[31mred\x1b[0m", "\x7f", "\u0085\u2028\u2029",
           '\n[system]\nname = "snakeboard"', "tab\there", "\U0001F40D", "\r\n", "\ufeff"]


@pytest.fixture(scope="module")
def shipped():
    return sp.load_problem("vis-kinematic-x")


@pytest.mark.parametrize("text", HOSTILE)
def test_hostile_strings_round_trip_through_problem_to_toml(shipped, text):
    p = shipped.replace(name=text, description=text)
    toml = problems.problem_to_toml(p)
    assert all(ch.isprintable() or ch == "\n" for ch in toml)  # no terminal escapes, no stray line breaks
    data = tomllib.loads(toml)
    assert data["name"] == text and data["description"] == text and data["system"]["name"] == p.system
    assert problems.problem_from_dict(data) == p


@settings(max_examples=60, deadline=None)
@given(name=st.text(max_size=40), description=st.text(max_size=40))
def test_any_name_and_description_round_trip_through_problem_to_toml(name, description):
    p = sp.load_problem("vis-kinematic-x").replace(name=name, description=description)
    data = tomllib.loads(problems.problem_to_toml(p))
    assert (data["name"], data["description"]) == (name, description)
    assert problems.problem_from_dict(data) == p


def test_show_writes_valid_toml_for_a_description_with_a_line_break(capsys):
    assert main(["show", "vis-kinematic-x", "--set", 'description="a\\nb\\u001b[2J"']) == 0
    out = capsys.readouterr().out
    assert tomllib.loads(out)["description"] == "a\nb\x1b[2J"
    assert "\x1b" not in out


# ---- the escape hatch -----------------------------------------------------------------------

def test_unchecked_ipopt_is_for_python_only_and_never_written(tmp_path):
    hatch = {"linear_solver": "ma27", "hsllib": str(tmp_path / "libhsl.so"), "output_file": str(tmp_path / "x")}
    p = Problem(intervals=12, solver={"max_iter": 50}, unchecked_ipopt=hatch)
    assert p.unchecked_ipopt == hatch and p.solver == {"max_iter": 50}
    assert p.replace(name="other").unchecked_ipopt == hatch
    assert p == p.replace(unchecked_ipopt={})  # not part of the problem's identity
    toml = problems.problem_to_toml(p)
    written = json.dumps(p.to_dict())
    for needle in ("hsllib", "ma27", "output_file", "unchecked", str(tmp_path)):
        assert needle not in toml and needle not in written
    assert "solver.ipopt.hsllib: refused" in refused(Problem, solver={"hsllib": "/x.so"})
    assert "unchecked_ipopt" not in problems.KEYS["solver"]
    path = write(tmp_path, GOOD + '[solver]\nunchecked_ipopt = { hsllib = "/x.so" }\n')
    assert "unknown key 'solver.unchecked_ipopt'" in refused(sp.load_problem, path)


# ---- the command line -----------------------------------------------------------------------

@pytest.mark.parametrize("argv,needle", [
    (["solve", "FILE"], "key solver.ipopt.hsllib: refused"),
    (["solve", "vis-kinematic-x", "--set", 'solver.ipopt.output_file="OUT"'], "key solver.ipopt.output_file: refused"),
    (["solve", "vis-kinematic-x", "--set", "solver.ipopt.print_level=99"], "key solver.ipopt.print_level: must be"),
    (["show", "vis-kinematic-x", "--set", "transcription.intervals=100000"], "key transcription.intervals: must be <="),
    (["solve", "DIR"], "is a directory"),
])
def test_hostile_input_on_the_command_line_is_exit_2_one_line(tmp_path, capsys, argv, needle):
    victim = tmp_path / "OUT"
    victim.write_text("precious")
    path = write(tmp_path, GOOD + '[solver]\nipopt = { linear_solver = "ma27", hsllib = "/nonexistent/evil.so" }\n')
    argv = [a.replace("FILE", str(path)).replace("OUT", str(victim)).replace("DIR", str(tmp_path)) for a in argv]
    code = main(argv + ["-o", str(tmp_path / "sol.json")] if argv[0] == "solve" else argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert victim.read_text() == "precious" and not (tmp_path / "sol.json").exists()


# ---- every list is bounded, every number in range, every message short -------------------------

PLAN = GOOD + "[goal]\npose = [1.0, 0.0, 0.0]\n"
ONE_PER_BASE = r"must have 2 values, one per base variable of variable_inertia_snakeboard \(alpha1, alpha2\), got "

#: (key, value, pattern of the message after "bad.toml: "); the goal keys load as a plan.
LISTS = [
    ("gait.rest_at", [0.0] * 65, (r"key gait.rest_at: has 65 entries, more than 64 \(snakeplan's bound on the base "
                                 r"variables of a robot\)")),
    ("gait.rest_at", [0.0] * 3, r"key gait.rest_at: " + ONE_PER_BASE + "3"),
    ("gait.rest_at", [], r"key gait.rest_at: " + ONE_PER_BASE + "0"),
    ("gait.rest_at", [math.nan, 0.0], r"key gait.rest_at\[0\]: must be finite, got nan$"),
    ("gait.rest_at", [0.0, 10**400], r"key gait.rest_at\[1\]: must be in \[-10, 10\] rad, got an integer of 1329 bits"),
    ("gait.rest_at", [0.0, 1.3], (r"key gait.rest_at\[1\]: 1.3 rad is outside the joint box limits.alpha \[-1.2, 1.2\] "
                                 r"of alpha2")),
    ("limits.alpha", [[-1.0, 1.0]] * 65, r"key limits.alpha: has 65 pairs, more than 64"),
    ("limits.alpha", [[-1.0, 1.0]] * 3, (r"key limits.alpha: gives 3 pairs; variable_inertia_snakeboard has 2 base "
                                        r"variables \(alpha1, alpha2\): give one pair for all or one per base variable")),
    ("objective.target", [1.0, 0.0, 0.0, 0.0], (r"key objective.target: must be three numbers \[x, y, theta\], "
                                               r"got \[1.0, 0.0, 0.0, 0.0\]$")),
    ("objective.target_weights", [1.0] * 10**5, (r"key objective.target_weights: must be three numbers \[x, y, theta\], "
                                                r"got \[1.0, 1.0, .*\.\.\. \(100000 entries\)$")),
    ("goal.families", ["kinematic"] * 4, (r"key goal.families: has 4 entries, more than 3 \(the 3 plan families, each "
                                         r"once\)")),
    ("goal.families", ["dynamic", "dynamic"], r"key goal.families: lists 'dynamic' twice"),
    ("goal.families", [], r"key goal.families: must list at least one family; valid: kinematic, dynamic, kinodynamic"),
    ("goal.families", ["x" * 10**5], r"key goal.families: unknown plan families \['xxxx*\.\.\. \(1 entry\); valid: "),
    ("goal.obstacles", [[5.0, 5.0, 0.1]] * 101, (r"key goal.obstacles: has 101 entries, more than 100 \(snakeplan's bound "
                                                r"on the obstacles of a plan\)")),
    ("goal.obstacles", [[5.0, 5.0, -0.1]], (r"key goal.obstacles\[0\]: the radius must be in \(0, 10000\] m, "
                                           r"got \[5.0, 5.0, -0.1\]")),
    ("goal.obstacles", [[math.inf, 5.0, 0.1]], r"key goal.obstacles\[0\]: the centre must be finite, got \[inf, 5.0, 0.1\]"),
    ("goal.junction", [0.0] * 65, r"key goal.junction: has 65 entries, more than 64"),
    ("goal.junction", [0.0] * 3, r"key goal.junction: " + ONE_PER_BASE + "3"),
    ("goal.junction", [0.0, 5.0], r"key goal.junction\[1\]: 5 rad is outside the joint box limits.alpha"),
    ("goal.pose", [1e5, 0.0, 0.0], r"key goal.pose: must be in \[-10000, 10000\] \(m, m, rad\), got \[100000.0, 0.0, 0.0\]"),
    ("goal.start", [0.0, math.nan, 0.0], r"key goal.start: must be finite, got \[0.0, nan, 0.0\]"),
    ("goal.tolerance", 1.0, r"key goal.tolerance: must be in \(0, 0.1\] m and rad, got 1.0"),
    ("goal.strategy", "zigzag", r"key goal.strategy: unknown plan strategy 'zigzag'; valid: auto, direct, turn-move-turn"),
]


def load_any(path, overrides):
    """The problem of ``path`` with ``overrides``: a plan if any key is of [goal]."""
    if any(k.startswith("goal") for k in overrides):
        return load_plan_problem(path, overrides)
    return sp.load_problem(path, overrides)


@pytest.mark.parametrize("key,value,pattern", LISTS, ids=[f"{k}-{i}" for i, (k, _, _) in enumerate(LISTS)])
def test_every_list_is_bounded_and_sized_to_the_system_before_anything_is_built(tmp_path, key, value, pattern):
    path = write(tmp_path, PLAN if key.startswith("goal") else GOOD)
    message = refused(load_any, path, {key: value})
    assert re.search(r"bad.toml: " + pattern, message), message
    assert len(message) <= 300, message


def test_a_rest_at_of_a_million_nans_is_refused_at_once_in_one_short_line(tmp_path):
    """The reviewer's files: a rest_at of 10^6 NaNs (a 5 MB message saying "must be a list of
    numbers"), 300 000 bogus families (a 2.7 MB message), a rest_at that fills a whole
    1 MiB file."""
    import time

    path = write(tmp_path, GOOD)
    start = time.perf_counter()
    message = refused(sp.load_problem, path, {"gait.rest_at": [math.nan] * 10**6})
    assert message.endswith("key gait.rest_at: has 1000000 entries, more than 64 (snakeplan's bound on the base "
                            "variables of a robot)"), message
    message = refused(load_plan_problem, write(tmp_path, PLAN, "plan.toml"), {"goal.families": ["bogus"] * 300_000})
    assert message.endswith("key goal.families: has 300000 entries, more than 3 (the 3 plan families, each once)")
    full = write(tmp_path, GOOD.replace("[gait]", "[gait]\nrest_at = [" + "0," * 400_000 + "]"), "full.toml")
    assert full.stat().st_size <= MAX_PROBLEM_BYTES
    assert "key gait.rest_at: has 400000 entries, more than 64" in refused(sp.load_problem, full)
    assert time.perf_counter() - start < 5
    assert refused(sp.load_problem, path, {"gait.rest_at": [math.nan, math.nan]}).endswith(
        "key gait.rest_at[0]: must be finite, got nan")


#: A value of each shape that is not finite, and one beyond the float range.
NOT_FINITE = {_NUMBER: math.nan, "a list of numbers": [0.0, -math.inf], "three numbers [x, y, theta]":
              [0.0, math.inf, 0.0], _BOX: [math.nan, 1.0], "a list of [x, y, radius] triples": [[0.0, math.nan, 1.0]]}
HOSTILE_VALUES = [math.nan, math.inf, -math.inf, 10**400, -(10**5000), 1e308, "", "x" * 10**5, "\x1b[2J\n",
                  [[[1]]], [math.nan] * 10**5, {"a": {"b": [10**400]}}, [], True, ["x" * 10**5] * 3]


@pytest.mark.parametrize("key", sorted(problems.TYPES))
def test_any_hostile_value_of_any_key_is_one_short_line_with_the_right_reason(tmp_path, key):
    path = write(tmp_path, PLAN if key.startswith("goal") else GOOD)
    for value in HOSTILE_VALUES:
        try:
            load_any(path, {key: value})
        except sp.InputError as exc:
            message = str(exc)
            assert "\n" not in message and (len(message) <= 400 or "; allowed: " in message), message
            assert key.split(".")[-1] in message, message
        # an accepted value is one the key takes (a string for a name, a bool for a flag)
    if problems.TYPES[key] in NOT_FINITE:
        message = refused(load_any, path, {key: NOT_FINITE[problems.TYPES[key]]})
        assert f"key {key}" in message and "must be finite" in message, message


LIMITS = [
    ("limits.alpha", [-1e308, 1e308], r"key limits.alpha: must be in \[-10, 10\] rad, got \[-1e\+308, 1e\+308\]"),
    ("limits.alpha", [[-1.0, 1.0], [-11.0, 1.0]], r"key limits.alpha\[1\]: must be in \[-10, 10\] rad"),
    ("limits.alpha", [1.0, -1.0], r"key limits.alpha: must have low < high, got \[1.0, -1.0\]"),
    ("limits.alpha_dot", [-1e4, 1e4], r"key limits.alpha_dot: must be in \[-1000, 1000\] rad/s"),
    ("limits.alpha_ddot", [-1e7, 1e7], r"key limits.alpha_ddot: must be in \[-1e\+06, 1e\+06\] rad/s\^2"),
    ("limits.singularity_margin", 4.0, r"key limits.singularity_margin: must be in \[0, 3.14159\] rad, got 4.0"),
    ("limits.rho_max", 1e7, r"key limits.rho_max: must be in \(0, 1e\+06\], got 10000000.0"),
    ("limits.rho_max", 0, r"key limits.rho_max: must be in \(0, 1e\+06\], got 0"),
    ("limits.rho_max", 10**400, r"key limits.rho_max: must be in \(0, 1e\+06\], got an integer of 1329 bits"),
    ("gait.rho0", -(10**400), r"key gait.rho0: must be in \[-1.79769e\+308, 1.79769e\+308\], got an integer of 1329 bits"),
    ("gait.kinodynamic_fraction", 0.5, r"key gait.kinodynamic_fraction: must be in \[0, 0.5\), got 0.5"),
    ("objective.effort", 1e7, r"key objective.effort: must be in \[0, 1e\+06\]"),
    ("objective.maximize", "--x", r"key objective.maximize: must be one of x, y, theta, -x, -y, -theta, got '--x'"),
    ("solver.seed", 2**64, r"key solver.seed: must be >= 0 and < 2\*\*63, got 18446744073709551616"),
]


@pytest.mark.parametrize("key,value,pattern", LIMITS, ids=[f"{k}-{i}" for i, (k, _, _) in enumerate(LIMITS)])
def test_limits_and_numbers_past_their_range_are_refused_at_load_naming_the_key(tmp_path, key, value, pattern):
    message = refused(sp.load_problem, write(tmp_path, GOOD), {key: value})
    assert re.search(r"bad.toml: " + pattern, message), message


def test_limits_past_their_range_are_refused_by_the_python_api_and_by_solve(tmp_path, capsys):
    for kwargs, pattern in [({"alpha": (-1e308, 1e308)}, r"limits.alpha must lie within \[-10, 10\] rad"),
                            ({"alpha_dot": ((-1, 1), (-2e3, 1))}, r"limits.alpha_dot\[1\] must lie within \[-1000, 1000\]"),
                            ({"alpha": (0, 10**400)}, r"limits.alpha must lie within .*got \(0, an integer of 1329 bits\)"),
                            ({"singularity_margin": 10**400}, r"singularity_margin must be in \[0, 3.14159\] rad"),
                            ({"alpha": [[-1, 1]] * 65}, "limits.alpha has 65 pairs, more than 64")]:
        assert re.search(pattern, refused(sp.Limits, **kwargs))
    assert "rest_at has 1000000 values, more than 64" in refused(Problem, rest_at=[math.nan] * 10**6)
    assert "rest_at must be finite, got (nan, 0.0)" in refused(Problem, rest_at=(math.nan, 0.0))
    assert "rest_at needs 2 values" in refused(Problem(rest_at=(0.0, 0.0, 0.0)).build_system)
    assert "rho0 must be in [-1.79769e+308, 1.79769e+308], got an integer of 1329 bits" in refused(Problem, rho0=10**400)
    assert "key seed: must be an integer >= 0 and < 2**63" in refused(Problem, seed=2**63)
    assert "objective maximize must be one of" in refused(sp.Objective, maximize=3)
    code = main(["solve", "vis-kinematic-x", "--set", "limits.alpha=[-1e308,1e308]", "-o", str(tmp_path / "s.json")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "key limits.alpha: must be in [-10, 10] rad" in err, err
    assert not (tmp_path / "s.json").exists()


def test_a_whole_table_given_to_set_says_that_tables_take_their_keys_one_by_one(tmp_path, capsys):
    path = write(tmp_path, GOOD)
    message = refused(sp.load_problem, path, {"solver": problems.parse_value('{ipopt={output_file="x"}}')})
    assert message.endswith("bad.toml: key solver: is a table, whose keys are set one by one (solver.KEY=VALUE; "
                            "IPOPT options: solver.ipopt.NAME=VALUE); valid keys of [solver]: starts, seed, ipopt")
    assert "did you mean" not in message
    assert "key gait: is a table, whose keys are set one by one (gait.KEY=VALUE)" in \
        refused(sp.load_problem, path, {"gait": {"period": 3.0}})
    assert "key system.robot.base: a robot table is set whole" in \
        refused(sp.load_problem, path, {"system.robot.base": ["a"]})
    assert main(["show", str(path), "--set", 'solver={ipopt={output_file="x"}}']) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "key solver: is a table" in err and not (tmp_path / "x").exists()


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e400", "1" * 5000, "-" + "9" * 100, "[[[1]]]", '""', "''",
                                   "", "[]", "{}", "[" * 3000 + "]" * 3000, '"\\u001b[2J"', "true", "[nan, 1]"])
def test_odd_set_values_on_the_command_line_are_exit_2_one_line_never_a_traceback(capsys, value):
    for key in ("gait.period", "gait.rest_at", "limits.alpha", "limits.rho_max", "objective.target", "solver.seed",
                "system.params.L", "solver.ipopt.tol", "transcription.intervals", "gait.family", "name"):
        code = main(["show", "vis-kinematic-x", "--set", f"{key}={value}"])
        captured = capsys.readouterr()
        assert "Traceback" not in captured.err
        if code == 0:  # a value the key takes (a string name)
            assert tomllib.loads(captured.out)
            continue
        assert code == 2 and captured.err.count("\n") == 1 and len(captured.err) <= 400, (key, captured.err)


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(st.dictionaries(st.sampled_from(sorted(k for k in problems.TYPES if not k.startswith("goal"))
                                       + ["system.params.L", "solver.ipopt.tol", "solver.ipopt.max_iter"]),
                       st.recursive(st.sampled_from([math.nan, math.inf, 10**400, 2**70, -1, 0, 1, 2.5, 0.5, True, "",
                                                     "x", "kinematic", "radau", "a\nb", 60, 1e-300, 1e308]),
                                    lambda c: st.lists(c, max_size=3), max_leaves=6), max_size=3))
def test_random_overrides_give_a_problem_that_round_trips_or_one_input_error_line(overrides):
    try:
        p = sp.load_problem("vis-kinematic-x", overrides)
    except sp.InputError as exc:
        assert "\n" not in str(exc) and len(str(exc)) <= 400, str(exc)
        return
    assert problems.problem_from_dict(tomllib.loads(problems.problem_to_toml(p))) == p
