"""Evaluate a gait: integrate the reduced equations (or the full model) along a base curve.

:func:`evaluate` drives the base along a :class:`~snakeplan.gaits.Gait` for a number of
cycles and returns a :class:`Motion`: the fiber motion, the scaled momentum, the geometric
and dynamic phases, the net displacement and the measured gait family.

The reduced integration carries eta = ln h along the path (d eta/dt = -sigma_p_rdot rdot)
instead of re-evaluating h(r) by quadrature at every step: the same ODE (9)-(10), exact up
to the integrator's tolerance and about 15x cheaper per step.
"""

from __future__ import annotations

import functools
import math
import weakref

import casadi as ca
import numpy as np

from .. import lie
from ..analysis import initial_integrating_factor, integrating_factor
from ..errors import InputError, IntegrationError
from ..interrupts import reraise, watch
from ..mechanics.torques import joint_torques
from .motion import DEFAULT_FAMILY_TOL, Displacement, FamilyTolerances, Motion, classify
from .regularity import check_regular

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
    R, RD, RDD = gait.sample(t_grid)
    rho_t = X[:, :n_p]
    eta_t = X[:, n_p]
    p_t = rho_t * np.exp(-eta_t)[:, None] if red.scaled else rho_t
    n = len(t_grid)
    xi_t = np.array(red.mapped("path_xi", n)(R.T, RD.T, rho_t.T, eta_t[None, :]).full()).T
    pose_t = X[:, n_p + 1:n_p + 4]
    I_geo_t, I_dyn_t = X[:, n_p + 4:n_p + 7], X[:, n_p + 7:n_p + 10]
    return _motion(system, gait, "reduced", cycles, t_grid, R, RD, RDD, rho_t, p_t, xi_t, pose_t, I_geo_t,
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
    R, RD, RDD = gait.sample(t_grid)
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
    return _motion(system, gait, "full", cycles, t_grid, R, RD, RDD, rho_t, p_t, xi_t, X[:, :3], I_geo_t, I_dyn_t,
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


def _motion(system, gait, model, cycles, t, R, RD, RDD, rho_t, p_t, xi_t, pose_t, I_geo_t, I_dyn_t, start,
            family_tol, cres, tol) -> Motion:
    disp = lie.relative(start, pose_t[-1])
    rho_max = float(np.max(np.abs(rho_t))) if rho_t.size else 0.0
    fam = classify(rho_max, I_geo_t[-1], I_dyn_t[-1], family_tol)
    return Motion(
        system=system.name, gait=gait.name, model=model, cycles=cycles, period=gait.period, t=t, r=R, rdot=RD,
        rho=rho_t, p=p_t, xi=xi_t, pose=pose_t, I_geo_t=I_geo_t, I_dyn_t=I_dyn_t,
        displacement=Displacement(*map(float, disp)), rho_max_abs=rho_max, family=fam, family_tol=family_tol,
        constraint_residual=cres, tolerance=float(tol), torques=functools.partial(_torques, system, R, RD, RDD, p_t),
    )


def _torques(system, R, RD, RDD, p_t) -> np.ndarray:
    """Return the joint torques (n, m) at the samples (N m), from the reduced model."""
    n = R.shape[0]
    fn = joint_torques(system).map(n)
    return np.array(fn(R.T, RD.T, RDD.T, np.asarray(p_t, dtype=float).reshape(n, -1).T)[0].full()).T.reshape(n, system.m)
