"""Untrusted files: every malformed or hostile solution file is a one-line InputError that
names the file (and the key), raised before any system is built or any integration runs.

Reading (files.load_json): a directory, a FIFO (never opened: it would block), a file too
large, bytes that are not UTF-8, JSON nested 100 000 deep, millions of empty tables, NaN, a
key twice. Structure (structure.check_structure): a string or a boolean where a number
belongs, an infinite number, samples of different lengths, knots of the wrong shape, a claim
of absurd size (cycles 1e9), knots and limits of absurd magnitude, negative violations, a
success without a converged status, collocation points that are not the scheme's, base
names that are not the system's. Random edits of a written file, and extreme numbers at
random keys, never make verify fail otherwise than with an InputError or a report, and
never warn (hypothesis).
"""

import copy
import json
import os
import re
import threading
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import snakeplan as sp
import snakeplan.verification.checks as verify_module
from snakeplan import bounds, files
from snakeplan.bounds import (
    MAX_CYCLES,
    MAX_INTERVALS,
    MAX_JSON_CONTAINERS,
    MAX_JSON_DEPTH,
    MAX_TRANSCRIBED_INTERVALS,
)
from snakeplan.solution import SCHEMA, Solution, json_schema
from snakeplan.structure import check_structure, collocation_points
from snakeplan.verification import verify


def load_json(path):
    return files.load_json(path, SCHEMA)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """One small solved file for the module (N = 24: its prediction need not pass here)."""
    problem = sp.load_problem("vis-kinematic-x", {"transcription.intervals": 24})
    path = tmp_path_factory.mktemp("hostile") / "kin.json"
    sp.solve(problem).save(path)
    return path, json.loads(path.read_text())


def write(tmp_path, data, name="hostile.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


def variant(solved, edit):
    data = copy.deepcopy(solved[1])
    edit(data)
    return data


def refused(tmp_path, data, match, monkeypatch=None):
    """verify(file) raises an InputError matching ``match`` on one line naming the file,
    without building the system or integrating anything."""
    if monkeypatch is not None:
        def boom(*args, **kwargs):
            raise AssertionError("verify did work before refusing a malformed file")
        monkeypatch.setattr(sp.systems, "from_data", boom)
        monkeypatch.setattr(verify_module, "reduced_ivp", boom)
    path = write(tmp_path, data) if not isinstance(data, os.PathLike) else data
    with pytest.raises(sp.InputError, match=match) as exc:
        verify(path)
    msg = str(exc.value)
    assert msg.startswith(str(path)) and "\n" not in msg, msg
    return msg


# -- reading --------------------------------------------------------------------------------


def test_a_directory_is_refused(tmp_path):
    d = tmp_path / "folder.json"
    d.mkdir()
    refused(tmp_path, d, "is a directory")


def test_a_fifo_is_refused_without_being_opened(tmp_path):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    out = {}

    def run():
        try:
            verify(fifo)
        except sp.InputError as exc:
            out["error"] = str(exc)

    worker = threading.Thread(target=run, daemon=True)  # daemon: a blocked open cannot hold the run
    worker.start()
    worker.join(30)
    assert not worker.is_alive(), "verify blocked on a FIFO"
    assert out["error"] == f"{fifo}: not a regular file (a FIFO, socket or device)"


def test_a_file_over_the_size_bound_is_refused_before_reading(solved, tmp_path, monkeypatch):
    monkeypatch.setattr(files, "MAX_FILE_BYTES", 1000)
    size = solved[0].stat().st_size
    refused(tmp_path, solved[0], f"is {size} bytes; snakeplan reads at most 1000")


def test_bytes_that_are_not_utf8_are_refused(tmp_path):
    path = tmp_path / "latin1.json"
    path.write_bytes(b'{"schema": "snakeplan.solution/1", "name": "caf\xe9"}')
    refused(tmp_path, path, r"not UTF-8 text \(byte 0xe9 at offset 47\)")


@pytest.mark.parametrize("depth", [MAX_JSON_DEPTH + 1, 100_000])
def test_deeply_nested_json_is_refused(tmp_path, depth):
    """100 000 levels overflow the parser's recursion; a few levels past the bound do not,
    and are found by the iterative depth check after parsing."""
    text = f'{{"schema": "{SCHEMA}", "deep": {"[" * depth}{"]" * depth}}}'
    refused(tmp_path, write(tmp_path, text), f"nested deeper than {MAX_JSON_DEPTH} levels")


def test_nan_and_duplicate_keys_are_refused(solved, tmp_path):
    text = solved[0].read_text().replace('"rho_max_abs": ', '"rho_max_abs": NaN, "was": ', 1)
    refused(tmp_path, write(tmp_path, text), r"not valid JSON \(NaN is not allowed\)")
    text = f'{{"schema": "{SCHEMA}", "cycles": 1, "cycles": 2}}'
    refused(tmp_path, write(tmp_path, text), "key 'cycles' appears twice in one table")


def test_not_a_table_at_the_top_is_a_schema_error(tmp_path):
    refused(tmp_path, write(tmp_path, "[1, 2, 3]"), "schema None is not")


def test_millions_of_empty_tables_are_refused_before_parsing(solved, tmp_path, monkeypatch):
    """A 12 MB file of {} would take ~0.4 GB parsed (10 million: 1.6 GB): the '{' and '['
    of the text are counted first, and the file is refused unparsed."""
    n = MAX_JSON_CONTAINERS + 1
    path = tmp_path / "tables.json"
    path.write_text(f'{{"schema": "{SCHEMA}", "x": [{"{}," * (n - 3)}{{}}]}}')  # n in all

    def boom(*args, **kwargs):
        raise AssertionError("the file was parsed")
    monkeypatch.setattr(files.json, "loads", boom)
    refused(tmp_path, path, f"holds {n} tables and lists .*; a snakeplan file holds at most {MAX_JSON_CONTAINERS}")
    monkeypatch.undo()
    # the bound is that of the largest file the structure check accepts, far above a real one
    assert MAX_JSON_CONTAINERS >= 2 * MAX_INTERVALS * MAX_CYCLES  # a plan: a row of r and rdot per knot
    assert MAX_JSON_CONTAINERS >= 64 * MAX_TRANSCRIBED_INTERVALS  # a solution: a row per state and interval
    text = solved[0].read_text()
    assert text.count("{") + text.count("[") < 300
    monkeypatch.setattr(bounds, "MAX_JSON_CONTAINERS", 100)
    with pytest.raises(sp.InputError, match="tables and lists"):
        load_json(solved[0])


# -- structure ------------------------------------------------------------------------------


def test_a_string_where_a_number_belongs_is_refused(solved, tmp_path, monkeypatch):
    data = variant(solved, lambda d: d["system"]["params"].update(L="0.5"))
    refused(tmp_path, data, "key system.params.L: must be a number, got a string '0.5'", monkeypatch)
    # Solution.load reads through the same check
    with pytest.raises(sp.InputError, match="key system.params.L: must be a number"):
        Solution.load(tmp_path / "hostile.json")


@pytest.mark.parametrize("key,value,match", [
    ("period", True, "key period: must be a number, got a boolean True"),
    ("objective", None, "key objective: must be a number, got null"),
    ("family", "wiggly", "key family: must be one of kinematic, dynamic, kinodynamic, none"),
    ("cycles", 2.5, r"key cycles: must be an integer, got 2.5"),
    ("period", -1.0, "key period: must be > 0"),
])
def test_wrong_types_and_values_are_refused(solved, tmp_path, monkeypatch, key, value, match):
    refused(tmp_path, variant(solved, lambda d: d.update({key: value})), match, monkeypatch)


def test_a_number_too_large_for_a_float_is_refused(solved, tmp_path, monkeypatch):
    """1e999 is valid JSON and parses as infinity."""
    text = re.sub(r'"rho_max_abs": [^,]+,', '"rho_max_abs": 1e999,', solved[0].read_text(), count=1)
    refused(tmp_path, write(tmp_path, text), "key rho_max_abs: must be a finite number, got float inf", monkeypatch)


def test_an_absurd_cycle_count_is_refused_at_once(solved, tmp_path, monkeypatch):
    """cycles: 1e9 would re-simulate for days: refused by its bound, nothing integrated."""
    data = variant(solved, lambda d: d.update(cycles=1e9))
    refused(tmp_path, data, f"key cycles: must be <= {MAX_CYCLES} .*, got 1000000000", monkeypatch)
    # within the bound but more than the NLP could have transcribed at this N
    data = variant(solved, lambda d: d.update(cycles=MAX_CYCLES))
    refused(tmp_path, data, "key collocation.grid: 24 intervals x 1000 cycles = 24000 transcribed intervals",
            monkeypatch)


def test_samples_of_different_lengths_are_refused(solved, tmp_path, monkeypatch):
    data = variant(solved, lambda d: d["samples"]["x"].pop())
    refused(tmp_path, data, "key samples.x: must have 401 values, got 400", monkeypatch)
    data = variant(solved, lambda d: d["samples"].pop("alpha2_dot"))
    refused(tmp_path, data, "key samples.alpha2_dot: missing", monkeypatch)


def test_knots_of_the_wrong_shape_are_refused(solved, tmp_path, monkeypatch):
    data = variant(solved, lambda d: d["collocation"]["r"][3].pop())
    refused(tmp_path, data, r"key collocation.r\[3\]: must have 2 values, got 1", monkeypatch)
    data = variant(solved, lambda d: d["collocation"]["rdot"].pop())
    refused(tmp_path, data, "key collocation.rdot: must be a list of 24 rows, got a list of 23", monkeypatch)
    data = variant(solved, lambda d: d["collocation"]["states"]["x"][0].pop())
    refused(tmp_path, data, r"key collocation.states.x\[0\]: must be a list of 24 rows", monkeypatch)
    data = variant(solved, lambda d: d["collocation"].update(grid=d["collocation"]["grid"][::-1]))
    refused(tmp_path, data, "key collocation.grid: must start at 0 and increase strictly", monkeypatch)


def _set(path, value):
    def edit(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return edit


@pytest.mark.parametrize("path,value,match", [
    (("collocation", "r", 0, 0), 1e308, r"key collocation.r\[0\]\[0\]: must be within \+-1000 .*, got 1e\+308"),
    (("collocation", "r", 3, 1), -1001.0, r"key collocation.r\[3\]\[1\]: must be within \+-1000"),
    (("collocation", "rdot", 0, 0), 1e308, r"key collocation.rdot\[0\]\[0\]: must be within \+-1e\+06"),
    (("collocation", "rdot", 5, 1), -1e308, r"key collocation.rdot\[5\]\[1\]: must be within \+-1e\+06"),
    (("problem", "limits", "alpha"), [-1e5, 1.2], r"key problem.limits.alpha\[0\]: must be within \+-1000"),
    (("problem", "limits", "alpha_dot"), [-2.0, 1e300], r"key problem.limits.alpha_dot\[1\]: must be within"),
    (("problem", "limits", "alpha_ddot"), [-1e10, 1.0], r"key problem.limits.alpha_ddot\[0\]: must be within"),
    (("problem", "gait", "rest_at"), [0.0, 1e4], r"key problem.gait.rest_at\[1\]: must be within \+-1000"),
])
def test_knots_and_limits_of_absurd_magnitude_are_refused(solved, tmp_path, monkeypatch, path, value, match):
    """1e308 in a knot overflowed the cubic and made solve_ivp's initial state infinite
    (a ValueError and RuntimeWarnings): refused before any work."""
    refused(tmp_path, variant(solved, _set(path, value)), match, monkeypatch)


@pytest.mark.parametrize("path,value,match", [
    (("violations", "collocation"), -1.0, "key violations.collocation: must be >= 0.0, got -1.0"),
    (("violations", "collocation"), "0", "key violations.collocation: must be a number"),
    (("status", "return_status"), 3, "key status.return_status: must be a string, got int 3"),
    (("status", "return_status"), "Maximum_Iterations_Exceeded",
     "key status.return_status: must be 'Solve_Succeeded' when status.success is true"),
    (("status", "solve_time_s"), 1e300, r"key status.solve_time_s: must be <= 1e\+07"),
    (("status", "solve_time_s"), -1.0, "key status.solve_time_s: must be >= 0.0"),
    (("status", "iterations"), -1, "key status.iterations: must be >= 0"),
    (("status", "iterations"), 2.5, "key status.iterations: must be an integer"),
    (("snakeplan_version",), 1.0, "key snakeplan_version: must be a string, got float 1.0"),
    (("collocation", "form"), None, "key collocation.form: must be a string, got null"),
    (("collocation", "points"), "gauss", "key collocation.points: must be one of radau, legendre"),
    (("problem", "transcription", "scheme"), "gauss", "key problem.transcription.scheme: must be one of"),
    (("collocation", "tau", 1), 0.2, r"key collocation.tau: must be 0 and the radau points of degree 3 .*differs by"),
    (("collocation", "tau", 3), 1.5, r"key collocation.tau: must start at 0 and increase strictly within \[0, 1\]"),
    (("collocation", "tau", 0), 0.1, r"key collocation.tau: must start at 0"),
])
def test_stored_status_violations_and_collocation_are_checked(solved, tmp_path, monkeypatch, path, value, match):
    """Values a mutation fuzz found unchecked (each still verified): refused before any work."""
    refused(tmp_path, variant(solved, _set(path, value)), match, monkeypatch)


def test_an_unconverged_status_may_be_any_string(solved, tmp_path):
    data = variant(solved, _set(("status",), {"success": False, "return_status": "Maximum_Iterations_Exceeded",
                                             "iterations": 500, "solve_time_s": 1.0}))
    assert not verify(write(tmp_path, data), full_model=False).converged


def test_tau_must_be_the_points_of_the_stated_scheme(solved, tmp_path, monkeypatch):
    """verify computes the points itself (numpy: Gauss-Legendre roots, Radau IIA roots of
    P_d - P_{d-1}); they agree with CasADi's, which the NLP used, for every degree."""
    import casadi as ca

    for d in range(1, 10):
        for scheme in ("radau", "legendre"):
            ours = collocation_points(d, scheme)
            assert ours[0] == 0.0 and (abs(ours[-1] - 1.0) < 1e-15 if scheme == "radau" else ours[-1] < 1)
            assert max(abs(ours[1:] - ca.collocation_points(d, scheme))) < 1e-14, (d, scheme)
    # Radau points stored under the name of Legendre (and in the problem, so consistent)
    def legendre(d):
        d["collocation"]["points"] = d["problem"]["transcription"]["scheme"] = "legendre"
    refused(tmp_path, variant(solved, legendre), "key collocation.tau: must be 0 and the legendre points of degree 3",
            monkeypatch)


def test_base_names_and_boxes_must_fit_the_system(solved, tmp_path):
    def swap(d):
        d["collocation"]["base_names"] = ["alpha2", "alpha1"]
    refused(tmp_path, variant(solved, swap), r"key collocation.base_names: \['alpha2', 'alpha1'\] but the system")

    def boxes(d):
        d["problem"]["limits"]["alpha"] = [[-1, 1], [-1, 1], [-1, 1]]
    refused(tmp_path, variant(solved, boxes), "key problem.limits.alpha: must be .* or 2 such pairs")
    refused(tmp_path, variant(solved, lambda d: d["system"]["params"].update(Q=1.0)),
            "key system: unknown parameter 'Q'")


def test_a_plan_whose_phases_claim_too_many_cycles_is_refused(solved, tmp_path, monkeypatch):
    def plan(d):
        d["requested_family"] = "plan"
        d["problem"]["goal"] = {"pose": [1.0, 0.0, 0.0], "start": [0.0, 0.0, 0.0], "tolerance": 1e-3,
                                "obstacles": [], "keep_out": "origin", "families": ["kinematic"],
                                "max_cycles": 1000}
        phase = {"family": "kinematic", "cycles": 600, "period": 6.28, "t_start": 0.0, "t_end": 3768.0,
                 "leg": [0.0, 0.0, 0.0], "pose_start": [0.0, 0.0, 0.0]}
        d["plan"] = {"goal": [1.0, 0.0, 0.0], "start": [0.0, 0.0, 0.0], "tolerance": 1e-3, "obstacles": [],
                     "keep_out": "origin", "phases": [phase, phase]}
    refused(tmp_path, variant(solved, plan), "key plan.phases: the phases' cycles add up to 1200", monkeypatch)


# -- the written file against a declared schema, and random edits ----------------------------

def test_a_written_file_matches_the_published_schema(solved):
    import jsonschema

    SOLUTION_SCHEMA = json_schema()
    jsonschema.Draft202012Validator.check_schema(SOLUTION_SCHEMA)
    jsonschema.validate(solved[1], SOLUTION_SCHEMA)
    layout = check_structure(solved[1], "kin.json")
    assert (layout.kind, layout.intervals, layout.cycles, layout.samples) == ("solution", 24, 1, 401)
    # a string where a number belongs: both refuse it
    bad = copy.deepcopy(solved[1])
    bad["system"]["params"]["L"] = "0.5"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, SOLUTION_SCHEMA)
    with pytest.raises(sp.InputError):
        check_structure(bad, "kin.json")


def test_every_file_the_suite_writes_is_checked_against_the_schema(solved, tmp_path):
    """(tests/conftest.py) A solution document written through snakeplan's writer that
    does not match the published schema stops the test that wrote it."""
    from snakeplan.files import write_json

    bad = copy.deepcopy(solved[1])
    bad["family"] = "purple"
    with pytest.raises(AssertionError, match=r"\$\.family: 'purple' is not one of"):
        write_json(tmp_path / "bad.json", bad)
    assert not (tmp_path / "bad.json").exists()
    write_json(tmp_path / "good.json", solved[1])


def _paths(data, prefix=()):
    """Every key of the tree, and the first and last item of every list."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list) and data:
        for i in {0, len(data) - 1}:
            yield (*prefix, i)
            yield from _paths(data[i], (*prefix, i))


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**30), 10**30) | st.floats(allow_nan=False) | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=6)


@pytest.fixture(scope="module")
def paths(solved):
    return list(_paths(solved[1]))


def _replace(data, path, value):
    out = copy.deepcopy(data)
    node = out
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return out


@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_random_edits_are_an_input_error_or_pass_the_structure_check(solved, paths, data):
    """Any value at any key: check_structure raises InputError or accepts (never a TypeError,
    KeyError, IndexError ... from deeper down)."""
    path = data.draw(st.sampled_from(paths))
    value = data.draw(JSON_VALUES)
    try:
        check_structure(_replace(solved[1], path, value), "edited.json")
    except sp.InputError as exc:
        assert str(exc).startswith("edited.json: ")


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_random_numbers_anywhere_give_an_input_error_or_a_report(solved, paths, tmp_path, data):
    """A number at any numeric key (the edits that pass the structure check): verify returns a
    report or raises InputError, whatever the number does to the motion."""
    numeric = [p for p in paths if _leaf_is_number(solved[1], p)]
    path = data.draw(st.sampled_from(numeric))
    value = data.draw(st.floats(-1e3, 1e3, allow_nan=False) | st.sampled_from([0, 1, -1, 1e-300, 1e300]))
    file = write(tmp_path, _replace(solved[1], path, value), "numbers.json")
    try:
        report = verify(file, full_model=False)
    except sp.InputError:
        return
    assert report.checks and all(isinstance(c.passed, bool) for c in report.checks)


#: Numbers at the edges of what JSON holds: the largest floats, the smallest, integers beyond
#: a float and beyond int64 (a file may hold any), zero, negative.
EXTREMES = st.sampled_from([1e308, -1e308, 1.7976931348623157e308, -1, 0, 1e-300, -1e-300, 2**63, -(2**70),
                            10**400, -(10**400)])


@pytest.mark.slow
@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_extreme_numbers_anywhere_give_an_input_error_or_a_report_and_no_warning(solved, paths, tmp_path, data):
    """One to three numeric leaves set to extreme values: verify (full model too) returns a
    report or raises InputError, never another exception, and emits no warning (warnings are
    errors here: no RuntimeWarning of an overflow, no warning of the system's construction)."""
    numeric = [p for p in paths if _leaf_is_number(solved[1], p)]
    edits = data.draw(st.lists(st.tuples(st.sampled_from(numeric), EXTREMES), min_size=1, max_size=3))
    edited = solved[1]
    for path, value in edits:
        edited = _replace(edited, path, value)
    file = write(tmp_path, edited, "extreme.json")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            report = verify(file)
        except sp.InputError as exc:
            assert str(exc).startswith(f"{file}: ") and "\n" not in str(exc)
            return
    assert report.checks and all(isinstance(c.passed, bool) for c in report.checks)


def _leaf_is_number(data, path):
    node = data
    for k in path:
        node = node[k]
    return isinstance(node, (int, float)) and not isinstance(node, bool)


def test_load_json_reads_a_written_file(solved):
    assert load_json(solved[0])["schema"] == SCHEMA
