"""The integration of the models along the stored curve: DOP853, piece by piece, within a budget.

The model's CasADi Function along a cubic of the curve (:class:`~snakeplan.verification.curve.Curve`),
the right-hand side scipy calls (one call of that compiled Function, counted against the
evaluation budget), scipy's DOP853 with the error of each model's part of a stacked state
measured on its own, and the integration of the stacked models one piece of the curve after
another. :mod:`snakeplan.verification.resimulation` starts the models, sets the budget and
reads the results.

A file's numbers are bounded (:mod:`snakeplan.structure`), but a hostile combination of them
can still overflow: the integration runs under ``np.errstate`` (no RuntimeWarning escapes),
and an integration that cannot start, spends its budget or leaves the floating-point range
is a failed result (``success`` False), never an exception.
"""

from __future__ import annotations

import bisect
import math
from types import SimpleNamespace

import numpy as np
from scipy.integrate import DOP853, OdeSolution, solve_ivp

from .. import lie
from .curve import Curve, worst

#: DOP853 tolerances of the re-simulations (each model's error is held to them on its own).
IVP_RTOL, IVP_ATOL = 1e-11, 1e-12


class _OverBudget(Exception):
    pass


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


def _failed(message):
    return SimpleNamespace(success=False, message=message)
