"""The transcription's interval-by-interval derivatives equal CasADi's own on the full graph."""

import casadi as ca
import numpy as np
import pytest

import snakeplan as sp
from snakeplan.ocp import Objective, Problem
from snakeplan.ocp.solve import default_guess
from snakeplan.ocp.transcription import Transcription, collocation_coefficients

#: The assembled derivatives are the same sums of the same terms: round-off only.
EXACT = 1e-12


@pytest.mark.parametrize("family,cycles,retrace", [("kinodynamic", 2, False), ("kinematic", 1, False),
                                                   ("dynamic", 1, True), ("dynamic", 2, False)])
def test_assembled_jacobian_and_hessian_equal_casadi_derivatives(family, cycles, retrace, rng):
    p = Problem(family=family, objective=Objective(maximize="y"), intervals=8, cycles=cycles, retrace=retrace)
    tr = Transcription(p, sp.systems.get(p.system))
    d = tr.derivative_functions()
    assert set(d) == {"jac_g", "hess_lag"}
    x0 = np.clip(tr.guess_from_gait(default_guess(p, tr.system)), tr.lbx, tr.ubx)
    x0 = x0 + 0.01 * rng.normal(size=x0.size)
    lam = rng.normal(size=tr.nlp["g"].numel())
    g, J = d["jac_g"](x0, [])
    J_ref = ca.Function("J", [tr.x], [ca.jacobian(tr.nlp["g"], tr.x)])(x0)
    L = 0.7 * tr.nlp["f"] + ca.dot(ca.DM(lam), tr.nlp["g"])
    H_ref = ca.Function("H", [tr.x], [ca.triu(ca.hessian(L, tr.x)[0])])(x0)
    H = d["hess_lag"](x0, [], 0.7, lam)
    scale = float(ca.mmax(ca.fabs(H_ref)))
    assert float(ca.mmax(ca.fabs(ca.densify(J) - ca.densify(J_ref)))) <= EXACT * 10
    assert float(ca.mmax(ca.fabs(ca.densify(H) - ca.densify(H_ref)))) <= EXACT * max(1.0, scale)


def test_nonlinear_use_of_the_phases_falls_back_to_casadi_derivatives():
    p = Problem(family="kinodynamic", objective=Objective(maximize="x"), intervals=8)
    p = p.add_cost(lambda s: s.I_geo[0] ** 2, weight=0.1, where="end", name="squared phase")
    tr = Transcription(p, sp.systems.get(p.system))
    assert tr.derivative_functions() == {}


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
    mapped = tr.mapped_nlp()
    F = ca.Function("mapped", [mapped["x"]], [mapped["f"], mapped["g"]])
    F_ref = ca.Function("inlined", [tr.x], [tr.nlp["f"], tr.nlp["g"], ca.gradient(tr.nlp["f"], tr.x)])
    grad = tr.objective_gradient()
    for _ in range(3):
        x = np.clip(tr.guess_from_gait(default_guess(p, tr.system)), tr.lbx, tr.ubx) + 0.01 * rng.normal(size=tr.lbx.size)
        f, g = F(x)
        f_ref, g_ref, df_ref = F_ref(x)
        f2, df = grad(x, [])
        assert abs(float(f) - float(f_ref)) <= EXACT and abs(float(f2) - float(f_ref)) <= EXACT
        assert float(ca.mmax(ca.fabs(g - g_ref))) <= EXACT
        assert float(ca.mmax(ca.fabs(df - df_ref))) <= EXACT
