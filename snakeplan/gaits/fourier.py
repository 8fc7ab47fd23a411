"""Fourier gaits: a truncated Fourier series per base variable.

:class:`FourierGait` evaluates the series in CasADi (:meth:`FourierGait.expression`) and in
closed form with numpy (:meth:`FourierGait.sample`), and fits one to any other gait by the
FFT (:meth:`FourierGait.fit`); the optimizer's seeds and solutions use this form.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..errors import InputError
from .base import Gait, _check_period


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
