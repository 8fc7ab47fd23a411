"""The re-simulation :func:`snakeplan.verify.verify` certifies a file by.

:class:`Curve` evaluates the stored base curve from its knots alone (not through
:mod:`snakeplan.gaits`), in numpy for the dense grids and inside the model's CasADi Function
for the integrator; :func:`reduced_ivp` and :func:`full_ivp` integrate the reduced equations
and the full unreduced Lagrange-d'Alembert model along it with scipy's DOP853.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from scipy.integrate import solve_ivp

from . import lie

#: The dense grids are evaluated in pieces of at most this many points, so memory does not
#: grow with the motion (a plan of MAX_CYCLES cycles at MAX_INTERVALS knots has 4e7 points).
CHUNK = 200_000

#: solve_ivp tolerances of the re-simulations.
IVP_RTOL, IVP_ATOL = 1e-11, 1e-12

#: Right-hand-side evaluations one re-simulation may make, per collocation interval of the
#: motion (and at least MIN_CALLS): a file's numbers (a period of 1e300 s, knot rates of 1e9
#: rad/s) must not make the integrator run for hours. Measured: 155-330 per interval on the
#: reduced model and 490-760 on the full one (N = 24 to 80, gaits and plans).
CALLS_PER_INTERVAL = 10_000
MIN_CALLS = 200_000


class _OverBudget(Exception):
    pass


class Curve:
    """The stored base curve, evaluated by verify itself: on [t_k, t_k+1) the cubic with
    r(t_k) = r_k, rdot(t_k) = rdot_k, r(t_k+1) = r_k+1, rdot(t_k+1) = rdot_k+1, the last
    piece closing onto (r_0, rdot_0) at the period T (periodic C^1 cubic Hermite spline).

    Parameters
    ----------
    grid : (n,) s
        Knot times, from 0, increasing, below ``period``.
    r, rdot : (n, m)
        Knot values (rad) and rates (rad/s).
    period : float
        T (s).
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

    def locate(self, t):
        """(piece index, local time s) of times t (s), wrapped into one period."""
        tau = np.mod(np.asarray(t, dtype=float), self.period)
        k = np.clip(np.searchsorted(self.breaks, tau, side="right") - 1, 0, len(self.breaks) - 2)
        return k, tau - self.breaks[k]

    def sample(self, t):
        """(r, rdot, rddot) at times ``t`` (s), each (len(t), m)."""
        k, s = self.locate(np.atleast_1d(t))
        c = self.coefficients[k]  # (n, 4, m)
        s = s[:, None]
        return (c[:, 0] + s * (c[:, 1] + s * (c[:, 2] + s * c[:, 3])),
                c[:, 1] + s * (2 * c[:, 2] + 3 * s * c[:, 3]), 2 * c[:, 2] + 6 * s * c[:, 3])


def dense_times(t_end: float, n: int):
    """np.linspace(0, t_end, n) in pieces of at most CHUNK points."""
    step = t_end / (n - 1)
    for a in range(0, n, CHUNK):
        t = np.arange(a, min(a + CHUNK, n)) * step
        if a + CHUNK >= n:
            t[-1] = t_end
        yield t


def _rhs_function(system, curve: Curve, full: bool, budget: int):
    """The model's right-hand side (t, y) -> ydot along the stored curve, for solve_ivp.

    One CasADi Function takes the local time s and the piece's coefficients and evaluates the
    cubic and the model; Python only finds the piece (bisection on the knots, O(log n) a call
    however many knots a plan has)."""
    import casadi as ca

    m = curve.m
    s, c = ca.SX.sym("s"), ca.SX.sym("c", 4, m)  # c: the piece's (4, m) coefficients
    r = (c[0, :] + s * (c[1, :] + s * (c[2, :] + s * c[3, :]))).T
    rd = (c[1, :] + s * (2 * c[2, :] + 3 * s * c[3, :])).T
    rdd = (2 * c[2, :] + 6 * s * c[3, :]).T
    if full:
        y = ca.SX.sym("y", 6)
        gdd, _ = system.full_model.fiber_acceleration(ca.vertcat(y[:3], r), ca.vertcat(y[3:], rd), rdd)
        ydot = ca.vertcat(y[3:], gdd)
    else:
        red = system.reduced
        n_p = red.n_p
        y = ca.SX.sym("y", n_p + 10)
        rho_dot, eta_dot, xi, xg, xd = red.path_rhs(r, rd, y[:n_p], y[n_p])
        ydot = ca.vertcat(rho_dot, eta_dot, *lie.body_to_world_rate(y[n_p + 3], xi, ca), xg, xd)
    F = ca.Function("ydot", [s, ca.vec(c), y], [ydot])
    T, starts = curve.period, curve.breaks[:-1].tolist()
    # (n, 4m) in CasADi's column-major order of the (4, m) symbol
    coef = np.ascontiguousarray(curve.coefficients.transpose(0, 2, 1).reshape(len(starts), 4 * m))

    calls = [0]

    def piece(tt):
        calls[0] += 1
        if calls[0] > budget:
            raise _OverBudget(f"stopped after {budget} evaluations of the model (its bound for this motion)")
        tau = tt - T * math.floor(tt / T)
        k = min(max(bisect.bisect_right(starts, tau) - 1, 0), len(starts) - 1)
        return tau - starts[k], k

    if not hasattr(F, "buffer"):  # CasADi older than the low-overhead call interface
        def slow(tt, yy):
            sk, k = piece(tt)
            return np.array(F(sk, coef[k], yy).full()).ravel()
        return slow
    # a FunctionBuffer call skips the per-call numpy -> DM conversions (~90 -> ~13 us a call;
    # solve_ivp makes ~15 000 calls per model and cycle at these tolerances)
    buf, call = F.buffer()
    s_in, c_in, y_in, out = np.zeros(1), np.zeros(4 * m), np.zeros(y.numel()), np.zeros(ydot.numel())
    for i, a in enumerate((s_in, c_in, y_in)):
        buf.set_arg(i, memoryview(a))
    buf.set_res(0, memoryview(out))

    def rhs(tt, yy):
        s_in[0], k = piece(tt)
        c_in[:] = coef[k]
        y_in[:] = yy
        call()
        return out.copy()

    rhs.buffer = buf  # keep the buffer alive as long as the right-hand side
    return rhs


def reduced_ivp(system, curve, t_end, rho0, intervals):
    """The reduced model along the curve over [0, t_end] from g(0) = identity, rho(0) = rho0;
    ``intervals`` (the motion's knots x cycles) sets the evaluation budget."""
    red = system.reduced
    r0 = curve.sample(0.0)[0][0]
    eta0 = math.log(float(red.h(r0))) if red.scaled else 0.0
    y0 = np.concatenate([np.full(red.n_p, rho0), [eta0], np.zeros(9)])
    return _ivp(_rhs_function(system, curve, False, _budget(intervals)), t_end, y0)


def full_ivp(system, curve, t_end, rho0, intervals):
    """The full unreduced model likewise, from the momentum rho0 / h(r(0))."""
    fm, red = system.full_model, system.reduced
    r0, rd0, _ = (v[0] for v in curve.sample(0.0))
    p0 = np.full(red.n_p, rho0) / (float(red.h(r0)) if red.scaled else 1.0)
    gd0 = np.array(fm.initial_fiber_velocity(np.concatenate([np.zeros(3), r0]), rd0, p0).full()).ravel()
    return _ivp(_rhs_function(system, curve, True, _budget(intervals)), t_end, np.concatenate([np.zeros(3), gd0]))


def _budget(intervals: int) -> int:
    return max(MIN_CALLS, CALLS_PER_INTERVAL * int(intervals))


def _ivp(rhs, t_end, y0):
    """solve_ivp's result, or one with success False when the budget ran out or the state
    left the floating-point range."""
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=IVP_RTOL, atol=IVP_ATOL, dense_output=True)
    except _OverBudget as exc:
        return SimpleNamespace(success=False, message=str(exc))
    if sol.success and not np.all(np.isfinite(sol.y)):
        return SimpleNamespace(success=False, message="the re-simulated state is not finite")
    return sol


@dataclass
class Resimulation:
    """What the checks read from the re-simulation of the stored curve.

    Attributes
    ----------
    sol : OdeSolution
        Reduced model, state (rho (n_p), eta, x, y, theta, I_geo (3), I_dyn (3)).
    full : OdeResult or None
        Full model, state (x, y, theta, xdot, ydot, thdot); None without one (or not asked).
    n_p : int
    pose_end, I_geo, I_dyn : (3,)
        At the end of the motion, from g(0) = identity.
    rho_dense : float
        max |rho| on the dense grid.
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
        """The reduced state at times t: (n_p + 10, len(t))."""
        return self.sol.sol(np.asarray(t, dtype=float))

    def rho(self, t):
        Y = self.at(t)
        return Y[:self.n_p] if self.n_p else np.zeros((1, np.size(t)))
