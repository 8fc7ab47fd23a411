"""The joint multi-phase NLP: its assembled derivatives equal CasADi's own, and its coupling
rows are the SE(2) composition of the phases and the keep-out placed at the right poses."""

import math

import casadi as ca
import numpy as np
import pytest

import snakeplan as sp
from snakeplan import lie
from snakeplan.obstacles import Disc, Polygon
from snakeplan.ocp import Objective, Problem
from snakeplan.ocp.multiphase import JointNLP, JointPhase
from snakeplan.ocp.solve import _transcription, default_guess

#: The assembled derivatives are the same sums of the same terms: round-off only.
EXACT = 1e-12
START, GOAL = (0.2, -0.1, 0.3), (1.0, 0.5, math.pi / 4)


def _phase(family, cycles, name):
    obj = Objective(target=(0.1, 0.0, 0.0), target_mode="least_squares", target_weights=(0.0, 0.0, 0.0), effort=0.05)
    p = Problem(family=family, objective=obj, intervals=8, cycles=cycles, rest_at=(0.0, 0.0), name=name)
    if family != "kinematic":
        p = p.subject_to(lambda s: s.rho == 0.0, name="rho = 0 at the end", where="end")
    return p


def _joint(obstacles, keep_out):
    """A kino-dynamic phase of 2 cycles, then a kinematic cycle repeated 3 times, with
    obstacles kept out by ``keep_out``."""
    system = sp.systems.get("variable_inertia_snakeboard")
    phases = [JointPhase(_phase("kinodynamic", 2, "a"), 1), JointPhase(_phase("kinematic", 1, "b"), 3)]
    guesses = []
    for ph in phases:
        tr = _transcription(ph.problem, system)
        guesses.append(tr.guess_from_gait(default_guess(ph.problem, system, seed=3)))
    nlp = JointNLP(phases, system, START, lie.relative(np.array(START), np.array(GOAL)), guesses,
                   obstacles=obstacles, clearance=0.05, keep_out=keep_out)
    return system, phases, nlp


@pytest.fixture(scope="module")
def joint():
    """One disc kept out by the origin and the wheels."""
    return _joint([Disc(0.5, 0.2, 0.1)], "wheels")


@pytest.fixture(scope="module")
def joint_body():
    """A disc and a box kept out by the whole body: points and links, squared distances and
    the smooth separating-axis rows."""
    return _joint([Disc(0.5, 0.2, 0.1), Polygon.from_box((-0.4, 0.6, 0.2, 0.9))], "body")


@pytest.mark.parametrize("which", ["joint", pytest.param("joint_body", marks=pytest.mark.slow)])
def test_joint_derivatives_equal_casadi_derivatives(which, request, rng):
    _, _, nlp = request.getfixturevalue(which)
    d = nlp.derivatives
    assert set(d) == {"jac_g", "hess_lag"}
    X, g, f = nlp.nlp["x"], nlp.nlp["g"], nlp.nlp["f"]
    x0 = np.clip(np.concatenate(nlp.guess), nlp.lbx, nlp.ubx) + 0.01 * rng.normal(size=X.numel())
    lam = rng.normal(size=g.numel())
    gv, J = d["jac_g"](x0, [])
    assert float(ca.mmax(ca.fabs(gv - ca.Function("g", [X], [g])(x0)))) <= EXACT
    J_ref = ca.Function("J", [X], [ca.jacobian(g, X)])(x0)
    assert float(ca.mmax(ca.fabs(ca.densify(J) - ca.densify(J_ref)))) <= EXACT * 10
    H_ref = ca.Function("H", [X], [ca.triu(ca.hessian(0.7 * f + ca.dot(ca.DM(lam), g), X)[0])])(x0)
    H = d["hess_lag"](x0, [], 0.7, lam)
    scale = float(ca.mmax(ca.fabs(H_ref)))
    assert float(ca.mmax(ca.fabs(ca.densify(H) - ca.densify(H_ref)))) <= EXACT * max(1.0, scale)


def test_coupling_rows_are_the_composed_poses(joint):
    """The goal rows are D_a D_b^3 - start^-1 goal with the phases' own end poses, and each
    keep-out row the squared distance of a point placed at start D_a (d_b)^j."""
    system, phases, nlp = joint
    x0 = np.concatenate(nlp.guess)
    ends = []
    for tr, x in zip(nlp.trs, nlp.guess):
        z_end = tr.unpack(x)["z_end"]
        ends.append(np.array([z_end[tr._idx[k]] for k in ("x", "y", "theta")]))
    D_a, d_b = ends
    total = lie.compose(D_a, lie.power(d_b, 3))
    goal_rel = lie.relative(np.array(START), np.array(GOAL))
    rows = np.array(ca.Function("c", [nlp.nlp["x"]], [nlp.coupling])(x0).full()).ravel()
    # (the rows are the composition itself, bounded by the target on both sides)
    np.testing.assert_allclose(rows[:3], total, atol=EXACT)
    i = nlp.lbg.size - rows.size
    np.testing.assert_array_equal(nlp.lbg[i:i + 3], nlp.target)
    np.testing.assert_array_equal(nlp.ubg[i:i + 3], nlp.target)
    # the heading target is the goal's, up to a whole turn
    turns = (nlp.target[2] - goal_rel[2]) / (2 * math.pi)
    np.testing.assert_allclose(nlp.target[:2], goal_rel[:2], atol=EXACT)
    assert abs(turns - round(turns)) <= EXACT
    # the last keep-out row of the origin in phase b, repeat j = 2: the last point of its cycle
    tr_b = nlp.trs[1]
    parts = tr_b.unpack(nlp.guess[1])
    z_last = parts["z"][0, -1, -1]
    pose_last = np.array([z_last[tr_b._idx[k]] for k in ("x", "y", "theta")])
    W = lie.compose(lie.compose(np.array(START), D_a), lie.power(d_b, 2))
    p = lie.compose(W, pose_last)
    n_wheels = len(system.robot.wheels)
    origin_rows = rows[3:][:: 1 + n_wheels]
    assert origin_rows[-1] == pytest.approx((p[0] - 0.5) ** 2 + (p[1] - 0.2) ** 2, abs=EXACT)
    n_pts = sum(len(tr.points) * ph.repeats for tr, ph in zip(nlp.trs, phases))
    assert rows.size == 3 + n_pts * (1 + n_wheels)
    np.testing.assert_allclose(nlp.lbg[-n_pts * (1 + n_wheels):], (0.1 + 0.05) ** 2)


def test_objective_is_cycles_times_per_cycle_effort(joint):
    """Every cycle of a phase follows the same base curve, so a phase of n cycles weighs n
    whether its cycles are transcribed (kino-dynamic, C = 2) or repeated (kinematic, 3 x 1);
    checked against (effort / T) * integral |rddot|^2 dt of the phases' curves by Gauss
    quadrature."""
    system, phases, nlp = joint
    assert nlp.weights == [2.0, 3.0]
    x0 = np.concatenate(nlp.guess)
    f = float(ca.Function("f", [nlp.nlp["x"]], [nlp.nlp["f"]])(x0))
    total = 0.0
    for ph, tr, x in zip(phases, nlp.trs, nlp.guess):
        parts = tr.unpack(x)
        T = ph.problem.period
        gait = sp.HermiteGait(np.append(tr.knot_times, T), parts["r"], parts["rdot"])
        # 3-point Gauss-Legendre on every knot interval: exact for the quadratic |rddot|^2
        u, w = np.polynomial.legendre.leggauss(3)
        a, b = gait.breaks[:-1, None], gait.breaks[1:, None]
        t = (0.5 * (a + b) + 0.5 * (b - a) * u).ravel()
        _, _, rdd = gait.sample(t)
        integral = float(np.sum((0.5 * (b - a) * w).ravel() * np.sum(rdd**2, axis=1)))
        per_cycle = ph.problem.objective.effort / T * integral
        total += ph.cycles * per_cycle
    assert f == pytest.approx(total, rel=EXACT)


def test_phases_of_the_same_structure_get_their_own_variables():
    """The two turns of a turn-move-turn plan can be the same problem: the joint NLP must not
    reuse one cached transcription (its symbols would appear twice in x)."""
    system = sp.systems.get("variable_inertia_snakeboard")
    p = _phase("kinematic", 1, "turn")
    guess = _transcription(p, system).guess_from_gait(default_guess(p, system, seed=1))
    nlp = JointNLP([JointPhase(p, 2), JointPhase(p, 2)], system, START, (0.0, 0.0, 0.2), [guess, guess])
    assert nlp.trs[0] is not nlp.trs[1]
    X = nlp.nlp["x"]
    assert X.numel() == 2 * guess.size
    assert ca.depends_on(nlp.coupling, nlp.trs[0].x) and ca.depends_on(nlp.coupling, nlp.trs[1].x)
    ca.Function("x", [X], [X])  # CasADi refuses inputs that repeat a symbol ("not independent")


def test_a_retargeted_joint_nlp_is_solved_warm_to_its_new_goal():
    """retarget moves the composition's bounds (a whole turn of heading kept as the guess
    had it), not the NLP; a warm solve from the first optimum reaches the new target to
    IPOPT's tolerance in fewer iterations than the cold solve took."""
    system = sp.systems.get("variable_inertia_snakeboard")
    phases = [JointPhase(_phase("kinodynamic", 1, "a"), 1), JointPhase(_phase("kinodynamic", 1, "b"), 2)]
    guesses = [_transcription(ph.problem, system).guess_from_gait(default_guess(ph.problem, system, seed=5))
               for ph in phases]
    goal = np.array([0.3, 0.1, 0.2])
    nlp = JointNLP(phases, system, (0.0, 0.0, 0.0), goal, guesses)
    cold = nlp.solve({"max_iter": 300})
    assert cold.success, cold.return_status
    legs = ca.Function("legs", [nlp.nlp["x"]], [nlp.coupling[:3]])

    def reached(res):
        return np.array(legs(np.concatenate(res.x)).full()).ravel()

    np.testing.assert_allclose(reached(cold), goal, atol=1e-9)
    built = nlp.nlp
    nudged = goal + np.array([2e-3, -1e-3, 2 * math.pi + 1e-3])  # a whole turn more: the same heading
    nlp.retarget(nudged)
    assert nlp.nlp is built
    np.testing.assert_allclose(nlp.target, goal + np.array([2e-3, -1e-3, 1e-3]), atol=EXACT)
    warm = nlp.solve({"max_iter": 300}, start=cold)
    assert warm.success, warm.return_status
    np.testing.assert_allclose(reached(warm), nlp.target, atol=1e-9)
    assert warm.iterations < cold.iterations
