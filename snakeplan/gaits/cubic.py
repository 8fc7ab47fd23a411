"""Piecewise-cubic gaits: the periodic cubic spline and the cubic Hermite curve through knots.

:class:`PiecewiseCubicGait` evaluates a periodic piecewise-cubic curve in the power basis
exactly in CasADi; :class:`SplineGait` is the periodic cubic spline through samples and
:class:`HermiteGait` the C^1 cubic Hermite curve through knots (values and rates), the
optimizer's base curve, whose pieces :func:`hermite_coefficients` gives for numpy arrays and
CasADi expressions alike.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import GaitNotClosedError, InputError
from .base import CLOSURE_TOL, Gait


class PiecewiseCubicGait(Gait):
    """A periodic piecewise-cubic curve: on [t_k, t_k+1), r(t) = sum_j c[j, k] (t - t_k)^j.

    The common evaluator of :class:`SplineGait` and :class:`HermiteGait`; evaluated in CasADi
    with piecewise-constant coefficient lookups, so it is exact, not re-interpolated.

    Parameters
    ----------
    breaks : (n + 1,) array_like
        Strictly increasing times (s) starting at 0; the period is breaks[-1].
    coefficients : (4, n, m) array_like
        Power-basis coefficients, lowest power first (rad / s^j for the power j).
    name : str
        The gait's name.

    Attributes
    ----------
    breaks : (n + 1,) ndarray
        The break times (s).
    coefficients : (4, n, m) ndarray
        The power-basis coefficients.

    Raises
    ------
    InputError
        ``breaks`` does not start at 0 or does not increase strictly, or ``coefficients``
        does not have n pieces of four coefficients.
    """

    def __init__(self, breaks, coefficients, name: str = "piecewise"):
        self.breaks = np.asarray(breaks, dtype=float)
        self.coefficients = np.asarray(coefficients, dtype=float)
        if self.breaks[0] != 0.0 or np.any(np.diff(self.breaks) <= 0):
            raise InputError("breaks must start at 0 and increase strictly")
        if self.coefficients.shape[:2] != (4, self.breaks.size - 1):
            raise InputError(f"coefficients must have shape (4, n, m) with n = {self.breaks.size - 1}")
        self.period = float(self.breaks[-1])
        self.name = name

    def expression(self, t):
        """Return r(t) as a CasADi SX column (m, 1): the cubic piece that holds ``t``.

        ``t`` is wrapped into [0, T) first, so times past one period repeat the curve.

        Parameters
        ----------
        t : casadi.SX
            Scalar symbol of time (s).

        Returns
        -------
        casadi.SX
            r(t), shape (m, 1) (rad).
        """
        T = self.period
        tau = t - T * ca.floor(t / T)  # local time in [0, T)
        inner = ca.DM(self.breaks[1:-1])
        s = tau - ca.pw_const(tau, inner, ca.DM(self.breaks[:-1]))
        c = self.coefficients
        rows = []
        for i in range(c.shape[2]):
            coef = [ca.pw_const(tau, inner, ca.DM(c[j, :, i])) for j in range(4)]
            rows.append(((coef[3] * s + coef[2]) * s + coef[1]) * s + coef[0])
        return ca.vertcat(*rows)


def hermite_coefficients(r0, r1, v0, v1, h):
    """Return the power-basis coefficients (c0, c1, c2, c3) of a cubic Hermite piece.

    The cubic with r(0) = r0, r(h) = r1, r'(0) = v0, r'(h) = v1. Works on numpy arrays and
    CasADi expressions alike, so the optimizer's base curve and :class:`HermiteGait` are the
    same polynomials.

    Parameters
    ----------
    r0, r1 : float, ndarray or casadi expression
        Values at the start and the end of the piece (rad).
    v0, v1 : float, ndarray or casadi expression
        Rates at the start and the end of the piece (rad/s).
    h : float, ndarray or casadi expression
        Length of the piece (s), broadcast against the values.

    Returns
    -------
    tuple
        (c0, c1, c2, c3): r(s) = c0 + c1 s + c2 s^2 + c3 s^3 on [0, h], each of the
        broadcast shape of the arguments (rad / s^j).
    """
    d = r1 - r0
    c2 = 3 * d / h**2 - (2 * v0 + v1) / h
    c3 = -2 * d / h**3 + (v0 + v1) / h**2
    return r0, v0, c2, c3


class HermiteGait(PiecewiseCubicGait):
    """The C^1 periodic cubic Hermite curve through knots: the optimizer's base curve.

    The curve runs through the knots (t_k, r_k, rdot_k), k = 0..n-1, closing from t_{n-1}
    to t_n = period back to (r_0, rdot_0).

    Parameters
    ----------
    breaks : (n + 1,) array_like
        Knot times (s), from 0 to the period.
    r, rdot : (n, m) array_like
        Values (rad) and rates (rad/s) at the first n knots.
    name : str
        The gait's name.

    Attributes
    ----------
    knot_r : (n, m) ndarray
        The knots' values (rad).
    knot_rdot : (n, m) ndarray
        The knots' rates (rad/s).

    Raises
    ------
    InputError
        ``r`` and ``rdot`` are not both of shape (n, m), a knot is not finite, or ``breaks``
        does not start at 0 or does not increase strictly.
    """

    def __init__(self, breaks, r, rdot, name: str = "hermite"):
        breaks = np.asarray(breaks, dtype=float)
        r = np.atleast_2d(np.asarray(r, dtype=float))
        rdot = np.atleast_2d(np.asarray(rdot, dtype=float))
        n = breaks.size - 1
        if r.shape != rdot.shape or r.shape[0] != n:
            raise InputError(f"a Hermite gait needs r and rdot of shape (n, m) with n = {n}; got {r.shape}, {rdot.shape}")
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(rdot))):
            raise InputError("Hermite knots must be finite")
        r1, v1 = np.roll(r, -1, axis=0), np.roll(rdot, -1, axis=0)
        h = np.diff(breaks)[:, None]
        coeffs = np.stack(hermite_coefficients(r, r1, rdot, v1, h))
        self.knot_r, self.knot_rdot = r, rdot
        super().__init__(breaks, coeffs, name)


class SplineGait(PiecewiseCubicGait):
    """The periodic cubic spline through samples (t_j, r_j), j = 0..n, with r_n = r_0.

    The gait's time starts at the first sample: r(0) = r_0, r(t_j - t_0) = r_j. The last
    sample is set to the first exactly before the spline is fitted.

    Parameters
    ----------
    t : (n + 1,) array_like
        Strictly increasing sample times (s); the period is t_n - t_0.
    r : (n + 1, m) array_like
        Samples (rad); the last must equal the first (within CLOSURE_TOL). A one-dimensional
        ``r`` is one base variable.
    name : str
        The gait's name.

    Attributes
    ----------
    samples : (n + 1, m) ndarray
        The samples (rad), the last equal to the first.

    Raises
    ------
    InputError
        Fewer than 4 samples, ``t`` and ``r`` of different lengths, a sample that is not
        finite, or times that do not increase strictly.
    GaitNotClosedError
        |r_n - r_0| exceeds CLOSURE_TOL.
    """

    def __init__(self, t, r, name: str = "spline"):
        from scipy.interpolate import CubicSpline

        t = np.asarray(t, dtype=float)
        r = np.asarray(r, dtype=float)
        if r.ndim == 1:
            r = r[:, None]
        if t.ndim != 1 or t.size < 4 or r.shape[0] != t.size:
            raise InputError(f"a spline gait needs >= 4 samples with matching t and r; got t {t.shape}, r {r.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
            raise InputError("spline samples must be finite")
        if np.any(np.diff(t) <= 0):
            raise InputError("spline sample times must be strictly increasing")
        mismatch = float(np.max(np.abs(r[-1] - r[0])))
        if mismatch > CLOSURE_TOL:
            raise GaitNotClosedError(
                f"gait {name!r} does not close: |r(t_n) - r(t_0)| = {mismatch:.3e} rad (tolerance {CLOSURE_TOL:g})"
            )
        r = r.copy()
        r[-1] = r[0]
        self.samples = r
        spline = CubicSpline(t - t[0], r, bc_type="periodic")
        super().__init__(t - t[0], spline.c[::-1], name)  # scipy stores the highest power first
