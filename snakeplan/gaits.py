"""Gaits: closed curves r(t) in the base space over one period, with rdot and rddot.

Three forms share one interface (:class:`Gait`):

* :class:`ExpressionGait` -- closed-form expressions in the paper's notation, parsed safely;
* :class:`FourierGait` -- a truncated Fourier series;
* :class:`SplineGait` -- the periodic cubic spline through samples.

Each gait is a CasADi expression of time, so the simulator's integrator and the optimizer
read the same curve, and each is checked to close (r and rdot) when it is made. The paper's
Table 1 closed-form gaits are in :data:`TABLE1`, exactly as printed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import cached_property

import casadi as ca
import numpy as np

from .errors import GaitNotClosedError, InputError, unknown_name
from .expressions import parse_expression

#: Largest |r(T) - r(0)| (rad) and |rdot(T) - rdot(0)| (rad/s) accepted as closed.
CLOSURE_TOL = 1e-9


class Gait:
    """A closed base curve over one period.

    Subclasses implement :meth:`expression`. Evaluating ``gait.r(t)``, ``gait.rdot(t)`` or
    ``gait.rddot(t)`` at times ``t`` (s, any shape (n,)) returns arrays of shape (n, m);
    times past one period wrap around (a gait repeats).

    Attributes
    ----------
    name : str
        The gait's name (in messages, pictures and files).
    period : float
        T (s).
    m : int
        Base dimension.
    """

    name: str = "gait"
    period: float = 2 * math.pi

    def expression(self, t: ca.SX) -> ca.SX:
        """Return r(t) as a CasADi SX column (m, 1) of the scalar symbol ``t``.

        Subclasses implement it; :attr:`function` differentiates it for rdot and rddot.

        Parameters
        ----------
        t : casadi.SX
            Scalar symbol of time (s).

        Returns
        -------
        casadi.SX
            r(t), shape (m, 1) (rad).
        """
        raise NotImplementedError

    @cached_property
    def function(self) -> ca.Function:
        """CasADi Function t -> (r, rdot, rddot), each (m,).

        Built once per gait from :meth:`expression`: rdot and rddot are its exact derivatives
        (rad, rad/s, rad/s^2); the outputs are named ``r``, ``rdot``, ``rddot``.
        """
        t = ca.SX.sym("t")
        r = ca.SX(self.expression(t))
        rd = ca.jacobian(r, t)
        rdd = ca.jacobian(rd, t)
        return ca.Function("gait", [t], [r, rd, rdd], ["t"], ["r", "rdot", "rddot"])

    @property
    def m(self) -> int:
        """Base dimension: the number of rows of r(t)."""
        return int(self.function.size1_out(0))

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (r, rdot, rddot) at times ``t`` (s), each of shape (n, m), in one evaluation.

        The CasADi map of :attr:`function` over n times is built once per n and kept with
        the gait (building one costs ~0.5 ms; evaluations repeat sizes).

        Parameters
        ----------
        t : float or (n,) array_like
            Times (s); any shape is flattened to n times.

        Returns
        -------
        r : (n, m) ndarray
            Base configuration (rad).
        rdot : (n, m) ndarray
            Base velocity (rad/s).
        rddot : (n, m) ndarray
            Base acceleration (rad/s^2).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float)).ravel()
        maps = self.__dict__.setdefault("_maps", {})
        if t.size not in maps:  # building a map costs ~0.5 ms; evaluations repeat sizes
            maps[t.size] = self.function.map(t.size)
        return tuple(np.array(v.full()).T for v in maps[t.size](t.reshape(1, -1)))

    def _eval(self, t, which: int) -> np.ndarray:
        return self.sample(t)[which]

    def r(self, t) -> np.ndarray:
        """Return the base configuration (rad) at times ``t``, shape (n, m).

        The first output of :meth:`sample`.

        Parameters
        ----------
        t : float or (n,) array_like
            Times (s).

        Returns
        -------
        (n, m) ndarray
            r(t) (rad).
        """
        return self._eval(t, 0)

    def rdot(self, t) -> np.ndarray:
        """Return the base velocity (rad/s) at times ``t``, shape (n, m).

        The second output of :meth:`sample`.

        Parameters
        ----------
        t : float or (n,) array_like
            Times (s).

        Returns
        -------
        (n, m) ndarray
            rdot(t) (rad/s).
        """
        return self._eval(t, 1)

    def rddot(self, t) -> np.ndarray:
        """Return the base acceleration (rad/s^2) at times ``t``, shape (n, m).

        The third output of :meth:`sample`.

        Parameters
        ----------
        t : float or (n,) array_like
            Times (s).

        Returns
        -------
        (n, m) ndarray
            rddot(t) (rad/s^2).
        """
        return self._eval(t, 2)

    def closure_mismatch(self) -> tuple[float, float]:
        """Return (max |r(T) - r(0)|, max |rdot(T) - rdot(0)|) evaluated without wrapping.

        The maxima are over the base variables; T is the period.

        Returns
        -------
        dr : float
            Mismatch of r (rad).
        drdot : float
            Mismatch of rdot (rad/s).
        """
        f = self.function
        a = f(0.0)
        b = f(self.period)
        return (float(np.max(np.abs((b[0] - a[0]).full()))), float(np.max(np.abs((b[1] - a[1]).full()))))

    def check_closed(self, tol: float = CLOSURE_TOL) -> None:
        """Raise :class:`GaitNotClosedError` with the mismatch if the curve does not close.

        The curve closes when both mismatches of :meth:`closure_mismatch` are at most ``tol``.

        Parameters
        ----------
        tol : float
            Largest accepted mismatch (rad for r, rad/s for rdot).

        Raises
        ------
        GaitNotClosedError
            |r(T) - r(0)| or |rdot(T) - rdot(0)| exceeds ``tol``; the message gives both.
        """
        dr, drd = self.closure_mismatch()
        if dr > tol or drd > tol:
            raise GaitNotClosedError(
                f"gait {self.name!r} does not close over its period T = {self.period:g} s: "
                f"|r(T) - r(0)| = {dr:.3e} rad, |rdot(T) - rdot(0)| = {drd:.3e} rad/s (tolerance {tol:g})"
            )

    def __repr__(self) -> str:
        """Return ``<ClassName 'name' T=period>``."""
        return f"<{type(self).__name__} {self.name!r} T={self.period:g}>"


class ExpressionGait(Gait):
    """A gait given by one closed-form expression in ``t`` per base variable.

    The expressions are parsed safely (:func:`snakeplan.expressions.parse_expression`) and
    the curve is checked to close when the gait is made.

    Parameters
    ----------
    expressions : sequence of str
        E.g. ``["pi/4*(2*sin(t) + 1)", "pi/4*(2*sin(t) - 1)"]``; allowed: numbers, ``t``,
        ``pi``, the names in ``params`` and the functions of :mod:`snakeplan.expressions`.
    period : float
        T (s), > 0.
    name : str
        The gait's name.
    params : mapping of str to float, optional
        Extra named constants.

    Attributes
    ----------
    expressions : tuple of str
        The expressions as given, one per base variable (rad).
    params : dict of str to float
        The extra named constants.

    Raises
    ------
    InputError
        ``expressions`` is a string or empty, the period is not a finite number > 0, or an
        expression does not parse.
    GaitNotClosedError
        The curve does not close over the period (within CLOSURE_TOL).
    """

    def __init__(self, expressions: Sequence[str], period: float = 2 * math.pi, name: str = "expression",
                 params: Mapping[str, float] | None = None):
        if isinstance(expressions, str) or len(expressions) < 1:
            raise InputError("an expression gait needs one expression per base variable")
        self.expressions = tuple(expressions)
        self.period = _check_period(period)
        self.name = name
        self.params = dict(params or {})
        self._t = ca.SX.sym("t")
        names = {"t": self._t, **{k: float(v) for k, v in self.params.items()}}
        self._exprs = [
            ca.SX(parse_expression(e, names, what=f"gait {name!r} component {i + 1}"))
            for i, e in enumerate(self.expressions)
        ]
        self.check_closed()

    def expression(self, t):
        """Return r(t) as a CasADi SX column (m, 1): the parsed expressions at ``t``.

        Parameters
        ----------
        t : casadi.SX
            Scalar symbol of time (s).

        Returns
        -------
        casadi.SX
            r(t), shape (m, 1) (rad).
        """
        return ca.substitute(ca.vertcat(*self._exprs), self._t, t)


class FourierGait(Gait):
    """A gait given by a truncated Fourier series per base variable.

    r_i(t) = mean_i + sum_k (a_ik cos(k w t) + b_ik sin(k w t)), w = 2 pi / T, k = 1..K,
    with a_ik = ``cos[i, k - 1]`` and b_ik = ``sin[i, k - 1]``.

    Parameters
    ----------
    mean : (m,) array_like
        Offsets (rad).
    cos, sin : (m, K) array_like
        Coefficients of harmonics 1..K (rad).
    period : float
        T (s).
    name : str
        The gait's name.

    Attributes
    ----------
    mean : (m,) ndarray
        Offsets (rad).
    cos, sin : (m, K) ndarray
        Coefficients of harmonics 1..K (rad).

    Raises
    ------
    InputError
        The coefficients' shapes do not match (m, K), a coefficient is not finite, or the
        period is not a finite number > 0.
    """

    def __init__(self, mean, cos, sin, period: float = 2 * math.pi, name: str = "fourier"):
        self.mean = np.atleast_1d(np.asarray(mean, dtype=float))
        self.cos = np.atleast_2d(np.asarray(cos, dtype=float))
        self.sin = np.atleast_2d(np.asarray(sin, dtype=float))
        m = self.mean.size
        if self.cos.shape != self.sin.shape or self.cos.shape[0] != m:
            raise InputError(f"Fourier coefficients must have shape (m, K) with m = {m}; "
                             f"got cos {self.cos.shape}, sin {self.sin.shape}")
        if not (np.all(np.isfinite(self.mean)) and np.all(np.isfinite(self.cos)) and np.all(np.isfinite(self.sin))):
            raise InputError("Fourier coefficients must be finite")
        self.period = _check_period(period)
        self.name = name

    def expression(self, t):
        """Return r(t) as a CasADi SX column (m, 1): the Fourier sums at ``t``.

        Parameters
        ----------
        t : casadi.SX
            Scalar symbol of time (s).

        Returns
        -------
        casadi.SX
            r(t), shape (m, 1) (rad).
        """
        w = 2 * math.pi / self.period
        K = self.cos.shape[1]
        rows = []
        for i in range(self.mean.size):
            e = ca.SX(self.mean[i])
            for k in range(1, K + 1):
                e += self.cos[i, k - 1] * ca.cos(k * w * t) + self.sin[i, k - 1] * ca.sin(k * w * t)
            rows.append(e)
        return ca.vertcat(*rows)

    @property
    def m(self) -> int:
        """Base dimension: the number of offsets."""
        return int(self.mean.size)

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (r, rdot, rddot) at times ``t`` (s), each (n, m), in closed form with numpy.

        The same sums as :meth:`expression`, without building a CasADi function: seeds and
        guesses sample dozens of these curves once each.

        Parameters
        ----------
        t : float or (n,) array_like
            Times (s); any shape is flattened to n times.

        Returns
        -------
        r : (n, m) ndarray
            Base configuration (rad).
        rdot : (n, m) ndarray
            Base velocity (rad/s).
        rddot : (n, m) ndarray
            Base acceleration (rad/s^2).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float)).ravel()
        w = 2 * math.pi / self.period
        kw = w * np.arange(1, self.cos.shape[1] + 1)  # (K,)
        c, s = np.cos(np.outer(t, kw)), np.sin(np.outer(t, kw))  # (n, K)
        r = self.mean + c @ self.cos.T + s @ self.sin.T
        rd = (s * -kw) @ self.cos.T + (c * kw) @ self.sin.T
        rdd = (c * -kw**2) @ self.cos.T + (s * -kw**2) @ self.sin.T
        return r, rd, rdd

    @classmethod
    def fit(cls, gait: Gait, harmonics: int, samples: int = 256, name: str | None = None) -> "FourierGait":
        """Return the least-squares (FFT) Fourier approximation of another gait.

        ``gait`` is sampled at ``samples`` evenly spaced times over one period and the first
        ``harmonics`` harmonics of its FFT are kept.

        Parameters
        ----------
        gait : Gait
            The gait to approximate.
        harmonics : int
            Number K of harmonics kept.
        samples : int
            Number of samples over one period.
        name : str, optional
            Name of the new gait; default ``"<gait name>-fourier<harmonics>"``.

        Returns
        -------
        FourierGait
            The approximation, with the period of ``gait``.
        """
        T = gait.period
        t = np.arange(samples) * T / samples
        c = np.fft.rfft(gait.r(t), axis=0) / samples
        mean = c[0].real
        cos = 2 * c[1:harmonics + 1].real.T
        sin = -2 * c[1:harmonics + 1].imag.T
        return cls(mean, cos, sin, T, name or f"{gait.name}-fourier{harmonics}")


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


def _check_period(period) -> float:
    try:
        T = float(period)
    except (TypeError, ValueError):
        raise InputError(f"gait period must be a number, got {period!r}") from None
    if not math.isfinite(T) or T <= 0:
        raise InputError(f"gait period must be finite and > 0, got {period!r}")
    return T


#: The paper's Table 1 closed-form gaits, exactly as printed (t in [0, 2 pi]).
#: Keys are "<family>-<row>"; the purely kinematic column holds polygons, not formulas.
TABLE1: dict[str, tuple[str, str]] = {
    "dynamic-1": ("pi/4*(1 - sin(t) - 2*sin(t)^2)", "pi/4*(1 + sin(t) - 2*sin(t)^2)"),
    "dynamic-2": ("pi/10*(2*sin(3*t) - 5)", "pi/6*(sin(t) - 3)"),
    "dynamic-3": ("pi/4*(2*sin(t) + 1)", "pi/4*(2*sin(t) - 1)"),
    "kinodynamic-1": ("-1/sqrt(2)*(pi/2*sin(t) + pi/4*cos(t))", "1/sqrt(2)*(-pi/2*sin(t) + pi/4*cos(t))"),
    "kinodynamic-2": ("1/sqrt(2)*(pi/2*sin(2*t) + pi/4*sin(t))", "-1/sqrt(2)*(pi/2*sin(2*t) - pi/4*sin(t))"),
    "kinodynamic-3": ("1/sqrt(2)*(pi/3*sin(2*t) + pi/3*sin(t))", "1/sqrt(2)*(-pi/3*sin(2*t) + pi/3*sin(t))"),
}


def table1(key: str) -> ExpressionGait:
    """Return a Table 1 gait by key (``"dynamic-1"``) or full name (``"table1-dynamic-1"``).

    The gait is made from :data:`TABLE1` with the period 2 pi s and the name
    ``"table1-<key>"``.

    Parameters
    ----------
    key : str
        A key of :data:`TABLE1`, with or without the prefix ``table1-``.

    Returns
    -------
    ExpressionGait
        The gait, exactly as printed in the paper.

    Raises
    ------
    InputError
        An unknown key; the message lists the valid names.
    """
    k = key.removeprefix("table1-")
    if k not in TABLE1:
        raise unknown_name("Table 1 gait", key, [f"table1-{n}" for n in TABLE1])
    return ExpressionGait(TABLE1[k], 2 * math.pi, name=f"table1-{k}")


def names() -> list[str]:
    """Return the names of the built-in gaits.

    The built-in gaits are the paper's Table 1 gaits, named ``"table1-<key>"``.

    Returns
    -------
    list of str
        The names, in the order of :data:`TABLE1`.
    """
    return [f"table1-{k}" for k in TABLE1]


def get(name: str) -> Gait:
    """Return a built-in gait by name; unknown names list the valid ones.

    Parameters
    ----------
    name : str
        One of :func:`names`.

    Returns
    -------
    Gait
        The gait.

    Raises
    ------
    InputError
        An unknown name; the message lists the valid ones.
    """
    if name not in names():
        raise unknown_name("gait", name, names())
    return table1(name)
