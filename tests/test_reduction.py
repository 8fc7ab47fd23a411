"""The symbolic reduction: identities, the integrating factor, the published snakeboard
momentum equation, and consistency of the reconstruction with the constraints."""

import math
import warnings

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

import snakeplan as sp
from snakeplan.mechanics import Body, MixedSystem, PlanarRobot, Wheel

#: Algebraic identities that hold exactly, up to round-off.
EXACT = 1e-12
#: Relative size of sigma_pp and of the curl, relative to the quantities they are made of.
IDENTITY = 1e-12
#: Agreement of h along two different paths (both are quadratures, accurate to ~1e-13).
PATH = 1e-10
#: Central finite differences with step 1e-5 on smooth functions: truncation ~1e-10.
FD = 1e-8


@pytest.mark.parametrize("name", ["variable_inertia_snakeboard", "snakeboard"])
def test_sigma_pp_and_curl_of_sigma_p_rdot_vanish(name, rng):
    system = sp.systems.get(name)
    red = system.reduced
    pts = rng.uniform(-1.2, 1.2, size=(40, 2))
    res = red.identity_residuals(pts)
    assert res["sigma_pp"] <= IDENTITY
    assert res["curl_sigma_p_rdot"] <= IDENTITY
    assert red.scaled


@pytest.mark.parametrize("name", ["variable_inertia_snakeboard", "snakeboard"])
def test_h_is_path_independent(name, rng):
    """ln h along the straight ray (our quadrature) equals ln h along an L-shaped path."""
    red = sp.systems.get(name).reduced

    def sig(r):
        return np.array(red.sigma_p_rdot(r).full()).ravel()

    for a, b in rng.uniform(-1.1, 1.1, size=(5, 2)):
        leg1 = quad(lambda s: sig([s, 0.0])[0], 0.0, a, epsabs=1e-14, epsrel=1e-14)[0]
        leg2 = quad(lambda s: sig([a, s])[1], 0.0, b, epsabs=1e-14, epsrel=1e-14)[0]
        h_L = math.exp(-(leg1 + leg2))
        assert abs(float(red.h([a, b])) - h_L) <= PATH * h_L
    assert float(red.h([0.0, 0.0])) == 1.0


@pytest.mark.parametrize("name", ["variable_inertia_snakeboard", "snakeboard"])
def test_grad_ln_h_equals_minus_sigma_p_rdot(name, rng):
    red = sp.systems.get(name).reduced
    eps = 1e-5
    for r in rng.uniform(-1.1, 1.1, size=(5, 2)):
        grad = []
        for i in range(2):
            e = np.zeros(2)
            e[i] = eps
            grad.append((math.log(float(red.h(r + e))) - math.log(float(red.h(r - e)))) / (2 * eps))
        assert np.max(np.abs(np.array(grad) + np.array(red.sigma_p_rdot(r).full()).ravel())) <= FD


def test_snakeboard_h_is_the_closed_form_one_over_cos_phi(board, rng):
    for psi, phi in rng.uniform(-1.3, 1.3, size=(10, 2)):
        assert abs(float(board.reduced.h([psi, phi])) - 1 / math.cos(phi)) <= PATH / math.cos(phi)


def test_snakeboard_momentum_equation_matches_ostrowski_and_bullo_lewis(rng):
    """p_dot = 2 J_r cos^2(phi) phi_dot psi_dot - tan(phi) phi_dot p, with J + J_r + 2 J_w = m l^2
    and Omega oriented as theirs, (l cos phi, 0, sin phi) 2 cos phi = -(w1 x w2)."""
    m, l, J_r, J_w = 1.3, 0.7, 0.08, 0.02
    J = m * l**2 - J_r - 2 * J_w
    board = sp.systems.snakeboard(m=m, l=l, J=J, J_r=J_r, J_w=J_w)
    red = board.reduced
    for psi, phi, psid, phid, p_theirs in rng.uniform(-1.2, 1.2, size=(20, 5)):
        r, rd = [psi, phi], [psid, phid]
        Om = np.array(red.Omega(r).full()).ravel()
        assert np.allclose(-Om, 2 * math.cos(phi) * np.array([l * math.cos(phi), 0, math.sin(phi)]), atol=EXACT)
        p_ours = -p_theirs
        pdot_theirs = -float(red.pdot(r, rd, p_ours))
        published = 2 * J_r * math.cos(phi) ** 2 * phid * psid - math.tan(phi) * phid * p_theirs
        assert abs(pdot_theirs - published) <= EXACT


def test_reconstruction_satisfies_constraints_and_momentum(vis, rng):
    red = vis.reduced
    for _ in range(20):
        r, rd = rng.uniform(-1.2, 1.2, 2), rng.uniform(-2, 2, 2)
        p = rng.uniform(-2, 2)
        xi = np.array(red.reconstruction(r, rd, p).full()).ravel()
        b = vis.blocks_at(r)
        assert np.max(np.abs(b["omega_xi"] @ xi + b["omega_r"] @ rd)) <= EXACT
        assert abs(float(red.momentum(r, xi, rd)) - p) <= EXACT


def test_quadratic_form_reproduces_momentum_equation(vis, rng):
    """Eq. (5) with the extracted sigmas equals the Euler-Poincare-d'Alembert p_dot."""
    red = vis.reduced
    for _ in range(20):
        r, rd, p = rng.uniform(-1.2, 1.2, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2)
        s_pp = float(red.sigma_pp(r))
        s_prd = np.array(red.sigma_p_rdot(r).full()).ravel()
        S = np.array(red.sigma_rdot_rdot(r).full())
        form = s_pp * p * p + p * s_prd @ rd + rd @ S @ rd
        assert abs(form - float(red.pdot(r, rd, p))) <= EXACT


def test_scaled_rhs_is_d_dt_of_h_times_p(vis, rng):
    """rho_dot of (10) equals d/dt (h p) by the chain rule with the unscaled p_dot."""
    red = vis.reduced
    eps = 1e-6
    for _ in range(5):
        r, rd, p = rng.uniform(-1.0, 1.0, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2)
        h = float(red.h(r))
        grad_h = np.array([(float(red.h(r + eps * e)) - float(red.h(r - eps * e))) / (2 * eps) for e in np.eye(2)])
        chain = grad_h @ rd * p + h * float(red.pdot(r, rd, p))
        rho_dot, xi = red.rhs(r, rd, h * p)
        assert abs(float(rho_dot) - chain) <= FD
        assert np.allclose(np.array(xi.full()).ravel(), np.array(red.reconstruction(r, rd, p).full()).ravel(),
                           atol=EXACT)


def wheels_off_the_masses():
    """The variable inertia snakeboard with its wheels at mid-link: curl(sigma_p_rdot) != 0."""
    tip1 = lambda r: ca.vertcat(0.5 + ca.cos(r[0]), ca.sin(r[0]))  # noqa: E731
    tip2 = lambda r: ca.vertcat(-0.5 - ca.cos(r[1]), -ca.sin(r[1]))  # noqa: E731
    mid1 = lambda r: ca.vertcat(0.5 + 0.5 * ca.cos(r[0]), 0.5 * ca.sin(r[0]))  # noqa: E731
    mid2 = lambda r: ca.vertcat(-0.5 - 0.5 * ca.cos(r[1]), -0.5 * ca.sin(r[1]))  # noqa: E731
    robot = PlanarRobot(
        ("alpha1", "alpha2"),
        (Body("l1", 1.0, 1.0, tip1, lambda r: r[0]), Body("l2", 1.0, 1.0, tip2, lambda r: r[1] + math.pi)),
        (Wheel("w1", mid1, lambda r: r[0]), Wheel("w2", mid2, lambda r: r[1] + math.pi)),
    )
    return MixedSystem("wheels_mid_link", ("alpha1", "alpha2"), robot.reduced_blocks, robot=robot)


def test_no_integrating_factor_falls_back_to_p_with_a_clear_message():
    system = wheels_off_the_masses()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        red = system.reduced
    assert not red.scaled
    assert any("no integrating factor" in str(w.message) and "curl" in str(w.message) for w in caught)
    assert "unscaled momentum p" in red.scaling_note
    assert red.identity_residuals()["curl_sigma_p_rdot"] > 1e-3
    assert float(red.h([0.4, -0.3])) == 1.0
    # the rest of the toolkit still works: rho is p, and reduced agrees with the full model
    gait = sp.gaits.table1("kinodynamic-1")
    a = sp.evaluate(system, gait, cycles=1)
    b = sp.evaluate(system, gait, cycles=1, full_model=True)
    assert np.max(np.abs(a.rho - a.p)) == 0.0
    assert np.max(np.abs(a.pose - b.pose)) <= 1e-8
    assert a.rho_max_abs > 1e-3
