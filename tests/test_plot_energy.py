"""Torques, power and work in the pictures (Agg), and the Pareto picture of a sweep.

What is drawn is checked against the numbers it shows: the gait picture's torque lines are
the stored torques, its power line is sum_i tau_i rdot_i and its title the positive work per
cycle; a base of three joints draws its time histories and says why there is no height
function; the Pareto front is the non-dominated set (against a brute-force definition); the
sweep table's work column is the solution's work per cycle. Files only under tmp_path.
"""

import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeplan as sp
from snakeplan import plot
from snakeplan.cli import build_parser, main
from snakeplan.plot.gait import HISTORIES, work_per_cycle
from snakeplan.plot.pareto import WORK_KEY, pareto, pareto_front, wants_pareto
from snakeplan.sweep.table import write_table

#: The re-simulation of a stored curve repeats the file's evaluation (same calls, same
#: floats): its torques agree with the stored ones to round-off.
RESIM_TOL = 1e-12
#: Stored rates (the curve's) and the motion's rates are the same spline, sampled apart.
RATE_TOL = 1e-9

#: A four-link wheeled snake: three joints, a wheel pair on each outer link (l - k = 1).
FOUR_LINK = {
    "base": ["alpha1", "alpha2", "alpha3"],
    "params": {"a": 0.5, "R": 1.0},
    "bodies": [
        {"name": "tip 1", "mass": 1.0, "inertia": 1.0, "position": ["a + R*cos(alpha1)", "R*sin(alpha1)"],
         "orientation": "alpha1"},
        {"name": "link 2", "mass": 0.5, "inertia": 0.0104, "position": ["a/2", 0.0], "orientation": 0.0},
        {"name": "link 3", "mass": 0.5, "inertia": 0.0104, "position": ["-a/2*cos(alpha2)", "-a/2*sin(alpha2)"],
         "orientation": "alpha2 + pi"},
        {"name": "tip 4", "mass": 1.0, "inertia": 1.0,
         "position": ["-a*cos(alpha2) - R*cos(alpha2 + alpha3)", "-a*sin(alpha2) - R*sin(alpha2 + alpha3)"],
         "orientation": "alpha2 + alpha3 + pi"},
    ],
    "wheels": [
        {"name": "wheels 1", "contact": ["a + R*cos(alpha1)", "R*sin(alpha1)"], "heading": "alpha1"},
        {"name": "wheels 4",
         "contact": ["-a*cos(alpha2) - R*cos(alpha2 + alpha3)", "-a*sin(alpha2) - R*sin(alpha2 + alpha3)"],
         "heading": "alpha2 + alpha3 + pi"},
    ],
}


def _panels(fig):
    return {ax.get_gid(): ax for ax in fig.axes if ax.get_gid()}


def _lines(ax):
    return {ln.get_gid(): ln for ln in ax.lines if ln.get_gid()}


def _title_work(ax) -> float:
    return float(re.search(r"positive work per cycle[^:]*: ([0-9.eE+-]+) J", ax.get_title(loc="left")).group(1))


# -- the gait picture ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def kd2(vis):
    return sp.evaluate(vis, sp.gaits.table1("kinodynamic-1"), cycles=2)


def test_the_torque_panel_draws_each_joints_torque(vis, kd2):
    fig = plot.gait(vis, kd2, grid=11)
    byid = _panels(fig)
    assert set(byid) == {"curve", *HISTORIES}
    tau = byid["tau"]
    assert tau.get_ylabel() == "tau (N m)"
    lines = [ln for ln in tau.lines if (ln.get_gid() or "").startswith("tau:")]
    assert [ln.get_label() for ln in lines] == list(vis.base_names) == ["alpha1", "alpha2"]
    for j, ln in enumerate(lines):
        np.testing.assert_array_equal(ln.get_xdata(), kd2.t)
        np.testing.assert_array_equal(ln.get_ydata(), kd2.tau[:, j])
    assert byid["phases"].get_xlabel() == "t (s)" and byid["power"].get_xlabel() == ""  # one time axis, below


def test_the_power_panel_is_the_sum_of_tau_rdot_and_its_title_the_work_per_cycle(vis, kd2):
    power = _panels(plot.gait(vis, kd2, grid=11))["power"]
    lines = _lines(power)
    tau_rdot = kd2.tau * kd2.rdot  # computed here, not read from the motion's power
    np.testing.assert_allclose(lines["power"].get_ydata(), tau_rdot.sum(axis=1), rtol=0, atol=1e-14)
    for j, name in enumerate(vis.base_names):
        np.testing.assert_array_equal(lines[f"power:{name}"].get_ydata(), tau_rdot[:, j])
    # the title's positive work per cycle: the trapezoid of each joint's positive power, over 2 cycles
    t = lines["power"].get_xdata()
    per_joint = [np.trapezoid(np.maximum(lines[f"power:{n}"].get_ydata(), 0.0), t) / 2 for n in vis.base_names]
    w = sum(per_joint)
    assert w > 0.1  # a kino-dynamic gait works
    assert _title_work(power) == pytest.approx(w, rel=5e-4)  # printed to 4 significant digits
    assert _title_work(power) == float(f"{kd2.work / kd2.cycles:.4g}")
    assert "mean of 2" in power.get_title(loc="left")
    total, joints = work_per_cycle(kd2)
    assert total == pytest.approx(w, rel=1e-12) and joints == pytest.approx(per_joint, rel=1e-12)


@pytest.fixture(scope="module")
def four_link():
    from snakeplan.systems.custom import robot_from_data

    return robot_from_data("four_link_snake", FOUR_LINK, source="test")


@pytest.mark.filterwarnings("ignore:system 'four_link_snake':UserWarning")  # no integrating factor h(r)
def test_a_base_of_three_joints_draws_its_histories_and_says_why_there_is_no_height_function(four_link):
    assert four_link.m == 3
    gait = sp.gaits.ExpressionGait(["0.5*sin(t)", "0.4*sin(t + 1)", "0.5*cos(t)"], name="wave")
    m = sp.evaluate(four_link, gait)
    for direction in (None, "y"):
        fig = plot.gait(four_link, m, direction=direction)
        byid = _panels(fig)
        assert set(byid) == {"curve", "r", "rho", "xi", "phases", "tau", "power"}
        note = byid["curve"]
        assert not note.axison and len(note.collections) == len(note.lines) == 0  # no height function drawn
        text = " ".join(t.get_text() for t in note.texts)
        assert "height-function picture is for two base variables" in text
        assert "m = 3 (alpha1, alpha2, alpha3)" in text
        assert "3 base variables" in note.get_title()
        assert ("I_GEO2" if direction == "y" else f"I_GEO{plot.main_direction(m) + 1}") in text
        assert [ln.get_label() for ln in byid["r"].lines] == ["alpha1", "alpha2", "alpha3"]
        taus = [ln for ln in byid["tau"].lines if (ln.get_gid() or "").startswith("tau:")]
        assert [ln.get_label() for ln in taus] == ["alpha1", "alpha2", "alpha3"]
        for j, ln in enumerate(taus):
            np.testing.assert_array_equal(ln.get_ydata(), m.tau[:, j])
        np.testing.assert_allclose(_lines(byid["power"])["power"].get_ydata(), np.sum(m.tau * m.rdot, axis=1),
                                   rtol=0, atol=1e-14)
        assert _title_work(byid["power"]) == float(f"{m.work:.4g}")
    with pytest.raises(sp.errors.InputError, match="choose one of"):
        plot.gait(four_link, m, direction="z")


def test_plot_gait_of_a_solution_file_draws_the_stored_torques_and_power(tmp_path, monkeypatch, capsys):
    from snakeplan.ocp import compiled
    from snakeplan.problems import load_problem

    with compiled.jit(False):  # a small NLP: CasADi's virtual machine is faster than a compile
        sol = sp.solve(load_problem("vis-kinodynamic-x", {"transcription.intervals": 20}))
    assert sol.success
    path = tmp_path / "kd.json"
    sol.save(path)
    data = json.loads(path.read_text())
    drawn = []
    monkeypatch.setattr(plot, "save_figure", lambda fig, *a, **k: drawn.append(fig))  # what is drawn, not written
    assert main(["plot", "gait", str(path), "--grid", "11", "-o", str(tmp_path / "kd.png")]) == 0
    byid = _panels(drawn[0])
    s = data["samples"]
    taus = [ln for ln in byid["tau"].lines if (ln.get_gid() or "").startswith("tau:")]
    assert [ln.get_label() for ln in taus] == ["alpha1", "alpha2"]
    np.testing.assert_allclose(taus[0].get_xdata(), s["t"], rtol=0, atol=1e-12)
    for ln, name in zip(taus, ("alpha1", "alpha2")):
        stored = np.asarray(s[f"tau_{name}"])
        np.testing.assert_allclose(ln.get_ydata(), stored, rtol=0, atol=RESIM_TOL * np.max(np.abs(stored)))
    stored_power = np.asarray(s["power"])
    from_file = sum(np.asarray(s[f"tau_{n}"]) * np.asarray(s[f"{n}_dot"]) for n in ("alpha1", "alpha2"))
    scale = np.max(np.abs(stored_power))
    np.testing.assert_allclose(stored_power, from_file, rtol=0, atol=RATE_TOL * scale)
    np.testing.assert_allclose(_lines(byid["power"])["power"].get_ydata(), from_file, rtol=0, atol=RATE_TOL * scale)
    assert _title_work(byid["power"]) == float(f"{data['work'] / data['cycles']:.4g}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kd.json"]


# -- the Pareto front ----------------------------------------------------------------------------


def _dominated_brute_force(cost, gain, k) -> bool:
    return any(cost[j] <= cost[k] and gain[j] >= gain[k] and (cost[j] < cost[k] or gain[j] > gain[k])
               for j in range(len(cost)))


def test_the_front_of_a_hand_made_table():
    #             0    1    2    3    4    5    6    7
    cost = [4.0, 1.0, 2.0, 2.0, 3.0, 5.0, 2.0, np.nan]
    gain = [3.0, 1.0, 2.0, 1.5, 2.0, 3.0, 2.0, 9.0]
    # 1 (1, 1), 2 and 6 (2, 2, equal), 0 (4, 3); 3 is beaten by 2, 4 by 2, 5 by 0; 7 has no cost
    assert pareto_front(cost, gain).tolist() in ([1, 2, 6, 0], [1, 6, 2, 0])
    # a distance to be made small: the least distance for the least work
    assert pareto_front(cost, gain, maximize=False).tolist() == [1]
    assert pareto_front([], []).tolist() == []
    with pytest.raises(sp.errors.InputError, match="1-D of one length"):
        pareto_front([1.0, 2.0], [1.0])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), max_size=25), st.booleans())
def test_the_front_is_the_non_dominated_set(points, maximize):
    cost = np.array([p[0] for p in points], dtype=float)  # small integers: many ties
    gain = np.array([p[1] for p in points], dtype=float)
    front = pareto_front(cost, gain, maximize=maximize)
    g = gain if maximize else -gain
    expected = {k for k in range(len(points)) if not _dominated_brute_force(cost, g, k)}
    assert set(front.tolist()) == expected and len(front) == len(expected)
    assert np.all(np.diff(cost[front]) >= 0) and np.all(np.diff(g[front]) >= 0)  # a front: work up, motion up


def _rows(failed=(1,)):
    """A synthetic sweep over limits.work: the motion saturates with the budget; a failed and a pending point."""
    budgets = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0]
    rows = []
    for k, b in enumerate(budgets):
        work = min(b, 5.0) * (0.9 if k != 4 else 1.0)
        rows.append({"point": f"p{k:04d}", WORK_KEY: b, "status": "solved", "verified": True,
                     "family": "kinodynamic" if k % 2 else "dynamic", "motion": float(np.sqrt(work)),
                     "work_per_cycle": work})
    rows[3]["motion"] = 1.0  # dominated by p0002 (less work, more motion)
    rows[5]["status"] = "unverified"
    for k in failed:
        rows[k] = {**rows[k], "status": "failed", "family": None, "motion": None, "work_per_cycle": None}
    manifest = {"schema": "snakeplan.sweep/1", "axes": [{"key": WORK_KEY, "values": budgets}],
                "motion": "net x per cycle (m)", "problem": {"name": "synthetic"}, "points": len(budgets)}
    return manifest, rows


def test_the_pareto_picture_joins_the_front_and_leaves_failed_points_out():
    manifest, rows = _rows()
    fig = pareto(manifest, rows)
    ax = fig.axes[0]
    lines = _lines(ax)
    drawn = [r for r in rows if r["status"] != "failed"]
    assert sorted(g for g in lines if g.startswith("point:")) == sorted(
        f"point:{r['point']}:{r['family']}" for r in drawn)
    assert "point:p0001:none" not in lines and not any(g.startswith("point:p0001") for g in lines)
    for r in drawn:
        ln = lines[f"point:{r['point']}:{r['family']}"]
        assert (ln.get_xdata()[0], ln.get_ydata()[0]) == (r["work_per_cycle"], r["motion"])
    # the front by hand: p0000 (0.45), p0002 (1.8), p0004 (5.0) and p0005 (4.5 J: less work than p0004, less motion)
    by_work = sorted(drawn, key=lambda r: r["work_per_cycle"])
    front = [r for r in by_work if not any(o["work_per_cycle"] <= r["work_per_cycle"] and o["motion"] >= r["motion"]
                                           and o is not r for o in drawn)]
    assert [r["point"] for r in front] == ["p0000", "p0002", "p0005", "p0004"]
    np.testing.assert_array_equal(lines["front"].get_xdata(), [r["work_per_cycle"] for r in front])
    np.testing.assert_array_equal(lines["front"].get_ydata(), [r["motion"] for r in front])
    assert ax.get_xlabel() == "positive work per cycle (J)" and ax.get_ylabel() == "net x per cycle (m)"
    assert "5 of 6 points drawn (1 failed: left out); 4 on the front" in ax.get_title()
    assert {t.get_text() for t in ax.texts} == {f"work {r[WORK_KEY]:g}" for r in drawn}
    hollow = lines["point:p0005:kinodynamic"]
    assert hollow.get_markerfacecolor() == "none"  # converged, not verified


def test_the_sweep_picture_is_the_pareto_picture_for_a_work_budget_sweep():
    manifest, rows = _rows()
    assert wants_pareto(manifest)
    assert "front" in _lines(plot.sweep(manifest, rows).axes[0])
    assert "front" not in _lines(plot.sweep(manifest, rows, pareto=False).axes[0])
    other = {**manifest, "axes": [{"key": "objective.effort", "values": manifest["axes"][0]["values"]}]}
    assert not wants_pareto(other)
    assert "front" not in _lines(plot.sweep(other, rows).axes[0])
    assert "front" in _lines(plot.sweep(other, rows, pareto=True).axes[0])
    # a table from before the work column, and a sweep whose every point failed
    with pytest.raises(sp.errors.InputError, match="no work per cycle"):
        plot.sweep(manifest, [{**r, "work_per_cycle": None} for r in rows])
    _, failed = _rows(failed=range(6))
    ax = plot.sweep(manifest, failed).axes[0]
    assert "front" not in _lines(ax) and "no solved point to draw" in [t.get_text() for t in ax.texts]


def test_plot_sweep_reads_the_work_column_and_takes_pareto_flags(tmp_path, monkeypatch, capsys):
    manifest, rows = _rows()
    folder = tmp_path / "atlas"
    folder.mkdir()
    (folder / "sweep.json").write_text(json.dumps(manifest))
    write_table(folder / "sweep.csv", rows, [WORK_KEY])
    drawn = []
    real = plot.save_figure
    monkeypatch.setattr(plot, "save_figure", lambda fig, *a, **k: (drawn.append(fig), real(fig, *a, **k))[1])
    assert main(["plot", "sweep", str(folder), "-o", str(tmp_path / "auto.png")]) == 0
    assert main(["plot", "sweep", str(folder), "--no-pareto", "-o", str(tmp_path / "grid.png")]) == 0
    auto, grid = (_lines(f.axes[0]) for f in drawn)
    assert "front" in auto and "front" not in grid
    np.testing.assert_array_equal(auto["point:p0004:dynamic"].get_xdata(), [rows[4]["work_per_cycle"]])
    capsys.readouterr()
    assert main(["plot", "gait", "table1-dynamic-1", "--pareto", "-o", str(tmp_path / "g.png")]) == 2
    assert "--pareto and --no-pareto choose the picture of `plot sweep`" in capsys.readouterr().err
    parser = build_parser()
    assert parser.parse_args(["plot", "sweep", "d"]).pareto is None
    assert parser.parse_args(["sweep", "p", "--vary", "a=1,2", "--pareto"]).pareto is True
    assert sorted(p.name for p in tmp_path.iterdir()) == ["atlas", "auto.png", "grid.png"]


# -- the sweep table's work column ---------------------------------------------------------------


@pytest.mark.slow
def test_the_sweep_tables_work_column_is_the_solutions_work_per_cycle(tmp_path, monkeypatch):
    from snakeplan.solution import Solution
    from snakeplan.sweep import load_sweep, run_sweep

    res = run_sweep("vis-kinodynamic-x", ["objective.effort=0.03,0.3,3"], tmp_path / "effort",
                    overrides={"transcription.intervals": 20}, workers=0, verify=False)
    manifest, rows = load_sweep(res.directory)
    assert [r["status"] for r in rows] == ["solved"] * 3
    for r in rows:
        data = json.loads((res.directory / r["file"]).read_text())
        assert r["work_per_cycle"] == data["work"] / data["cycles"]  # the CSV round-trips floats exactly
        sol = Solution.load(res.directory / r["file"])
        assert r["work_per_cycle"] == pytest.approx(sol.motion.work / sol.cycles, rel=1e-9)
    work = [r["work_per_cycle"] for r in rows]
    motion = [r["motion"] for r in rows]
    assert work[0] > work[1] > work[2] > 0 and motion[0] > motion[1] > motion[2] > 0  # effort buys less motion
    # the effort sweep's picture on request: every point on the front (each costs more and moves further)
    drawn = []
    real = plot.save_figure
    monkeypatch.setattr(plot, "save_figure", lambda fig, *a, **k: (drawn.append(fig), real(fig, *a, **k))[1])
    assert main(["plot", "sweep", str(res.directory), "--pareto", "-o", str(tmp_path / "pareto.png")]) == 0
    front = _lines(drawn[0].axes[0])["front"]
    np.testing.assert_array_equal(front.get_xdata(), sorted(work))
    np.testing.assert_array_equal(front.get_ydata(), sorted(motion))
