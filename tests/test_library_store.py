"""The gait library on disk: a new process loads it instead of solving it again, and a
corrupt, stale or foreign entry is rebuilt, never trusted."""

import json
import os

import numpy as np
import pytest

from snakeplan import __version__, planning
from snakeplan.ocp import Limits, Problem
from snakeplan.planning import library, search, store, strategy

BASE = Problem(family="kinodynamic", intervals=12)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SNAKEPLAN_CACHE", str(tmp_path))
    monkeypatch.setattr(library, "_LIBRARY", {})
    return tmp_path / "library"


def _library(pp):
    system = pp.base.build_system()
    return planning.gait_library(pp, system, strategy._junction(pp, system), "kinodynamic")


def _entry(cache):
    (path,) = cache.glob("library-*.json")
    return path


def test_a_new_process_loads_the_library_instead_of_solving(cache, monkeypatch):
    pp = planning.PlanProblem(base=BASE, goal=(1.0, 0.0, 0.0))
    built = _library(pp)
    path = _entry(cache)
    assert oct(path.parent.stat().st_mode & 0o777) == "0o700"
    # a new process: nothing in memory, and no solve may run
    monkeypatch.setattr(library, "_LIBRARY", {})
    monkeypatch.setattr(library, "solve", lambda *a, **k: pytest.fail("the library was solved again"))
    loaded = _library(pp)
    for d in ("x", "y", "theta"):
        assert loaded[d][0] == built[d][0]
        np.testing.assert_array_equal(loaded[d][1].knot_r, built[d][1].knot_r)
        np.testing.assert_array_equal(loaded[d][1].knot_rdot, built[d][1].knot_rdot)
        np.testing.assert_array_equal(loaded[d][1].breaks, built[d][1].breaks)
    assert loaded["seeds"] == [] == built["seeds"]  # (momentum families have no traced polygons)
    # another limit is another key: it is solved, not loaded
    other = pp.replace(base=BASE.replace(limits=Limits(alpha=(-1.0, 1.0))))
    with pytest.raises(pytest.fail.Exception, match="solved again"):
        _library(other)


def _corruptions():
    def truncate(path):
        path.write_bytes(path.read_bytes()[:-50])

    def edit_number(path):  # the checksum no longer matches
        data = json.loads(path.read_text())
        data["directions"]["x"]["capability"] *= 2
        path.write_text(json.dumps(data))

    def resign(path):  # a forged entry with a fresh checksum but a curve of the wrong shape
        data = json.loads(path.read_text())
        data["directions"]["y"]["guess"]["r"] = data["directions"]["y"]["guess"]["r"][:-1]
        body = {k: v for k, v in data.items() if k != "content_sha256"}
        data["content_sha256"] = store._content_digest(body)
        path.write_text(json.dumps(data))

    def old_version(path):
        data = json.loads(path.read_text())
        data["snakeplan_version"] = "0.0.1"
        body = {k: v for k, v in data.items() if k != "content_sha256"}
        data["content_sha256"] = store._content_digest(body)
        path.write_text(json.dumps(data))

    def nan(path):
        path.write_text(path.read_text().replace('"capability": ', '"capability": NaN, "x": ', 1))

    def world_writable(path):
        os.chmod(path, 0o666)

    def not_json(path):
        path.write_bytes(b"\xff\xfe not json")

    return [truncate, edit_number, resign, old_version, nan, world_writable, not_json]


@pytest.mark.slow
@pytest.mark.parametrize("corrupt", _corruptions(), ids=lambda f: f.__name__)
def test_a_corrupt_entry_is_rebuilt_not_trusted(cache, monkeypatch, corrupt):
    pp = planning.PlanProblem(base=BASE, goal=(1.0, 0.0, 0.0))
    built = _library(pp)
    path = _entry(cache)
    text = library._store_text(next(iter(library._LIBRARY)), "kinodynamic")
    assert store.load(text, __version__, 2) is not None
    corrupt(path)
    assert store.load(text, __version__, 2) is None
    monkeypatch.setattr(library, "_LIBRARY", {})
    solves = []
    real = library.solve
    monkeypatch.setattr(library, "solve", lambda p: solves.append(p) or real(p))
    rebuilt = _library(pp)
    assert len(solves) == 3  # x, y and theta solved again
    assert rebuilt["x"][0] == pytest.approx(built["x"][0], rel=1e-9)
    assert store.load(text, __version__, 2) is not None  # and the entry is good again


def test_keys_with_callables_stay_in_memory():
    assert store.key_text(("a", 1.0, (2, 3))) == "('a', 1.0, (2, 3))"
    assert store.key_text(("a", lambda s: s)) is None


def test_the_library_command_shows_the_capabilities_and_reuses_the_cache(cache, monkeypatch, capsys):
    from snakeplan.cli import main

    args = ["library", "--families", "kinodynamic", "--set", "transcription.intervals=12", "--json"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    (row,) = first["families"]
    assert first["system"] == "variable_inertia_snakeboard" and first["intervals"] == 12
    assert row["family"] == "kinodynamic" and row["source"] == "solved"
    assert row["x"] > 0.1 and row["y"] >= 0 and row["theta"] > 0  # it moves along every direction
    monkeypatch.setattr(library, "_LIBRARY", {})  # as a new process
    assert main(args) == 0
    (again,) = json.loads(capsys.readouterr().out)["families"]
    assert again["source"] == "loaded from the cache"
    assert (again["x"], again["y"], again["theta"]) == (row["x"], row["y"], row["theta"])
    # --plot draws the library's gaits (from the cache: no solve)
    picture = cache.parent / "library.png"
    assert main(args[:-1] + ["--plot", str(picture)]) == 0
    assert "loaded from the cache" in capsys.readouterr().out
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(args[:-1] + ["--plot", str(cache.parent / "library.xyz")]) == 2  # before any work
    assert "unknown picture format" in capsys.readouterr().err
    assert main(["library", "--families", "walking"]) == 2
    assert "unknown plan families" in capsys.readouterr().err


def _reference(pp, direction="x"):
    system = pp.base.build_system()
    return planning.steady_reference(pp, system, strategy._junction(pp, system), "kinodynamic", direction)


def test_a_steady_reference_is_a_steady_phase_along_its_direction_and_is_stored(cache, monkeypatch):
    from snakeplan import lie
    from snakeplan.ocp.steady import phase_gait
    from snakeplan.simulate import evaluate

    pp = planning.PlanProblem(base=BASE, goal=(1.0, 0.0, 0.0))
    system = pp.base.build_system()
    junction = strategy._junction(pp, system)
    cap = _library(pp)["x"][0]
    ref = _reference(pp)
    assert ref is not None and ref.period == pytest.approx(3 * BASE.period)
    # at rest at the junction at both ends
    r, rd, _ = ref.sample(np.array([0.0]))
    np.testing.assert_allclose(r[0], junction, atol=1e-12)
    np.testing.assert_allclose(rd[0], 0.0, atol=1e-12)
    # taken with its steady cycle REFERENCE_CYCLES - 2 times, it is the phase its NLP solved:
    # REFERENCE_CYCLES cycles to exp(REFERENCE_CYCLES * fraction * capability * e_x)
    # (re-simulated: within the collocation error at N = 12), for one of the tried fractions
    k = library.REFERENCE_CYCLES - 2
    moved = evaluate(system, phase_gait(ref, k), cycles=1, rho0=0.0).displacement.as_array()
    errors = [lie.pose_error(moved, lie.exp(np.array([library.REFERENCE_CYCLES * f * cap, 0.0, 0.0])))
              for f, _ in library.REFERENCE_TRIES]
    assert min(errors) <= 5e-3, errors
    assert moved[0] > 1.0 * cap  # it moves along +x, farther than one cycle at full speed
    # along -x: the same curve backwards (exactly: r(3T - t), -rdot(3T - t)), which moves the
    # robot by the inverse pose, up to what the forward phase leaves of rho at its end (the
    # collocation error at N = 12; the backward phase starts with none)
    back = search._steady_guess(pp, system, junction, "kinodynamic", "x", True, None, strategy._Tally())
    t = np.linspace(0.0, ref.period, 50, endpoint=False)
    rb, rdb, _ = back.sample(t)
    rf, rdf, _ = ref.sample(np.mod(ref.period - t, ref.period))
    np.testing.assert_allclose(rb, rf, atol=1e-12)
    np.testing.assert_allclose(rdb, -rdf, atol=1e-12)
    moved_back = evaluate(system, phase_gait(back, k), cycles=1, rho0=0.0).displacement.as_array()
    assert lie.pose_error(moved_back, lie.inverse(moved)) <= 1e-2
    # a new process loads it instead of solving it
    [path] = [p for p in cache.glob("library-*.json") if "steady-reference" in p.read_text()]
    monkeypatch.setattr(library, "_LIBRARY", {})
    monkeypatch.setattr(library, "solve", lambda *a, **k: pytest.fail("the reference was solved again"))
    loaded = _reference(pp)
    np.testing.assert_array_equal(loaded.knot_r, ref.knot_r)
    np.testing.assert_array_equal(loaded.breaks, ref.breaks)
    # a corrupt entry is solved again, not trusted
    path.write_bytes(path.read_bytes()[:-40])
    monkeypatch.setattr(library, "_LIBRARY", {})
    with pytest.raises(pytest.fail.Exception, match="solved again"):
        _reference(pp)


def test_a_reference_that_does_not_converge_is_remembered_as_none(cache, monkeypatch):
    pp = planning.PlanProblem(base=BASE, goal=(1.0, 0.0, 0.0))
    _library(pp)
    real, tried = library.solve, []

    def failing(prob):  # every try stops at its first iteration
        tried.append(prob.name)
        return real(prob.replace(solver={**prob.solver, "max_iter": 1}))

    monkeypatch.setattr(library, "solve", failing)
    assert _reference(pp, "y") is None
    assert len(tried) == len(library.REFERENCE_TRIES)  # each (fraction, scale) once
    monkeypatch.setattr(library, "_LIBRARY", {})
    monkeypatch.setattr(library, "solve", lambda *a, **k: pytest.fail("the reference was solved again"))
    _library(pp)
    assert _reference(pp, "y") is None  # loaded: known not to converge


def test_the_library_command_solves_the_steady_references_when_asked(cache, monkeypatch, capsys):
    from snakeplan.cli import main

    args = ["library", "--families", "kinodynamic,kinematic", "--set", "transcription.intervals=12", "--steady"]
    assert main(args + ["--json"]) == 0
    rows = {r["family"]: r for r in json.loads(capsys.readouterr().out)["families"]}
    assert "steady_references" not in rows["kinematic"]  # (no momentum, no steady phase)
    refs = rows["kinodynamic"]["steady_references"]
    assert set(refs) == {"x", "y", "theta"} and refs["x"] is True
    # a new process loads them (and says along which directions they converged)
    monkeypatch.setattr(library, "_LIBRARY", {})
    monkeypatch.setattr(library, "solve", lambda *a, **k: pytest.fail("solved again"))
    assert main(args) == 0
    out = capsys.readouterr().out
    have = ", ".join(d for d in ("x", "y", "theta") if refs[d])
    assert f"steady reference phases along {have}" in out


@pytest.mark.parametrize(("seeded", "coarse_ok", "capability", "excursion"),
                         [(0.2, True, 0.7, 0.6), (0.6, True, 0.7, 0.2), (0.2, False, 0.2, 0.2)])
def test_the_library_keeps_the_farther_of_the_seeded_and_the_coarse_to_fine_optimum(cache, monkeypatch, seeded,
                                                                                    coarse_ok, capability, excursion):
    """Above COARSE_INTERVALS a momentum family's optimum is solved from its seed and from the
    optimum at COARSE_INTERVALS; the one that moves farther along the direction is the
    capability (a failed coarse solve leaves the seeded one). The guess is the seeded
    optimum's curve unless it moves less than SEEDED_GUESS_FRACTION of the capability."""
    from types import SimpleNamespace

    from snakeplan.gaits import HermiteGait

    base = Problem(family="kinodynamic", intervals=24)
    pp = planning.PlanProblem(base=base, goal=(1.0, 0.0, 0.0))

    def loop(size):  # a closed curve of excursion 2 size about its centre
        t = np.linspace(0.0, base.period, 9)[:-1, None] * 2 * np.pi / base.period
        return HermiteGait(np.linspace(0.0, base.period, 9), size * np.hstack([np.cos(t), np.sin(t)]),
                           np.zeros((8, 2)), name=f"loop-{size}")

    calls = []

    def fake(prob):  # seeded at N: loop 0.1; coarse 0.5; refined from coarse 0.7 and loop 0.3
        far, ok = ((0.5, coarse_ok) if prob.intervals == library.COARSE_INTERVALS
                   else (seeded if prob.guess is None else 0.7, True))
        curve = loop(0.1 if prob.guess is None else 0.3)
        calls.append((prob.intervals, prob.guess is not None))
        return SimpleNamespace(success=ok, to_gait=lambda: curve,
                               motion=SimpleNamespace(displacement=SimpleNamespace(as_array=lambda: np.full(3, far))))

    monkeypatch.setattr(library, "solve", fake)
    lib = _library(pp)
    assert [lib[d][0] for d in ("x", "y", "theta")] == [capability] * 3
    per_direction = [(24, False), (20, False), (24, True)] if coarse_ok else [(24, False), (20, False)]
    assert calls == per_direction * 3
    for d in ("x", "y", "theta"):  # the chosen loop, moved to start at the junction
        assert np.ptp(lib[d][1].knot_r[:, 0]) == pytest.approx(excursion, abs=0.02)
