"""Joint torques from the reduced model: the base equations with the multipliers eliminated.

In body coordinates the Lagrangian is l(xi, r, rdot) = 1/2 xi^T I xi + xi^T IA rdot +
1/2 rdot^T m~ rdot (eq. (1)) and the constraints are omega_xi xi + omega_r rdot = 0
(eq. (2)). The Lagrange-d'Alembert-Poincaré equations are

    d/dt mu - ad*_xi mu = omega_xi^T lambda,                 mu = I xi + IA rdot,
    d/dt (dl/drdot) - dl/dr = tau + omega_r^T lambda.

Along a motion given by (r, rdot, rddot) and the momentum p, the reconstruction gives xi and
the momentum equation pdot, so d/dt mu follows by the chain rule; the fiber equation then
gives the multipliers (omega_xi has full row rank k away from singular configurations) and
the base equation the torque each base joint needs. Everything is derived symbolically from
the blocks the reduction uses, for any robot. The full model's KKT solve
(:attr:`snakeplan.mechanics.FullModel.joint_torques`) is the independent check
(tests/test_torques.py: agreement to round-off, and work equal to the change of kinetic
energy over any interval).
"""

from __future__ import annotations

import casadi as ca

from .reduction import _ad_star


def joint_torques(system) -> ca.Function:
    """Return the joint torques and constraint multipliers along a motion, as a CasADi function.

    Parameters
    ----------
    system : MixedSystem
        Any system (built once per system and cached on it).

    Returns
    -------
    casadi.Function
        ``(r (m,) rad, rdot (m,) rad/s, rddot (m,) rad/s^2, p (n_p,)) -> (tau (m,), lambda
        (k,))``: the torque (N m, or N for a prismatic base variable) each base joint applies,
        and the body-frame constraint multipliers (N, N m), with p the unscaled momentum
        (rho = h(r) p).
    """
    cached = system.__dict__.get("_joint_torques")
    if cached is not None:
        return cached
    red = system.reduced
    r, m, k, n_p = system.r, system.m, system.k, red.n_p
    b = system.blocks
    I, IA, mt, w_xi, w_r = b["I"], b["IA"], b["m_tilde"], b["omega_xi"], b["omega_r"]
    rd, rdd, p = ca.SX.sym("rdot", m), ca.SX.sym("rddot", m), ca.SX.sym("p", n_p)
    xi = red.reconstruction(r, rd, p)
    pdot = red.pdot(r, rd, p)

    def ddt(e):
        # the time derivative along the motion: r' = rdot, rdot' = rddot, p' = pdot
        return ca.jacobian(e, r) @ rd + ca.jacobian(e, rd) @ rdd + ca.jacobian(e, p) @ pdot

    mu = I @ xi + IA @ rd
    fiber_force = ddt(mu) - _ad_star(xi, mu)  # = omega_xi^T lambda
    lam = ca.solve(w_xi @ w_xi.T, w_xi @ fiber_force) if k else ca.SX.zeros(0, 1)
    xi_s, rd_s = ca.SX.sym("xi", 3), ca.SX.sym("rd", m)
    lag = 0.5 * xi_s.T @ I @ xi_s + xi_s.T @ IA @ rd_s + 0.5 * rd_s.T @ mt @ rd_s
    dl_dr = ca.substitute(ca.gradient(lag, r), ca.vertcat(xi_s, rd_s), ca.vertcat(xi, rd))
    tau = ddt(IA.T @ xi + mt @ rd) - dl_dr
    if k:
        tau = tau - w_r.T @ lam
    fn = ca.Function("joint_torques", [r, rd, rdd, p], [tau, lam], ["r", "rdot", "rddot", "p"], ["tau", "lambda"])
    system.__dict__["_joint_torques"] = fn
    return fn


def kinetic_energy(system) -> ca.Function:
    """Return the kinetic energy of the robot as a function of the base motion and p.

    Parameters
    ----------
    system : MixedSystem
        Any system.

    Returns
    -------
    casadi.Function
        ``(r (m,), rdot (m,), p (n_p,)) -> T`` (J): l(xi, r, rdot) at the reconstructed xi.
    """
    red = system.reduced
    r, m, n_p = system.r, system.m, red.n_p
    b = system.blocks
    rd, p = ca.SX.sym("rdot", m), ca.SX.sym("p", n_p)
    xi = red.reconstruction(r, rd, p)
    energy = 0.5 * xi.T @ b["I"] @ xi + xi.T @ b["IA"] @ rd + 0.5 * rd.T @ b["m_tilde"] @ rd
    return ca.Function("kinetic_energy", [r, rd, p], [energy], ["r", "rdot", "p"], ["T"])
