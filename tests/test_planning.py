"""Motion planning: plans reach their goals on the full unreduced model, kinematic-only plans
stay kinematic, unreachable goals are reported as such, obstacles (origin or wheels) are kept
out on the dense trace, and the joint refinement of several phases lowers the effort and the
cycles. The SE(2) exponential, logarithm and roots the planner composes phases with are exact."""

import json
import math
import re

import numpy as np
import pytest
import shapely

from snakeplan import lie
from snakeplan.cli import main
from snakeplan.obstacles import Disc
from snakeplan.planning import load_plan_problem, plan, plan_to_dict, save_plan
from snakeplan.verification import verify

#: exp, log, power and root are closed forms: exact up to round-off.
GROUP = 1e-12
#: max |rho| along a purely kinematic plan: collocation-error scale (the band is held at the
#: collocation points), two orders below any purely dynamic gait of Table 1 (>= 0.3).
KINEMATIC_RHO = 5e-3


def test_se2_exp_log_and_roots_are_inverse(rng):
    for _ in range(20):
        g = np.array([*rng.normal(size=2), rng.uniform(-3.1, 3.1)])
        np.testing.assert_allclose(lie.exp(lie.log(g)), g, atol=GROUP)
        for n in (1, 2, 7):
            np.testing.assert_allclose(lie.power(lie.root(g, n), n), g, atol=GROUP)
    # constant body velocity (1, 0, w) for unit time is an arc of radius 1/w
    w = 0.8
    np.testing.assert_allclose(lie.exp([1.0, 0.0, w]), [math.sin(w) / w, (1 - math.cos(w)) / w, w], atol=GROUP)
    # the small-angle series agrees with the closed form where it takes over (the closed
    # form's cancellation in 1 - cos w costs ~ eps / w ~ 2e-12 there)
    w, v = 0.99e-4, np.array([0.3, -0.2])
    a, b = math.sin(w) / w, (1 - math.cos(w)) / w
    np.testing.assert_allclose(lie.exp([*v, w])[:2], [a * v[0] - b * v[1], b * v[0] + a * v[1]], atol=1e-11)
    np.testing.assert_allclose(lie.log([0.5, 0.0, 0.0]), [0.5, 0.0, 0.0], atol=GROUP)


#: The tests plan at N = 40 (the named problem uses 60; tests/test_named_problems.py plans it).
FAST = {"transcription.intervals": 40}


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """The named plan to (1, 0.5, pi/4), here from a start pose away from the origin."""
    pp = load_plan_problem("vis-plan-mixed", FAST).replace(start=(0.2, -0.1, 0.3))
    pl = plan(pp)
    path = tmp_path_factory.mktemp("plan") / "mixed.json"
    save_plan(pl, path)
    return pp, pl, path


@pytest.mark.slow
def test_mixed_goal_is_reached_on_the_full_model(mixed):
    pp, pl, path = mixed
    assert pl.success, pl.message
    # the time per stage adds up to the plan's time
    assert set(pl.stages) == {"library", "corridor", "phase solves", "refinement", "search"}
    assert all(v >= 0 for v in pl.stages.values()) and pl.stages["phase solves"] > 0
    assert sum(pl.stages.values()) == pytest.approx(pl.solve_time, rel=1e-9)
    # the phases' targets compose to the goal exactly; the re-simulation reaches it in tolerance
    np.testing.assert_allclose(pl.predicted_final, pp.goal, atol=GROUP)
    rep = verify(path)
    assert rep.verified, rep.lines()
    checks = {c.name: c for c in rep.checks}
    for model in ("reduced", "full"):
        assert checks[f"goal ({model} model)"].worst <= pp.tolerance
    assert checks["models"].worst <= 1e-6 and checks["junctions"].passed
    data = json.loads(path.read_text())
    assert data["requested_family"] == "plan" and data["cycles"] == 1
    assert data["period"] == pytest.approx(sum(p["cycles"] for p in data["plan"]["phases"]) * 2 * math.pi)
    # fewest cycles: with every family allowed one phase of one or two kino-dynamic or dynamic
    # cycles (purely kinematic gaits would need > 140: 0.0034 rad per cycle at most)
    assert len(pl.phases) == 1 and pl.cycles <= 2 and pl.phases[0].family in ("kinodynamic", "dynamic")


@pytest.mark.parametrize("goal,axis", [((1.0, 0.0, 0.0), 0), ((-0.5, 0.0, 0.0), 0), ((0.0, -0.3, 0.0), 1),
                                       ((0.0, 0.0, 0.5), 2)])
@pytest.mark.slow
def test_goals_along_each_direction_are_reached_on_the_full_model(mixed, goal, axis):
    """Pure goals along x (both ways), y and theta from the origin, any family (the gait
    library is the mixed plan's, built by the fixture): measured 1-2 kino-dynamic cycles each."""
    pp = mixed[0].replace(start=(0.0, 0.0, 0.0), goal=goal)
    pl = plan(pp)
    assert pl.success, pl.message
    np.testing.assert_allclose(pl.predicted_final, goal, atol=1e-8)
    full = pl.motion(full_model=True)
    assert pl.goal_error(full) <= pp.tolerance
    # the motion is along the goal's axis, with its sign, and the others stay at the tolerance
    d = full.displacement.as_array()
    assert math.copysign(1.0, d[axis]) == math.copysign(1.0, goal[axis])
    assert np.all(np.abs(np.delete(d - goal, axis)) <= pp.tolerance)
    assert all(p.family in ("kinodynamic", "dynamic") for p in pl.phases) and pl.cycles <= 2


@pytest.fixture(scope="module")
def mixed_kinodynamic(mixed):
    """The mixed plan with kino-dynamic phases only. The obstacle tests place their discs on
    the free plan's trace and check that the keep-out, not another family's path, avoids
    them: so the free and the constrained plan must choose among the same phases (with every
    family allowed, whether a one-cycle purely dynamic phase reaches the goal depends on the
    floating-point path of its solve)."""
    pp = mixed[0].replace(families=("kinodynamic",))
    return pp, plan(pp), None


@pytest.mark.slow
def test_an_obstacle_in_the_way_is_kept_out_on_the_dense_trace(mixed_kinodynamic, tmp_path):
    pp, free, _ = mixed_kinodynamic
    # a disc of 0.15 m centred 5 cm beyond the free plan's farthest swing along x: the free
    # trace runs 0.1 m deep into it
    W = free.motion(start=pp.start).pose
    k = int(np.argmax(W[:, 0]))
    ob = Disc(float(W[k, 0]) + 0.05, float(W[k, 1]), 0.15)

    def gap(pose):
        return float(np.min(np.hypot(pose[:, 0] - ob.x, pose[:, 1] - ob.y) - ob.radius))

    assert gap(W) < -0.09
    pl = plan(pp.replace(obstacles=(ob,)))
    assert pl.success, pl.message
    path = tmp_path / "around.json"
    save_plan(pl, path)
    rep = verify(path)
    assert rep.verified, rep.lines()
    assert {c.name for c in rep.checks} >= {"obstacles", "goal (full model)"}
    # independently, on the full unreduced model's dense trace: outside the disc (which the
    # free plan's trace runs into)
    full = pl.motion(full_model=True, start=pp.start)
    assert 0.0 < gap(full.pose)
    assert pl.goal_error(full) <= pp.tolerance


def _verified(pl, tmp_path, name):
    """The plan saved under tmp_path and verified (reduced and full model); its report."""
    path = tmp_path / f"{name}.json"
    save_plan(pl, path)
    rep = verify(path)
    assert rep.verified, rep.lines()
    return rep


def _free_plan_depth(free, ob, keep_out, tmp_path) -> float:
    """The free plan's file with the disc ``ob`` and ``keep_out`` written in: its obstacles
    check must fail; the depth it reports (m)."""
    data = plan_to_dict(free)
    data["plan"].update(obstacles=[[ob.x, ob.y, ob.radius]], keep_out=keep_out)
    bad = tmp_path / f"free-{keep_out}.json"
    bad.write_text(json.dumps(data))
    check = next(c for c in verify(bad).checks if c.name == "obstacles")
    assert not check.passed
    return check.worst


def _wheel_traces(pl, motion):
    """World positions (n, 2) of each wheel's contact point along a motion of a plan."""
    Cw = pl.system.robot.drawing(motion.r)["wheel_contacts"]
    x, y, th = motion.pose.T
    return [np.column_stack([x + np.cos(th) * Cw[:, j, 0] - np.sin(th) * Cw[:, j, 1],
                             y + np.sin(th) * Cw[:, j, 0] + np.cos(th) * Cw[:, j, 1]]) for j in range(Cw.shape[1])]


@pytest.mark.slow
def test_wheels_keep_out_when_asked(mixed_kinodynamic, tmp_path):
    pp, free, _ = mixed_kinodynamic
    # a disc of 0.1 m on the free plan's wheel trace where it passes the body origin's trace
    # at least 0.4 m away (the wheels sit 1.5 m from the body origin), as far as it can be
    # from where the wheels rest at the start and at the goal
    m = free.motion(start=pp.start)
    traces = _wheel_traces(free, m)
    wheels = np.vstack(traces)
    rest = np.vstack([w[[0, -1]] for w in traces])
    far = np.min(np.hypot(wheels[:, None, 0] - m.pose[None, ::8, 0], wheels[:, None, 1] - m.pose[None, ::8, 1]), axis=1)
    clear = np.min(np.hypot(wheels[:, None, 0] - rest[None, :, 0], wheels[:, None, 1] - rest[None, :, 1]), axis=1)
    k = int(np.argmax(np.where(far > 0.4, clear, -np.inf)))
    ob = Disc(float(wheels[k, 0]), float(wheels[k, 1]), 0.1)

    def gap(points):
        return float(np.min(np.hypot(points[:, 0] - ob.x, points[:, 1] - ob.y) - ob.radius))

    assert gap(m.pose) > 0.3  # so keeping the origin out changes nothing
    assert min(gap(w) for w in _wheel_traces(free, m)) < -0.05  # but a wheel runs through it
    # (the phases alone: the joint refinement's wheel rows are checked in test_multiphase)
    pl = plan(pp.replace(obstacles=(ob,), keep_out="wheels", refine=False))
    assert pl.success, pl.message
    rep = _verified(pl, tmp_path, "wheels")
    assert "2 wheels" in next(c.detail for c in rep.checks if c.name == "obstacles")
    full = pl.motion(full_model=True, start=pp.start)  # independently, on the full model
    worst = min(gap(full.pose), *(gap(w) for w in _wheel_traces(pl, full)))
    assert 0.0 < worst  # clear of the disc the free plan's wheel runs through
    assert pl.goal_error(full) <= pp.tolerance
    # the free plan's file, checked for wheels, fails: the check is not vacuous
    assert _free_plan_depth(free, ob, "wheels", tmp_path) > 0.05


def _link_traces(pl, motion):
    """shapely segments (n,) of each link of the robot's drawing along a motion of a plan."""
    L = pl.system.robot.drawing(motion.r)["links"]  # (n, nl, 2, 2), body frame
    x, y, th = motion.pose.T
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    out = []
    for j in range(L.shape[1]):
        P = L[:, j]  # (n, 2 ends, 2)
        world = np.stack([x[:, None] + c * P[..., 0] - s * P[..., 1], y[:, None] + s * P[..., 0] + c * P[..., 1]],
                         axis=-1)
        out.append(shapely.linestrings(world))
    return out


@pytest.mark.slow
def test_a_link_is_kept_out_when_asked(mixed_kinodynamic, tmp_path):
    """A disc that the free plan's links sweep through, clear of its body origin's and wheels'
    traces: keep_out = "body" keeps the links out (the NLP's segment rows), and verify's
    exact geometry agrees; the free plan's file, checked for the body, fails."""
    pp, free, _ = mixed_kinodynamic
    m = free.motion(start=pp.start)
    points = np.vstack([m.pose[:, :2], *_wheel_traces(free, m)])
    # the middle of an outer link (a rotor arm, 0.5-1.5 m from the body origin) at the sample
    # farthest from every traced point
    L = free.system.robot.drawing(m.r)["links"][:, 1]  # (n, 2, 2): link 2, body frame
    mid = 0.5 * (L[:, 0] + L[:, 1])
    x, y, th = m.pose.T
    world = np.column_stack([x + np.cos(th) * mid[:, 0] - np.sin(th) * mid[:, 1],
                             y + np.sin(th) * mid[:, 0] + np.cos(th) * mid[:, 1]])
    far = np.min(np.hypot(world[:, None, 0] - points[None, ::4, 0], world[:, None, 1] - points[None, ::4, 1]), axis=1)
    k = int(np.argmax(far))
    ob = Disc(float(world[k, 0]), float(world[k, 1]), 0.06)

    def gaps(pl, motion):
        pts = np.vstack([motion.pose[:, :2], *_wheel_traces(pl, motion)])
        point_gap = float(np.min(np.hypot(pts[:, 0] - ob.x, pts[:, 1] - ob.y)) - ob.radius)
        link_gap = min(float(np.min(shapely.distance(seg, shapely.Point(ob.x, ob.y)))) for seg in _link_traces(pl, motion))
        return point_gap, link_gap - ob.radius

    point_gap, link_gap = gaps(free, m)
    assert point_gap > 0.1 and link_gap < -0.03  # a link, not a point, runs through it
    pl = plan(pp.replace(obstacles=(ob,), keep_out="body", refine=False))
    assert pl.success, pl.message
    rep = _verified(pl, tmp_path, "body")
    assert "3 links" in next(c.detail for c in rep.checks if c.name == "obstacles")
    full = pl.motion(full_model=True, start=pp.start)  # independently, on the full model
    assert min(gaps(pl, full)) > 0.0
    assert pl.goal_error(full) <= pp.tolerance
    assert _free_plan_depth(free, ob, "body", tmp_path) > 0.03


@pytest.mark.slow
def test_a_detour_around_a_disc_on_the_straight_line(mixed_kinodynamic, tmp_path):
    """A disc on the straight line from the start to the goal: the corridor search (OMPL)
    finds a way round, the phases follow it with the disc kept out, and the plan verifies
    (the full model's dense trace stays clear of the disc and reaches the goal)."""
    pytest.importorskip("ompl")
    pp = mixed_kinodynamic[0]
    a, b = np.array(pp.start[:2]), np.array(pp.goal[:2])
    c = 0.5 * (a + b)
    ob = Disc(float(c[0]), float(c[1]), 0.12)
    pl = plan(pp.replace(obstacles=(ob,), refine=False))
    assert pl.success, pl.message
    assert pl.strategy == "corridor" and len(pl.phases) >= 2
    assert any("the straight line passes obstacle 1" in t for t in pl.tried)
    assert pl.stages["corridor"] > 0
    rep = _verified(pl, tmp_path, "detour")
    assert any(c.name == "obstacles" and c.passed for c in rep.checks)
    full = pl.motion(full_model=True, start=pp.start)
    assert float(np.min(ob.distance(full.pose[:, :2]))) > 0.0
    assert pl.goal_error(full) <= pp.tolerance
    # the detour: the trace leaves the straight line by more than the disc's radius
    u = (b - a) / np.linalg.norm(b - a)
    off = (full.pose[:, 0] - a[0]) * u[1] - (full.pose[:, 1] - a[1]) * u[0]
    assert float(np.max(np.abs(off))) > ob.radius


@pytest.mark.slow
def test_kinematic_only_plan_stays_kinematic(tmp_path):
    pp = load_plan_problem("vis-plan-mixed", FAST).replace(goal=(0.3, 0.1, 0.0), families=("kinematic",))
    pl = plan(pp)
    assert pl.success, pl.message
    assert all(p.family == "kinematic" for p in pl.phases)
    # purely kinematic gaits move little: 0.156 m per cycle at most along x under these limits
    assert pl.cycles >= 2
    path = tmp_path / "kin.json"
    save_plan(pl, path)
    rep = verify(path)
    assert rep.verified, rep.lines()
    data = json.loads(path.read_text())
    # measured kinematic: the dynamic phase is below the family tolerance (1e-3) and rho stays
    # at the collocation error's scale, against 0.3 - 14 for the Table 1 dynamic gaits
    assert max(abs(v) for v in data["phases"]["I_dyn"]) <= 1e-3
    assert data["rho_max_abs"] < KINEMATIC_RHO
    full = pl.motion(full_model=True)
    assert pl.goal_error(full) <= pp.tolerance


@pytest.mark.parametrize("goal,axis", [((0.3, 0.0, 0.0), 0), ((0.0, 0.1, 0.0), 1), ((0.0, 0.0, 0.01), 2)])
def test_kinematic_goals_along_each_direction(goal, axis):
    """Purely kinematic plans along x, y and theta (N = 40): each phase starts from the traced
    junction polygons nearest its per-cycle target (measured: 2, 2 and 3 cycles; before, the
    x goal was not reachable in 40 cycles from the single farthest-moving polygon)."""
    pp = load_plan_problem("vis-plan-mixed", FAST).replace(goal=goal, families=("kinematic",))
    pl = plan(pp)
    assert pl.success, pl.message
    assert all(p.family == "kinematic" for p in pl.phases) and pl.cycles <= 4
    full = pl.motion(full_model=True)
    assert pl.goal_error(full) <= pp.tolerance
    assert full.rho_max_abs < KINEMATIC_RHO
    d = full.displacement.as_array()
    assert math.copysign(1.0, d[axis]) == math.copysign(1.0, goal[axis])


@pytest.mark.slow
def test_joint_refinement_trades_motion_between_phases_and_removes_cycles(tmp_path):
    """The snakeboard to (1.5, 0.5, pi/2): its gaits cannot move along y alone, so the
    sequential planner turns, translates and turns (three phases of one cycle). Refined in
    one NLP, where only the composition of the legs is fixed, the same three cycles cost
    less than half the effort (measured 1.21 against 3.87: the legs changed, since each
    sequential phase was already the least effort for its own leg), and the phases then share
    the motion until one kino-dynamic cycle reaches the goal. With a disc on that cycle's
    trace, the refinement goes around it."""
    pp = load_plan_problem("snakeboard-plan", FAST)
    pl = plan(pp)
    assert pl.success, pl.message
    rec = pl.refinement
    assert rec["accepted"] and rec["cycles_before"] == 3 and pl.strategy == "turn-move-turn"
    assert pl.solves >= 3 + rec["solves"]  # a solve at least per sequential phase, and the joint ones
    assert rec["effort_same_cycles"] < 0.5 * rec["effort_before"]
    assert rec["cycles_after"] == pl.cycles < rec["cycles_before"]
    assert any(t.startswith("joint") for t in pl.tried)
    # the refined legs compose to the goal (the NLP's equality, to IPOPT's tolerance)
    np.testing.assert_allclose(pl.predicted_final, pp.goal, atol=1e-8)
    # accepted only if the whole plan, re-simulated in one piece, is within half the tolerance
    assert pl.goal_error(pl.motion()) <= 0.5 * pp.tolerance
    full = pl.motion(full_model=True)
    assert pl.goal_error(full) <= pp.tolerance
    path = tmp_path / "refined.json"
    save_plan(pl, path)
    rep = verify(path)
    assert rep.verified, rep.lines()
    data = json.loads(path.read_text())
    assert data["plan"]["refinement"]["cycles_after"] == pl.cycles
    assert data["problem"]["goal"]["refine"] is True
    # without refinement the plan stays as solved one phase after another
    seq = plan(pp.replace(refine=False, strategy="turn-move-turn"))
    assert seq.success and seq.refinement is None and len(seq.phases) == seq.cycles == 3
    # a disc of 0.1 m centred on the refined trace where it passes nearest (0.75, 0.25): the
    # joint NLP places each phase's points at the poses its own earlier phases reach, so the
    # refined plan must go around it, which costs a cycle (measured: 4 -> 2 cycles, the one
    # cycle of the free plan not found, 0.11 m clear)
    W = pl.motion().pose
    k = int(np.argmin(np.hypot(W[:, 0] - 0.75, W[:, 1] - 0.25)))
    ob = Disc(float(W[k, 0]), float(W[k, 1]), 0.1)
    around = plan(pp.replace(obstacles=(ob,)))
    assert around.success and around.refinement["accepted"], around.message
    assert pl.cycles < around.refinement["cycles_after"] < around.refinement["cycles_before"]
    full = around.motion(full_model=True).pose
    gap = float(np.min(np.hypot(full[:, 0] - ob.x, full[:, 1] - ob.y) - ob.radius))
    assert gap >= pp.clearance - 1e-3  # (the NLP keeps the collocation points the clearance out)
    path = tmp_path / "refined-around.json"
    save_plan(around, path)
    rep = verify(path)
    assert rep.verified, rep.lines()


def test_an_unreachable_goal_is_reported_not_planned(tmp_path, capsys):
    pp = load_plan_problem("vis-plan-mixed", FAST).replace(goal=(5.0, 0.0, 0.0), families=("kinematic",),
                                                           max_cycles=3)
    pl = plan(pp)
    assert not pl.success and not pl.phases
    assert "not reachable with kinematic gaits in at most 3 cycles" in pl.message
    # 5 m at <= 0.156 m per cycle (the gait library's capability along x)
    needs = [int(re.search(r"needs >= (\d+) cycles", t).group(1)) for t in pl.tried if "needs >=" in t]
    assert needs and min(needs) >= 30
    assert pl.solves == 0 and "(0 phase solves tried;" in pl.message  # the bound, not a solve, said no
    data = plan_to_dict(pl)
    assert data["status"] == {**data["status"], "success": False, "return_status": "Not_Reachable"}
    out = tmp_path / "far.json"
    code = main(["plan", "vis-plan-mixed", "--goal", "5,0,0", "--families", "kinematic", "--max-cycles", "3",
                 "--set", "transcription.intervals=40", "--quiet", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and "not reachable" in err and err.count("\n") == 1
    assert json.loads(out.read_text())["status"]["success"] is False
    assert main(["verify", str(out)]) == 3


def test_plan_problem_files_are_checked_strictly(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (
        'schema = "snakeplan.problem/1"\n[system]\nname = "variable_inertia_snakeboard"\n'
        '[goal]\npose = [1.0, 0.0, 0.0]\n'
    )
    bad.write_text(text + "colour = 3\n")
    with pytest.raises(Exception, match=r"bad.toml: unknown key 'goal.colour'; valid keys of \[goal\]: pose"):
        load_plan_problem(bad)
    bad.write_text(text + "obstacles = [[1.0, 2.0]]\n")
    with pytest.raises(Exception, match=r"key goal.obstacles: must be a list of obstacles: \[x, y, radius\]"):
        load_plan_problem(bad)
    bad.write_text(text + 'families = ["kinematic", "wiggle"]\n')
    with pytest.raises(Exception, match="unknown plan families"):
        load_plan_problem(bad)
    bad.write_text(text)
    assert load_plan_problem(bad).goal == (1.0, 0.0, 0.0)
    with pytest.raises(Exception, match="a planning problem .* use `snakeplan plan"):
        from snakeplan.problems import load_problem

        load_problem(bad)


def test_phase_problems_of_one_structure_share_it_and_the_library_keys_on_the_base_numbers():
    """Two dynamic phases that differ only in their targets have one NLP structure (their
    rho = 0 end constraint is one function), and the gait library is not shared by bases that
    differ in a number the structure key leaves to the built NLP."""
    from snakeplan import planning
    from snakeplan.ocp import Objective, Problem
    from snakeplan.planning import library, phases

    base = Problem(family="kinodynamic", intervals=8)
    system = base.build_system()
    pp = planning.PlanProblem(base=base, goal=(1.0, 0.0, 0.0))
    j = np.zeros(2)
    a = phases._phase_problem(pp, system, j, "kinodynamic", 2, Objective(target=(0.5, 0, 0)), "a")
    b = phases._phase_problem(pp, system, j, "kinodynamic", 2, Objective(target=(0.7, 0.1, 0)), "b")
    assert a.structure_key() == b.structure_key()
    library._LIBRARY.clear()
    calls = []
    real = library.solve
    try:
        library.solve = lambda prob: calls.append(prob.kinodynamic_fraction) or real(prob.replace(solver={"max_iter": 3}))
        planning.gait_library(pp, system, j, "kinodynamic")
        n = len(calls)
        planning.gait_library(planning.PlanProblem(base=base.replace(kinodynamic_fraction=0.3), goal=(1, 0, 0)),
                              system, j, "kinodynamic")
    finally:
        library.solve = real
    assert n > 0 and len(calls) == 2 * n and set(calls[n:]) == {0.3}


def test_long_solves_report_their_progress(monkeypatch):
    """Inside ``reporting``, an IPOPT solve longer than PROGRESS_SECONDS reports its
    iterations, time, objective and constraint violation (here every iteration: the period
    set to 0); the iteration count of the last line is IPOPT's own, and outside nothing is
    reported."""
    import importlib

    from snakeplan.problems import load_problem

    solve_mod = importlib.import_module("snakeplan.ocp.solve")
    monkeypatch.setattr(solve_mod, "PROGRESS_SECONDS", 0.0)
    prob = load_problem("vis-kinodynamic-x", {"transcription.intervals": 16})
    lines = []
    with solve_mod.reporting(lines.append):
        sol = solve_mod.solve(prob)
    assert sol.success and lines
    pat = re.compile(r"^ +\.\.\. (\d+) iterations, \d+ s, objective \S+, constraint violation (\S+)$")
    found = [pat.match(t) for t in lines]
    assert all(found), lines[:3]
    counts = [int(m.group(1)) for m in found]
    assert counts == sorted(counts) and counts[-1] == sol.iterations + 1  # IPOPT's iterate 0 too
    assert float(found[-1].group(2)) <= 1e-6  # converged: feasible
    n = len(lines)
    solve_mod.solve(prob.replace(name="again"))  # outside: the same reader hears nothing
    assert len(lines) == n


def test_steady_phases_start_one_cycle_above_the_bound_from_the_steady_reference(monkeypatch):
    """A leg of r = need / capability > 1 cycles of a momentum family starts at the smaller of
    ceil(r / REPEATED_FRACTION) and ceil(r + START_STOP_DEFICIT) cycles (both per family); from 3 cycles it is
    tried first as a steady phase, from the family's steady reference along the leg's most
    demanding direction (reversed for a negative leg); at 2 as one cycle repeated, from the
    library's one-cycle gait."""
    from snakeplan import planning
    from snakeplan.gaits import HermiteGait
    from snakeplan.ocp import Problem
    from snakeplan.planning import phases, search, strategy

    base = Problem(family="kinodynamic", intervals=8)
    system = base.build_system()
    one = HermiteGait(np.linspace(0, base.period, 5), np.full((4, 2), 0.1), np.zeros((4, 2)), name="one-cycle")
    three = HermiteGait(np.linspace(0, 3 * base.period, 13), np.full((12, 2), 0.2), np.zeros((12, 2)), name="ref")
    lib = {"x": (1.0, one), "y": (0.5, one), "theta": (2.0, one), "seeds": [], "source": "test"}
    monkeypatch.setattr(search, "gait_library", lambda *a: lib)
    asked = []
    monkeypatch.setattr(search, "steady_reference", lambda pp, s, j, fam, d, log=None: asked.append((fam, d)) or three)
    calls = []
    monkeypatch.setattr(phases, "_attempt",  # (every attempt fails: no phase, no motion)
                        lambda pp, s, j, fam, leg, n, pose, tol, guess, log, tally, steady: calls.append(
                            (fam, n, steady, guess.name)) or (None, None))
    # dynamic phases start half a cycle higher (6.6: 9 cycles, kino-dynamic 8); a repeated
    # cycle beyond REPEATED_FRACTION of the capability per cycle is not tried after the steady
    # phase (6.6 / 9 > 0.55, 6.6 / 8 and 5.9 / 7 > 0.75), one below it is (2.1 / 3 < 0.75)
    for goal, fams, seq in [((6.6, 0.0, 0.0), ("dynamic",), [("dynamic", 9, True, "ref"),
                                                             ("dynamic", 15, True, "ref")]),
                            ((2.1, 0.0, 0.0), ("kinodynamic",), [("kinodynamic", 3, True, "ref"),
                                                                 ("kinodynamic", 3, False, "one-cycle")]),
                            ((6.6, 0.0, 0.0), ("kinodynamic",), [("kinodynamic", 8, True, "ref"),
                                                                 ("kinodynamic", 13, True, "ref")]),
                            ((5.9, 0.0, 0.0), ("kinodynamic",), [("kinodynamic", 7, True, "ref"),
                                                                 ("kinodynamic", 12, True, "ref")])]:
        calls.clear()
        pp = planning.PlanProblem(base=base, goal=goal, families=fams)
        search._fewest_cycles(pp, system, np.zeros(2), np.array(goal), np.zeros(3), 1e-3, lambda m: None,
                              strategy._Tally())
        assert calls[:2] == seq
    for goal, first in [((4.2, 0.0, 0.0), ("kinodynamic", 6, True, "ref")),
                        ((-4.2, 0.0, 0.0), ("kinodynamic", 6, True, "ref-reversed")),
                        ((0.0, 2.2, 0.0), ("kinodynamic", 6, True, "ref")),  # y: 2.2 / 0.5 = 4.4 -> 6
                        ((1.8, 0.0, 0.0), ("kinodynamic", 3, True, "ref")),  # 1.8 / REPEATED_FRACTION > 2
                        ((1.5, 0.0, 0.0), ("kinodynamic", 2, False, "one-cycle"))]:
        calls.clear()
        asked.clear()
        pp = planning.PlanProblem(base=base, goal=goal, families=("kinodynamic",))
        leg = np.array(goal)
        assert search._fewest_cycles(pp, system, np.zeros(2), leg, np.zeros(3), 1e-3, lambda m: None,
                                     strategy._Tally()) is None
        assert calls[0] == first
        if first[2]:
            assert asked[0] == ("kinodynamic", "y" if goal[1] else "x")
    # the steady attempt's NLP starts from the three-cycle curve as it is (not taken three times)
    prob = phases._attempt_problem(planning.PlanProblem(base=base, goal=(4.2, 0, 0)), system, np.zeros(2),
                                   "kinodynamic", np.array([4.2, 0.0, 0.0]), 6, np.zeros(3), three, True)
    assert prob.guess is three and prob.repeats == 4


def _accepting_joint_solves(monkeypatch) -> list:
    """Every joint solve accepted at the cycles asked, each plan's effort its cycles: the list
    the cycles asked of each solve go to."""
    from types import SimpleNamespace

    from snakeplan.planning import refinement

    asked = []

    def fake_joint(pp, system, junction, items, log, record, seconds=None):
        asked.append([n for _, n, _ in items])
        record["solves"] += 1
        return [SimpleNamespace(family=f, cycles=n, solution=None) for f, n, _ in items], True

    monkeypatch.setattr(refinement, "_joint", fake_joint)
    monkeypatch.setattr(refinement, "_effort", lambda ph: float(sum(p.cycles for p in ph)))
    return asked


def test_the_refinement_tries_no_reduction_after_its_time_budget(monkeypatch):
    """Once the refinement has taken REFINE_MAX_SECONDS no further joint solve with fewer
    cycles starts; the record says so, and the accepted joint plan stands."""
    from types import SimpleNamespace

    from snakeplan.planning import refinement, strategy

    phases = [SimpleNamespace(family="kinodynamic", cycles=3, solution=None),
              SimpleNamespace(family="dynamic", cycles=2, solution=None)]
    asked = _accepting_joint_solves(monkeypatch)
    monkeypatch.setattr(refinement, "_within_reach", lambda *a: True)
    lines = []
    for budget, expected in [(0.0, [[3, 2]]), (1e9, [[3, 2], [2, 2], [1, 2], [1, 1], [1]])]:
        asked.clear()
        monkeypatch.setattr(refinement, "REFINE_MAX_SECONDS", budget)
        best, record = refinement._refine(None, None, None, phases, lines.append, strategy._Tally())
        assert asked == expected[:1 + refinement.MAX_REDUCTIONS]
        assert record["accepted"] and best is not None
        assert ("stopped" in record) == (budget == 0.0)
    assert any("no further reductions" in line for line in lines)


def _fake_library(monkeypatch):
    """Every family's library moves 1 m along x, 0.5 m along y and turns 0.5 rad per cycle."""
    from snakeplan.planning import refinement

    monkeypatch.setattr(refinement, "gait_library", lambda pp, system, junction, family:
                        {"x": (1.0, None), "y": (0.5, None), "theta": (0.5, None)})


def test_a_plan_within_reach_of_the_library_turns_no_more_than_its_cycles_can(monkeypatch):
    """Headings add on SE(2): n cycles turn at most n cap_theta, modulo whole turns; the
    translation is not bounded by the library (a cycle that turns as it moves goes farther)."""
    from types import SimpleNamespace

    from snakeplan.planning.refinement import _within_reach

    _fake_library(monkeypatch)

    def reach(goal, *cycles, start=(0.0, 0.0, 0.0)):
        pp = SimpleNamespace(start=start, goal=goal)
        return _within_reach(pp, None, None, [("kinodynamic", n, None) for n in cycles])

    assert not reach((0.0, 0.0, 0.8), 1) and reach((0.0, 0.0, 0.8), 1, 1) and reach((0.0, 0.0, 0.8), 2)
    assert reach((0.0, 0.0, 2 * math.pi - 0.4), 1)  # a turn of -0.4 rad
    assert not reach((0.0, 0.0, -0.6), 1) and reach((0.0, 0.0, -0.6), 2)
    assert reach((5.0, 0.0, 0.0), 1)
    assert reach((1.0, 1.0, 0.6), 1, start=(1.0, 0.0, 0.2)) and not reach((1.0, 1.0, 0.8), 1, start=(1.0, 0.0, 0.2))


def test_the_refinement_tries_no_reduction_beyond_the_library_and_no_plan_of_many_phases(monkeypatch):
    """A reduction whose cycles cannot turn the robot to the goal heading by the library's
    capability costs no joint solve (the log says so); a plan of more than REFINE_MAX_PHASES
    phases is not refined (the record says why, and the sequential phases stand)."""
    from types import SimpleNamespace

    from snakeplan.planning import refinement, strategy

    _fake_library(monkeypatch)
    asked = _accepting_joint_solves(monkeypatch)
    pp = SimpleNamespace(start=(0.0, 0.0, 0.0), goal=(0.5, 0.0, 0.8))  # two cycles at least (0.8 rad)
    phases = [SimpleNamespace(family="kinodynamic", cycles=2, solution=None),
              SimpleNamespace(family="dynamic", cycles=1, solution=None)]
    lines = []
    best, record = refinement._refine(pp, None, None, phases, lines.append, strategy._Tally())
    assert asked == [[2, 1], [1, 1]]  # then [1] (1 cycle: 0.5 rad) and [1] again are not tried
    assert record["accepted"] and record["cycles_after"] == 2 and record["solves"] == 2
    assert sum("beyond the gait library's capabilities" in line for line in lines) == 2
    asked.clear()
    many = [SimpleNamespace(family="kinodynamic", cycles=1, solution=None, effort=1.0)] * (refinement.REFINE_MAX_PHASES + 1)
    best, record = refinement._refine(pp, None, None, many, lines.append, strategy._Tally())
    assert asked == [] and best is many and not record["accepted"] and record["solves"] == 0
    assert record["stopped"] == (f"not tried: {len(many)} phases, more than the {refinement.REFINE_MAX_PHASES} "
                                 "refined jointly")
    assert record["cycles_after"] == record["cycles_before"] == len(many)
