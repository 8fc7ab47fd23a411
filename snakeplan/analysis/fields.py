"""Fields on the base space: height, gamma, Sigma_bar, Delta_rho and the rho_dot = 0 directions.

The height functions F and gamma functions G, Sigma_bar and Delta_rho (scaled by the
integrating factor h of :mod:`~snakeplan.analysis.integrating`), the rho_dot = 0 direction
fields and their integral curves, and a regular grid over the base box to evaluate them on.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ._common import _map, _points, _require_planar_momentum
from .integrating import integrating_factor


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
    from ..bounds import MAX_GRID, check_count

    if system.m != 2:
        raise InputError(f"base grids are for two-dimensional bases; {system.name} has m = {system.m}")
    n = check_count(n, MAX_GRID, "grid", "base grid", low=2)  # n^2 model evaluations: bounded first
    (a0, a1), (b0, b1) = bounds or system.base_bounds
    R1, R2 = np.meshgrid(np.linspace(a0, a1, n), np.linspace(b0, b1, n), indexing="xy")
    return R1, R2, np.column_stack([R1.ravel(), R2.ravel()])
