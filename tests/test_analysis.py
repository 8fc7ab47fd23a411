"""Height and gamma functions, Delta_rho, direction fields and singular configurations,
checked against finite differences, Stokes' theorem and the paper's stated properties."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import dblquad, solve_ivp

import snakeplan as sp
from snakeplan import analysis as an
from snakeplan.analysis.singular import _cluster_representatives

#: Identities that hold exactly up to round-off (symmetries of trigonometric expressions).
EXACT = 1e-12
#: Central differences with step 1e-5: truncation ~1e-10 relative.
FD = 1e-7
#: Stokes: line integral by CVODES vs the area integral by dblquad (issue: 1e-6).
STOKES = 1e-6


def reflect_diag(P):  # across alpha1 = alpha2
    return P[:, ::-1]


def reflect_anti(P):  # across alpha1 = -alpha2
    return -P[:, ::-1]


@pytest.fixture
def points(rng):
    return rng.uniform(-1.3, 1.3, size=(200, 2))


def test_F2_G2_vanish_on_alpha1_equals_minus_alpha2(vis):
    a = np.linspace(-1.4, 1.4, 57)
    line = np.column_stack([a, -a])
    assert np.max(np.abs(an.height_functions(vis, line)[:, 1])) <= EXACT
    assert np.max(np.abs(an.gamma_functions(vis, line)[:, 1])) <= EXACT


def test_F3_G3_vanish_on_alpha1_equals_alpha2(vis):
    a = np.linspace(-1.4, 1.4, 57)
    line = np.column_stack([a, a])
    assert np.max(np.abs(an.height_functions(vis, line)[:, 2])) <= EXACT
    assert np.max(np.abs(an.gamma_functions(vis, line)[:, 2])) <= EXACT


# parity of component i about (alpha1 = alpha2, alpha1 = -alpha2): +1 even, -1 odd (paper §4.2)
PARITIES = {0: (+1, +1), 1: (+1, -1), 2: (-1, +1)}


@pytest.mark.parametrize("i", [0, 1, 2])
def test_parities_stated_by_the_paper(vis, points, i):
    for fn in (an.height_functions, an.gamma_functions):
        base = fn(vis, points)[:, i]
        diag, anti = PARITIES[i]
        assert np.max(np.abs(fn(vis, reflect_diag(points))[:, i] - diag * base)) <= EXACT
        assert np.max(np.abs(fn(vis, reflect_anti(points))[:, i] - anti * base)) <= EXACT
        # and the other parity is genuinely violated (the claim is not vacuous)
        assert np.max(np.abs(fn(vis, reflect_diag(points))[:, i] + diag * base)) > 1e-2


@pytest.mark.parametrize("k", [-1, 0, 1])
def test_rho_dot_vanishes_along_the_lines_l1_and_l2(vis, k):
    a = np.linspace(-1.4, 1.4, 29)
    on_l1 = np.column_stack([a, a + k * math.pi])
    S = an.sigma_bar(vis, on_l1)
    v = np.array([1.0, 1.0])
    assert np.max(np.abs(np.einsum("i,nij,j->n", v, S, v))) <= EXACT * 100
    on_l2 = np.column_stack([a, -a + 2 * k * math.pi])
    S = an.sigma_bar(vis, on_l2)
    v = np.array([1.0, -1.0])
    assert np.max(np.abs(np.einsum("i,nij,j->n", v, S, v))) <= EXACT * 100


def test_height_functions_are_the_curl_of_minus_A(vis, rng):
    """F^i = dA^i_1/dr2 - dA^i_2/dr1 by central differences of the A Function."""
    eps = 1e-5
    A = vis.reduced.A
    for r in rng.uniform(-1.2, 1.2, size=(10, 2)):
        dA_dr2 = (np.array(A(r + [0, eps]).full()) - np.array(A(r - [0, eps]).full())) / (2 * eps)
        dA_dr1 = (np.array(A(r + [eps, 0]).full()) - np.array(A(r - [eps, 0]).full())) / (2 * eps)
        fd = dA_dr2[:, 0] - dA_dr1[:, 1]
        F = an.height_functions(vis, r)[0]
        assert np.max(np.abs(F - fd)) <= FD * max(1.0, np.max(np.abs(F)))


@pytest.mark.parametrize("centre,radius", [((0.3, -0.2), 0.5), ((-0.6, -0.5), 0.35)])
def test_geometric_phase_is_the_area_integral_of_the_height_function(vis, centre, radius):
    """Stokes: I_GEO over a counter-clockwise circle = integral of F over the disc."""
    c1, c2 = centre
    gait = sp.ExpressionGait((f"{c1} + {radius}*cos(t)", f"{c2} + {radius}*sin(t)"), name="circle")
    I_geo = sp.evaluate(vis, gait).I_geo
    for i in range(3):
        def f(rho, phi):
            r = [c1 + rho * math.cos(phi), c2 + rho * math.sin(phi)]
            return float(vis.reduced.height(r)[i]) * rho
        area = dblquad(f, 0.0, 2 * math.pi, 0.0, radius, epsabs=1e-11, epsrel=1e-11)[0]
        assert abs(I_geo[i] - area) <= STOKES


def test_phases_add_up_to_the_integral_of_xi(vis):
    """I_GEO + I_DYN (CasADi, ln h along the path) = integral of xi by scipy with the
    quadrature-h right-hand side (9)-(10): two formulations, two integrators."""
    gait = sp.gaits.get("table1-kinodynamic-2")
    motion = sp.evaluate(vis, gait, cycles=2)
    red = vis.reduced

    def f(t, y):
        r, rd = gait.r([t])[0], gait.rdot([t])[0]
        rho_dot, xi = red.rhs(r, rd, y[0])
        return np.concatenate([[float(rho_dot)], np.array(xi.full()).ravel()])

    sol = solve_ivp(f, (0.0, 2 * gait.period), np.zeros(4), method="DOP853", rtol=1e-12, atol=1e-13)
    assert np.max(np.abs(sol.y[1:, -1] - (motion.I_geo + motion.I_dyn))) <= 1e-8
    assert abs(sol.y[0, -1] - motion.rho[-1, 0]) <= 1e-8


@pytest.mark.slow
def test_delta_rho_negative_regions_exist_for_vis_but_not_for_snakeboard(vis, board):
    R1, R2, P = an.base_grid(vis, 121)
    d = an.delta_rho(vis, P)
    frac = float(np.mean(d < 0))
    assert 0.01 < frac < 0.99
    _, _, Q = an.base_grid(board, 61, [(-3.0, 3.0), (-1.4, 1.4)])
    assert np.min(an.delta_rho(board, Q)) >= 0.0


def test_kinematic_directions_null_the_momentum_equation(vis, points):
    V = an.kinematic_directions(vis, points)
    S = an.sigma_bar(vis, points)
    d = an.delta_rho(vis, points)
    ok = d >= 0
    assert np.all(np.isnan(V[~ok]))
    for j in range(2):
        v = V[ok, j]
        assert np.allclose(np.linalg.norm(v, axis=1), 1.0, atol=EXACT)
        assert np.max(np.abs(np.einsum("ni,nij,nj->n", v, S[ok], v))) <= 1e-10


def test_kinematic_curve_through_the_diagonal_stays_on_l1(vis):
    curve = an.kinematic_curve(vis, [-0.5, -0.5], [1.0, 1.0], length=1.2)
    assert np.max(np.abs(curve[:, 0] - curve[:, 1])) <= 1e-8
    assert curve[-1, 0] > 0.3


def test_singular_configurations_of_vis_are_the_two_points_the_paper_names(vis):
    found = an.singular_configurations(vis)
    assert [s.dimension for s in found] == [0, 0]
    pts = np.array([s.r for s in found])
    assert np.max(np.abs(pts - [[-math.pi / 2, math.pi / 2], [math.pi / 2, -math.pi / 2]])) <= 1e-10
    assert np.max(an.rcond_K(vis, pts)) <= 1e-12


def test_a_double_root_at_the_corner_is_one_isolated_singular_configuration():
    """At L = R = 1 the VIS has a third singular configuration, at (-pi, -pi): a double root
    (the minors' Jacobian has rank 1 there), and the four corners of the base box are one
    point on the torus. It is found once, as a point: rcond(K) vanishes like the squared
    distance from it, not along a curve."""
    board = sp.systems.variable_inertia_snakeboard(L=1.0, R=1.0)
    found = an.singular_configurations(board)
    pts = np.array([s.r for s in found])
    assert pts.shape == (3, 2) and [s.dimension for s in found] == [0, 0, 0]
    assert np.max(np.abs(pts - [[-math.pi, -math.pi], [-math.pi / 2, math.pi / 2], [math.pi / 2, -math.pi / 2]])) <= 1e-10
    assert np.all(pts < math.pi)  # (one representative of the box's faces: the lower one)
    th = np.linspace(0.0, 2 * math.pi, 721)
    for radius in (0.2, 0.05, 0.01):
        ring = np.array([-math.pi, -math.pi]) + radius * np.column_stack([np.cos(th), np.sin(th)])
        assert np.min(an.rcond_K(board, ring)) == pytest.approx(radius**2 / 4, rel=0.02)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)), min_size=1, max_size=6, unique=True),
       st.randoms(use_true_random=False))
def test_converged_points_merge_within_the_radius_and_across_the_box_faces(centres, rnd):
    """Copies of a point jittered by less than MERGE_RADIUS / 10, or shifted by a full turn
    (the box's faces are one point), are one cluster; points farther apart stay apart."""
    centres = np.array(centres)
    apart = np.min([np.linalg.norm(np.mod(a - b + math.pi, 2 * math.pi) - math.pi)
                    for i, a in enumerate(centres) for b in centres[i + 1:]], initial=np.inf)
    if apart < 10 * an.MERGE_RADIUS:
        return
    copies, owner = [], []
    for i, c in enumerate(centres):
        for _ in range(rnd.randint(1, 4)):
            jitter = np.array([rnd.uniform(-1, 1), rnd.uniform(-1, 1)]) * an.MERGE_RADIUS / 15
            turn = 2 * math.pi * np.array([rnd.choice((-1, 0, 1)), rnd.choice((-1, 0, 1))])
            copies.append(c + jitter + turn)
            owner.append(i)
    copies = np.array(copies)
    keep = _cluster_representatives(copies, np.array([rnd.random() for _ in owner]), np.full(2, 2 * math.pi))
    assert sorted(owner[k] for k in keep) == list(range(len(centres)))
    no_wrap = _cluster_representatives(copies, np.zeros(len(owner)), np.full(2, np.inf))
    assert len(no_wrap) >= len(keep)


def test_singular_configurations_of_snakeboard_are_the_lines_phi_pm_half_pi(board):
    found = an.singular_configurations(board)
    assert len(found) > 10
    assert all(s.dimension == 1 for s in found)
    assert max(abs(abs(s.r[1]) - math.pi / 2) for s in found) <= 1e-10


def test_free_chain_has_no_singular_configurations():
    assert an.singular_configurations(sp.systems.free_three_link()) == []


#: ln h by independent adaptive quadrature (scipy.quad, epsabs 1e-13) vs the composite rule.
LN_H = 1e-10


def _ln_h_along(vis, path, dpath):
    """-integral of sigma_p_rdot . dr along a parametrized path on [0, 1] (scipy.quad)."""
    from scipy.integrate import quad

    s = vis.reduced.sigma_p_rdot

    def f(t):
        return float(np.array(s(path(t)).full()).ravel() @ dpath(t))

    val, err = quad(f, 0.0, 1.0, epsabs=1e-13, epsrel=1e-13, limit=400)
    return -val


def test_integrating_factor_equals_the_symbolic_h_where_gaits_live(vis, rng):
    pts = rng.uniform(-1.2, 1.2, (50, 2))
    h_sym = np.array(vis.reduced.h.map(50)(pts.T).full()).ravel()
    np.testing.assert_allclose(an.integrating_factor(vis, pts), h_sym, rtol=EXACT)


def test_integrating_factor_behind_a_singular_configuration(vis):
    """Seen from r = 0, the corner (2.6, -2.4) lies behind the singular configuration
    (pi/2, -pi/2): the straight segment passes 0.089 rad from it. An L-shaped path (first
    along alpha1, then alpha2) stays > 1 rad away; h is path independent, so both agree."""
    r = np.array([2.6, -2.4])
    L_path = _ln_h_along(vis, lambda t: np.array([min(2 * t, 1) * r[0], max(2 * t - 1, 0) * r[1]]),
                         lambda t: np.array([2 * r[0], 0.0]) if t < 0.5 else np.array([0.0, 2 * r[1]]))
    got = math.log(an.integrating_factor(vis, r)[0])
    assert abs(got - L_path) < LN_H
    # the single 24-node panel of the symbolic h is not resolved there (why analysis has its own)
    assert abs(math.log(float(vis.reduced.h(r))) - L_path) > 1e-2
    G = an.gamma_functions(vis, r)[0]
    np.testing.assert_allclose(G, np.array(vis.reduced.Gamma(r).full()).ravel() / math.exp(L_path), rtol=1e-9)
    # on the ray through the singular configuration the path goes around it, and h is the same
    # as along the L-shaped path; at the singular configuration itself h is not defined
    ray = np.array([1.2 * math.pi / 2, -1.2 * math.pi / 2])
    L_ray = _ln_h_along(vis, lambda t: np.array([min(2 * t, 1) * ray[0], max(2 * t - 1, 0) * ray[1]]),
                        lambda t: np.array([2 * ray[0], 0.0]) if t < 0.5 else np.array([0.0, 2 * ray[1]]))
    assert abs(math.log(an.integrating_factor(vis, ray)[0]) - L_ray) < LN_H
    assert np.isnan(an.integrating_factor(vis, [math.pi / 2, -math.pi / 2])[0])


@pytest.mark.parametrize("radius", [0.3, 0.05])
def test_h_is_single_valued_around_the_singular_configurations(vis, radius):
    """The loop integral of sigma_p_rdot around each singular configuration vanishes, so h is
    well defined behind them (and any resolved path gives it)."""
    for c in ([math.pi / 2, -math.pi / 2], [-math.pi / 2, math.pi / 2]):
        c = np.array(c)
        loop = _ln_h_along(vis, lambda t: c + radius * np.array([math.cos(2 * math.pi * t), math.sin(2 * math.pi * t)]),
                           lambda t: 2 * math.pi * radius * np.array([-math.sin(2 * math.pi * t),
                                                                      math.cos(2 * math.pi * t)]))
        assert abs(loop) < LN_H


def test_one_integrating_factor_behind_a_singular_configuration(vis):
    """Seen from r = 0, (2.6, -2.4) is behind the VIS's singular configuration (pi/2, -pi/2).
    There the one h (graded panels, detour) agrees with ODE integrations of ln h along two
    axis-aligned paths to 1e-10, where one 24-node panel along the segment (the reduction's
    symbolic h) is 13 % off; a motion started there has rho = h(r(t)) p(t) with that h at
    every sample, on the reduced and on the full model (rho0 = 1, so p0 = 1 / h(r0))."""
    from scipy.integrate import solve_ivp

    r = np.array([2.6, -2.4])

    def ln_h_along(points):
        total = 0.0
        for a, b in zip(points[:-1], points[1:]):
            a, b = np.asarray(a, float), np.asarray(b, float)
            f = lambda s, y: [-(np.array(vis.reduced.sigma_p_rdot(a + s * (b - a)).full()).ravel() @ (b - a))]  # noqa: E731, B023
            total += solve_ivp(f, (0.0, 1.0), [0.0], rtol=1e-12, atol=1e-14).y[0, -1]
        return total

    want = np.exp(ln_h_along([(0, 0), (2.6, 0), (2.6, -2.4)]))
    assert np.exp(ln_h_along([(0, 0), (0, -2.4), (2.6, -2.4)])) == pytest.approx(want, rel=1e-10)  # path independent
    assert an.integrating_factor(vis, r)[0] == pytest.approx(want, rel=1e-10)
    assert float(vis.reduced.h(r)) == pytest.approx(want * 0.8734, rel=1e-3)  # (why there is one h)
    gait = sp.gaits.ExpressionGait(["2.6 + 0.1*sin(t)", "-2.5 + 0.1*cos(t)"], period=2 * math.pi)
    for full in (False, True):
        m = sp.evaluate(vis, gait, cycles=1, rho0=1.0, full_model=full)
        h = an.integrating_factor(vis, m.r)
        assert np.max(np.abs(m.rho[:, 0] / m.p[:, 0] / h - 1.0)) <= 1e-8, full
