"""Analysis on the base space: height, gamma and direction fields, singular configurations.

The height and gamma functions, Delta_rho, the rho_dot = 0 direction fields and the
singular configurations, all read from the reduction.

Functions take base points ``r`` of shape (n, m) (or (m,)) and return numpy arrays; they
evaluate the CasADi Functions of :class:`~snakeplan.mechanics.reduction.ReducedDynamics`
and never re-derive anything.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from .errors import InputError, SingularConfigurationError


def _points(system, r) -> np.ndarray:
    r = np.atleast_2d(np.asarray(r, dtype=float))
    if r.shape[1] != system.m:
        raise InputError(f"base points must have {system.m} columns, got shape {r.shape}")
    return r


_MAPS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _map(fn, r: np.ndarray) -> np.ndarray:
    """Evaluate (the first output of) a CasADi Function of r at n points: (n, rows, cols).

    Maps are cached per function and size: building one costs more than evaluating it at a
    few points, and tracing curves evaluates one point at a time.
    """
    n = r.shape[0]
    maps = _MAPS.setdefault(fn, {})
    if n not in maps:
        maps[n] = fn.map(n)
    out = maps[n](r.T)
    out = np.array((out[0] if isinstance(out, tuple) else out).full())
    rows, cols = fn.size1_out(0), fn.size2_out(0)
    return out.reshape(rows, n, cols).transpose(1, 0, 2)


def rcond_K(system, r) -> np.ndarray:
    """Return the inverse condition number of K(r) = [omega_xi; Omega^T I] at base points ``r``.

    The ratio of the smallest to the largest singular value of the (3, 3) matrix K, in
    [0, 1]; 0 where the reconstruction is singular (also where K is zero or the ratio is NaN).

    Parameters
    ----------
    system : MixedSystem
        The system, whose reduction gives K.
    r : (n, m) or (m,) array_like
        Base points (rad).

    Returns
    -------
    (n,) ndarray
        rcond(K) at each point.

    Raises
    ------
    InputError
        When ``r`` does not have m columns.
    """
    K = _map(system.reduced.K, _points(system, r))
    s = np.linalg.svd(K, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        rc = np.where(s[:, 0] > 0, s[:, -1] / s[:, 0], 0.0)
    return np.nan_to_num(rc, nan=0.0)


def _require_planar_momentum(system, what: str):
    red = system.reduced
    if red.n_p != 1:
        raise InputError(f"{what} needs one momentum variable (l - k = 1); {system.name} is {system.kind}")
    if system.m != 2:
        raise InputError(f"{what} needs a two-dimensional base; {system.name} has m = {system.m}")
    return red


def height_functions(system, r) -> np.ndarray:
    """Return the height functions F^i(r) = dA^i_1/dr2 - dA^i_2/dr1, i = 1..3, shape (n, 3).

    With this sign, I_GEO^i over a gait equals the integral of F^i over the region it
    encloses counter-clockwise (DESIGN §3; the paper's F has the opposite sign). So F
    integrated over an area of the base (rad^2) gives (m, m, rad).

    Parameters
    ----------
    system : MixedSystem
        A system with a two-dimensional base (m = 2).
    r : (n, 2) or (2,) array_like
        Base points (rad).

    Returns
    -------
    (n, 3) ndarray
        F^1, F^2, F^3 at each point.

    Raises
    ------
    InputError
        When the base is not two-dimensional, or ``r`` does not have m columns.
    """
    red = system.reduced
    if red.height is None:
        raise InputError(f"height functions need a two-dimensional base; {system.name} has m = {system.m}")
    return _map(red.height, _points(system, r))[:, :, 0]


#: ln h by composite Gauss-Legendre along the straight segment from r = 0: panels of this
#: many nodes, each no longer than H_PANEL_FRACTION times the segment's clearance from the
#: nearest singular configuration, where the integrand sigma_p_rdot has a pole. (The
#: symbolic h of the reduction uses one 24-node panel: exact to ~1e-15 where gaits live, but
#: behind a singular configuration, seen from r = 0, its error reaches 0.03 in ln h at a
#: clearance of 0.5 rad and 1 at 0.1 rad; these panels bring that to ~1e-15 and < 3e-10.)
H_PANEL_NODES = 24
H_PANEL_FRACTION = 1.0
#: A segment closer than this (rad) to a singular configuration is not used (the integrand
#: grows like 1 / distance): the path goes around it (see :func:`integrating_factor`).
H_MIN_CLEARANCE = 0.02
_H_MAX_PANELS = 128


def integrating_factor(system, r) -> np.ndarray:
    """Return the integrating factor h(r) = exp(-integral of sigma_p_rdot . dr from 0 to r), shape (n,).

    Accurate over the whole base box (see H_PANEL_NODES); h(0) = 1, and h is identically 1
    when the momentum is unscaled (no integrating factor exists).

    The path is the straight segment from 0, or, where that passes within H_MIN_CLEARANCE of
    a singular configuration, two segments through a waypoint beside it. h is path
    independent (curl(sigma_p_rdot) = 0, checked when the system is built, and the loop
    integral around each singular configuration vanishes: tests/test_analysis.py). NaN only
    where neither path is resolved (r itself at a singular configuration).

    This is the one h: :func:`snakeplan.evaluate`, the verification and the guesses take
    rho = h(r) p from it. The NLP needs h as an expression of its start r(0) and uses the
    reduction's symbolic ``h`` (one 24-node panel along the straight segment): equal to this
    one to ~1e-15 where that segment keeps clear of the singular configurations, and wrong
    behind one (13 % at (2.6, -2.4) for the VIS); a solution whose start lies there fails
    its verification, which re-simulates with this h.

    Parameters
    ----------
    system : MixedSystem
        A system with one momentum variable (l - k = 1), on a base of any dimension m (the
        detour leaves the segment along a direction orthogonal to it; with m = 1 there is
        none).
    r : (n, m) or (m,) array_like
        Base points (rad).

    Returns
    -------
    (n,) ndarray
        h at each point (dimensionless, > 0), NaN where the path is not resolved.

    Raises
    ------
    InputError
        When the system has not exactly one momentum variable, or ``r`` does not have m
        columns.
    """
    red = system.reduced
    if red.n_p != 1:
        raise InputError(f"the integrating factor h needs one momentum variable (l - k = 1); {system.name} is "
                         f"{system.kind}")
    pts = _points(system, r)
    if not red.scaled:
        return np.ones(pts.shape[0])
    sing = np.array([s.r for s in singular_configurations(system)]).reshape(-1, system.m)
    zero = np.zeros_like(pts)
    ln_h, clearance = _ln_h_segments(red, sing, zero, pts)
    bad = np.flatnonzero(clearance < H_MIN_CLEARANCE)
    if bad.size and system.m > 1:
        # detour: a waypoint half-way, pushed sideways by a quarter of the segment's length
        b = pts[bad]
        way = 0.5 * b + 0.25 * np.linalg.norm(b, axis=1, keepdims=True) * _orthogonal(b)
        l1, c1 = _ln_h_segments(red, sing, np.zeros_like(b), way)
        l2, c2 = _ln_h_segments(red, sing, way, b)
        ok = np.minimum(c1, c2) >= H_MIN_CLEARANCE
        ln_h[bad] = np.where(ok, l1 + l2, np.nan)
    return np.exp(ln_h)


def _orthogonal(b) -> np.ndarray:
    """Return unit vectors orthogonal to the rows of ``b`` (n, m >= 2); (-b2, b1)/|b| for m = 2."""
    if b.shape[1] == 2:
        return np.column_stack([-b[:, 1], b[:, 0]]) / np.maximum(np.linalg.norm(b, axis=1, keepdims=True), 1e-300)
    unit = b / np.maximum(np.linalg.norm(b, axis=1, keepdims=True), 1e-300)
    e = np.eye(b.shape[1])[np.argmin(np.abs(unit), axis=1)]  # the axis least along b
    u = e - np.einsum("nj,nj->n", e, unit)[:, None] * unit
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def initial_integrating_factor(system, r0) -> float:
    """Return h(r0) for the start of a motion: 1 when the momentum is unscaled.

    Parameters
    ----------
    system : MixedSystem
        Any system.
    r0 : (m,) array_like
        The base configuration at the start (rad).

    Returns
    -------
    float
        :func:`integrating_factor` at ``r0`` (dimensionless, > 0).

    Raises
    ------
    SingularConfigurationError
        ``r0`` is at a singular configuration, where no path resolves h.
    """
    if not system.reduced.scaled:
        return 1.0
    h = float(integrating_factor(system, np.asarray(r0, dtype=float)[None, :])[0])
    if not (math.isfinite(h) and h > 0):
        raise SingularConfigurationError(f"the integrating factor h is not resolved at r = {np.round(r0, 6).tolist()} "
                                         "(a singular configuration)")
    return h


def _ln_h_segments(red, sing, a, b):
    """Return the -integral of sigma_p_rdot . dr along the segments a_i -> b_i and their clearance.

    Both are (n,): the increments of ln h, and the distances of the segments from the
    singular configurations ``sing`` (rad); by graded composite Gauss-Legendre.
    """
    d = b - a
    length = np.linalg.norm(d, axis=1)
    clearance = np.full(a.shape[0], np.inf)
    for c in sing:
        t = np.clip(np.einsum("nj,nj->n", c - a, d) / np.maximum(length**2, 1e-300), 0.0, 1.0)
        clearance = np.minimum(clearance, np.linalg.norm(a + t[:, None] * d - c, axis=1))
    panels = np.clip(np.ceil(length / (H_PANEL_FRACTION * np.maximum(clearance, 1e-300))), 1, _H_MAX_PANELS)
    x, w = np.polynomial.legendre.leggauss(H_PANEL_NODES)
    x, w = 0.5 * (x + 1.0), 0.5 * w
    m = a.shape[1]
    # all quadrature nodes of all segments in one evaluation
    groups = [(np.flatnonzero(panels == P), int(P)) for P in np.unique(panels)]
    nodes = [((np.arange(P)[:, None] + x[None, :]) / P).ravel() for _, P in groups]
    q = np.concatenate([(a[sel, None, :] + sn[None, :, None] * d[sel, None, :]).reshape(-1, m)
                        for (sel, _), sn in zip(groups, nodes)])
    S = np.array(red.sigma_p_rdot.map(q.shape[0])(q.T).full()).reshape(-1, m)  # (total nodes, m)
    ln_h = np.empty(a.shape[0])
    start = 0
    for (sel, P), sn in zip(groups, nodes):
        block = S[start:start + sel.size * sn.size].reshape(sel.size, sn.size, m)
        start += sel.size * sn.size
        ln_h[sel] = -np.einsum("k,nkj,nj->n", np.tile(w / P, P), block, d[sel])
    return ln_h, clearance


def gamma_functions(system, r) -> np.ndarray:
    """Return the gamma functions G^i(r) = Gamma_bar^i(r) = Gamma^i(r) / h(r), i = 1..3, shape (n, 3).

    For one momentum variable, with h from :func:`integrating_factor` on a two-dimensional
    base; on a base of another dimension, the reduction's symbolic Gamma_bar; with the
    momentum unscaled, Gamma itself (h = 1).

    Parameters
    ----------
    system : MixedSystem
        A system with one momentum variable (l - k = 1).
    r : (n, m) or (m,) array_like
        Base points (rad).

    Returns
    -------
    (n, 3) ndarray
        G^1, G^2, G^3 at each point.

    Raises
    ------
    InputError
        When the system has not exactly one momentum variable, or ``r`` does not have m
        columns.
    """
    red = system.reduced
    if red.n_p != 1:
        raise InputError(f"gamma functions need one momentum variable; {system.name} is {system.kind}")
    pts = _points(system, r)
    G = _map(red.Gamma, pts)[:, :, 0]
    if not red.scaled:
        return G
    if system.m != 2:
        return _map(red.Gamma_bar, pts)[:, :, 0]
    return G / integrating_factor(system, pts)[:, None]


def sigma_bar(system, r) -> np.ndarray:
    """Return Sigma_bar(r) = h(r) sigma_rdot_rdot(r), symmetric, shape (n, m, m).

    With h from :func:`integrating_factor`; sigma_rdot_rdot is made symmetric
    ((S + S^T) / 2) first. rho_dot = rdot^T Sigma_bar rdot, eq. (10).

    Parameters
    ----------
    system : MixedSystem
        A system with one momentum variable (l - k = 1) and a two-dimensional base.
    r : (n, 2) or (2,) array_like
        Base points (rad).

    Returns
    -------
    (n, 2, 2) ndarray
        Sigma_bar at each point.

    Raises
    ------
    InputError
        When the system has not exactly one momentum variable or its base is not
        two-dimensional, or ``r`` does not have m columns.
    """
    red = _require_planar_momentum(system, "Sigma_bar")
    pts = _points(system, r)
    S = _map(red.sigma_rdot_rdot, pts)
    S = 0.5 * (S + np.transpose(S, (0, 2, 1)))
    return S * integrating_factor(system, pts)[:, None, None]


def delta_rho(system, r) -> np.ndarray:
    """Return Delta_rho = Sigma_bar_12^2 - Sigma_bar_11 Sigma_bar_22, shape (n,).

    Where Delta_rho < 0, rdot^T Sigma_bar rdot is sign-definite: no base velocity keeps rho
    constant, so no purely kinematic gait passes there.

    Parameters
    ----------
    system : MixedSystem
        A system with one momentum variable (l - k = 1) and a two-dimensional base.
    r : (n, 2) or (2,) array_like
        Base points (rad).

    Returns
    -------
    (n,) ndarray
        Delta_rho at each point.

    Raises
    ------
    InputError
        As :func:`sigma_bar`.
    """
    S = sigma_bar(system, r)
    return S[:, 0, 1] ** 2 - S[:, 0, 0] * S[:, 1, 1]


def kinematic_directions(system, r) -> np.ndarray:
    """Return the two unit directions v with v^T Sigma_bar v = 0 at each point, shape (n, 2, 2).

    ``out[:, j]`` is field j (j = 0: root with +sqrt(Delta_rho), 1: with -sqrt); NaN where
    Delta_rho < 0. Each field is defined up to sign; the first non-zero component is made
    positive-oriented consistently by choosing the better-conditioned of the two formulas.
    The directions are those of sigma_rdot_rdot = Sigma_bar / h (h > 0), which is ~20x
    cheaper to evaluate than Sigma_bar with its quadrature of ln h. NaN also where
    sigma_rdot_rdot is zero (every direction keeps rho constant).

    Parameters
    ----------
    system : MixedSystem
        A system with one momentum variable (l - k = 1) and a two-dimensional base.
    r : (n, 2) or (2,) array_like
        Base points (rad).

    Returns
    -------
    (n, 2, 2) ndarray
        ``out[i, j]`` is the unit vector of field j at point i (components along r1, r2).

    Raises
    ------
    InputError
        When the system has not exactly one momentum variable or its base is not
        two-dimensional, or ``r`` does not have m columns.
    """
    red = _require_planar_momentum(system, "kinematic directions")
    S = _map(red.sigma_rdot_rdot, _points(system, r))
    S = 0.5 * (S + np.transpose(S, (0, 2, 1)))
    s11, s12, s22 = S[:, 0, 0], S[:, 0, 1], S[:, 1, 1]
    d = s12**2 - s11 * s22
    root = np.sqrt(np.where(d >= 0, d, np.nan))
    out = np.full((S.shape[0], 2, 2), np.nan)
    use1 = np.abs(s11) >= np.abs(s22)
    for j, sign in enumerate((1.0, -1.0)):
        # v = (-s12 + sign*root, s11) or, better conditioned when |s22| > |s11|,
        # v = (s22, -s12 + sign*root); both solve v^T S v = 0.
        a = np.where(use1, -s12 + sign * root, s22)
        b = np.where(use1, s11, -s12 + sign * root)
        norm = np.hypot(a, b)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[:, j, 0] = a / norm
            out[:, j, 1] = b / norm
    degenerate = np.all(np.abs(S.reshape(-1, 4)) == 0, axis=1)
    out[degenerate] = np.nan
    return out


def kinematic_curves(system, P0, V0, length, steps=24):
    """Trace the rho_dot = 0 integral curves from a batch of K starts, by RK4.

    RK4 along the rho_dot = 0 direction field closest to V0, for a batch of K starts, keeping
    each direction continuous, for arc lengths ``length``. A row is NaN where the fields do
    not exist.

    Parameters
    ----------
    system : MixedSystem
        A system with one momentum and a two-dimensional base.
    P0 : (K, 2) array_like
        Start points (rad).
    V0 : (K, 2) array_like
        Start directions (of any length: normalised); the field closest to each is followed.
    length : (K,) array_like
        Arc length of each curve (rad).
    steps : int, optional
        RK4 steps per curve.

    Returns
    -------
    (K, steps + 1, 2) ndarray
        The points (rad) of each curve, from P0.

    Raises
    ------
    InputError
        If the system has no single momentum or no two-dimensional base
        (:func:`kinematic_directions`).
    """
    P = [np.asarray(P0, dtype=float)]
    prev = np.asarray(V0, dtype=float)
    prev = prev / np.linalg.norm(prev, axis=1, keepdims=True)
    hstep = (np.asarray(length, dtype=float) / steps)[:, None]

    def field(X):
        V = kinematic_directions(system, X)  # (K, 2 fields, 2)
        dots = np.einsum("kfi,ki->kf", V, prev)
        j = np.nanargmax(np.abs(np.nan_to_num(dots, nan=-1.0)), axis=1)
        pick = V[np.arange(len(X)), j]
        return pick * np.sign(dots[np.arange(len(X)), j])[:, None]

    for _ in range(steps):
        X = P[-1]
        k1 = field(X)
        k2 = field(X + 0.5 * hstep * k1)
        k3 = field(X + 0.5 * hstep * k2)
        k4 = field(X + hstep * k3)
        step = (k1 + 2 * k2 + 2 * k3 + k4) / 6
        prev = step / np.linalg.norm(step, axis=1, keepdims=True)
        P.append(X + hstep * step)
    return np.stack(P, axis=1)


def kinematic_curve(system, r0, direction, length: float, step: float = 1e-3):
    """Return an integral curve of the rho_dot = 0 direction fields from ``r0``.

    One row of :func:`kinematic_curves` (RK4 in arc length, one step per output point): the
    curve starts along the field direction closest to ``direction`` and keeps the direction
    continuous. It stops where Delta_rho < 0 (there the field is undefined and the remaining
    points repeat the last one).

    Parameters
    ----------
    system : MixedSystem
        A system with one momentum variable (l - k = 1) and a two-dimensional base.
    r0 : (2,) array_like
        Start point (rad).
    direction : (2,) array_like
        Initial direction (any non-zero length).
    length : float
        Arc length of the curve (rad).
    step : float
        Arc length between output points (rad); RK4's error per unit length is O(step^4).

    Returns
    -------
    (n, 2) ndarray
        The points, n = max(2, int(length / step) + 1), evenly spaced in arc length.

    Raises
    ------
    InputError
        When the system has not exactly one momentum variable or its base is not
        two-dimensional.
    """
    steps = max(1, int(length / step))
    pts = kinematic_curves(system, np.asarray(r0, dtype=float)[None, :], np.asarray(direction, dtype=float)[None, :],
                           np.array([float(length)]), steps=steps)[0]
    undefined = ~np.all(np.isfinite(pts), axis=1)
    if undefined.any():  # (Delta_rho < 0 from there on: the curve stays where it stopped)
        first = int(np.argmax(undefined))
        pts[first:] = pts[max(first - 1, 0)]
    return pts


@dataclass(frozen=True)
class SingularConfiguration:
    """A configuration where the constraints lose rank (or K is singular).

    Frozen; :func:`singular_configurations` finds them.

    Attributes
    ----------
    r : (m,) tuple of float
        The configuration (rad).
    dimension : int
        Local dimension of the singular set through r: 0 for an isolated point,
        1 for a point on a curve of singular configurations, ...
    """

    r: tuple
    dimension: int


def singular_configurations(system, grid: int = 25, tol: float = 1e-10) -> list[SingularConfiguration]:
    """Find the singular configurations in the system's base box numerically.

    Seeds on a ``grid``^m lattice where rcond(K) is small are refined together by
    Gauss-Newton on the k x k minors of omega_xi (least-norm steps, so seeds on a curve of
    singular configurations land on the curve); converged points (all minors < tol,
    relative) are merged within MERGE_RADIUS = 1e-4 rad (across the faces of a box that is
    one turn), and each is labelled with the local dimension of the singular set: the number
    of null directions of the minors' Jacobian (at most m - its rank) along which the set
    extends. Results are cached on the system, per ``grid`` and ``tol``.

    Parameters
    ----------
    system : MixedSystem
        The system; its base box is :attr:`~snakeplan.mechanics.system.MixedSystem.base_bounds`
        (a coordinate whose box is one full turn is an angle on a circle: iterates wrap
        across its faces).
    grid : int
        Seeds per base variable; those where rcond(K) < 0.25 are refined.
    tol : float
        Largest minor (relative to the minors' typical size) of a converged point.

    Returns
    -------
    list of SingularConfiguration
        Sorted by coordinates; empty for a purely mechanical system.
    """
    key = (grid, tol)
    cache = system.__dict__.setdefault("_singular_cache", {})
    if key in cache:
        return cache[key]
    fn = system.reduced.constraint_minors
    if fn is None:
        cache[key] = []
        return []
    lo = np.array([b[0] for b in system.base_bounds])
    hi = np.array([b[1] for b in system.base_bounds])
    # a coordinate whose box is one full turn is an angle on a circle: iterates wrap across
    # the box's faces (which are one point), and points are merged across them
    period = np.where(np.isclose(hi - lo, 2 * np.pi, rtol=0.0, atol=1e-12), 2 * np.pi, np.inf)
    circle = np.isfinite(period)

    def into_box(x):
        out = np.clip(x, lo, hi)
        out[:, circle] = lo[circle] + np.mod(x[:, circle] - lo[circle], 2 * np.pi)
        return out

    axes = [np.linspace(lo[i], hi[i], grid) for i in range(system.m)]
    seeds = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, system.m)
    r = seeds[rcond_K(system, seeds) < 0.25]
    # scale the minors by their typical size so that tol is relative
    typical = np.abs(_map(fn, system.generic_points(5))).max()
    r = _gauss_newton(fn, r, typical, into_box)
    found: list[np.ndarray] = []
    dims: list[int] = []
    if r.shape[0]:
        phi, J = _minors(fn, r, typical)
        residual = np.max(np.abs(phi), axis=1)
        ok = np.flatnonzero(residual < tol)
        ok = ok[_cluster_representatives(r[ok], residual[ok], period)]
        found = list(r[ok])
        dims = [_local_dimension(fn, x, Jx, typical, into_box, tol) for x, Jx in zip(r[ok], J[ok])]
    order = np.lexsort(np.array(found).T[::-1]) if found else []
    result = [SingularConfiguration(tuple(float(v) for v in found[i]), dims[i]) for i in order]
    cache[key] = result
    return result


def _minors(fn, r, typical):
    """Return the constraint minors phi (n, q) and their Jacobians (n, q, m) at the points r (n, m).

    Both relative to the minors' typical size ``typical``.
    """
    n = r.shape[0]
    out = fn.map(n)(r.T)
    phi = np.array(out[0].full()).reshape(-1, n).T / typical
    J = np.array(out[1].full()).reshape(-1, n, r.shape[1]).transpose(1, 0, 2) / typical
    return phi, J


def _gauss_newton(fn, r, typical, into_box, iterations: int = 60):
    """Run Gauss-Newton on the minors with least-norm steps.

    A point near a curve of singular configurations lands on the curve, not along it.
    """
    for _ in range(iterations):
        if r.shape[0] == 0:
            break
        phi, J = _minors(fn, r, typical)
        step = np.einsum("nmq,nq->nm", np.linalg.pinv(J, rcond=1e-12), phi)
        r = into_box(r - step)
        if np.max(np.abs(step)) < 1e-15:
            break
    return r


#: Step (rad) along a null direction of the minors' Jacobian at which a singular set that
#: extends that way is told from a degenerate isolated point (see _local_dimension).
PROBE_STEP = 1e-2


def _local_dimension(fn, r, J, typical, into_box, tol) -> int:
    """Return the dimension of the singular set through ``r``.

    It is the number of null directions of the minors' Jacobian J (q, m) along which the set
    extends. The rank alone overstates it at a
    degenerate isolated point, where J loses rank too (the VIS at L = R = 1 has one at
    (-pi, -pi): J of rank 1, the set a point). So from PROBE_STEP along each null direction
    Gauss-Newton goes back to the set: it lands about PROBE_STEP away where the set extends,
    and back on ``r`` where it is a point.
    """
    sv, vt = np.linalg.svd(J)[1:]
    rank = int(np.sum(sv > 1e-8 * max(float(sv.max(initial=0.0)), 1e-300)))
    null = vt[rank:]
    if null.shape[0] == 0:
        return 0
    probes = np.concatenate([r + PROBE_STEP * null, r - PROBE_STEP * null])
    back = _gauss_newton(fn, into_box(probes), typical, into_box)
    phi, _ = _minors(fn, back, typical)
    away = np.linalg.norm(back - r, axis=1) > PROBE_STEP / 2
    extends = (np.max(np.abs(phi), axis=1) < tol) & away
    return int(np.sum(extends.reshape(2, -1).any(axis=0)))


#: Converged points closer than this (rad, on the torus where the box is one turn) are one
#: singular configuration. Gauss-Newton converges only linearly to a double root (the VIS at
#: L = R = 1 has one at the corner (-pi, -pi)): seeds from either side stop some 4e-6 apart.
#: Distinct singular configurations of a robot are a sizeable fraction of a radian apart.
MERGE_RADIUS = 1e-4


def _cluster_representatives(points, residual, period) -> np.ndarray:
    """Return the indices of one point per cluster of ``points`` (n, m).

    A cluster is points within MERGE_RADIUS of each other (differences wrapped by ``period``
    (m,), inf where a coordinate does not wrap); its point is the one with the smallest
    ``residual``. The indices are in the order of first appearance (sorted).
    """
    order = np.argsort(residual, kind="stable")
    keep: list[int] = []
    for i in order:
        if keep:
            d = points[keep] - points[i]
            turn = np.isfinite(period)
            d[:, turn] = (d[:, turn] + np.pi) % (2 * np.pi) - np.pi
            if np.min(np.linalg.norm(d, axis=1)) < MERGE_RADIUS:
                continue
        keep.append(int(i))
    return np.sort(np.array(keep, dtype=int))


def keep_out_points(system, margin: float, lo: float, hi: float) -> np.ndarray:
    """Return the singular configurations (and their 2 pi images) within ``margin`` of the box [lo, hi]^m.

    They are points (n, m) whose discs of radius ``margin`` make the keep-out region.
    Isolated points are kept as found. Where the singular set is a curve (e.g. the
    snakeboard's phi = +-pi/2, the wheeled snake's alpha1 = -alpha2), it is re-sampled on a
    seed grid fine enough that the discs around the samples cover a tube of radius
    >= 0.97 margin around the curve, and thinned to about margin / 4 apart.

    Parameters
    ----------
    system : MixedSystem
        The system (:func:`singular_configurations`).
    margin : float
        Keep-out radius (rad), ``limits.singularity_margin``; with 0 no point is returned.
    lo, hi : float
        The box [lo, hi] of every base variable (rad): the joint limits.

    Returns
    -------
    (n, m) ndarray
        The centres of the keep-out discs (rad); n may be 0.
    """
    found = singular_configurations(system)
    curves = margin > 0 and any(sc.dimension > 0 for sc in found)
    if curves:
        width = max(b[1] - b[0] for b in system.base_bounds)
        found = singular_configurations(system, grid=int(min(256, np.ceil(width / (margin / 2)) + 1)))
    shifts = np.array(np.meshgrid(*[[-2 * np.pi, 0.0, 2 * np.pi]] * system.m)).T.reshape(-1, system.m)
    pts: list[np.ndarray] = []
    for sc in found:
        for s in np.array(sc.r) + shifts:
            gap = np.maximum(0.0, np.maximum(lo - s, s - hi))
            if np.linalg.norm(gap) < margin and not any(np.allclose(s, q) for q in pts):
                pts.append(s)
    if curves and len(pts) > 1:
        keep: list[np.ndarray] = []
        for q in pts:
            if all(np.linalg.norm(q - k) >= margin / 4 for k in keep):
                keep.append(q)
        pts = keep
    return np.array(pts).reshape(-1, system.m)


def base_grid(system, n: int = 101, bounds=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return a regular grid over the base box (2-D bases): (R1, R2, points (n*n, 2)).

    Parameters
    ----------
    system : MixedSystem
        A system with a two-dimensional base.
    n : int
        Points per axis, in [2, MAX_GRID] (checked first: the grid costs n^2 model
        evaluations).
    bounds : ((float, float), (float, float)) or None
        The box ((r1 low, r1 high), (r2 low, r2 high)) (rad); None for the system's
        :attr:`~snakeplan.mechanics.system.MixedSystem.base_bounds`.

    Returns
    -------
    R1, R2 : (n, n) ndarray
        Coordinates r1 and r2 of the grid (``numpy.meshgrid`` with ``indexing="xy"``: r1
        varies along the columns, r2 along the rows) (rad).
    points : (n*n, 2) ndarray
        The grid points (r1, r2), in the order of ``R1.ravel()`` (rad).

    Raises
    ------
    InputError
        When the base is not two-dimensional, or ``n`` is not an integer in [2, MAX_GRID].
    """
    from .bounds import MAX_GRID, check_count

    if system.m != 2:
        raise InputError(f"base grids are for two-dimensional bases; {system.name} has m = {system.m}")
    n = check_count(n, MAX_GRID, "grid", "base grid", low=2)  # n^2 model evaluations: bounded first
    (a0, a1), (b0, b1) = bounds or system.base_bounds
    R1, R2 = np.meshgrid(np.linspace(a0, a1, n), np.linspace(b0, b1, n), indexing="xy")
    return R1, R2, np.column_stack([R1.ravel(), R2.ravel()])
