"""The unreduced Lagrange-d'Alembert model in coordinates q = (x, y, theta, r).

This model never uses the group structure: the Lagrangian is the kinetic energy of the
bodies written in world coordinates, the constraints are the wheels' no-side-slip
conditions in world coordinates, and the equations of motion are

    M(q) qddot + b(q, qdot) = omega(q)^T lambda + (0, tau),    omega(q) qdot = 0,

with b = d/dt(dL/dqdot) - dL/dq - M qddot. With the base r(t) prescribed, the fiber
accelerations and the multipliers solve the linear system

    [ M_gg   -omega_g^T ] [gddot ]   [ -(M_gr rddot + b_g)              ]
    [ omega_g     0     ] [lambda] = [ -(omega_r rddot + d(omega)/dt qdot) ].

It is the independent reference against which the reduction is checked.
"""

from __future__ import annotations

import casadi as ca


def null_basis(rows):
    """Return a basis of the null space of k constraint rows on SE(2).

    k = 2 gives the cross product of the two rows, in that order (DESIGN §3); k = 0 the
    identity; k = 3 an empty basis. The case k = 1 is :func:`null_basis_1`: the cross products
    of the row with the two coordinate axes least aligned with it at the evaluation point
    chosen by the caller.

    Parameters
    ----------
    rows : (k, 3) casadi.SX
        The constraint rows (e.g. omega_xi), k in {0, 2, 3}.

    Returns
    -------
    (3, 3 - k) casadi.SX
        The basis vectors as columns (unnormalised).

    Raises
    ------
    ValueError
        For k = 1, which needs explicit axes (:func:`null_basis_1`).
    """
    k = rows.shape[0]
    if k == 0:
        return ca.SX.eye(3)
    if k == 3:
        return ca.SX.zeros(3, 0)
    if k == 2:
        return ca.cross(rows[0, :].T, rows[1, :].T)
    raise ValueError("k = 1 needs explicit axes; use null_basis_1(row, axes)")


def null_basis_1(row, axes):
    """Return the null-space basis of one constraint row: e_a x w for the two given axes.

    With w = row^T, each column is the cross product of the coordinate axis e_a with w, so it
    is orthogonal to the row; with the two axes least aligned with the row (as the callers
    choose them) the two columns are independent.

    Parameters
    ----------
    row : (1, 3) casadi.SX
        The constraint row.
    axes : pair of int
        Indices (0, 1 or 2) of the two coordinate axes e_a.

    Returns
    -------
    (3, 2) casadi.SX
        The columns e_a x w, in the order of ``axes``.
    """
    w = row.T
    cols = []
    for a in axes:
        e = ca.SX.zeros(3, 1)
        e[a] = 1.0
        cols.append(ca.cross(e, w))
    return ca.horzcat(*cols)


class FullModel:
    """Lagrange-d'Alembert equations of a planar robot in coordinates.

    The equations of the module docstring, built from a Lagrangian and constraint rows in
    coordinates q = (x, y, theta, r): x, y (m) and theta (rad) are the pose in the world frame,
    r the base. :meth:`from_robot` builds them from a
    :class:`~snakeplan.mechanics.planar.PlanarRobot`.

    Parameters
    ----------
    q : (n, 1) casadi.SX
        Symbolic coordinates (x, y, theta, r), n = 3 + m.
    qd : (n, 1) casadi.SX
        Symbolic velocities qdot (m/s, m/s, rad/s, rdot).
    L : casadi.SX
        The Lagrangian (kinetic energy, J), a scalar expression in ``q`` and ``qd``.
    omega : (k, n) casadi.SX
        The constraint rows omega(q) in ``q``: omega(q) qdot = 0.
    m : int
        Dimension of the base.
    null_axes : pair of int, optional
        For k = 1: the two coordinate axes of :func:`null_basis_1` that span the allowed
        directions of the momentum; unused otherwise.

    Attributes
    ----------
    n : int
        Number of coordinates, 3 + m.
    m : int
        Dimension of the base.
    k : int
        Number of constraints (wheels).
    mass_matrix : casadi.Function
        q -> M(q), (n, n).
    constraint : casadi.Function
        q -> omega(q), (k, n).
    fiber_acceleration : casadi.Function
        (q, qdot, rddot) -> (gddot (3,), lambda (k,)): the fiber accelerations (world frame)
        and the multipliers with the base acceleration rddot prescribed.
    joint_torques : casadi.Function
        (q, qdot, rddot) -> (tau (m,), lambda (k,)): the torques (N m) the base joints need
        for that rddot, from the base rows of the equations of motion.
    lagrangian : casadi.Function
        (q, qdot) -> kinetic energy (J).
    momentum : casadi.Function
        (q, qdot) -> p (3 - k,): the momentum along the allowed directions, in body axes so
        that it is the same number as the reduced p at any heading.
    initial_fiber_velocity : casadi.Function
        (q, rdot, p) -> gdot (3,): the world-frame fiber velocity that satisfies the
        constraints and has momentum p (both are affine in gdot).
    constraint_residual : casadi.Function
        (q, qdot) -> omega(q) qdot (k,).
    """

    def __init__(self, q, qd, L, omega, m: int, null_axes=None):
        self.n = 3 + m
        self.m = m
        self.k = int(omega.shape[0])
        rdd = ca.SX.sym("rddot", m)
        M = ca.hessian(L, qd)[0]
        # b = (d/dq (M qd)) qd - dL/dq : everything in d/dt(dL/dqdot) - dL/dq except M qddot
        b = ca.jacobian(M @ qd, q) @ qd - ca.gradient(L, q)
        omega_dot_qd = ca.jacobian(omega @ qd, q) @ qd
        Mgg, Mgr = M[:3, :3], M[:3, 3:]
        wg, wr = omega[:, :3], omega[:, 3:]
        k = self.k
        KKT = ca.vertcat(ca.horzcat(Mgg, -wg.T), ca.horzcat(wg, ca.SX.zeros(k, k)))
        rhs = ca.vertcat(-(Mgr @ rdd + b[:3]), -(wr @ rdd + omega_dot_qd))
        sol = ca.solve(KKT, rhs)
        self.lagrangian = ca.Function("L", [q, qd], [L], ["q", "qdot"], ["L"])
        self.mass_matrix = ca.Function("M", [q], [M], ["q"], ["M"])
        self.constraint = ca.Function("omega", [q], [omega], ["q"], ["omega"])
        self.fiber_acceleration = ca.Function(
            "fiber_acceleration", [q, qd, rdd], [sol[:3], sol[3:]],
            ["q", "qdot", "rddot"], ["gddot", "lambda"],
        )
        # the torques the base rows need to follow the prescribed rddot: the independent
        # reference for snakeplan.mechanics.torques (the constraint forces do no work)
        tau = (M[3:, :] @ ca.vertcat(sol[:3], rdd) + b[3:] - wr.T @ sol[3:])
        self.joint_torques = ca.Function("joint_torques", [q, qd, rdd], [tau, sol[3:]],
                                         ["q", "qdot", "rddot"], ["tau", "lambda"])
        # Momentum along the allowed directions, in body axes so that it is the same number
        # as the reduced p at any heading: with T(theta) = diag(R(theta)^T, 1), the body
        # constraint rows are omega_g T^T and the body covector is T dL/dgdot.
        th = q[2]
        T = ca.SX.eye(3)
        T[0, 0], T[0, 1], T[1, 0], T[1, 1] = ca.cos(th), ca.sin(th), -ca.sin(th), ca.cos(th)
        wb = wg @ T.T
        Om = null_basis_1(wb, null_axes) if k == 1 else null_basis(wb)
        mom = Om.T @ (T @ ca.gradient(L, qd)[:3])
        self.momentum = ca.Function("p", [q, qd], [mom], ["q", "qdot"], ["p"])
        # initial fiber velocity from (r, rdot, p): constraints + momentum definition,
        # both affine in gdot
        gd = qd[:3]
        eqs = ca.vertcat(omega @ qd, mom)
        p_sym = ca.SX.sym("p", 3 - k)
        target = ca.vertcat(ca.SX.zeros(k, 1), p_sym)
        E = ca.jacobian(eqs, gd)
        e0 = ca.substitute(eqs, gd, ca.SX.zeros(3, 1))
        gd0 = ca.solve(E, target - e0)
        self.initial_fiber_velocity = ca.Function(
            "initial_fiber_velocity", [q, qd[3:], p_sym], [gd0], ["q", "rdot", "p"], ["gdot"]
        )
        self.constraint_residual = ca.Function("constraint_residual", [q, qd], [omega @ qd], ["q", "qdot"], ["res"])

    @classmethod
    def from_robot(cls, robot):
        """Build the model of a :class:`~snakeplan.mechanics.planar.PlanarRobot`.

        The Lagrangian is the bodies' kinetic energy in world coordinates (mass times the squared
        speed of the reference point plus inertia times the squared angular rate, halved); each
        wheel contributes the row normal^T d(contact)/dq, the normal being the rolling direction
        turned by 90 degrees. With one wheel the allowed directions use the two coordinate axes
        least aligned with the row at q = 0.

        Parameters
        ----------
        robot : PlanarRobot
            The robot, with m base variables.

        Returns
        -------
        FullModel
            The unreduced model in coordinates q = (x, y, theta, r).

        Raises
        ------
        InputError
            When a geometry expression of the robot cannot be evaluated.
        """
        m = robot.m
        q = ca.SX.sym("q", 3 + m)
        qd = ca.SX.sym("qdot", 3 + m)
        geo = robot.world_geometry(q)
        L = ca.SX(0.0)
        for mass, inertia, pos, ang in geo["bodies"]:
            v = ca.jacobian(pos, q) @ qd
            w = ca.jacobian(ang, q) @ qd
            L += 0.5 * mass * ca.dot(v, v) + 0.5 * inertia * w**2
        rows = []
        for contact, heading in geo["wheels"]:
            normal = ca.vertcat(-ca.sin(heading), ca.cos(heading))
            rows.append(normal.T @ ca.jacobian(contact, q))
        omega = ca.vertcat(*rows) if rows else ca.SX.zeros(0, 3 + m)
        axes = None
        if len(rows) == 1:
            axes = _least_aligned_axes(omega[:, :3], q)
        return cls(q, qd, L, omega, m, null_axes=axes)


def _least_aligned_axes(row, q):
    """Return the two coordinate axes least aligned with a constraint row at q = 0."""
    f = ca.Function("row", [q], [row])
    w = abs(f(ca.DM.zeros(q.shape[0])).full().ravel())
    order = sorted(range(3), key=lambda i: w[i])
    return tuple(sorted(order[:2]))
