"""The re-simulation :func:`snakeplan.verification.verify` certifies a file by.

:func:`resimulate` integrates the reduced equations and the full unreduced
Lagrange-d'Alembert model along the stored curve (:class:`~snakeplan.verification.curve.Curve`)
with scipy's DOP853, both in one integration of their stacked states, piece of the curve by
piece (:func:`reduced_ivp` and :func:`full_ivp` integrate one model alone), each within an
evaluation budget per collocation interval (CALLS_PER_INTERVAL). The integration itself is
:mod:`snakeplan.verification.integrator`; :class:`Resimulation` is what the checks read
from it.

A file's numbers are bounded (:mod:`snakeplan.structure`), but a hostile combination of them (knots
1e-300 s apart, a momentum of 1e300) can still overflow: an integration that cannot start or
leaves the floating-point range is a failed result, never an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..analysis import initial_integrating_factor
from ..errors import SingularConfigurationError
from .curve import Curve
from .integrator import _failed, _integrate

#: Right-hand-side evaluations one re-simulation may make, per collocation interval of the
#: motion (and at least MIN_CALLS): a file's numbers (a period of 1e300 s, knot rates of 1e9
#: rad/s) must not make the integrator run for hours. Measured: 32-47 per interval for both
#: models stacked (vis-kinodynamic-x and vis-kinematic-x, N = 30 and 60; one integration
#: over the whole motion, piecewise=False, takes 155-330 on the reduced model and 490-760
#: on the full one).
CALLS_PER_INTERVAL = 10_000
MIN_CALLS = 200_000


def _reduced_initial_state(system, curve: Curve, rho0: float):
    """Return the reduced state at t = 0 (rho0, log h(r(0)), identity pose, zero phases).

    h(r(0)) is :func:`snakeplan.analysis.initial_integrating_factor` (positive and finite, or
    it raises). A failed result when r(0) is a singular configuration (the reason in its
    message).
    """
    red = system.reduced
    r0 = curve.sample(0.0)[0][0]
    try:
        h0 = initial_integrating_factor(system, r0)  # (the one h: analysis.integrating_factor)
    except SingularConfigurationError as exc:
        return _failed(str(exc))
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
