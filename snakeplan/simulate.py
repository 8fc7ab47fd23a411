"""Evaluate a gait: integrate the reduced equations (or the full model) along a base curve.

:func:`evaluate` drives the base along a :class:`~snakeplan.gaits.Gait` for a number of
cycles and returns a :class:`Motion`: the fiber motion, the scaled momentum, the geometric
and dynamic phases, the net displacement and the measured gait family.

The reduced integration carries eta = ln h along the path (d eta/dt = -sigma_p_rdot rdot)
instead of re-evaluating h(r) by quadrature at every step: the same ODE (9)-(10), exact up
to the integrator's tolerance and about 15x cheaper per step.
"""

from __future__ import annotations

import math

import weakref
from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

from . import lie
from .analysis import initial_integrating_factor, integrating_factor
from .errors import IntegrationError, InputError, SingularConfigurationError
from .interrupts import reraise, watch

#: Integrator tolerances of :func:`evaluate` (relative, absolute) for the reduced model.
RTOL = 1e-12
ATOL = 1e-12

#: Tolerances for the full model, whose index-1 form lets the constraints drift at the
#: integrator's error level; 1e-14 keeps it within 1e-9 of the reduced model over 3 cycles.
FULL_RTOL = 1e-14
FULL_ATOL = 1e-14
#: 1e-14 is ~50 ulp of the states: CVODES can fail its error test where the base's
#: acceleration jumps (the knots of a C^1 Hermite curve; measured: a 2-cycle plan to
#: (0, 0.5, 0) failed at a knot with h = 2e-9). The default then retries with these, in order
#: (that plan: 1e-13 agrees with the reduced model to 2e-8); Motion.tolerance says which held.
FULL_FALLBACK_TOL = (1e-13, 1e-12)

#: Output samples per cycle.
SAMPLES_PER_CYCLE = 400

#: Regularity of K (|det K| / product of its row norms) at or below which a configuration
#: counts as singular.
SINGULAR_REGULARITY = 1e-6

#: Sampled local minima of the regularity below this are refined (a crossing of a singular
#: point between samples shows up as ~ the sample spacing, far above SINGULAR_REGULARITY).
REFINE_REGULARITY = 0.05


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


# -- singular configurations along a gait -------------------------------------------------
_REGULARITY_FNS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def regularity_along(system, gait, dense: int):
    """Return CasADi Functions t -> Hadamard ratio of K(r(t)), for one time and mapped over ``dense`` times.

    The ratio is :attr:`ReducedDynamics.regularity
    <snakeplan.mechanics.reduction.ReducedDynamics.regularity>`, |det K| / prod |K_i|, in
    [0, 1]. Cached per gait and system (both weakly).

    Parameters
    ----------
    system : MixedSystem
        The system whose K is evaluated.
    gait : Gait
        The base curve r(t).
    dense : int
        Number of times of the mapped Function.

    Returns
    -------
    one : casadi.Function
        Scalar time t (s) -> the ratio at r(t).
    mapped : casadi.Function
        Times (1, dense) (s) -> the ratios (1, dense).
    """
    per_system = _REGULARITY_FNS.setdefault(gait, weakref.WeakKeyDictionary())
    if system not in per_system:
        t = ca.SX.sym("t")
        per_system[system] = {"one": ca.Function("regularity_t", [t], [system.reduced.regularity(gait.function(t)[0])])}
    fns = per_system[system]
    if dense not in fns:
        fns[dense] = fns["one"].map(dense)
    return fns["one"], fns[dense]


def _check_finite(system, gait, t) -> None:
    """Raise an InputError naming the first time and base variable where the curve is NaN or infinite.

    The curve's values, rates or accelerations: a gait undefined there, not a singularity.
    """
    for what, values in zip(("value", "rate", "acceleration"), gait.sample(t)):
        bad = ~np.isfinite(np.asarray(values, dtype=float))
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise InputError(f"gait {gait.name!r} is not defined at t = {t[i]:.6g} s: the {what} of "
                             f"{system.base_names[j]} is {values[i, j]} (e.g. the log or sqrt of a negative number)")


_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0  # 1/golden ratio


def golden_minimum(f, a: float, b: float, xatol: float = 1e-12) -> tuple[float, float]:
    """Return (t, f(t)) of a minimum of ``f`` on [a, b] by golden-section search, to ``xatol``.

    This 1-D refinement is all the regularity check needs; scipy.optimize's bounded
    minimize_scalar does the same, but importing scipy.optimize costs 0.4-0.7 s, more than a
    whole gait solve's IPOPT time. About 50 evaluations bring an interval of 1e-2 s to 1e-12 s.
    The result is the best of the last two inner points and the ends ``a`` and ``b``.

    Parameters
    ----------
    f : callable
        float -> float, the function to minimize.
    a, b : float
        The interval, a < b.
    xatol : float
        Width of the interval at which the search stops.

    Returns
    -------
    t : float
        Where the minimum found is.
    value : float
        f(t).
    """
    x1, x2 = b - _INVPHI * (b - a), a + _INVPHI * (b - a)
    f1, f2 = f(x1), f(x2)
    while b - a > xatol:
        if f1 <= f2:  # the minimum is in [a, x2]
            b, x2, f2 = x2, x1, f1
            x1 = b - _INVPHI * (b - a)
            f1 = f(x1)
        else:  # in [x1, b]
            a, x1, f1 = x1, x2, f2
            x2 = a + _INVPHI * (b - a)
            f2 = f(x2)
    best = min(((x1, f1), (x2, f2), (a, f(a)), (b, f(b))), key=lambda p: p[1])
    return float(best[0]), float(best[1])


def check_regular(system, gait, t_end: float, threshold: float = SINGULAR_REGULARITY, dense: int = 1000) -> None:
    """Raise :class:`SingularConfigurationError` if the base curve reaches a singular configuration in [0, t_end].

    Singular is a regularity of K at or below ``threshold``. The regularity
    |det K| / prod |K_i| is sampled densely over one period (the curve repeats); every
    sampled local minimum below ``REFINE_REGULARITY`` (the 16 lowest) is refined by a
    bounded scalar search (:func:`golden_minimum`), so that a curve passing exactly through
    a singular point between samples is caught. The curve is first checked to be finite at
    the samples.

    Parameters
    ----------
    system : MixedSystem
        The system whose K is checked.
    gait : Gait
        The base curve.
    t_end : float
        End of the motion (s); the samples cover [0, min(t_end, T)].
    threshold : float
        Regularity at or below which a configuration counts as singular
        (:data:`SINGULAR_REGULARITY`).
    dense : int
        Number of sample intervals (``dense + 1`` samples).

    Raises
    ------
    SingularConfigurationError
        With the time (s) and the base configuration (rad) of the first singular
        configuration the motion reaches.
    InputError
        When the curve (its values, rates or accelerations) is NaN or infinite at a sample.
    """
    t = np.linspace(0.0, min(t_end, gait.period), dense + 1)
    _check_finite(system, gait, t)
    fn, fn_dense = regularity_along(system, gait, t.size)
    reg = np.nan_to_num(np.array(fn_dense(t.reshape(1, -1)).full()).ravel(), nan=0.0)
    # candidates: samples at or below the threshold, and refined sampled local minima
    hits = [(float(t[i]), float(reg[i])) for i in np.flatnonzero(reg <= threshold)[:1]]
    idx = [i for i in range(1, len(t) - 1)
           if reg[i] <= reg[i - 1] and reg[i] <= reg[i + 1] and reg[i] < REFINE_REGULARITY]
    for i in sorted(idx, key=lambda i: reg[i])[:16]:
        t_min, value = golden_minimum(lambda s: float(fn(s)), t[i - 1], t[i + 1], xatol=1e-12)
        if value <= threshold:
            hits.append((t_min, value))
    if hits:
        t_hit, value = min(hits)  # the first singular configuration the motion reaches
        r = gait.r([t_hit])[0]
        names = ", ".join(f"{n} = {v:.6g}" for n, v in zip(system.base_names, r))
        raise SingularConfigurationError(
            f"gait {gait.name!r} reaches a singular configuration of {system.name} at t = {t_hit:.6g} s "
            f"({names} rad; |det K| / prod |K_i| = {value:.2e})", t_hit, r,
        )


# -- evaluation -----------------------------------------------------------------------------
def evaluate(system, gait, cycles: int = 1, rho0=0.0, *, full_model: bool = False, start=(0.0, 0.0, 0.0),
             samples_per_cycle: int = SAMPLES_PER_CYCLE, rtol: float | None = None, atol: float | None = None,
             family_tol: FamilyTolerances = DEFAULT_FAMILY_TOL) -> Motion:
    """Drive the base of ``system`` along ``gait`` and integrate the fiber motion.

    The curve is first checked for singular configurations (:func:`check_regular`). The
    reduced model integrates rho, eta = ln h, the pose and the phases I_GEO, I_DYN (see the
    module docstring); the full model integrates g and gdot with the base prescribed, and
    reports rho = h p, I_GEO from :func:`line_integral_A` and the constraint residual.

    Parameters
    ----------
    system : MixedSystem
        The system (a built-in or a robot; the full model needs one built from bodies and
        wheels).
    gait : Gait
        Its base dimension must match the system's.
    cycles : int
        Number of periods, >= 1 (converted with ``int``).
    rho0 : float or (n_p,) array_like
        Initial (scaled) momentum; default 0.
    full_model : bool
        Integrate the unreduced Lagrange-d'Alembert model instead of (9)-(10).
    start : (3,) array_like
        Initial pose (x, y, theta) (m, m, rad); the displacement is measured relative to it.
    samples_per_cycle : int
        Output samples per period.
    rtol, atol : float, optional
        Integrator tolerances (CVODES); default RTOL/ATOL, or FULL_RTOL/FULL_ATOL for the
        full model. With neither given, the full model retries with FULL_FALLBACK_TOL, in
        order, when the integrator fails.
    family_tol : FamilyTolerances
        The tolerances that decide the motion's family (:func:`classify`).

    Returns
    -------
    Motion
        The motion, sampled at ``cycles * samples_per_cycle + 1`` times from 0 to cycles T.

    Raises
    ------
    InputError
        If ``cycles`` < 1, the gait's base dimension differs from the system's, ``rho0`` is
        not finite, the gait is not defined (NaN or infinite) at a sample of its first period
        (:func:`check_regular`), or the full model is asked of a system without one.
    SingularConfigurationError
        If the gait reaches a singular configuration.
    IntegrationError
        If the integrator fails or produces non-finite values.
    """
    cycles = int(cycles)
    if cycles < 1:
        raise InputError(f"cycles must be >= 1, got {cycles}")
    if gait.m != system.m:
        raise InputError(f"gait {gait.name!r} has {gait.m} base variables, system {system.name} has {system.m}")
    red = system.reduced
    rho0 = np.broadcast_to(np.asarray(rho0, dtype=float), (red.n_p,)).copy() if red.n_p else np.zeros(0)
    if not np.all(np.isfinite(rho0)):
        raise InputError("rho0 must be finite")
    start = np.asarray(start, dtype=float)
    T_end = cycles * gait.period
    check_regular(system, gait, T_end)
    n_out = cycles * samples_per_cycle + 1
    t_grid = np.linspace(0.0, T_end, n_out)
    if full_model:
        if not system.has_full_model:
            raise InputError(f"system {system.name} has no full model (it was not built from bodies and wheels)")
        if rtol is not None or atol is not None:
            return _evaluate_full(system, gait, cycles, rho0, start, t_grid, rtol or FULL_RTOL, atol or FULL_ATOL,
                                  family_tol)
        for k, tol in enumerate((FULL_RTOL, *FULL_FALLBACK_TOL)):
            try:
                return _evaluate_full(system, gait, cycles, rho0, start, t_grid, tol, tol, family_tol)
            except IntegrationError:
                if k == len(FULL_FALLBACK_TOL):
                    raise
    return _evaluate_reduced(system, gait, cycles, rho0, start, t_grid, rtol or RTOL, atol or ATOL, family_tol)


# Integrators cached per (gait, system), both weakly, then by model, grid and tolerances:
# building one costs ~1 ms, a third of integrating a cycle, and gaits get re-evaluated.
_INTEGRATORS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _integrate(system, gait, model, make_dae, x0, t_grid, rtol, atol):
    """Integrate the ODE ``make_dae()`` -> (t, x, ode) with CVODES; states on t_grid (n, nx)."""
    per_system = _INTEGRATORS.setdefault(gait, weakref.WeakKeyDictionary()).setdefault(system, {})
    key = (model, float(t_grid[0]), float(t_grid[-1]), len(t_grid), rtol, atol)
    name = f"{model}_{system.name}"
    try:
        if key not in per_system:
            t, x, ode = make_dae()
            # Adams-Moulton: the equations are not stiff; it takes ~6x fewer steps than BDF here
            opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 200000, "linear_multistep_method": "adams"}
            per_system[key] = ca.integrator(name, "cvodes", {"t": t, "x": x, "ode": ode}, float(t_grid[0]),
                                            [float(v) for v in t_grid[1:]], opts)
        with watch():  # Ctrl-C inside CVODES ends the command, without CVODES's error lines
            xf = np.array(per_system[key](x0=ca.DM(x0))["xf"].full()).T
    except RuntimeError as exc:
        reraise(exc)  # an interrupt inside CVODES is an interrupt, not a failed integration
        raise IntegrationError(f"{name}: the integrator failed: {str(exc).splitlines()[-1]}") from None
    X = np.vstack([np.asarray(x0, dtype=float)[None, :], xf])
    if not np.all(np.isfinite(X)):
        bad = int(np.argmax(~np.all(np.isfinite(X), axis=1)))
        raise IntegrationError(f"{name}: non-finite state at t = {t_grid[bad]:.6g} s")
    return X


def _reduced_dae(system, gait):
    """Return the reduced equations along the gait: (t, state, ode).

    The state is (rho, eta = ln h, pose, I_GEO, I_DYN).
    """
    red = system.reduced
    t = ca.SX.sym("t")
    r, rd, _ = gait.function(t)
    rho, eta = ca.SX.sym("rho", red.n_p), ca.SX.sym("eta")
    pose, Ig, Id = ca.SX.sym("pose", 3), ca.SX.sym("I_geo", 3), ca.SX.sym("I_dyn", 3)
    rho_dot, eta_dot, xi, xi_geo, xi_dyn = red.path_rhs(r, rd, rho, eta)
    ode = ca.vertcat(rho_dot, eta_dot, *lie.body_to_world_rate(pose[2], xi, ca), xi_geo, xi_dyn)
    return t, ca.vertcat(rho, eta, pose, Ig, Id), ode


def _full_dae(system, gait):
    """Return the full model with the base prescribed by the gait: (t, state, ode).

    The state is (g, gdot, integral of xi).
    """
    fm = system.full_model
    t = ca.SX.sym("t")
    r, rd, rdd = gait.function(t)
    g, gd, S = ca.SX.sym("g", 3), ca.SX.sym("gdot", 3), ca.SX.sym("int_xi", 3)
    gdd, _ = fm.fiber_acceleration(ca.vertcat(g, r), ca.vertcat(gd, rd), rdd)
    xi = ca.vertcat(*lie.world_to_body_rate(g[2], gd, ca))
    return t, ca.vertcat(g, gd, S), ca.vertcat(gd, gdd, xi)


def _geometric_phase_dae(system, gait):
    t = ca.SX.sym("t")
    r, rd, _ = gait.function(t)
    Ig = ca.SX.sym("I_geo", 3)
    return t, Ig, -system.reduced.A(r) @ rd


def _evaluate_reduced(system, gait, cycles, rho0, start, t_grid, rtol, atol, family_tol):
    red = system.reduced
    n_p = red.n_p
    r0 = gait.r([0.0])[0]
    eta0 = math.log(initial_integrating_factor(system, r0))
    x0 = np.concatenate([rho0, [eta0], start, np.zeros(6)])
    X = _integrate(system, gait, "reduced", lambda: _reduced_dae(system, gait), x0, t_grid, rtol, atol)
    R, RD, _ = gait.sample(t_grid)
    rho_t = X[:, :n_p]
    eta_t = X[:, n_p]
    p_t = rho_t * np.exp(-eta_t)[:, None] if red.scaled else rho_t
    n = len(t_grid)
    xi_t = np.array(red.mapped("path_xi", n)(R.T, RD.T, rho_t.T, eta_t[None, :]).full()).T
    pose_t = X[:, n_p + 1:n_p + 4]
    I_geo_t, I_dyn_t = X[:, n_p + 4:n_p + 7], X[:, n_p + 7:n_p + 10]
    return _motion(system, gait, "reduced", cycles, t_grid, R, RD, rho_t, p_t, xi_t, pose_t, I_geo_t,
                   I_dyn_t, start, family_tol, 0.0, rtol)


def _evaluate_full(system, gait, cycles, rho0, start, t_grid, rtol, atol, family_tol):
    fm = system.full_model
    red = system.reduced
    r0, rd0 = gait.r([0.0])[0], gait.rdot([0.0])[0]
    p0 = rho0 / initial_integrating_factor(system, r0)
    gd0 = np.array(fm.initial_fiber_velocity(np.concatenate([start, r0]), rd0, p0).full()).ravel()
    x0 = np.concatenate([start, gd0, np.zeros(3)])
    X = _integrate(system, gait, "full", lambda: _full_dae(system, gait), x0, t_grid, rtol, atol)
    n = len(t_grid)
    R, RD, _ = gait.sample(t_grid)
    Q = np.hstack([X[:, :3], R])
    QD = np.hstack([X[:, 3:6], RD])
    p_t = np.array(fm.momentum.map(n)(Q.T, QD.T).full()).T.reshape(n, red.n_p)
    h_t = integrating_factor(system, R) if red.scaled else np.ones(n)  # (the one h, as at the start)
    rho_t = p_t * h_t[:, None]
    c, s = np.cos(X[:, 2]), np.sin(X[:, 2])
    xi_t = np.column_stack([c * X[:, 3] + s * X[:, 4], -s * X[:, 3] + c * X[:, 4], X[:, 5]])
    # I_GEO depends only on the base curve; I_DYN is what the full motion adds to it
    I_geo_t = line_integral_A(system, gait, t_grid)
    I_dyn_t = X[:, 6:9] - I_geo_t
    resid = np.array(fm.constraint_residual.map(n)(Q.T, QD.T).full())
    cres = float(np.max(np.abs(resid))) if resid.size else 0.0
    return _motion(system, gait, "full", cycles, t_grid, R, RD, rho_t, p_t, xi_t, X[:, :3], I_geo_t, I_dyn_t,
                   start, family_tol, cres, rtol)


def line_integral_A(system, gait, t_grid, rtol: float = RTOL, atol: float = ATOL) -> np.ndarray:
    """Return I_GEO(t) = integral of -A(r) rdot dt along the gait, on ``t_grid`` (n, 3).

    Integrated with CVODES from 0 at ``t_grid[0]``; it depends only on the base curve.

    Parameters
    ----------
    system : MixedSystem
        The system, whose reduction gives A.
    gait : Gait
        The base curve.
    t_grid : (n,) array_like
        Increasing times (s).
    rtol, atol : float
        Integrator tolerances (relative, absolute).

    Returns
    -------
    (n, 3) ndarray
        I_GEO at the times (body coordinates) (m, m, rad).

    Raises
    ------
    IntegrationError
        If the integrator fails or produces non-finite values.
    """
    return _integrate(system, gait, "geometric_phase", lambda: _geometric_phase_dae(system, gait), np.zeros(3),
                      np.asarray(t_grid, dtype=float), rtol, atol)


def _motion(system, gait, model, cycles, t, R, RD, rho_t, p_t, xi_t, pose_t, I_geo_t, I_dyn_t, start,
            family_tol, cres, tol) -> Motion:
    disp = lie.relative(start, pose_t[-1])
    rho_max = float(np.max(np.abs(rho_t))) if rho_t.size else 0.0
    fam = classify(rho_max, I_geo_t[-1], I_dyn_t[-1], family_tol)
    return Motion(
        system=system.name, gait=gait.name, model=model, cycles=cycles, period=gait.period, t=t, r=R, rdot=RD,
        rho=rho_t, p=p_t, xi=xi_t, pose=pose_t, I_geo_t=I_geo_t, I_dyn_t=I_dyn_t,
        displacement=Displacement(*map(float, disp)), rho_max_abs=rho_max, family=fam, family_tol=family_tol,
        constraint_residual=cres, tolerance=float(tol),
    )
