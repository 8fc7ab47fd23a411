"""The stored curve verify reads from a file, and the checks of the curve itself.

:class:`Curve` evaluates the stored base curve from its knots alone (not through
:mod:`snakeplan.gaits`), in numpy for the dense grids and inside the model's CasADi Function
for the integrator (:mod:`snakeplan.verification.integrator`). The checks of the curve
itself (limits, singularity margin, gait constraints, effort) are here too, on dense grids
evaluated piece by piece (:func:`dense_times`).

A file's numbers are bounded (:mod:`snakeplan.structure`), but a hostile combination of them (knots
1e-300 s apart, a momentum of 1e300) can still overflow: the curve is evaluated under
``np.errstate`` (no RuntimeWarning escapes), and a non-finite value makes its check fail
(:func:`worst`: NaN counts as infinite).
"""

from __future__ import annotations

import math

import numpy as np

from ..schema.values import box_bounds

#: The dense grids are evaluated in pieces of at most this many points, so memory does not
#: grow with the motion (a plan of MAX_CYCLES cycles at MAX_INTERVALS knots has 4e7 points).
CHUNK = 200_000

#: Points per collocation interval of the dense grid for limits and margins (>= 10x nodes).
DENSE_PER_INTERVAL = 20


class Curve:
    """The stored base curve, evaluated by verify itself (periodic C^1 cubic Hermite spline).

    On [t_k, t_k+1) the cubic with r(t_k) = r_k, rdot(t_k) = rdot_k, r(t_k+1) = r_k+1,
    rdot(t_k+1) = rdot_k+1, the last piece closing onto (r_0, rdot_0) at the period T.

    Parameters
    ----------
    grid : (n,) array_like
        Knot times (s), from 0, increasing, below ``period``.
    r : (n, m) array_like
        Knot values (rad).
    rdot : (n, m) array_like
        Knot rates (rad/s).
    period : float
        T (s).

    Attributes
    ----------
    period : float
        T (s).
    breaks : (n + 1,) ndarray
        The knot times and T (s): piece k is [breaks[k], breaks[k + 1]).
    coefficients : (n, 4, m) ndarray
        Each piece's power basis in its local time s = t - t_k: c0 + c1 s + c2 s^2 + c3 s^3
        (a hostile knot spacing may overflow: the re-simulation then fails, the limits check
        says so).
    m : int
        Number of base variables.
    finite : bool
        Every coefficient finite: else the curve cannot be evaluated (nor re-simulated).
    """

    def __init__(self, grid, r, rdot, period: float):
        self.period = float(period)
        self.breaks = np.append(np.asarray(grid, dtype=float), self.period)
        r, v = np.asarray(r, dtype=float), np.asarray(rdot, dtype=float)
        r1, v1 = np.roll(r, -1, axis=0), np.roll(v, -1, axis=0)
        h = np.diff(self.breaks)[:, None]
        d = r1 - r
        # power basis in the local time s = t - t_k: c0 + c1 s + c2 s^2 + c3 s^3 (a hostile
        # knot spacing may overflow: the re-simulation then fails, the limits check says so)
        with np.errstate(over="ignore", invalid="ignore"):
            self.coefficients = np.stack([r, v, 3 * d / h**2 - (2 * v + v1) / h, -2 * d / h**3 + (v + v1) / h**2],
                                         axis=1)  # (n, 4, m)
        self.m = r.shape[1]
        #: Every coefficient finite: else the curve cannot be evaluated (nor re-simulated).
        self.finite = bool(np.all(np.isfinite(self.coefficients)))

    def locate(self, t):
        """Return (piece index, local time s) of times ``t``, wrapped into one period.

        Parameters
        ----------
        t : float or (n_t,) array_like
            Times (s), any number of periods.

        Returns
        -------
        k : int or (n_t,) ndarray of int
            The piece of each time, 0 to n - 1 (n knots).
        s : float or (n_t,) ndarray
            The time since the piece's start (s), after wrapping ``t`` into [0, T).
        """
        tau = np.mod(np.asarray(t, dtype=float), self.period)
        k = np.clip(np.searchsorted(self.breaks, tau, side="right") - 1, 0, len(self.breaks) - 2)
        return k, tau - self.breaks[k]

    def sample(self, t):
        """Return (r, rdot, rddot) of the curve at times ``t``.

        Evaluated under ``np.errstate(all="ignore")``: an overflow is a non-finite value,
        which fails its check.

        Parameters
        ----------
        t : float or (n_t,) array_like
            Times (s), wrapped into one period; a float is one time (n_t = 1).

        Returns
        -------
        r : (n_t, m) ndarray
            The base variables (rad).
        rdot : (n_t, m) ndarray
            Their rates (rad/s).
        rddot : (n_t, m) ndarray
            Their accelerations (rad/s^2).
        """
        with np.errstate(all="ignore"):  # an overflow is a non-finite value, which fails its check
            k, s = self.locate(np.atleast_1d(t))
            c = self.coefficients[k]  # (n, 4, m)
            s = s[:, None]
            return (c[:, 0] + s * (c[:, 1] + s * (c[:, 2] + s * c[:, 3])),
                    c[:, 1] + s * (2 * c[:, 2] + 3 * s * c[:, 3]), 2 * c[:, 2] + 6 * s * c[:, 3])


def dense_times(t_end: float, n: int):
    """Yield np.linspace(0, t_end, n) in pieces of at most CHUNK points.

    The dense grids are evaluated piece by piece, so memory does not grow with the motion;
    the last point is ``t_end`` exactly.

    Parameters
    ----------
    t_end : float
        The grid's last time (s).
    n : int
        Points of the whole grid (at least 2).

    Yields
    ------
    (k,) ndarray
        The next consecutive times of the grid (s), k <= CHUNK.
    """
    step = t_end / (n - 1)
    for a in range(0, n, CHUNK):
        t = np.arange(a, min(a + CHUNK, n)) * step
        if a + CHUNK >= n:
            t[-1] = t_end
        yield t


def check_limits(rep, curve, prob, m, n_int, tol):
    """Check the joint, rate and acceleration boxes on the dense grid of one period.

    Adds the ``limits`` check: the largest excess of r, rdot and rddot over the boxes alpha,
    alpha_dot and alpha_ddot of ``problem.limits`` (infinite where the curve is not finite),
    on DENSE_PER_INTERVAL points per knot interval; custom constraints are named in its
    detail, not checked. Returns the range of r the curve covers (for the keep-out points).

    Parameters
    ----------
    rep : VerificationReport
        The report the check is added to.
    curve : Curve
        The stored base curve.
    prob : dict
        The file's ``problem`` table.
    m : int
        Number of base variables of the system.
    n_int : int
        Knots of the stored curve in one period.
    tol : VerifyTolerances
        Its ``limits`` is the check's tolerance.

    Returns
    -------
    lo : float
        The smallest value of any base variable on the grid (rad).
    hi : float
        The largest value of any base variable on the grid (rad).
    """
    lim = prob["limits"]
    boxes = [(i, box_bounds(lim[key], m, key)) for i, key in enumerate(("alpha", "alpha_dot", "alpha_ddot"))
             if lim.get(key) is not None]
    excess, lo, hi = 0.0, math.inf, -math.inf
    for td in dense_times(curve.period, n_int * DENSE_PER_INTERVAL + 1):
        values = curve.sample(td)
        lo, hi = -worst(-lo, -float(np.min(values[0]))), worst(hi, float(np.max(values[0])))
        excess = worst(excess, *(math.inf for v in values if not np.all(np.isfinite(v))))
        for i, (b_lo, b_hi) in boxes:
            excess = worst(excess, float(np.max(values[i] - b_hi)), float(np.max(b_lo - values[i])))
    custom = len(prob["constraints"])
    rep.add("limits", excess, tol.limits,
            detail=f"{custom} custom constraint(s) not checked (the file names them only)" if custom else "")
    return lo, hi


def check_margin(rep, system, curve, lim, n_int, lo, hi, tol):
    """Check that the curve keeps ``limits.singularity_margin`` from the singular configurations.

    Adds the ``singularity margin`` check when the margin is > 0: its worst is the shortfall
    of the closest distance (rad, in r) of the dense grid of one period to a keep-out point
    (:func:`snakeplan.analysis.keep_out_points` within [lo, hi]); a range that is not finite
    fails it (the curve is not finite).

    Parameters
    ----------
    rep : VerificationReport
        The report the check is added to.
    system : MixedSystem
        The system rebuilt from the file.
    curve : Curve
        The stored base curve.
    lim : dict
        The file's ``problem.limits`` table.
    n_int : int
        Knots of the stored curve in one period.
    lo : float
        The smallest value of any base variable on the curve (rad; :func:`check_limits`).
    hi : float
        The largest value of any base variable on the curve (rad).
    tol : VerifyTolerances
        Its ``margin`` is the check's tolerance.
    """
    margin = float(lim.get("singularity_margin", 0.0))
    if margin <= 0:
        return
    from ..analysis import keep_out_points

    if not (math.isfinite(lo) and math.isfinite(hi)):
        rep.add("singularity margin", math.inf, tol.margin, detail="the curve is not finite")
        return
    pts = keep_out_points(system, margin, lo, hi)
    d = math.inf
    if len(pts):
        for td in dense_times(curve.period, n_int * DENSE_PER_INTERVAL + 1):
            R = curve.sample(td)[0]
            with np.errstate(all="ignore"):
                d = -worst(-d, *(-float(np.min(np.linalg.norm(R - s, axis=1))) for s in pts))
    rep.add("singularity margin", max(margin - d, 0.0), tol.margin,
            detail=f"closest {d:.4f} rad" if math.isfinite(d) else "none within the margin of the curve")


def check_gait_constraints(rep, curve, prob, tol):
    """Check the gait constraints rest_at and retrace on the knots' curve.

    rest_at: r(0) = rest_at, rdot(0) = 0; retrace (of a dynamic gait): r(T - t) = r(t) and
    rdot(T - t) = -rdot(t) on about 40 points per knot. steady (rho(T) = rho0) holds only to the
    collocation error and is not checked. Adds the ``gait constraints`` check when there is
    one to check.

    Parameters
    ----------
    rep : VerificationReport
        The report the check is added to.
    curve : Curve
        The stored base curve.
    prob : dict
        The file's ``problem`` table (its ``gait``).
    tol : VerifyTolerances
        Its ``limits`` is the check's tolerance.
    """
    g = prob["gait"]
    err, what = 0.0, []
    if g.get("rest_at") is not None:
        r0, v0, _ = (a[0] for a in curve.sample(0.0))
        err = worst(err, float(np.max(np.abs(r0 - np.asarray(g["rest_at"], dtype=float)))),
                    float(np.max(np.abs(v0))))
        what.append("at rest at rest_at at t = 0")
    if g.get("retrace") and prob["gait"]["family"] == "dynamic":
        for t in dense_times(curve.period, 40 * len(curve.breaks) + 1):  # in pieces: a plan may have 2e6 knots
            a, b = curve.sample(t), curve.sample(curve.period - t)
            with np.errstate(all="ignore"):
                err = worst(err, float(np.max(np.abs(a[0] - b[0]))), float(np.max(np.abs(a[1] + b[1]))))
        what.append("retraced: r(T - t) = r(t)")
    if what:
        rep.add("gait constraints", err, tol.limits, detail="; ".join(what))


def effort(curve: Curve) -> float:
    """Return the integral of |rddot|^2 over one period of the curve.

    Two-point Gauss-Legendre on each piece: exact, rddot being linear there.

    Parameters
    ----------
    curve : Curve
        The stored base curve.

    Returns
    -------
    float
        The integral ((rad/s^2)^2 s), summed over the base variables.
    """
    b = curve.breaks
    mid, half = (b[1:] + b[:-1]) / 2, (b[1:] - b[:-1]) / 2
    total = 0.0
    for node in (-1 / math.sqrt(3), 1 / math.sqrt(3)):
        k = np.arange(len(mid))
        s = (mid + node * half) - b[:-1]
        c = curve.coefficients
        with np.errstate(all="ignore"):
            rdd = 2 * c[k, 2] + 6 * s[:, None] * c[k, 3]
            total += float(np.sum(np.sum(rdd**2, axis=1) * half))
    return total


def worst(*values) -> float:
    """Return the largest of ``values``, infinite if one is NaN.

    Python's max keeps whichever of a NaN and a number comes first, so a NaN would pass a
    check.

    Parameters
    ----------
    *values : float
        Numbers (anything ``float`` reads).

    Returns
    -------
    float
        The largest, inf if one is NaN, -inf without values.
    """
    out = -math.inf
    for v in values:
        v = float(v)
        if math.isnan(v):
            return math.inf
        out = max(out, v)
    return out
