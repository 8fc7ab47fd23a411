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
"""

from __future__ import annotations

import numpy as np

from ..mechanics.torques import joint_torques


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
    R, RD, RDD = curve.sample(st)
    stored = np.column_stack([np.asarray(smp[f"tau_{n}"], dtype=float) for n in names])
    n = st.size
    if sim.full is not None and sim.full.success:
        G = sim.full.sol(st)  # (x, y, theta, xdot, ydot, thetadot) of the full model
        q, qd = np.vstack([G[:3], R.T]), np.vstack([G[3:6], RD.T])
        tau = np.array(system.full_model.joint_torques.map(n)(q, qd, RDD.T)[0].full()).T.reshape(n, -1)
        source = "the re-simulated full model's base equations"
    else:
        Y = sim.at(st)
        n_p = sim.n_p
        p = Y[:n_p] * np.exp(-Y[n_p]) if n_p else np.zeros((0, n))
        tau = np.array(joint_torques(system).map(n)(R.T, RD.T, RDD.T, p)[0].full()).T.reshape(n, -1)
        source = "the reduced model at the re-simulated momentum"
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
