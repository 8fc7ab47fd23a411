"""The integrating factor h of the momentum: rho = h(r) p.

:func:`integrating_factor` is h(r) = exp(-integral of sigma_p_rdot . dr from 0 to r), by
graded composite Gauss-Legendre along a path that keeps clear of the singular
configurations (:mod:`~snakeplan.analysis.singular`); :func:`initial_integrating_factor`
is h at the start of a motion.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError, SingularConfigurationError
from ._common import _points
from .singular import singular_configurations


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
