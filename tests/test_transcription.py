"""The transcription's interval-by-interval derivatives equal CasADi's own on the full graph."""

import importlib

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeplan as sp
from snakeplan.ocp import Limits, Objective, Problem
from snakeplan.ocp.collocation import collocation_coefficients
from snakeplan.ocp.derivatives import (
    derivative_functions,
    mapped_nlp,
    objective_gradient,
)
from snakeplan.ocp.solve import default_guess
from snakeplan.ocp.transcription import Transcription

solve_module = importlib.import_module("snakeplan.ocp.solve")  # (snakeplan.ocp.solve is also the function)

#: The assembled derivatives are the same sums of the same terms: round-off only.
EXACT = 1e-12


@pytest.mark.parametrize("family,cycles,retrace", [("kinodynamic", 2, False), ("kinematic", 1, False),
                                                   ("dynamic", 1, True), ("dynamic", 2, False)])
def test_assembled_jacobian_and_hessian_equal_casadi_derivatives(family, cycles, retrace, rng):
    p = Problem(family=family, objective=Objective(maximize="y"), intervals=8, cycles=cycles, retrace=retrace)
    tr = Transcription(p, sp.systems.get(p.system))
    d = derivative_functions(tr)
    assert set(d) == {"jac_g", "hess_lag"}
    x0 = np.clip(tr.guess_from_gait(default_guess(p, tr.system)), tr.lbx, tr.ubx)
    x0 = x0 + 0.01 * rng.normal(size=x0.size)
    lam = rng.normal(size=tr.nlp["g"].numel())
    pv = tr.bounds(p)["p"]  # the NLP parameters: the effort and kino-dynamic fraction here
    g, J = d["jac_g"](x0, pv)
    J_ref = ca.Function("J", [tr.x, tr.P], [ca.jacobian(tr.nlp["g"], tr.x)])(x0, pv)
    L = 0.7 * tr.nlp["f"] + ca.dot(ca.DM(lam), tr.nlp["g"])
    H_ref = ca.Function("H", [tr.x, tr.P], [ca.triu(ca.hessian(L, tr.x)[0])])(x0, pv)
    H = d["hess_lag"](x0, pv, 0.7, lam)
    scale = float(ca.mmax(ca.fabs(H_ref)))
    assert float(ca.mmax(ca.fabs(ca.densify(J) - ca.densify(J_ref)))) <= EXACT * 10
    assert float(ca.mmax(ca.fabs(ca.densify(H) - ca.densify(H_ref)))) <= EXACT * max(1.0, scale)


def test_nonlinear_use_of_the_phases_falls_back_to_casadi_derivatives():
    p = Problem(family="kinodynamic", objective=Objective(maximize="x"), intervals=8)
    p = p.add_cost(lambda s: s.I_geo[0] ** 2, weight=0.1, where="end", name="squared phase")
    tr = Transcription(p, sp.systems.get(p.system))
    assert derivative_functions(tr) == {}


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_collocation_coefficients_differentiate_and_integrate_polynomials_exactly(scheme):
    d = 3
    tau, C, D, B = collocation_coefficients(d, scheme)
    p = np.poly1d([0.3, -1.2, 0.5, 2.0])  # degree d
    vals = p(tau)
    assert np.allclose(vals @ C, np.polyder(p)(tau), atol=EXACT)
    assert abs(vals @ D - p(1.0)) <= EXACT
    assert abs(vals @ B - np.polyint(p)(1.0)) <= EXACT


@pytest.mark.parametrize("family,cycles", [("kinodynamic", 2), ("kinematic", 1), ("dynamic", 1)])
def test_the_mapped_nlp_is_the_inlined_nlp(family, cycles, rng):
    """nlpsol gets the interval function mapped over the intervals: the same f, g and grad f."""
    p = Problem(family=family, objective=Objective(maximize="x"), intervals=8, cycles=cycles)
    tr = Transcription(p, sp.systems.get(p.system))
    mapped = mapped_nlp(tr)
    pv = tr.bounds(p)["p"]
    F = ca.Function("mapped", [mapped["x"], mapped["p"]], [mapped["f"], mapped["g"]])
    F_ref = ca.Function("inlined", [tr.x, tr.P], [tr.nlp["f"], tr.nlp["g"], ca.gradient(tr.nlp["f"], tr.x)])
    grad = objective_gradient(tr)
    for _ in range(3):
        x = np.clip(tr.guess_from_gait(default_guess(p, tr.system)), tr.lbx, tr.ubx) + 0.01 * rng.normal(size=tr.lbx.size)
        f, g = F(x, pv)
        f_ref, g_ref, df_ref = F_ref(x, pv)
        f2, df = grad(x, pv)
        assert abs(float(f) - float(f_ref)) <= EXACT and abs(float(f2) - float(f_ref)) <= EXACT
        assert float(ca.mmax(ca.fabs(g - g_ref))) <= EXACT
        assert float(ca.mmax(ca.fabs(df - df_ref))) <= EXACT


# -- one transcription per structure -------------------------------------------------------


def _numbers_equal(tr_shared, tr_own, p, rng):
    """The shared transcription, given p's numbers, is p's own NLP: same bounds, same
    parameters, and the same f, g and derivatives at random points."""
    a, b = tr_shared.bounds(p), tr_own.bounds(p)
    for key in ("lbx", "ubx", "lbg", "ubg", "p"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    np.testing.assert_array_equal(b["lbx"], tr_own.lbx)
    np.testing.assert_array_equal(b["lbg"], tr_own.lbg)
    fa = ca.Function("a", [tr_shared.x, tr_shared.P], [tr_shared.nlp["f"], tr_shared.nlp["g"]])
    fb = ca.Function("b", [tr_own.x, tr_own.P], [tr_own.nlp["f"], tr_own.nlp["g"]])
    for _ in range(2):
        x = np.clip(tr_own.guess_from_gait(default_guess(p, tr_own.system), p), b["lbx"], b["ubx"])
        x = x + 0.01 * rng.normal(size=x.size)
        (f1, g1), (f2, g2) = fa(x, a["p"]), fb(x, b["p"])
        assert abs(float(f1) - float(f2)) <= EXACT
        assert float(ca.mmax(ca.fabs(g1 - g2))) <= EXACT
        lam = rng.normal(size=g1.numel())
        H1 = tr_shared.derivatives["hess_lag"](x, a["p"], 0.3, lam)
        H2 = tr_own.derivatives["hess_lag"](x, b["p"], 0.3, lam)
        assert float(ca.mmax(ca.fabs(ca.densify(H1 - H2)))) <= EXACT


@settings(max_examples=6, deadline=None)
@given(tx=st.floats(0.5, 2.0), ty=st.floats(-0.4, 0.4), w=st.floats(0.1, 10.0), effort=st.floats(0.001, 1.0),
       vmax=st.floats(0.5, 4.0), alpha=st.floats(0.8, 1.4), rho0=st.floats(-1.0, 1.0),
       fraction=st.floats(0.05, 0.4), seed=st.integers(0, 2**16))
def test_one_transcription_serves_every_problem_of_its_structure(tx, ty, w, effort, vmax, alpha, rho0, fraction,
                                                                  seed):
    """Targets, weights, the effort weight, the kino-dynamic fraction, the limits and rho0
    are arguments of a built NLP (bounds and parameters), not part of it."""
    rng = np.random.default_rng(seed)
    a = Problem(family="kinodynamic", intervals=8, objective=Objective(target=(0.5, 0.0, 0.0), target_mode="least_squares"),
                limits=Limits(singularity_margin=0.0))
    # (a kino-dynamic target's main axis and its sign are structure: x, positive here)
    b = a.replace(objective=Objective(target=(tx, ty, 0.1), target_mode="least_squares", target_weights=(w, 1.0, 2.0),
                                      effort=effort),
                  limits=Limits(alpha=(-alpha, alpha), alpha_dot=(-vmax, vmax), singularity_margin=0.0),
                  rho0=rho0, kinodynamic_fraction=fraction)
    assert a.structure_key() == b.structure_key()
    system = sp.systems.get(a.system)
    _numbers_equal(Transcription(a, system), Transcription(b, system), b, rng)


def test_structure_changes_are_not_shared():
    """What shapes the expressions stays in the key: the family, the number of intervals,
    whether there is a target or acceleration limits, and the box when a keep-out is on."""
    key = Problem.structure_key
    a = Problem(family="kinodynamic", intervals=8, objective=Objective(target=(0.5, 0.0, 0.0)))
    assert key(a) != key(a.replace(family="dynamic"))
    assert key(a) != key(a.replace(intervals=10))
    assert key(a) != key(a.replace(objective=Objective(maximize="x")))
    assert key(a) != key(a.replace(objective=Objective(target=(0.5, 0, 0), target_mode="least_squares")))
    assert key(a) != key(a.replace(limits=Limits(alpha_ddot=(-5.0, 5.0))))
    assert key(a) != key(a.replace(limits=Limits(alpha=(-1.0, 1.0))))  # margin 0.2: the keep-out set may change
    assert key(a) != key(a.replace(objective=Objective(target=(-0.5, 0.0, 0.0))))  # the parts' sign
    assert key(a) == key(a.replace(limits=Limits(alpha_dot=(-1.0, 1.0)), rho0=0.3))
    assert key(a) == key(a.replace(objective=Objective(target=(0.9, 0.2, 0.0)), kinodynamic_fraction=0.3))


def test_a_second_problem_of_the_same_structure_reuses_the_solver_and_gets_its_own_optimum():
    """Solved after another problem of its structure (shared transcription and IPOPT
    instance) a problem gets exactly the optimum a cold build gives it."""
    solve_module.clear_caches()
    a = Problem(family="kinodynamic", intervals=12, objective=Objective(target=(0.6, 0.1, 0.0), target_mode="least_squares"),
                solver={"max_iter": 60})
    b = a.replace(objective=Objective(target=(0.3, -0.2, 0.1), target_mode="least_squares", target_weights=(2.0, 1.0, 1.0)),
                  limits=Limits(alpha_dot=(-1.5, 1.5)))
    sa = solve_module.solve(a)
    sb = solve_module.solve(b)
    assert len(solve_module._TRANSCRIPTIONS) == 1 and len(solve_module._SOLVERS) == 1
    solve_module.clear_caches()
    cold = solve_module.solve(b)
    assert sb.iterations == cold.iterations
    np.testing.assert_allclose(sb.x, cold.x, rtol=0, atol=1e-12)
    assert sb.objective != sa.objective
    assert np.max(np.abs(sb.rdot)) <= 1.5 + 1e-8  # b's own rate limit holds, not a's


@pytest.mark.parametrize("family,cycles", [("kinodynamic", 2), ("kinematic", 1)])
def test_the_numeric_phases_are_the_symbolic_path_points(family, cycles):
    """unpack's phases (interval function evaluated for all intervals, increments summed in
    numpy) equal the NLP's own symbolic phases at every path point and at the end."""
    p = Problem(family=family, objective=Objective(maximize="x"), intervals=8, cycles=cycles)
    tr = Transcription(p, sp.systems.get(p.system))
    x = tr.guess_from_gait(default_guess(p, tr.system))
    cols = ca.horzcat(*[pt.z[tr.nz:] for pt in tr.points], tr.Zfull_end[tr.nz:])
    aux = ca.Function("A", [tr.x], [tr._A])(x)
    ref = np.array(ca.Function("ref", [tr.x, tr.aux], [cols])(x, aux).full())
    assert tr.phases(x).shape == ref.shape == (tr.nq, cycles * 8 * (tr.d + 1) + 1)
    assert np.max(np.abs(tr.phases(x) - ref)) <= EXACT
    assert np.max(np.abs(ref)) > 1e-3  # the guess moves: the comparison is not of zeros
