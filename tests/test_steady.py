"""Momentum phases as start-up, steady and stopping cycles: the closed-form SE(2) power, the
steady NLP's assembled derivatives against CasADi's own, and a solved phase a s^k b
re-simulated in one piece on the reduced and the full model (the brute-force check of the
composition d_a d_s^k d_b)."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeplan as sp
from snakeplan import lie
from snakeplan.errors import InputError
from snakeplan.ocp import Problem
from snakeplan.ocp.solve import _SOLVERS, _transcription, solve
from snakeplan.ocp.steady import (
    SteadyPhaseProblem,
    SteadyTranscription,
    phase_gait,
    steady_phase_problem,
    three_cycle_guess,
)
from snakeplan.simulate import evaluate

#: The closed-form power and the repeated product are the same pose: round-off only
#: (relative to the distance travelled).
GROUP = 1e-12
#: Assembled and CasADi derivatives are the same sums: round-off only.
EXACT = 1e-12
#: A converged phase reaches its leg in the re-simulation to the collocation error (N = 30).
PHASE = 1e-4


def _repeated(g, n):
    out = np.zeros(3)
    for _ in range(n):
        out = lie.compose(out, g)
    return out


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), th=st.floats(-3.0, 3.0), n=st.integers(0, 80),
       tiny=st.booleans())
def test_power_is_the_repeated_product(x, y, th, n, tiny):
    g = np.array([x, y, th * 1e-7 if tiny else th])  # tiny: the small-angle series
    scale = max(1.0, n * math.hypot(x, y))
    np.testing.assert_allclose(lie.power(g, n), _repeated(g, n), atol=GROUP * scale)
    G, K = ca.SX.sym("g", 3), ca.SX.sym("k")
    sym = ca.Function("power", [G, K], [lie.power(G, K, ca)])
    np.testing.assert_allclose(np.array(sym(g, n)).ravel(), _repeated(g, n), atol=GROUP * scale)


def test_power_refuses_a_fractional_count():
    with pytest.raises(ValueError):
        lie.power(np.array([1.0, 0.0, 0.1]), 2.5)


BASE = Problem(family="kinodynamic", intervals=30, limits=sp.ocp.Limits(alpha=(-1.2, 1.2), alpha_dot=(-2.0, 2.0)))


def _steady(k, leg=(3.0, 0.0, 0.0), **kw):
    return steady_phase_problem(BASE, "kinodynamic", (0.0, 0.0), leg, k, 0.05, f"steady-{k}", **kw)


def test_steady_problem_is_checked():
    assert _steady(4).phase_cycles == 6 and _steady(4).cycle_period == pytest.approx(2 * math.pi)
    with pytest.raises(InputError, match="repeats"):
        _steady(-1)
    with pytest.raises(InputError, match="multiple of 3"):
        SteadyPhaseProblem(family="dynamic", intervals=31, rest_at=(0.0, 0.0),
                           objective=sp.ocp.Objective(target=(1.0, 0.0, 0.0)))
    with pytest.raises(InputError, match="dynamic or kino-dynamic"):
        SteadyPhaseProblem(family="kinematic", intervals=30, rest_at=(0.0, 0.0),
                           objective=sp.ocp.Objective(target=(1.0, 0.0, 0.0)))


def test_steady_derivatives_equal_casadi_derivatives(vis, rng):
    """The steady rows (the composition with the power, the k-weighted phases and effort) go
    through the interval-by-interval assembly; it must equal CasADi's own derivatives."""
    prob = steady_phase_problem(BASE.replace(intervals=6), "kinodynamic", (0.0, 0.0), (1.0, 0.2, 0.1), 5, 0.05, "d")
    tr = SteadyTranscription(prob, vis)
    d = tr.derivatives
    assert set(d) >= {"jac_g", "hess_lag"}
    nlp = tr.nlp
    b = tr.bounds(prob)
    assert b["p"][-1] == 5.0  # k is the NLP's last parameter
    x0 = 0.3 * rng.standard_normal(tr.x.numel())
    lam = rng.standard_normal(tr.ng)
    X, P = nlp["x"], nlp["p"]
    gv, J = d["jac_g"](x0, b["p"])
    assert float(ca.mmax(ca.fabs(gv - ca.Function("g", [X, P], [nlp["g"]])(x0, b["p"])))) <= EXACT
    J_ref = ca.Function("J", [X, P], [ca.jacobian(nlp["g"], X)])(x0, b["p"])
    assert float(ca.mmax(ca.fabs(ca.densify(J) - ca.densify(J_ref)))) <= EXACT * 10
    L = 0.7 * nlp["f"] + ca.dot(ca.DM(lam), nlp["g"])
    H_ref = ca.Function("H", [X, P], [ca.triu(ca.hessian(L, X)[0])])(x0, b["p"])
    H = d["hess_lag"](x0, b["p"], 0.7, lam)
    scale = float(ca.mmax(ca.fabs(H_ref)))
    assert float(ca.mmax(ca.fabs(ca.densify(H) - ca.densify(H_ref)))) <= EXACT * max(1.0, scale)


@pytest.fixture(scope="module")
def phase(vis):
    """A kino-dynamic phase of 3 m along x in 2 + 4 cycles, from a rest-to-rest loop."""
    loop = sp.gaits.FourierGait([0.0, 0.0], [[0.5, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.5, 0.0]], 2 * math.pi)
    from snakeplan.planning.guesses import _rest_start

    guess = three_cycle_guess(_rest_start(loop, np.zeros(2), 30))
    prob = _steady(4).replace(guess=guess)
    sol = solve(prob)
    return prob, sol


@pytest.mark.slow
def test_steady_phase_repeats_exactly_and_reaches_its_leg_on_the_full_model(vis, phase):
    prob, sol = phase
    assert sol.success, sol.return_status
    k = prob.repeats
    gait = phase_gait(sol, k)
    T = prob.cycle_period
    assert gait.period == pytest.approx((k + 2) * T)
    # at rest at the junction at the phase's start and end
    r0, rd0, _ = gait.sample(np.array([0.0]))
    np.testing.assert_allclose(r0[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(rd0[0], [0.0, 0.0], atol=1e-12)
    reduced = evaluate(vis, gait, cycles=1, rho0=0.0, samples_per_cycle=400 * (k + 2))
    full = evaluate(vis, gait, cycles=1, rho0=0.0, full_model=True, samples_per_cycle=400 * (k + 2))
    for m in (reduced, full):
        assert lie.pose_error(m.displacement.as_array(), (3.0, 0.0, 0.0)) <= PHASE
        assert abs(float(m.rho[-1, 0])) <= PHASE  # back to rest with no momentum
    # the steady cycle coasts: the momentum at each steady cycle's start is the same, and not 0
    t = reduced.t
    starts = [np.argmin(np.abs(t - c * T)) for c in range(1, k + 2)]
    rho_star = reduced.rho[starts, 0]
    assert abs(rho_star[0]) > 0.05
    np.testing.assert_allclose(rho_star, rho_star[0], atol=PHASE)
    # the composition the NLP imposed is the one the re-simulation measures: d_a d_s^k d_b
    pose = reduced.pose
    D_a = pose[starts[0]]
    D_s = lie.relative(pose[starts[0]], pose[starts[1]])
    D_b = lie.relative(pose[starts[-1]], pose[-1])
    composed = lie.compose(lie.compose(D_a, lie.power(D_s, k)), D_b)
    assert lie.pose_error(composed, pose[-1]) <= PHASE


@pytest.mark.slow
def test_other_repeats_reuse_the_built_nlp(vis, phase):
    prob, sol = phase
    tr = _transcription(prob, vis)
    built = [S for key, S in _SOLVERS.items() if key[0] == prob.structure_key()]
    assert len(built) == 1
    again = solve(_steady(6, leg=(4.0, 0.3, 0.2)).replace(guess=sol.to_gait()))  # (a curve: no warm start)
    # k and the leg are NLP parameters: the same transcription and the same IPOPT instance
    assert _transcription(_steady(6), vis) is tr and _steady(6).structure_key() == prob.structure_key()
    assert [S for key, S in _SOLVERS.items() if key[0] == prob.structure_key()] == built
    assert again.success
    m = evaluate(vis, phase_gait(again, 6), cycles=1, rho0=0.0, samples_per_cycle=400 * 8)
    assert lie.pose_error(m.displacement.as_array(), (4.0, 0.3, 0.2)) <= PHASE
