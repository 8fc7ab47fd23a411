"""Singular configurations: where K is singular or the constraints lose rank.

:func:`rcond_K` measures how far a base point is from one; :func:`singular_configurations`
finds them numerically in the base box (Gauss-Newton on the constraint minors, clustering
within MERGE_RADIUS, the local dimension of the singular set), and
:func:`keep_out_points` gives the centres of the keep-out discs around them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._common import _map, _points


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


def singular_configurations(system, grid: int = 25, tol: float = 1e-10,
                            region=None) -> list[SingularConfiguration]:
    """Find the singular configurations in the system's base box numerically.

    Seeds on a ``grid``^m lattice (those in ``region`` if given) where rcond(K) is small are
    refined together by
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
    region : pair of (m,) array_like, optional
        Lower and upper corners of a box: only the lattice's seeds in it (or, along a
        coordinate that is an angle on a circle, in one of its 2 pi images) are refined, so
        the points found are those near it. Default: the whole base box.

    Returns
    -------
    list of SingularConfiguration
        Sorted by coordinates; empty for a purely mechanical system.
    """
    region = None if region is None else tuple(tuple(float(v) for v in np.broadcast_to(c, (system.m,)))
                                               for c in region)
    key = (grid, tol, region)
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
    if region is not None:
        seeds = seeds[_in_region(seeds, np.array(region[0]), np.array(region[1]), circle)]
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
        dims = [int(d) for d in _local_dimensions(fn, r[ok], J[ok], typical, into_box, tol)]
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


def _in_region(seeds, low, high, circle) -> np.ndarray:
    """Tell which seeds (n, m) lie in the box [low, high] (on a circle coordinate: an image of it)."""
    inside = (seeds >= low) & (seeds <= high)
    # an angle on a circle is in the box when one of its 2 pi images is
    wrapped = np.mod(seeds - low, 2 * np.pi) <= high - low
    return np.where(circle, wrapped, inside).all(axis=1)


def _gauss_newton(fn, r, typical, into_box, iterations: int = 60):
    """Run Gauss-Newton on the minors with least-norm steps.

    A point near a curve of singular configurations lands on the curve, not along it. Each
    point stops once its step is below 1e-15 rad (the others go on): the points are
    independent, and most of a large batch of seeds converges in a few steps.
    """
    r = np.array(r, dtype=float)
    active = np.arange(r.shape[0])
    for _ in range(iterations):
        if active.size == 0:
            break
        phi, J = _minors(fn, r[active], typical)
        step = np.einsum("nmq,nq->nm", np.linalg.pinv(J, rcond=1e-12), phi)
        r[active] = into_box(r[active] - step)
        active = active[np.max(np.abs(step), axis=1) >= 1e-15]
    return r


#: Step (rad) along a null direction of the minors' Jacobian at which a singular set that
#: extends that way is told from a degenerate isolated point (see _local_dimensions).
PROBE_STEP = 1e-2


def _local_dimensions(fn, r, J, typical, into_box, tol) -> np.ndarray:
    """Return the dimension of the singular set through each point of ``r`` (n, m).

    It is the number of null directions of the minors' Jacobian J (n, q, m) along which the set
    extends. The rank alone overstates it at a
    degenerate isolated point, where J loses rank too (the VIS at L = R = 1 has one at
    (-pi, -pi): J of rank 1, the set a point). So from PROBE_STEP along each null direction
    Gauss-Newton goes back to the set: it lands about PROBE_STEP away where the set extends,
    and back on the point where it is a point. The probes of all points go through one
    Gauss-Newton run (a curve in a base of m = 3 yields hundreds of points).
    """
    dims = np.zeros(r.shape[0], dtype=int)
    probes, owner, direction = [], [], []
    for i, (x, Jx) in enumerate(zip(r, J)):
        sv, vt = np.linalg.svd(Jx)[1:]
        rank = int(np.sum(sv > 1e-8 * max(float(sv.max(initial=0.0)), 1e-300)))
        for j, v in enumerate(vt[rank:]):
            probes += [x + PROBE_STEP * v, x - PROBE_STEP * v]
            owner += [i, i]
            direction += [j, j]
    if not probes:
        return dims
    owner, direction = np.array(owner), np.array(direction)
    back = _gauss_newton(fn, into_box(np.array(probes)), typical, into_box)
    phi, _ = _minors(fn, back, typical)
    away = np.linalg.norm(back - r[owner], axis=1) > PROBE_STEP / 2
    extends = (np.max(np.abs(phi), axis=1) < tol) & away
    # a null direction counts once, whether the set extends on one side of the point or both
    for i, j in set(zip(owner[extends].tolist(), direction[extends].tolist())):
        dims[i] += 1
    return dims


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
    >= 0.97 margin around the curve (seeds within 3 margins of the box only), and thinned to
    about margin / 4 apart.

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
        # only the lattice's seeds within 3 margins of the box are refined: the whole lattice
        # has grid^m points (79507 for four-link-x, m = 3: 25 s), and the points that seeds
        # farther out find near the box, nearer seeds find too (measured: the same keep-out
        # points for the snakeboard and the wheeled snake, to 1e-9; for four-link-x within
        # 0.013 rad). The lattice's spacing stays that of the whole base box.
        found = singular_configurations(system, grid=int(min(256, np.ceil(width / (margin / 2)) + 1)),
                                        region=(np.full(system.m, lo - 3 * margin), np.full(system.m, hi + 3 * margin)))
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
