"""The gait base class: a closed curve r(t) in the base space, with rdot and rddot.

:class:`Gait` holds what every form of gait shares: a CasADi function t -> (r, rdot, rddot)
differentiated from the subclass's :meth:`Gait.expression`, its sampling at many times in
one evaluation, and the check that the curve closes (r and rdot) over one period within
:data:`CLOSURE_TOL`. The forms are the subclasses in :mod:`snakeplan.gaits.expression`,
:mod:`snakeplan.gaits.fourier` and :mod:`snakeplan.gaits.cubic`.
"""

from __future__ import annotations

import math
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import GaitNotClosedError, InputError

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


def _check_period(period) -> float:
    try:
        T = float(period)
    except (TypeError, ValueError):
        raise InputError(f"gait period must be a number, got {period!r}") from None
    if not math.isfinite(T) or T <= 0:
        raise InputError(f"gait period must be finite and > 0, got {period!r}")
    return T
