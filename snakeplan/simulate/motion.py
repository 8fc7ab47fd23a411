"""A motion and what measures it: the displacement, the gait family and its tolerances.

:class:`Motion` is what :func:`~snakeplan.simulate.evaluate` returns: the fiber motion, the
scaled momentum, the geometric and dynamic phases, the net :class:`Displacement` and the
gait family, measured by :func:`classify` with the named :class:`FamilyTolerances`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class FamilyTolerances:
    """Named tolerances that decide a motion's gait family.

    Frozen; the constructor takes the attributes below (default 1e-6 each,
    :data:`DEFAULT_FAMILY_TOL`). :func:`classify` reads them.

    Attributes
    ----------
    rho : float
        max |rho| over the motion at or below which rho == 0 (purely kinematic).
    geo : float
        max_i |I_GEO^i| (m, m, rad) at or below which the geometric phase is zero.
    dyn : float
        max_i |I_DYN^i| (m, m, rad) at or below which the dynamic phase is zero.
    """

    rho: float = 1e-6
    geo: float = 1e-6
    dyn: float = 1e-6


DEFAULT_FAMILY_TOL = FamilyTolerances()

FAMILIES = ("kinematic", "dynamic", "kinodynamic", "none")


def classify(rho_max_abs: float, I_geo, I_dyn, tol: FamilyTolerances = DEFAULT_FAMILY_TOL) -> str:
    """Return the gait family a motion belongs to, by measurement (DESIGN §3).

    ``"kinematic"`` (rho == 0 all along, with geometric motion), ``"dynamic"``
    (I_GEO == 0, I_DYN != 0), ``"kinodynamic"`` (both non-zero) or ``"none"`` (no phase).
    "Zero" is at or below the tolerances ``tol``. A motion with rho != 0 whose I_GEO is
    non-zero but whose I_DYN is zero is ``"kinematic"`` too; one with rho == 0 and I_GEO
    zero is ``"none"`` whatever I_DYN.

    Parameters
    ----------
    rho_max_abs : float
        max |rho| over the motion.
    I_geo : (3,) array_like
        Geometric phase I_GEO at the end of the motion (m, m, rad).
    I_dyn : (3,) array_like
        Dynamic phase I_DYN at the end of the motion (m, m, rad).
    tol : FamilyTolerances
        The tolerances below which rho, I_GEO and I_DYN count as zero (largest component).

    Returns
    -------
    str
        One of :data:`FAMILIES`: ``"kinematic"``, ``"dynamic"``, ``"kinodynamic"`` or
        ``"none"``.
    """
    geo = float(np.max(np.abs(I_geo)))
    dyn = float(np.max(np.abs(I_dyn)))
    if rho_max_abs <= tol.rho:
        return "kinematic" if geo > tol.geo else "none"
    if geo <= tol.geo:
        return "dynamic" if dyn > tol.dyn else "none"
    return "kinodynamic" if dyn > tol.dyn else "kinematic"


@dataclass(frozen=True)
class Displacement:
    """Net world-frame displacement g(0)^-1 g(t_end): x, y (m) and theta (rad).

    Frozen; the constructor takes the attributes in this order.

    Attributes
    ----------
    x, y : float
        Translation (m), in the frame of the start pose g(0).
    theta : float
        Rotation (rad).
    """

    x: float
    y: float
    theta: float

    def as_array(self) -> np.ndarray:
        """Return the displacement as an array (x, y, theta).

        Returns
        -------
        (3,) ndarray
            x, y (m) and theta (rad).
        """
        return np.array([self.x, self.y, self.theta])

    def as_dict(self) -> dict:
        """Return the displacement as a dict with keys ``x``, ``y``, ``theta``.

        Returns
        -------
        dict of str to float
            x, y (m) and theta (rad).
        """
        return asdict(self)


@dataclass
class Motion:
    """The result of driving the base along a gait.

    Arrays are sampled at the ``n`` times ``t`` (s). Made by :func:`evaluate`; the
    constructor takes the attributes below (except the properties :attr:`I_geo` and
    :attr:`I_dyn`).

    Attributes
    ----------
    system, gait : str
        Names of the system and of the gait.
    cycles : int
        Number of periods driven.
    period : float
        The gait's period T (s).
    t : (n,) ndarray
        Sample times (s), from 0 to cycles T.
    r, rdot : (n, m) ndarray
        Base configuration (rad) and rates (rad/s).
    rho : (n, n_p) ndarray
        Scaled momentum (the momentum variable of the reduction; p when unscaled).
    p : (n, n_p) ndarray
        Generalized non-holonomic momentum.
    xi : (n, 3) ndarray
        Body velocity (m/s, m/s, rad/s).
    pose : (n, 3) ndarray
        World pose (x, y, theta) (m, m, rad).
    I_geo_t, I_dyn_t : (n, 3) ndarray
        Accumulated geometric and dynamic phases (body coordinates) (m, m, rad).
    I_geo, I_dyn : (3,) ndarray
        Their final values.
    displacement : Displacement
        Net displacement from the start pose to the last one.
    rho_max_abs : float
        max |rho| over the samples (0 without a momentum variable).
    family : str
        The measured gait family (:func:`classify` with ``family_tol``).
    family_tol : FamilyTolerances
        The tolerances ``family`` was measured with.
    model : str
        ``"reduced"`` or ``"full"``.
    constraint_residual : float
        Full model only: max |omega(q) qdot| along the motion (0 for the reduced model,
        where the constraints hold by construction).
    tolerance : float or None
        The integrator's relative (= absolute) tolerance that held (:func:`evaluate` sets it;
        with ``rtol`` and ``atol`` given apart, the relative one).
    torques : callable or None
        () -> (n, m) ndarray: computes :attr:`tau` on first use (evaluate sets it; a motion
        whose torques nobody asks for, as the planner's re-simulations, does not pay for them).
    """

    system: str
    gait: str
    model: str
    cycles: int
    period: float
    t: np.ndarray
    r: np.ndarray
    rdot: np.ndarray
    rho: np.ndarray
    p: np.ndarray
    xi: np.ndarray
    pose: np.ndarray
    I_geo_t: np.ndarray
    I_dyn_t: np.ndarray
    displacement: Displacement
    rho_max_abs: float
    family: str
    family_tol: FamilyTolerances = field(default=DEFAULT_FAMILY_TOL)
    constraint_residual: float = 0.0
    tolerance: float | None = None
    torques: Callable | None = field(default=None, repr=False, compare=False)

    @cached_property
    def tau(self) -> np.ndarray | None:
        """Torque each base joint applies at the samples, (n, m) N m (None without ``torques``).

        :func:`snakeplan.mechanics.joint_torques` of the base curve and p (the same on both
        models, whose p agree), computed on first use.
        """
        return None if self.torques is None else self.torques()

    @property
    def power(self) -> np.ndarray:
        """Mechanical power of the joints, sum of tau_i rdot_i, at the samples.

        Returns
        -------
        (n,) ndarray
            W.
        """
        return np.sum(self.tau * self.rdot, axis=1)

    @property
    def positive_work(self) -> np.ndarray:
        """Positive work of each joint over the motion: the integral of max(tau_i rdot_i, 0).

        Returns
        -------
        (m,) ndarray
            J, by the trapezoidal rule on the samples.
        """
        return np.trapezoid(np.maximum(self.tau * self.rdot, 0.0), self.t, axis=0)

    @property
    def work(self) -> float:
        """Positive mechanical work over the motion, summed over the joints (J)."""
        return float(np.sum(self.positive_work))

    @property
    def work_per_metre(self) -> float:
        """Positive work per metre of net displacement in the plane (J/m; inf for none)."""
        distance = math.hypot(self.displacement.x, self.displacement.y)
        return self.work / distance if distance > 0 else math.inf

    @property
    def I_geo(self) -> np.ndarray:
        """Geometric phase I_GEO at the end of the motion.

        Returns
        -------
        (3,) ndarray
            The last row of :attr:`I_geo_t` (m, m, rad).
        """
        return self.I_geo_t[-1]

    @property
    def I_dyn(self) -> np.ndarray:
        """Dynamic phase I_DYN at the end of the motion.

        Returns
        -------
        (3,) ndarray
            The last row of :attr:`I_dyn_t` (m, m, rad).
        """
        return self.I_dyn_t[-1]

    def summary(self) -> dict:
        """Return the JSON-ready summary (the ``evaluate --json`` object).

        Returns
        -------
        dict
            ``system``, ``gait``, ``model``, ``cycles``, ``period`` (s), ``displacement``
            (:meth:`Displacement.as_dict`), ``phases`` (``I_geo`` and ``I_dyn``, lists of 3),
            ``family``, ``rho_max_abs``, ``rho_end`` (rho at the last sample, a list of n_p),
            ``family_tolerances`` and ``constraint_residual``; plain floats and lists.
        """
        return {
            "system": self.system,
            "gait": self.gait,
            "model": self.model,
            "cycles": self.cycles,
            "period": self.period,
            "displacement": self.displacement.as_dict(),
            "phases": {"I_geo": [float(v) for v in self.I_geo], "I_dyn": [float(v) for v in self.I_dyn]},
            "family": self.family,
            "rho_max_abs": float(self.rho_max_abs),
            "rho_end": [float(v) for v in self.rho[-1]],
            "family_tolerances": asdict(self.family_tol),
            "constraint_residual": float(self.constraint_residual),
        }
