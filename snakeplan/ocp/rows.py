"""The rows a problem adds to its collocation NLP, and the numbers a built NLP takes.

What a problem asks of its collocation: the family's rows, the limits, the objective, the
custom terms, and the numbers that a built NLP takes as arguments.

:class:`ProblemRows` is the part of :class:`~snakeplan.ocp.transcription.Transcription` that
reads the problem; the transcription itself holds the variables and the collocation of the
reduced dynamics that these rows are written on (``R``, ``V``, ``Z``, ``Zfull_end``, the
interval outputs, :meth:`~snakeplan.ocp.transcription.Transcription.base`, ``_add``).
Problems of one structure (:meth:`~snakeplan.schema.problem.Problem.structure_key`) share
the rows; their numbers (bounds and parameters) come from :meth:`ProblemRows.bounds`.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import casadi as ca
import numpy as np

from ..analysis import keep_out_points
from ..errors import InputError

_INF = math.inf

#: Purely kinematic gaits: |rdot^T sigma_rdot_rdot rdot| <= KINEMATIC_BAND at every
#: collocation point. The exact equality has a vanishing gradient where rdot -> 0, and IPOPT
#: then stops with Error_In_Step_Computation (measured: theta at N = 40); the band adds at
#: most T * KINEMATIC_BAND ~ 6e-7 to rho per cycle, below the collocation error (~1e-5).
KINEMATIC_BAND = 1e-7

#: Times per interval at which the keep-out from singular configurations is imposed.
KEEP_OUT_POINTS = 8


class ProblemRows:
    """The problem's rows, costs and numbers on a transcription (a base of it).

    A base class of :class:`~snakeplan.ocp.transcription.Transcription`, with no constructor
    of its own: its methods read ``self.problem`` and write their rows with the
    transcription's ``_add`` on its variables and interval outputs.

    Attributes
    ----------
    P : casadi.SX
        The NLP parameters p (n_p, 1): the problem numbers that enter expressions.
    singular_points : (n, m) ndarray
        The singular configurations (rad) the base curve keeps ``limits.singularity_margin``
        from (:func:`snakeplan.analysis.keep_out_points`).
    """

    # -- the numbers of a problem of this structure --------------------------------------
    def _declare_parameters(self):
        """Declare the NLP parameters p: the problem numbers that enter expressions.

        Bounds do not: they are IPOPT's arguments. Their values come from :meth:`bounds`.
        """
        obj, fam = self.problem.objective, self.problem.family
        self._params = {}
        if obj.maximize is None and obj.target is not None:
            self._params["target"] = (3, lambda P: np.asarray(P.objective.target, dtype=float))
            if obj.target_mode != "equality":
                self._params["sqrt_weights"] = (3, lambda P: np.sqrt(np.asarray(P.objective.target_weights, dtype=float)))
        if obj.effort > 0:
            self._params["effort"] = (1, lambda P: np.array([float(P.objective.effort)]))
        if fam == "kinodynamic":
            self._params["kinodynamic_fraction"] = (1, lambda P: np.array([float(P.kinodynamic_fraction)]))
        self._param_sym = {name: ca.SX.sym(name, n) for name, (n, _) in self._params.items()}
        self.P = ca.vertcat(*self._param_sym.values()) if self._params else ca.SX.zeros(0, 1)

    def _z_bounds(self, start: bool):
        """Return the function bounds(problem) of one interval's fiber states (nz, d + 1), column-major.

        At the start of the motion g(0) = identity and rho(0) = rho0 (the phases start at 0).
        """
        nz, d = self.nz, self.d

        def bounds(P):
            lo = np.full((nz, d + 1), -_INF)
            hi = np.full((nz, d + 1), _INF)
            if not self.kinematic and P.limits.rho_max is not None:
                lo[0, :], hi[0, :] = -P.limits.rho_max, P.limits.rho_max
            if start:
                for name in self.core_names:
                    if name != "eta":
                        v = float(P.rho0) if name == "rho" else 0.0
                        lo[self._idx[name], 0] = hi[self._idx[name], 0] = v
            return lo.ravel(order="F"), hi.ravel(order="F")
        return bounds

    def bounds(self, problem) -> dict:
        """Return the numbers of ``problem`` for this transcription's NLP.

        The NLP must have been built for a problem of the same
        :meth:`~snakeplan.schema.problem.Problem.structure_key`. The bounds of the last
        problem asked for are kept, and the arrays are read-only: they are shared with every
        caller.

        Parameters
        ----------
        problem : Problem
            A problem of this transcription's structure.

        Returns
        -------
        dict
            ``lbx``, ``ubx`` (nx,), ``lbg``, ``ubg`` (ng,) and ``p`` (np,): IPOPT's arguments.

        Raises
        ------
        InputError
            If the system has no single momentum and ``rho0`` is not 0, if ``rest_at`` does not
            have m values, if a box of ``limits`` does not fit the m base variables, or if
            ``limits.work`` is not above the smoothed work's floor m T eps / 2.
        """
        if self._last_bounds is not None and self._last_bounds[0] is problem:
            return self._last_bounds[1]
        if self.red.n_p != 1 and problem.rho0 != 0.0:
            raise InputError(f"{self.system.name} is {self.system.kind}: rho0 must be 0")
        if problem.rest_at is not None and len(problem.rest_at) != self.m:
            raise InputError(f"rest_at needs {self.m} values for {self.system.name}, got {len(problem.rest_at)}")
        work = problem.limits.work
        floor = self.m * float(problem.period) * float(problem.objective.work_smoothing) / 2
        if work is not None and work <= floor:
            # the smoothed work the NLP holds is at least m T eps / 2 (snakeplan.ocp.energy)
            raise InputError(f"limits.work = {work:g} J is not above the smoothing's floor m T eps / 2 = {floor:.3g} J "
                             f"(objective.work_smoothing = {problem.objective.work_smoothing:g} W): lower "
                             "objective.work_smoothing or raise the budget")

        def fill(specs):
            lo, hi = [], []
            for n, spec in specs:
                a, b = spec(problem) if callable(spec) else spec
                lo.append(np.broadcast_to(np.asarray(a, dtype=float), (n,)))
                hi.append(np.broadcast_to(np.asarray(b, dtype=float), (n,)))
            return (np.concatenate(lo) if lo else np.zeros(0)), (np.concatenate(hi) if hi else np.zeros(0))

        lbx, ubx = fill(self._x_bounds)
        lbg, ubg = fill(self._g_bounds)
        p = [fn(problem) for _, fn in self._params.values()]
        out = {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg, "p": np.concatenate(p) if p else np.zeros(0)}
        for v in out.values():
            v.setflags(write=False)  # shared with every caller
        self._last_bounds = (problem, out)
        return out

    # -- rows --------------------------------------------------------------------------
    def _family_constraints(self):
        p = self.problem
        N = self.N
        if self.kinematic and self.kin_residual is not None:
            kin = ca.vertcat(*self._kin_aux)
            if p.rest_at is not None and self.tau[-1] == 1.0:
                kin = kin[:-1]  # t = T: rdot = 0 there, the condition holds identically (degenerate)
            self._add("kinematic (rho_dot = 0)", kin, -KINEMATIC_BAND, KINEMATIC_BAND, linear=True)
        if p.family == "dynamic":
            if p.retrace:
                for k in range(N // 2 + 1):
                    k2 = (N - k) % N
                    if k2 != k:
                        self._add("retrace", self.R[:, k2] - self.R[:, k], 0.0, 0.0, linear=True)
                    self._add("retrace", self.V[:, k2] + self.V[:, k] if k2 != k else self.V[:, k], 0.0, 0.0, linear=True)
            else:
                z1 = self.state_at_cycle_end(0)
                self._add("zero area (I_GEO = 0)", z1[[self._idx[f"I_geo{i}"] for i in (1, 2, 3)]], 0.0, 0.0, linear=True)
        if p.family == "kinodynamic":
            i, s = p.objective.direction
            z = self.Zfull_end
            geo, dyn = s * z[self._idx[f"I_geo{i + 1}"]], s * z[self._idx[f"I_dyn{i + 1}"]]
            f = self._param_sym["kinodynamic_fraction"]
            self._add("kinodynamic", ca.vertcat(geo - f * (geo + dyn), dyn - f * (geo + dyn), geo + dyn),
                      0.0, _INF, linear=True)
        if p.steady and not self.kinematic:
            # rho(0) is the variable fixed to rho0 by its bounds
            self._add("steady (rho(T) = rho(0))", self.state_at_cycle_end(0)[0] - self.Z[0][0][0, 0], 0.0, 0.0, linear=True)

    def _limits(self):
        lim, m = self.problem.limits, self.m
        N, h = self.N, self.h
        lo, hi = lim.bounds("alpha", m)
        acc = lim.bounds("alpha_ddot", m)
        c0, c1, c2, c3 = self._pieces()
        R1, V1 = self._next_knots()

        def tiled(name, copies):
            def bounds(P):
                a, b = P.limits.bounds(name, m)
                return np.tile(a, copies * N), np.tile(b, copies * N)
            return bounds

        # Bernstein control points of the cubic r (the end points are knots, bounded as
        # variables) and of the quadratic rdot, interval by interval (column-major vec)
        self._add("joint limits", ca.vec(ca.vertcat(c0 + h * c1 / 3, R1 - h * V1 / 3)), tiled("alpha", 2), linear=True)
        self._add("rate limits", ca.vec(3 * (R1 - c0) / h - c1 - V1), tiled("alpha_dot", 1), linear=True)
        if acc is not None:
            self._add("acceleration limits", ca.vec(ca.vertcat(2 * c2, 2 * c2 + 6 * h * c3)), tiled("alpha_ddot", 2), linear=True)
        margin = float(lim.singularity_margin)
        self.singular_points = keep_out_points(self.system, margin, float(np.min(lo)), float(np.max(hi)))
        if margin > 0 and self.singular_points.size:
            # the keep-out is non-convex, so it is held at KEEP_OUT_POINTS times per interval
            # (the base is known there exactly, without dynamics). Between two of them a chord
            # of length c <= h |rdot|max / KEEP_OUT_POINTS comes at most c^2 / (8 margin)
            # closer, so the radius imposed is inflated by that much
            def keep_out(P):
                vlo, vhi = P.limits.bounds("alpha_dot", m)
                chord = h * float(np.max(np.abs(np.concatenate([vlo, vhi])))) * math.sqrt(m) / KEEP_OUT_POINTS
                margin = float(P.limits.singularity_margin)
                return (margin + chord**2 / (8 * margin)) ** 2, _INF

            rows = []  # (KEEP_OUT_POINTS * points, N): interval by interval, then time, then point
            for s_ in np.arange(KEEP_OUT_POINTS) / KEEP_OUT_POINTS * h:
                r = c0 + s_ * (c1 + s_ * (c2 + s_ * c3))
                for pt in self.singular_points:
                    rows.append(ca.sum1((r - ca.DM(pt)) ** 2))
            self._add("singularity margin", ca.vec(ca.vertcat(*rows)), keep_out)

    def signals(self, t, r, rd, rdd, z):
        """Return the named symbolic signals custom constraints and costs receive.

        The namespace a custom constraint's or cost's ``fn`` is called with
        (:meth:`~snakeplan.schema.problem.Problem.subject_to`,
        :meth:`~snakeplan.schema.problem.Problem.add_cost`), on the transcription's symbols
        at one point of the motion.

        Parameters
        ----------
        t : float or casadi.SX
            Time (s).
        r : (m, 1) casadi.SX
            Base configuration (rad).
        rd : (m, 1) casadi.SX
            Base rates (rad/s).
        rdd : (m, 1) casadi.SX
            Base accelerations (rad/s^2).
        z : (nz + nq, 1) casadi.SX
            Fiber states and phases, in the order of ``state_names``.

        Returns
        -------
        types.SimpleNamespace
            ``t``, ``r``, ``rdot``, ``rddot``; for every base variable ``<name>``,
            ``<name>_dot`` and ``<name>_ddot``; the pose ``x``, ``y`` (m), ``theta`` (rad);
            ``rho`` (0 for purely kinematic problems); ``I_geo`` and ``I_dyn`` (3, 1) (zeros
            for purely kinematic problems).
        """
        s = SimpleNamespace(t=t, r=r, rdot=rd, rddot=rdd)
        for i, name in enumerate(self.system.base_names):
            setattr(s, name, r[i])
            setattr(s, f"{name}_dot", rd[i])
            setattr(s, f"{name}_ddot", rdd[i])
        g = self._idx
        s.x, s.y, s.theta = z[g["x"]], z[g["y"]], z[g["theta"]]
        s.rho = ca.SX(0.0) if self.kinematic else z[g["rho"]]
        s.I_geo = ca.vertcat(*[z[g[f"I_geo{i}"]] for i in (1, 2, 3)])
        s.I_dyn = ca.SX.zeros(3) if self.kinematic else ca.vertcat(*[z[g[f"I_dyn{i}"]] for i in (1, 2, 3)])
        return s

    def _end_signals(self):
        N = self.N
        r, rd, rdd = self.base(N - 1, self.h)
        return self.signals(self.C * self.T, r, rd, rdd, self.Zfull_end)

    def _objective(self):
        p, obj = self.problem, self.problem.objective
        z = self.Zfull_end
        pose = ca.vertcat(z[self._idx["x"]], z[self._idx["y"]], z[self._idx["theta"]])
        f = ca.SX(0.0)
        if obj.maximize is not None:
            i, s = obj.direction
            scale = self.C if obj.per_cycle else 1
            f -= s * pose[i] / scale
        elif obj.target_mode == "equality":
            self._add("target displacement", pose - self._param_sym["target"], 0.0, 0.0, linear=True)
        else:
            f += ca.sumsqr(self._param_sym["sqrt_weights"] * (pose - self._param_sym["target"]))
        if obj.effort > 0:
            if obj.effort_kind == "accel":
                f += self._param_sym["effort"] * self.effort_expression() / self.T
            else:  # the joint torques' or the positive work's (snakeplan.ocp.energy)
                self.f_without_energy = f  # its Hessian is assembled point by point
                f = f + self._param_sym["effort"] * self.energy_effort()
        for cost in p.costs:
            if cost.where == "end":
                f += cost.weight * _scalar(cost.fn(self._end_signals()), cost.name)
            else:
                total = 0
                for pt in self.points:
                    if self.Bc[pt.j]:
                        total += self.Bc[pt.j] * self.h * _scalar(cost.fn(self.signals(*pt.signals)), cost.name)
                f += cost.weight * total
        return f

    def effort_expression(self):
        """Return the integral of |rddot|^2 over one period.

        Exact for the piecewise-linear rddot: h/3 (a^2 + a b + b^2) per interval and joint, a
        and b its end values.

        Returns
        -------
        casadi.SX
            The scalar integral (rad^2/s^3), summed over the joints and the N intervals.
        """
        _, _, c2, c3 = self._pieces()
        a, b = 2 * c2, 2 * c2 + 6 * self.h * c3
        return self.h / 3 * ca.sum1(ca.sum2(a * a + a * b + b * b))

    def _custom_constraints(self):
        for con in self.problem.constraints:
            if con.where == "path":
                if self._affine_in_r(con):
                    # affine in r alone: hold it on the Bernstein control points of every
                    # cubic piece, which keeps it on the whole curve (convex hull)
                    for k in range(self.N):
                        for P in self._bernstein_points(k):
                            pt = self.points[k * (self.d + 1)]
                            self._relation(con, con.fn(self.signals(pt.t, P, pt.rdot, pt.rddot, pt.z)))
                    continue
                for pt in self.points:
                    self._relation(con, con.fn(self.signals(*pt.signals)))
                self._relation(con, con.fn(self._end_signals()))
            elif con.where == "start":
                self._relation(con, con.fn(self.signals(*self.points[0].signals)))
            else:
                self._relation(con, con.fn(self._end_signals()))

    def _affine_in_r(self, con) -> bool:
        """Return whether the constraint depends on the base configuration alone, affinely."""
        m = self.m
        r, rd, rdd = ca.SX.sym("r", m), ca.SX.sym("rd", m), ca.SX.sym("rdd", m)
        z, t = ca.SX.sym("z", self.nz + self.nq), ca.SX.sym("t")
        try:
            rels = _relations(con.fn(self.signals(t, r, rd, rdd, z)), con.name)
        except Exception:
            return False
        for _, lhs, rhs in rels:
            e = lhs - rhs
            if ca.depends_on(e, ca.vertcat(rd, rdd, z, t)):
                return False
            if ca.depends_on(ca.jacobian(e, r), r):
                return False
        return True

    def _bernstein_points(self, k):
        """Return the four Bernstein control points (m,) of the cubic base piece on interval k."""
        k1 = (k + 1) % self.N
        R0, R1, V0, V1 = self.R[:, k], self.R[:, k1], self.V[:, k], self.V[:, k1]
        return [R0, R0 + self.h * V0 / 3, R1 - self.h * V1 / 3, R1]

    def _relation(self, con, rel):
        for e in _relations(rel, con.name):
            kind, lhs, rhs = e
            if kind == "le":
                self._add(con.name, lhs - rhs, -_INF, 0.0)
            else:
                self._add(con.name, lhs - rhs, 0.0, 0.0)


def _scalar(expr, name):
    e = ca.SX(expr)
    if e.numel() != 1:
        raise InputError(f"custom cost {name!r} must return a scalar, got shape {e.shape}")
    return e


def _relations(rel, name):
    """Split a CasADi relation (elementwise <=, >=, ==) into (kind, lhs, rhs) triples."""
    rel = ca.SX(rel) if not isinstance(rel, ca.SX) else rel
    out = []
    for i in range(rel.numel()):
        e = rel[i]
        if e.is_op(ca.OP_LE) or e.is_op(ca.OP_LT):
            out.append(("le", e.dep(0), e.dep(1)))
        elif e.is_op(ca.OP_EQ):
            out.append(("eq", e.dep(0), e.dep(1)))
        else:
            raise InputError(f"custom constraint {name!r} must return a relation (<=, >= or ==), "
                             f"e.g. lambda s: s.alpha1 - s.alpha2 <= 1.5")
    return out

