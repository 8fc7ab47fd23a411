"""The joint torques, power and work a file stores, against the re-simulated full model.

A file written by snakeplan stores, on its sample grid, the torque each base joint applies
(``samples.tau_<base variable>``, N m), the total mechanical power (``samples.power``, W)
and, at the top level, the positive mechanical work over the stored motion (``work``, J,
summed over the joints). This module recomputes them: the torques from the full unreduced
model's base equations (:attr:`snakeplan.mechanics.FullModel.joint_torques`, its KKT solve)
at the re-simulated full state and the stored curve's rddot; without a full model (or when
its integration failed), from the reduced model's (:func:`snakeplan.mechanics.joint_torques`)
at the re-simulated momentum. A file written before these keys existed stores none and is
not checked for them.

:func:`check_energy_limits` holds ``limits.torque``, ``limits.power`` and ``limits.work`` on
the dense grid of the whole motion (DENSE_PER_INTERVAL points per knot interval), with the
torques of the re-simulated full model, and recomputes the effort of an ``effort_kind``
``"torque"`` or ``"work"`` objective from them (:mod:`snakeplan.verification.checks` compares
it with the stored objective). The NLP holds the limits at a finite set of times of its own
collocated motion, so the re-simulated motion may exceed them by its resolution: the
tolerance ``energy_limits`` is relative to max(1, |bound|).
"""

from __future__ import annotations

import numpy as np

from ..mechanics.torques import joint_torques
from ..schema.values import box_bounds
from .curve import DENSE_PER_INTERVAL, dense_times, worst


def stores_torques(data, base_names) -> bool:
    """Tell whether the file stores joint torques (one ``tau_<name>`` series per base variable).

    Parameters
    ----------
    data : dict
        The parsed file.
    base_names : sequence of str
        The system's base variables.

    Returns
    -------
    bool
    """
    return all(f"tau_{n}" in data["samples"] for n in base_names)


def check_torques(rep, data, system, sim, curve, tol) -> None:
    """Add the ``torques``, ``power`` and ``work`` checks to the report.

    Parameters
    ----------
    rep : VerificationReport
        The report the checks are added to.
    data : dict
        The parsed file (``samples`` with ``t``, the ``tau_<name>`` series and ``power``;
        ``work``).
    system : MixedSystem
        The system the file names.
    sim : Resimulation
        The re-simulation of the stored curve (reduced, and full where there is one).
    curve : Curve
        The stored base curve.
    tol : VerifyTolerances
        ``torques`` (relative to max(1, max |tau|)) and ``work`` (relative to max(1, work)).
    """
    smp = data["samples"]
    names = system.base_names
    st = np.asarray(smp["t"], dtype=float)
    stored = np.column_stack([np.asarray(smp[f"tau_{n}"], dtype=float) for n in names])
    tau, RD, source = torques_at(system, sim, curve, st)
    scale = max(1.0, float(np.max(np.abs(tau))))
    rep.add("torques", float(np.max(np.abs(stored - tau))) / scale, tol.torques,
            detail=f"stored tau vs {source}, relative to max(1, max |tau|) = {scale:.3g} N m")
    power = np.sum(tau * RD, axis=1)
    stored_power = np.asarray(smp["power"], dtype=float)
    rep.add("power", float(np.max(np.abs(stored_power - power))) / max(1.0, float(np.max(np.abs(power)))),
            tol.torques, detail="stored power vs the recomputed torques times the curve's rdot (relative)")
    work = float(np.sum(np.trapezoid(np.maximum(tau * RD, 0.0), st, axis=0)))
    rep.add("work", abs(float(data["work"]) - work) / max(1.0, work), tol.work,
            detail=f"stored positive work vs {work:.6g} J from the recomputed torques (relative)")


def torques_at(system, sim, curve, t):
    """Return the joint torques of the re-simulated motion at times ``t``.

    Parameters
    ----------
    system : MixedSystem
        The system the file names.
    sim : Resimulation
        The re-simulation of the stored curve.
    curve : Curve
        The stored base curve.
    t : (n,) ndarray
        Times within the motion (s).

    Returns
    -------
    tau : (n, m) ndarray
        The torques (N m): the full model's base equations at its re-simulated state, or
        without a full model (or when its integration failed) the reduced model's at the
        re-simulated momentum.
    rdot : (n, m) ndarray
        The curve's rates there (rad/s).
    source : str
        Which model gave them, in words.
    """
    R, RD, RDD = curve.sample(t)
    n = t.size
    if sim.full is not None and sim.full.success:
        G = sim.full.sol(t)  # (x, y, theta, xdot, ydot, thetadot) of the full model
        q, qd = np.vstack([G[:3], R.T]), np.vstack([G[3:6], RD.T])
        tau = np.array(system.full_model.joint_torques.map(n)(q, qd, RDD.T)[0].full()).T.reshape(n, -1)
        return tau, RD, "the re-simulated full model's base equations"
    Y = sim.at(t)
    n_p = sim.n_p
    p = Y[:n_p] * np.exp(-Y[n_p]) if n_p else np.zeros((0, n))
    tau = np.array(joint_torques(system).map(n)(R.T, RD.T, RDD.T, p)[0].full()).T.reshape(n, -1)
    return tau, RD, "the reduced model at the re-simulated momentum"


def check_energy_limits(rep, data, system, sim, curve, n_int, tol):
    """Add the ``torque limit``, ``power limit`` and ``work budget`` checks the problem asks for.

    On the dense grid of the whole motion (C N DENSE_PER_INTERVAL + 1 points), with
    :func:`torques_at`. Also returns the effort of an ``effort_kind`` ``"torque"`` or
    ``"work"`` objective recomputed there, for the objective check.

    Parameters
    ----------
    rep : VerificationReport
        The report the checks are added to.
    data : dict
        The parsed file.
    system : MixedSystem
        The system the file names.
    sim : Resimulation
        The re-simulation of the stored curve.
    curve : Curve
        The stored base curve.
    n_int : int
        Knots of the stored curve in one period.
    tol : VerifyTolerances
        ``energy_limits``: the excess allowed over a torque or power bound or the work
        budget, relative to max(1, |bound|).

    Returns
    -------
    (float, float) or None
        The effort and the width of the band above it that the NLP's value may take:
        ``"torque"``: (1/T) integral |tau|^2 dt over one cycle, averaged over the cycles
        ((N m)^2), and 0; ``"work"``: the exact positive work per cycle (J) and the smoothing
        bound m T eps / 2 (the NLP integrates the smoothed work); None for the acceleration
        effort (or when nothing is asked).
    """
    prob = data["problem"]
    lim, obj = prob["limits"], prob["objective"]
    kind = obj.get("effort_kind", "accel")
    box, power, budget = lim.get("torque"), lim.get("power"), lim.get("work")
    if box is None and power is None and budget is None and kind == "accel":
        return None
    m = system.m
    C, T = int(data["cycles"]), curve.period
    eps = float(obj.get("work_smoothing", 0.01))
    lo_hi = None if box is None else box_bounds(box, m, "problem.limits.torque")
    torque_excess = power_excess = 0.0
    work = squared = 0.0
    last = None  # the previous chunk's last point: the trapezoid joins the chunks
    for t in dense_times(C * T, C * n_int * DENSE_PER_INTERVAL + 1):
        tau, RD, _ = torques_at(system, sim, curve, t)
        pw = tau * RD
        if lo_hi is not None:
            torque_excess = worst(torque_excess, float(np.max(tau - lo_hi[1])), float(np.max(lo_hi[0] - tau)))
        if power is not None:
            power_excess = worst(power_excess, float(np.max(np.abs(np.sum(pw, axis=1)))) - float(power))
        f = np.column_stack([np.sum(np.maximum(pw, 0.0), axis=1), np.sum(tau * tau, axis=1)])
        if last is not None:
            t, f = np.concatenate([[last[0]], t]), np.vstack([last[1], f])
        integral = np.trapezoid(f, t, axis=0)
        work, squared = work + integral[0], squared + integral[1]
        last = (t[-1], f[-1])
    if lo_hi is not None:
        scale = max(1.0, float(np.max(np.abs(np.concatenate(lo_hi)))))
        rep.add("torque limit", torque_excess / scale, tol.energy_limits,
                detail=f"largest excess of the joint torques over limits.torque on the dense re-simulation "
                       f"({torque_excess:.3g} N m), relative to max(1, |bound|)")
    if power is not None:
        rep.add("power limit", max(power_excess, 0.0) / max(1.0, float(power)), tol.energy_limits,
                detail=f"largest |power| on the dense re-simulation {power_excess + float(power):.6g} W, "
                       f"limit {float(power):g} W (excess relative to max(1, limit))")
    if budget is not None:
        per_cycle = work / C
        rep.add("work budget", max(per_cycle - float(budget), 0.0) / max(1.0, float(budget)), tol.energy_limits,
                detail=f"positive work per cycle {per_cycle:.6g} J on the dense re-simulation, budget "
                       f"{float(budget):g} J")
    if kind == "torque":
        return squared / (C * T), 0.0
    if kind == "work":
        # the NLP's smoothed work lies within [exact, exact + m T eps / 2] (ocp.energy), up to
        # quadrature: the smoothed kinks are eps wide in power, finer than any grid resolves
        return work / C, m * T * eps / 2
    return None
