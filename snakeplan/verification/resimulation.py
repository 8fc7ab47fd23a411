"""The stored curve and the re-simulation :func:`snakeplan.verification.verify` certifies a file by.

:class:`Curve` evaluates the stored base curve from its knots alone (not through
:mod:`snakeplan.gaits`), in numpy for the dense grids and inside the model's CasADi Function
for the integrator; :func:`resimulate` integrates the reduced equations and the full
unreduced Lagrange-d'Alembert model along it with scipy's DOP853, both in one integration of
their stacked states, piece of the curve by piece (:func:`reduced_ivp` and :func:`full_ivp`
integrate one model alone). The checks of the curve itself (limits, singularity margin, gait
constraints, effort) are here too.

A file's numbers are bounded (:mod:`snakeplan.structure`), but a hostile combination of them (knots
1e-300 s apart, a momentum of 1e300) can still overflow: the curve is evaluated under
``np.errstate`` (no RuntimeWarning escapes), a non-finite value makes its check fail
(:func:`worst`: NaN counts as infinite), and an integration that cannot start or leaves the
floating-point range is a failed result, never an exception.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from scipy.integrate import DOP853, OdeSolution, solve_ivp

from .. import lie
from ..analysis import initial_integrating_factor
from ..errors import SingularConfigurationError
from ..schema.values import box_bounds

#: The dense grids are evaluated in pieces of at most this many points, so memory does not
#: grow with the motion (a plan of MAX_CYCLES cycles at MAX_INTERVALS knots has 4e7 points).
CHUNK = 200_000

#: Points per collocation interval of the dense grid for limits and margins (>= 10x nodes).
DENSE_PER_INTERVAL = 20

#: DOP853 tolerances of the re-simulations (each model's error is held to them on its own).
IVP_RTOL, IVP_ATOL = 1e-11, 1e-12

#: Right-hand-side evaluations one re-simulation may make, per collocation interval of the
#: motion (and at least MIN_CALLS): a file's numbers (a period of 1e300 s, knot rates of 1e9
#: rad/s) must not make the integrator run for hours. Measured: 32-47 per interval for both
#: models stacked (vis-kinodynamic-x and vis-kinematic-x, N = 30 and 60; one integration
#: over the whole motion, piecewise=False, takes 155-330 on the reduced model and 490-760
#: on the full one).
CALLS_PER_INTERVAL = 10_000
MIN_CALLS = 200_000


class _OverBudget(Exception):
    pass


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


def _model(system, s, c, full: bool):
    """Return (state symbol, its rate) of the reduced (or full) model along a cubic of the curve.

    The cubic of local time ``s`` and (4, m) coefficients ``c``.
    """
    import casadi as ca

    r = (c[0, :] + s * (c[1, :] + s * (c[2, :] + s * c[3, :]))).T
    rd = (c[1, :] + s * (2 * c[2, :] + 3 * s * c[3, :])).T
    rdd = (2 * c[2, :] + 6 * s * c[3, :]).T
    if full:
        y = ca.SX.sym("g", 6)
        gdd, _ = system.full_model.fiber_acceleration(ca.vertcat(y[:3], r), ca.vertcat(y[3:], rd), rdd)
        return y, ca.vertcat(y[3:], gdd)
    red = system.reduced
    n_p = red.n_p
    y = ca.SX.sym("z", n_p + 10)
    rho_dot, eta_dot, xi, xg, xd = red.path_rhs(r, rd, y[:n_p], y[n_p])
    return y, ca.vertcat(rho_dot, eta_dot, *lie.body_to_world_rate(y[n_p + 3], xi, ca), xg, xd)


def _model_function(system, m: int, models):
    """Return one CasADi Function (s, vec(c), y) -> ydot of the given models, and their state sizes.

    ``models``: ``False`` the reduced, ``True`` the full model, stacked in one state in that
    order: each model's rate depends on its own part of y only (two models in one Function
    share only the time and the curve).
    """
    import casadi as ca

    s, c = ca.SX.sym("s"), ca.SX.sym("c", 4, m)
    parts = [_model(system, s, c, full) for full in models]
    y, ydot = ca.vertcat(*(p[0] for p in parts)), ca.vertcat(*(p[1] for p in parts))
    return ca.Function("ydot", [s, ca.vec(c), y], [ydot]), [p[0].numel() for p in parts]


class _Rhs:
    """The right-hand side (t, y) -> ydot for scipy: one call of the compiled Function.

    The call goes through the Function's FunctionBuffer (no numpy -> DM conversion: ~13
    instead of ~90 us a call). The integrator sets the piece of the curve
    (:meth:`on_piece`); :attr:`calls` counts the evaluations against the budget.
    """

    def __init__(self, F, coef, budget: int, periodic: Curve | None = None):
        self.coef, self.budget, self.calls, self.t0 = coef, budget, 0, 0.0
        self.periodic = periodic  # (piecewise=False: find the piece in every call, to compare with)
        n_y, n_out = F.nnz_in(2), F.nnz_out(0)
        self.s, self.c, self.y, self.out = np.zeros(1), np.zeros(F.nnz_in(1)), np.zeros(n_y), np.zeros(n_out)
        if hasattr(F, "buffer"):
            self.buf, self.call = F.buffer()  # the buffer must live as long as the calls
            for i, a in enumerate((self.s, self.c, self.y)):
                self.buf.set_arg(i, memoryview(a))
            self.buf.set_res(0, memoryview(self.out))
        else:  # CasADi older than the low-overhead call interface
            def call():
                self.out[:] = np.array(F(self.s, self.c, self.y).full()).ravel()
            self.call = call
        if periodic is not None:
            self.T, self.starts = periodic.period, periodic.breaks[:-1].tolist()

    def on_piece(self, k: int, t0: float):
        self.c[:] = self.coef[k]
        self.t0 = t0

    def __call__(self, t, y):
        self.calls += 1
        if self.calls > self.budget:
            raise _OverBudget(f"stopped after {self.budget} evaluations of the model (its bound for this motion)")
        if self.periodic is not None:
            tau = t - self.T * math.floor(t / self.T)
            k = min(max(bisect.bisect_right(self.starts, tau) - 1, 0), len(self.starts) - 1)
            self.c[:] = self.coef[k]
            self.s[0] = tau - self.starts[k]
        else:
            self.s[0] = t - self.t0
        self.y[:] = y
        self.call()
        return self.out.copy()


class _DOP853(DOP853):
    """Scipy's DOP853 with the error of each model's part of a stacked state measured on its own.

    A step is accepted when every model's error norm (scipy's, over that model's components)
    is below 1, so each model is integrated to the tolerance it would be alone.
    """

    def __init__(self, *args, groups=None, **kwargs):
        self.groups = groups
        super().__init__(*args, **kwargs)

    def _estimate_error_norm(self, K, h, scale):
        if not self.groups or len(self.groups) == 1:
            return super()._estimate_error_norm(K, h, scale)
        err5, err3 = np.dot(K.T, self.E5) / scale, np.dot(K.T, self.E3) / scale
        out = 0.0
        for a, b in self.groups:
            e5, e3 = float(np.dot(err5[a:b], err5[a:b])), float(np.dot(err3[a:b], err3[a:b]))
            if e5 == 0 and e3 == 0:
                continue
            out = worst(out, abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * (b - a)))
        return out


def _coefficients(curve: Curve):
    """Return the (n, 4m) piece coefficients in CasADi's column-major order of the (4, m) symbol."""
    n = len(curve.breaks) - 1
    return np.ascontiguousarray(curve.coefficients.transpose(0, 2, 1).reshape(n, 4 * curve.m))


def _pieces(curve: Curve, t_end: float):
    """Yield (piece index, start, end) of the curve's pieces over [0, t_end], cycle after cycle.

    A piece that rounding leaves empty is skipped.
    """
    b, n = curve.breaks, len(curve.breaks) - 1
    a, cycles = 0.0, max(1, math.ceil(t_end / curve.period - 1e-9))
    for cycle in range(cycles):
        for k in range(n):
            end = t_end if cycle == cycles - 1 and k == n - 1 else min(cycle * curve.period + b[k + 1], t_end)
            if end > a:
                yield k, a, end
                a = end
            if a >= t_end:
                return


def _integrate(system, curve: Curve, t_end: float, y0, models, budget: int, piecewise: bool = True):
    """Integrate the stacked models from y0 over [0, t_end] with DOP853 (IVP_RTOL, IVP_ATOL).

    ``piecewise``: one integration per piece of the curve, each from where the last ended
    with its last step size: the rate of a model is smooth within a piece, but its derivatives
    (the full model: its value, through rddot) jump at the knots, where an 8th-order method
    otherwise rejects step after step. Otherwise one solve_ivp over the whole motion, the
    piece found in every call (kept to compare with).

    Returns an OdeResult-like namespace (t, y, sol, success, message, nfev).
    """
    if not math.isfinite(t_end):
        return _failed(f"the motion's length {t_end!r} s (cycles x period) is not finite")
    if not np.all(np.isfinite(y0)):
        return _failed(f"the initial state is not finite ({np.asarray(y0).tolist()})")
    F, sizes = _model_function(system, curve.m, models)
    groups = [(int(a), int(a + n)) for a, n in zip(np.cumsum([0] + sizes[:-1]), sizes)]
    rhs = _Rhs(F, _coefficients(curve), budget, None if piecewise else curve)
    try:
        with np.errstate(all="ignore"):
            if not piecewise:
                sol = solve_ivp(rhs, (0.0, t_end), y0, method=_DOP853, rtol=IVP_RTOL, atol=IVP_ATOL,
                                dense_output=True, groups=groups)
                if not sol.success:
                    return sol
                ts, ys, dense = sol.t, sol.y, sol.sol
            else:
                ts, ys, interpolants = [0.0], [np.asarray(y0, dtype=float)], []
                y, h = ys[0], None
                for k, a, b in _pieces(curve, t_end):
                    rhs.on_piece(k, a)
                    step = _DOP853(rhs, a, y, b, rtol=IVP_RTOL, atol=IVP_ATOL, groups=groups,
                                   first_step=None if h is None else min(h, b - a))
                    while step.status == "running":
                        message = step.step()
                        if step.status == "failed":
                            return _failed(message)
                        ts.append(step.t)
                        ys.append(step.y)
                        interpolants.append(step.dense_output())
                    y, h = step.y, step.h_abs
                ts, ys = np.array(ts), np.array(ys).T
                dense = OdeSolution(ts, interpolants)
    except _OverBudget as exc:
        return _failed(str(exc))
    if not np.all(np.isfinite(ys)):
        return _failed("the re-simulated state is not finite")
    return SimpleNamespace(t=ts, y=ys, sol=dense, success=True, message="integrated", nfev=rhs.calls)


def _reduced_initial_state(system, curve: Curve, rho0: float):
    """Return the reduced state at t = 0 (rho0, log h(r(0)), identity pose, zero phases).

    h(r(0)) is :func:`snakeplan.analysis.initial_integrating_factor`. A failed result when
    r(0) is a singular configuration (the reason in its message) or h(r(0)) is not a positive
    number.
    """
    red = system.reduced
    r0 = curve.sample(0.0)[0][0]
    try:
        h0 = initial_integrating_factor(system, r0)  # (the one h: analysis.integrating_factor)
    except SingularConfigurationError as exc:
        return _failed(str(exc))
    if not (math.isfinite(h0) and h0 > 0):
        return _failed(f"the integrating factor h(r(0)) = {h0!r} is not a positive number")
    return np.concatenate([np.full(red.n_p, rho0), [math.log(h0)], np.zeros(9)])


def _full_initial_state(system, curve: Curve, rho0: float):
    """Return the full model's state at t = 0.

    The identity pose and the fiber velocity of the momentum rho0 / h(r(0)); a state of NaN
    (not finite: its integration fails) when r(0) is a singular configuration.
    """
    fm, red = system.full_model, system.reduced
    r0, rd0, _ = (v[0] for v in curve.sample(0.0))
    try:
        p0 = np.full(red.n_p, rho0) / initial_integrating_factor(system, r0)
    except SingularConfigurationError:  # (the reduced start fails with the reason; this one is not finite)
        return np.full(6, math.nan)
    gd0 = np.array(fm.initial_fiber_velocity(np.concatenate([np.zeros(3), r0]), rd0, p0).full()).ravel()
    return np.concatenate([np.zeros(3), gd0])


def reduced_ivp(system, curve, t_end, rho0, intervals, piecewise: bool = True):
    """Integrate the reduced model along the curve over [0, t_end] from g(0) = identity, rho(0) = rho0.

    ``intervals`` (the motion's knots x cycles) sets the evaluation budget: CALLS_PER_INTERVAL
    evaluations of the model per interval, at least MIN_CALLS.

    Parameters
    ----------
    system : MixedSystem
        The system rebuilt from the file.
    curve : Curve
        The stored base curve.
    t_end : float
        The motion's length (s): cycles x period.
    rho0 : float
        The initial scaled momentum rho(0).
    intervals : int
        Collocation intervals of the motion (knots x cycles).
    piecewise : bool
        One integration per piece of the curve (default); else one solve_ivp over the whole
        motion (see :func:`_integrate`).

    Returns
    -------
    types.SimpleNamespace or OdeResult
        OdeResult-like (scipy's own when ``piecewise`` is False and solve_ivp fails):
        ``success`` and ``message``, and when it succeeded ``t`` (k,), ``y``
        (n_p + 10, k), the dense solution ``sol`` and ``nfev``. The state is (rho (n_p),
        eta = ln h, x, y, theta, I_geo (3), I_dyn (3)): the world pose (m, m, rad) from
        g(0) = identity and the body-frame phases. A failed result (r(0) singular, h(r(0)) not
        positive, a motion's length or a state that is not finite, the evaluation budget
        spent, a failed step) is a result with ``success`` False, never an exception.
    """
    y0 = _reduced_initial_state(system, curve, rho0)
    if isinstance(y0, SimpleNamespace):
        return y0
    return _integrate(system, curve, t_end, y0, (False,), _budget(intervals), piecewise)


def full_ivp(system, curve, t_end, rho0, intervals, piecewise: bool = True):
    """Integrate the full unreduced model likewise, from the momentum rho0 / h(r(0)).

    From g(0) = identity, with the fiber velocity of that momentum; ``intervals`` sets the
    evaluation budget as for :func:`reduced_ivp`.

    Parameters
    ----------
    system : MixedSystem
        The system rebuilt from the file (it has a full model).
    curve : Curve
        The stored base curve.
    t_end : float
        The motion's length (s): cycles x period.
    rho0 : float
        The initial scaled momentum rho(0).
    intervals : int
        Collocation intervals of the motion (knots x cycles).
    piecewise : bool
        One integration per piece of the curve (default); else one solve_ivp over the whole
        motion.

    Returns
    -------
    types.SimpleNamespace or OdeResult
        OdeResult-like, as for :func:`reduced_ivp`, with the state (x, y, theta, xdot, ydot,
        thetadot) (6, k): the world pose (m, m, rad) and its rate.
    """
    return _integrate(system, curve, t_end, _full_initial_state(system, curve, rho0), (True,), _budget(intervals),
                      piecewise)


class _Part:
    """One model's rows of a stacked dense solution."""

    def __init__(self, sol, rows: slice):
        self.whole, self.rows = sol, rows

    def __call__(self, t):
        return self.whole(t)[self.rows]


def resimulate(system, curve, t_end, rho0, intervals):
    """Integrate the reduced and the full model along the curve, both in one integration.

    One integration of their stacked states: one Function evaluates both rates a call, and
    each model's error is held to the tolerances on its own (:class:`_DOP853`); the step
    sequence is all they share (the equations and states are each model's own). If that
    integration fails, each model is integrated alone, so that a failure is the failing
    model's: the reduced one fails ``re-simulation``, the full one ``models``.

    Parameters
    ----------
    system : MixedSystem
        The system rebuilt from the file (it has a full model).
    curve : Curve
        The stored base curve.
    t_end : float
        The motion's length (s): cycles x period.
    rho0 : float
        The initial scaled momentum rho(0).
    intervals : int
        Collocation intervals of the motion (knots x cycles): sets the evaluation budget.

    Returns
    -------
    reduced : types.SimpleNamespace
        The reduced model's result, as :func:`reduced_ivp` gives it.
    full : types.SimpleNamespace or None
        The full model's result, as :func:`full_ivp` gives it (it may have failed); None when
        the reduced model failed on its own.
    """
    y0 = _reduced_initial_state(system, curve, rho0)
    if isinstance(y0, SimpleNamespace):
        return y0, None
    g0 = _full_initial_state(system, curve, rho0)
    both = _integrate(system, curve, t_end, np.concatenate([y0, g0]), (False, True), _budget(intervals))
    if not both.success:
        red = reduced_ivp(system, curve, t_end, rho0, intervals)
        return red, (full_ivp(system, curve, t_end, rho0, intervals) if red.success else None)
    n = len(y0)
    parts = []
    for rows in (slice(0, n), slice(n, None)):
        parts.append(SimpleNamespace(t=both.t, y=both.y[rows], sol=_Part(both.sol, rows), success=True,
                                     message=both.message, nfev=both.nfev))
    return parts[0], parts[1]


def _budget(intervals: int) -> int:
    return max(MIN_CALLS, CALLS_PER_INTERVAL * int(intervals))


def _failed(message):
    return SimpleNamespace(success=False, message=message)


@dataclass
class Resimulation:
    """What the checks read from the re-simulation of the stored curve.

    Attributes
    ----------
    sol : types.SimpleNamespace
        The reduced model's result (:func:`reduced_ivp`); its dense solution ``sol.sol`` gives
        the state (rho (n_p), eta, x, y, theta, I_geo (3), I_dyn (3)).
    full : types.SimpleNamespace or None
        The full model's result, state (x, y, theta, xdot, ydot, thdot); None without one (or
        not asked). It may have failed (``success`` False).
    n_p : int
        The number of momenta: rho's rows of the reduced state (0: none).
    pose_end : (3,) ndarray
        The pose (x, y in m, theta in rad) at the end of the motion, from g(0) = identity.
    I_geo : (3,) ndarray
        The geometric phase I_GEO at the end of the motion (m, m, rad).
    I_dyn : (3,) ndarray
        The dynamic phase I_DYN at the end of the motion (m, m, rad).
    rho_dense : float
        max |rho| on the dense grid (0 until the dense pass sets it, and without momenta).
    models : float
        The largest difference of the reduced and the full model's pose on the dense grid
        (m or rad; 0 without the full model).
    """

    sol: object
    full: object
    n_p: int
    pose_end: np.ndarray
    I_geo: np.ndarray
    I_dyn: np.ndarray
    rho_dense: float = 0.0
    models: float = 0.0

    def at(self, t):
        """Return the reduced state at times ``t``.

        Parameters
        ----------
        t : float or (n_t,) array_like
            Times (s) within the motion.

        Returns
        -------
        (n_p + 10, n_t) ndarray
            The state (rho (n_p), eta, x, y, theta, I_geo (3), I_dyn (3)) at each time; a float
            ``t`` gives (n_p + 10,).
        """
        with np.errstate(all="ignore"):
            return self.sol.sol(np.asarray(t, dtype=float))

    def rho(self, t):
        """Return the momenta rho at times ``t``.

        Parameters
        ----------
        t : float or (n_t,) array_like
            Times (s) within the motion.

        Returns
        -------
        (n_p, n_t) ndarray
            rho at each time; zeros (1, n_t) without momenta.
        """
        Y = self.at(t)
        return Y[:self.n_p] if self.n_p else np.zeros((1, np.size(t)))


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
