"""The joint torques, power and work of a transcribed motion: their limits and effort terms.

The torque each base joint needs is the reduced model's
(:func:`snakeplan.mechanics.torques.joint_torques`), written on the transcription's symbols
at every collocation point: tau(r, rdot, rddot, p) with the unscaled momentum p = rho exp(-eta)
(eta = ln h is a fiber state; p = 0 for a purely kinematic problem, whose momentum is held
at zero). On them :class:`EnergyRows` writes ``limits.torque`` (a box on every tau_i),
``limits.power`` (|sum_i tau_i rdot_i| at most the bound) and ``limits.work`` (the smoothed
positive work per cycle at most the budget), and the effort terms of
``objective.effort_kind`` ``"torque"`` and ``"work"``.

Positive work is sum_i integral max(tau_i rdot_i, 0) dt, whose integrand has a kink where a
joint's power changes sign. IPOPT needs a C^2 function, so it sees

    max_eps(x) = (x + sqrt(x^2 + eps^2)) / 2,      eps = objective.work_smoothing,

which is smooth and satisfies 0 < max_eps(x) - max(x, 0) <= eps / 2 (the largest gap at
x = 0). The smoothed work per cycle therefore over-estimates the exact one by at most
m T eps / 2 (0.063 J for two joints at T = 2 pi and the default eps = 0.01 W), so a budget
it meets is met by the exact work too, up to the quadrature error. The integrals are
composite Simpson's rule on SAMPLES_PER_INTERVAL times of every interval of every cycle,
divided by the cycles.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..mechanics.torques import joint_torques
from ..polynomials import lagrange_values
from .compiled import LARGE_CFLAGS, compile_functions
from .compiled import enabled as compiled_enabled

#: Times per interval (uniform, both ends included, odd for Simpson's rule) at which
#: limits.torque and limits.power are held and the work and torque efforts integrated. At the
#: collocation points alone the optimizer shapes the power between them: a power bound of
#: 0.3 W on vis-kinodynamic-x (N = 30) was exceeded by 32 % mid-interval, and the positive
#: work integrated there missed the re-simulated one by up to 27 %. The momentum between the
#: nodes is the collocation polynomial's, so the rows are exact in the NLP's own motion.
SAMPLES_PER_INTERVAL = 9


def smoothed_positive(x, eps: float):
    """Return the smooth positive part (x + sqrt(x^2 + eps^2)) / 2.

    Parameters
    ----------
    x : casadi.SX, float or ndarray
        The argument (W).
    eps : float
        The smoothing (W), > 0.

    Returns
    -------
    same type as ``x``
        max_eps(x), within (0, eps / 2] above max(x, 0).
    """
    return 0.5 * (x + (x * x + eps * eps) ** 0.5)


class EnergyRows:
    """The torque, power and work rows and effort terms of a transcription (a base of it).

    A base class of :class:`~snakeplan.ocp.transcription.Transcription`, with no constructor
    of its own: it reads ``self.problem``, the system, the fiber variables ``Z``, the base
    curve (``base``) and the collocation nodes ``tau``, and writes with ``_add``.
    """

    def torque_at(self, r, rd, rdd, z):
        """Return the joint torques at one point of the motion, symbolic.

        Parameters
        ----------
        r, rd, rdd : (m, 1) casadi.SX
            The base configuration, rates and accelerations there (rad, rad/s, rad/s^2).
        z : (nz + nq, 1) casadi.SX
            The fiber states with the phases, in the order of ``state_names``.

        Returns
        -------
        (m, 1) casadi.SX
            tau (N m; N for a prismatic base variable).
        """
        z2 = None if self.kinematic else ca.vertcat(z[self._idx["rho"]], z[self._idx["eta"]])
        return self._torque_of(self._point(r, rd, rdd, z2))

    @staticmethod
    def _point(r, rd, rdd, z2):
        """Return the point vector q = (r, rdot, rddot[, rho, eta]): linear in the decision variables."""
        return ca.vertcat(r, rd, rdd) if z2 is None else ca.vertcat(r, rd, rdd, z2)

    def _torque_of(self, q):
        """Return tau (m, 1) at a point vector q (:meth:`_point`); p = rho exp(-eta), or 0 without rho."""
        m, n_p = self.m, self.red.n_p
        p = ca.SX.zeros(n_p) if q.numel() == 3 * m else q[3 * m] * ca.exp(-q[3 * m + 1])
        return joint_torques(self.system)(q[:m], q[m:2 * m], q[2 * m:3 * m], p)[0]

    def _energy_samples(self):
        """Return (weight, tau, power per joint) at SAMPLES_PER_INTERVAL times of every interval.

        Built on first use, for every interval of every cycle, at uniform times with both ends
        (rddot jumps at the knots). The base curve is exact there; rho and eta are the
        interval's collocation polynomial through its nodes (a purely kinematic problem has
        p = 0). The weights are composite Simpson's over each interval, divided by the
        cycles: sum_k w_k f_k is the integral of f over one cycle (averaged over the cycles).
        """
        if not hasattr(self, "_energy_cache"):
            s = np.linspace(0.0, 1.0, SAMPLES_PER_INTERVAL)
            L = lagrange_values(self.tau, s)  # (SAMPLES_PER_INTERVAL, d + 1)
            simpson = np.ones(SAMPLES_PER_INTERVAL)
            simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
            simpson *= self.h / (3 * (SAMPLES_PER_INTERVAL - 1)) / self.C
            out, qs = [], []
            for c in range(self.C):
                for k in range(self.N):
                    Zk = self.Z[c][k]
                    for i, s_ in enumerate(s):
                        r, rd, rdd = self.base(k, s_ * self.h)
                        z2 = None if self.kinematic else (Zk @ ca.DM(L[i]))[[self._idx["rho"], self._idx["eta"]]]
                        q = self._point(r, rd, rdd, z2)
                        tau = self._torque_of(q)
                        out.append((float(simpson[i]), tau, tau * rd))
                        qs.append(q)
            self._energy_cache = out
            self.energy_points = qs
        return self._energy_cache

    def work_expression(self):
        """Return the smoothed positive mechanical work per cycle.

        Returns
        -------
        casadi.SX
            sum_i integral max_eps(tau_i rdot_i) dt over the motion, divided by the cycles
            (J): at most m T eps / 2 above the exact positive work (eps =
            ``objective.work_smoothing``), plus the quadrature error.
        """
        eps = float(self.problem.objective.work_smoothing)
        return sum(w * ca.sum1(smoothed_positive(pw, eps)) for w, _, pw in self._energy_samples())

    def torque_effort_expression(self):
        """Return the integral of |tau|^2 over one cycle (averaged over the cycles).

        Returns
        -------
        casadi.SX
            The scalar integral ((N m)^2 s).
        """
        return sum(w * ca.sumsqr(tau) for w, tau, _ in self._energy_samples())

    def _energy_limits(self):
        """Add ``limits.torque``, ``limits.power`` and ``limits.work`` where they are set.

        Torque and power are held at the SAMPLES_PER_INTERVAL times of every interval (both
        ends: rddot jumps at the knots); the work budget on the smoothed work per cycle.
        """
        lim, m = self.problem.limits, self.m
        self.energy_rows = {}
        self.energy_blocks = []  # their blocks of _g: their Jacobian is assembled point by point
        if lim.torque is None and lim.power is None and lim.work is None:
            return
        pts = self._energy_samples()
        n = len(pts)
        rows = self.energy_rows  # first row of each group: the pointwise Hessian's multipliers
        if lim.torque is not None:
            def torque_box(P):
                a, b = P.limits.bounds("torque", m)
                return np.tile(a, n), np.tile(b, n)
            rows["torque"] = self._ng
            self.energy_blocks.append(len(self._g))
            self._add("torque limits", ca.vertcat(*[tau for _, tau, _ in pts]), torque_box)
        if lim.power is not None:
            rows["power"] = self._ng
            self.energy_blocks.append(len(self._g))
            self._add("power limit", ca.vertcat(*[ca.sum1(pw) for _, _, pw in pts]),
                      lambda P: (-P.limits.power, P.limits.power))
        if lim.work is not None:
            rows["work"] = self._ng
            self.energy_blocks.append(len(self._g))
            self._add("work budget", self.work_expression(), lambda P: (-np.inf, P.limits.work))

    def energy_effort(self):
        """Return the effort of ``objective.effort_kind`` ``"torque"`` or ``"work"``.

        The objective weighs it by ``objective.effort`` (``"accel"`` is
        :meth:`~snakeplan.ocp.rows.ProblemRows.effort_expression` over T).

        Returns
        -------
        casadi.SX
            ``"torque"``: (1/T) integral |tau|^2 over one cycle, averaged over the cycles
            ((N m)^2); ``"work"``: the smoothed positive work per cycle (J).
        """
        if self.problem.objective.effort_kind == "torque":
            return self.torque_effort_expression() / self.T
        return self.work_expression()


def energy_hessian(tr, xm, pm, lfm, lgm):
    """Return the energy terms' part of the Lagrangian's Hessian, assembled point by point.

    The torque, power and work rows and the torque or work effort are sums over points k of
    functions of q_k = (r, rdot, rddot[, rho, eta]) (:meth:`EnergyRows._point`), which is
    linear in the decision variables: q_k = T_k x. So their Hessian is sum_k T_k^T
    Hess(l)(q_k) T_k, with l the point's share of the Lagrangian, differentiated once per
    system on one point (SX) and mapped over the points (MX). CasADi's own Hessian of the
    inlined rows costs about 0.8 s per interval (measured: 34 s at N = 20 for limits.torque
    on vis-kinodynamic-x); this is built in a fraction of that.

    Parameters
    ----------
    tr : Transcription
        The transcription (with :class:`EnergyRows` terms).
    xm, pm, lfm, lgm : casadi.MX
        The decision vector (n_x,), the parameters (n_p,), the objective's factor and the
        constraints' multipliers (n_g,) of nlpsol's ``hess_lag``.

    Returns
    -------
    casadi.MX or None
        The upper triangle (n_x, n_x) of the energy terms' Hessian; None without energy
        terms.
    """
    qs = getattr(tr, "energy_points", None)
    if not qs:
        return None
    m, obj = tr.m, tr.problem.objective
    rows = tr.energy_rows
    nq, n = qs[0].numel(), len(qs)
    point, _, h_sparsity = _point_functions(tr, nq)
    Tq = _point_map(tr)
    zeros = ca.MX.zeros(1, n)
    if "torque" in rows:
        idx = rows["torque"] + np.arange(n * m).reshape(n, m)
        nu_tau = ca.horzcat(*[lgm[idx[:, i].tolist()] for i in range(m)]).T
    else:
        nu_tau = ca.MX.zeros(m, n)
    nu_p = lgm[(rows["power"] + np.arange(n)).tolist()].T if "power" in rows else zeros
    w = ca.DM(np.array([wk for wk, _, _ in tr._energy_samples()])).T  # (1, n): the quadrature weights
    effort = _parameter(tr, pm, "effort")
    alpha = ca.MX(0.0)
    if "work" in rows:
        alpha = alpha + lgm[rows["work"]]
    if obj.effort_kind == "work" and effort is not None:
        alpha = alpha + lfm * effort
    beta = lfm * effort / tr.T if obj.effort_kind == "torque" and effort is not None else ca.MX(0.0)
    C = ca.vertcat(nu_tau, nu_p, alpha * w, beta * w)  # (m + 3, n): each point's c
    Hnz = point.map(n)(ca.reshape(ca.mtimes(Tq, xm), nq, n), C)
    blocks = ca.diagcat(*[ca.MX(h_sparsity, Hnz[:, k]) for k in range(n)])
    return ca.triu(ca.mtimes(Tq.T, ca.mtimes(blocks, Tq)))


def energy_jacobian(tr, xm):
    """Return the Jacobian of the torque, power and work rows, assembled point by point.

    Each row is a function of one point's q_k = T_k x (a torque or the power at the point) or
    a weighted sum of them (the work budget), so the rows' Jacobian is
    Sel blockdiag(J_Y(q_k)) T with J_Y the Jacobian of Y(q) = (tau, sum(pw),
    sum(max_eps(pw))) differentiated once on one point and mapped over the points.

    Parameters
    ----------
    tr : Transcription
        The transcription (with :class:`EnergyRows` rows).
    xm : casadi.MX
        The decision vector (n_x,).

    Returns
    -------
    rows : (n_e,) ndarray of int
        The rows of G that the Jacobian's rows are, in order.
    jacobian : casadi.MX or None
        (n_e, n_x); None without energy rows.
    """
    erows = tr.energy_rows
    if not erows:
        return np.zeros(0, int), None
    qs, m = tr.energy_points, tr.m
    nq, n, ny = qs[0].numel(), len(qs), m + 2
    _, point, _ = _point_functions(tr, nq)
    Tq = _point_map(tr)
    Jn = point.map(n)(ca.reshape(ca.mtimes(Tq, xm), nq, n))  # (ny, nq n): the point blocks side by side
    blocks = ca.diagcat(*[Jn[:, k * nq:(k + 1) * nq] for k in range(n)])
    rows, sel_r, sel_c, sel_v = [], [], [], []
    for name in ("torque", "power", "work"):  # the groups' order in G (_energy_limits)
        if name not in erows:
            continue
        start, base = erows[name], len(rows)
        if name == "torque":
            for k in range(n):
                for i in range(m):
                    sel_r.append(base + k * m + i), sel_c.append(k * ny + i), sel_v.append(1.0)
            rows.extend(start + np.arange(n * m))
        elif name == "power":
            for k in range(n):
                sel_r.append(base + k), sel_c.append(k * ny + m), sel_v.append(1.0)
            rows.extend(start + np.arange(n))
        else:
            for k, (wk, _, _) in enumerate(tr._energy_samples()):
                sel_r.append(base), sel_c.append(k * ny + m + 1), sel_v.append(wk)
            rows.append(start)
    Sel = ca.DM.triplet(sel_r, sel_c, ca.DM(sel_v), len(rows), ny * n)
    return np.asarray(rows, dtype=int), ca.mtimes(Sel, ca.mtimes(blocks, Tq))


def _point_functions(tr, nq: int):
    """Return the energy terms' point Hessian, point Jacobian and the Hessian's sparsity.

    ``hessian(q, c)``: the nonzeros of Hess_q of nu_tau . tau + nu_P sum(pw) + alpha
    sum(max_eps(pw)) + beta |tau|^2 with c = (nu_tau, nu_P, alpha, beta); ``jacobian(q)``:
    d (tau, sum(pw), sum(max_eps(pw))) / dq, dense. They depend on the system, the point's
    size and the smoothing alone, so they are built (and compiled, :mod:`.compiled`) once per
    system and shared by every transcription.
    """
    m, eps = tr.m, float(tr.problem.objective.work_smoothing)
    memo = tr.red.__dict__.setdefault("_energy_point_functions", {})
    key = (nq, eps, compiled_enabled())
    if key not in memo:
        q, c = ca.SX.sym("q", nq), ca.SX.sym("c", m + 3)
        tau = tr._torque_of(q)
        pw = tau * q[m:2 * m]
        smooth = ca.sum1(smoothed_positive(pw, eps))
        ell = ca.dot(c[:m], tau) + c[m] * ca.sum1(pw) + c[m + 1] * smooth + c[m + 2] * ca.sumsqr(tau)
        Hq = ca.hessian(ell, q)[0]
        hess = ca.Function("energy_point_hessian", [q, c], [ca.cse(ca.vertcat(*Hq.nonzeros()))])
        jac = ca.Function("energy_point_jacobian", [q],
                          [ca.cse(ca.densify(ca.jacobian(ca.vertcat(tau, ca.sum1(pw), smooth), q)))])
        hess, jac = compile_functions([hess, jac], LARGE_CFLAGS)  # evaluated at every point each iteration
        memo[key] = (hess, jac, Hq.sparsity())
    return memo[key]


def _point_map(tr) -> ca.DM:
    """Return T (n nq, n_x): the stacked point vectors q_k = T_k x (linear in x), built once."""
    if getattr(tr, "_energy_point_map", None) is None:
        Q = ca.vertcat(*tr.energy_points)
        tr._energy_point_map = ca.DM(ca.Function("Tq", [tr.x], [ca.jacobian(Q, tr.x)])(np.zeros(tr.x.numel())))
    return tr._energy_point_map


def _parameter(tr, pm, name):
    """Return the NLP parameter ``name`` as a slice of the MX parameter vector (None if absent)."""
    start = 0
    for key, (size, _) in tr._params.items():
        if key == name:
            return pm[start] if size == 1 else pm[start:start + size]
        start += size
    return None
