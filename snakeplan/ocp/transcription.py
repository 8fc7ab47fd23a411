"""Direct collocation of a gait design problem into a CasADi SX NLP.

The base curve is a periodic C^1 cubic Hermite spline: its knot values r_k and rates
rdot_k (k = 0..N-1) are decision variables, so the curve closes in r and rdot by
construction and rddot is piecewise linear. (With rddot piecewise constant, a quadratic per
interval, the purely kinematic condition rdot^T Sigma_bar rdot = 0 at d = 3 collocation
points per interval would leave 2 free parameters per interval for 3 equations; the cubic
leaves 4.) The same polynomials are :class:`~snakeplan.gaits.HermiteGait`, so a solution's
curve is reproduced exactly.

The fiber states z (the scaled momentum rho and eta = ln h, the pose and the phases I_GEO,
I_DYN) are collocated with Lagrange polynomials of degree d at Radau or Legendre points,
driven by :attr:`ReducedDynamics.path_rhs` -- the function :func:`snakeplan.evaluate`
integrates. Purely kinematic problems drop rho (it is zero) and impose
rdot^T sigma_rdot_rdot rdot = 0 at the collocation points instead.

Box limits on r, rdot, rddot hold on the whole curve, not just at nodes: each is imposed on
the Bernstein coefficients of its polynomial on every interval (convex-hull property).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np

from .. import lie
from ..analysis import keep_out_points
from ..errors import InputError
from ..gaits import HermiteGait, hermite_coefficients
from ..interrupts import reraise, watch
from .compiled import compile_functions
from .compiled import enabled as compiled_enabled

_INF = math.inf

#: Purely kinematic gaits: |rdot^T sigma_rdot_rdot rdot| <= KINEMATIC_BAND at every
#: collocation point. The exact equality has a vanishing gradient where rdot -> 0, and IPOPT
#: then stops with Error_In_Step_Computation (measured: theta at N = 40); the band adds at
#: most T * KINEMATIC_BAND ~ 6e-7 to rho per cycle, below the collocation error (~1e-5).
KINEMATIC_BAND = 1e-7

#: Times per interval at which the keep-out from singular configurations is imposed.
KEEP_OUT_POINTS = 8


def collocation_coefficients(d: int, scheme: str):
    """(tau (d+1,), C (d+1, d+1), D (d+1,), B (d+1,)) for Lagrange collocation.

    C[i, j] is the derivative at tau_j of the i-th Lagrange basis polynomial, D[i] its value
    at tau = 1, B[i] its integral over [0, 1] (tau_0 = 0 is the interval start)."""
    tau = np.append(0.0, ca.collocation_points(d, scheme))
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    B = np.zeros(d + 1)
    for i in range(d + 1):
        p = np.poly1d([1.0])
        for j in range(d + 1):
            if j != i:
                p *= np.poly1d([1.0, -tau[j]]) / (tau[i] - tau[j])
        D[i] = p(1.0)
        dp = np.polyder(p)
        for j in range(d + 1):
            C[i, j] = dp(tau[j])
        B[i] = np.polyint(p)(1.0)
    return tau, C, D, B


@dataclass
class Group:
    """A named block of constraints g[start:stop] with bounds [lb, ub]."""

    name: str
    start: int
    stop: int


class Transcription:
    """The NLP of a :class:`~snakeplan.schema.problem.Problem` on a built system.

    Attributes
    ----------
    nlp : dict
        ``{"x", "f", "g"}`` SX expressions for :func:`casadi.nlpsol`.
    lbx, ubx, lbg, ubg : numpy arrays
    groups : list of Group
        Named constraint blocks, for reports.
    state_names : list of str
        Names of the fiber states z.
    """

    def __init__(self, problem, system):
        self.problem = problem
        self.system = system
        red = system.reduced
        self.red = red
        fam = problem.family
        if red.n_p != 1 and fam in ("dynamic", "kinodynamic"):
            raise InputError(f"family {fam} needs a mixed system with one momentum; {system.name} is {system.kind}")
        if red.n_p != 1 and problem.rho0 != 0.0:
            raise InputError(f"{system.name} is {system.kind}: rho0 must be 0")
        # purely kinematic: rho == 0 is imposed through rho_dot == 0, so rho is not a state
        self.kinematic = fam == "kinematic" or red.n_p != 1
        N, d, C = problem.intervals, problem.degree, problem.cycles
        m = system.m
        self.N, self.d, self.C, self.m = N, d, C, m
        self.T = float(problem.period)
        self.h = self.T / N
        self.tau, self.Cc, self.Dc, self.Bc = collocation_coefficients(d, problem.scheme)
        # core states are NLP variables; the phases are pure quadratures of them and enter as
        # expressions (exactly the collocated values, at half the NLP's size)
        self.core_names = ["x", "y", "theta"] if self.kinematic else ["rho", "eta", "x", "y", "theta"]
        self.phase_names = [f"I_geo{i}" for i in (1, 2, 3)]
        if not self.kinematic:
            self.phase_names += [f"I_dyn{i}" for i in (1, 2, 3)]
        self.state_names = self.core_names + self.phase_names
        self.nz = nz = len(self.core_names)
        self.nq = len(self.phase_names)
        self._idx = {n: i for i, n in enumerate(self.state_names)}
        self.Aint, self.Bint = _integration_matrices(self.tau[1:])
        self._build_dynamics()

        R = ca.SX.sym("r", m, N)
        V = ca.SX.sym("rdot", m, N)
        Z = [[ca.SX.sym(f"z_{c}_{k}", nz, d + 1) for k in range(N)] for c in range(C)]
        Zend = ca.SX.sym("z_end", nz)
        self.R, self.V, self.Z, self.Zend = R, V, Z, Zend

        # decision vector, interval by interval (keeps the KKT matrix banded)
        xs = []
        self._pos = {}
        count = [0]

        def add(sym, bounds, key=None):
            # bounds(problem) -> (lo, hi): the numbers come from the problem solved, so one
            # transcription serves every problem of its structure (see bounds())
            xs.append(ca.vec(sym))
            n = sym.numel()
            if key is not None:
                self._pos[key] = np.arange(count[0], count[0] + n)
            count[0] += n
            self._x_bounds.append((n, bounds))

        self._x_bounds = []
        rest = problem.rest_at
        if rest is not None and len(rest) != m:
            raise InputError(f"rest_at needs {m} values for {system.name}, got {len(rest)}")
        for k in range(N):
            if k == 0 and rest is not None:  # at rest at rest_at: fixed variables
                add(R[:, k], lambda P: (np.asarray(P.rest_at, dtype=float),) * 2, ("R", k))
                add(V[:, k], lambda P: (0.0, 0.0), ("V", k))
            else:
                add(R[:, k], lambda P: P.limits.bounds("alpha", m), ("R", k))
                add(V[:, k], lambda P: P.limits.bounds("alpha_dot", m), ("V", k))
            for c in range(C):
                add(Z[c][k], self._z_bounds(start=c == 0 and k == 0), ("Z", c, k))
        add(Zend, lambda P: tuple(b.reshape(nz, d + 1, order="F")[:, 0] for b in self._z_bounds(False)(P)))
        x = ca.vertcat(*xs)

        self._g, self._g_bounds, self._g_linear, self.groups = [], [], [], []
        self._ng = 0
        self._declare_parameters()
        self._cycle_ends = []
        self._collocation()
        self._family_constraints()
        self._limits()
        f = self._objective()
        self._custom_constraints()
        self.x = x
        # constraints and objective are built on auxiliary symbols standing for the outputs of
        # each interval's collocation; substituting the interval functions gives the NLP
        self._G = ca.vertcat(*self._g) if self._g else ca.SX.zeros(0, 1)
        self._f = ca.SX(f)
        self.aux = ca.vertcat(*self._aux)
        self.ng = self._G.numel()
        self._last_bounds = None  # (problem, its bounds): a solve asks again for its Solution
        b = self.bounds(problem)
        self.lbx, self.ubx, self.lbg, self.ubg = b["lbx"], b["ubx"], b["lbg"], b["ubg"]

    @property
    def _A(self):
        """The interval outputs a as SX expressions of x: every interval inlined (tenths of a
        second; only the inlined NLP needs it)."""
        if not hasattr(self, "_A_expr"):
            self._A_expr = ca.vertcat(*[self.interval(w) for w in self._aux_w])
        return self._A_expr

    @property
    def nlp(self) -> dict:
        """``{"x", "f", "g", "p"}``: the NLP as one SX graph, every interval inlined, for CasADi's
        own derivatives (when :meth:`derivative_functions` cannot assemble them) and for the
        joint NLP of a plan. Built on first use; a solve with assembled derivatives uses
        :meth:`mapped_nlp` instead."""
        if not hasattr(self, "_nlp"):
            g, f = ca.Function("G", [self.x, self.aux, self.P], [self._G, self._f])(self.x, self._A, self.P)
            self._nlp = {"x": self.x, "f": f, "g": g, "p": self.P}
        return self._nlp

    @property
    def _f_x(self):
        """The objective as an expression of x and p (f reads the interval outputs only
        through custom terms on the phases; then those intervals are inlined)."""
        if not hasattr(self, "_f_x_expr"):
            self._f_x_expr = self.nlp["f"] if ca.depends_on(self._f, self.aux) else self._f
        return self._f_x_expr

    # -- the numbers of a problem of this structure --------------------------------------
    def _declare_parameters(self):
        """The NLP parameters p: the problem numbers that enter expressions (bounds do not:
        they are IPOPT's arguments). Their values come from :meth:`bounds`."""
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
        """bounds(problem) of one interval's fiber states (nz, d + 1), column-major; at the
        start of the motion g(0) = identity and rho(0) = rho0 (the phases start at 0)."""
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
        """The numbers of ``problem`` for this transcription's NLP, which must have been built
        for a problem of the same :func:`~snakeplan.ocp.solve.structure_key`.

        Returns
        -------
        dict
            ``lbx``, ``ubx`` (nx,), ``lbg``, ``ubg`` (ng,) and ``p`` (np,): IPOPT's arguments.
        """
        if self._last_bounds is not None and self._last_bounds[0] is problem:
            return self._last_bounds[1]
        if self.red.n_p != 1 and problem.rho0 != 0.0:
            raise InputError(f"{self.system.name} is {self.system.kind}: rho0 must be 0")
        if problem.rest_at is not None and len(problem.rest_at) != self.m:
            raise InputError(f"rest_at needs {self.m} values for {self.system.name}, got {len(problem.rest_at)}")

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

    # -- pieces --------------------------------------------------------------------------
    def _build_dynamics(self):
        red, m = self.red, self.m
        r, rd = ca.SX.sym("r", m), ca.SX.sym("rdot", m)
        z = ca.SX.sym("z", self.nz)
        if self.kinematic:
            xi = -red.A(r) @ rd
            zdot, qdot = ca.vertcat(*lie.body_to_world_rate(z[2], xi, ca)), xi
        else:
            rho_dot, eta_dot, xi, xi_geo, xi_dyn = red.path_rhs(r, rd, z[0], z[1])
            zdot = ca.vertcat(rho_dot, eta_dot, *lie.body_to_world_rate(z[4], xi, ca))
            qdot = ca.vertcat(xi_geo, xi_dyn)
        self.f = ca.Function("zdot", [r, rd, z], [zdot, qdot])
        if self.kinematic and red.n_p == 1:
            self.kin_residual = ca.Function("rdot_sigma_rdot", [r, rd], [rd.T @ red.sigma_rdot_rdot(r) @ rd])
        else:
            self.kin_residual = None

    def base(self, k, s):
        """Symbolic (r, rdot, rddot) on interval k at local time s (s), exact Hermite cubic."""
        N = self.N
        cache = self.__dict__.setdefault("_hermite", {})
        if k not in cache:  # the coefficients are shared by every point of the interval
            cache[k] = hermite_coefficients(self.R[:, k], self.R[:, (k + 1) % N], self.V[:, k],
                                            self.V[:, (k + 1) % N], self.h)
        c0, c1, c2, c3 = cache[k]
        r = c0 + s * (c1 + s * (c2 + s * c3))
        rd = c1 + s * (2 * c2 + 3 * s * c3)
        rdd = 2 * c2 + 6 * s * c3
        return r, rd, rdd

    def _add(self, name, expr, lb, ub=None, linear=False):
        """Constraint rows lb <= expr <= ub; ``lb`` is a number or array, or a function of the
        problem returning (lb, ub) (then ``ub`` is None): the problem's numbers (limits).
        ``linear``: affine in the decision variables and the interval outputs, so the rows
        add nothing to L_xx (:meth:`derivative_functions` leaves them out of its Hessian;
        its test against CasADi's full Hessian would catch a wrong flag)."""
        expr = ca.vec(ca.SX(expr))
        n = expr.numel()
        if n == 0:
            return
        start = self._ng
        self._ng += n
        self._g.append(expr)
        self._g_bounds.append((n, lb if callable(lb) else (lb, ub)))
        self._g_linear.append(np.full(n, bool(linear)))
        if self.groups and self.groups[-1].name == name and self.groups[-1].stop == start:
            self.groups[-1].stop = start + n
        else:
            self.groups.append(Group(name, start, start + n))

    def _interval_function(self):
        """One interval in SX: w = (r_k, r_k+1, rdot_k, rdot_k+1, vec Z (nz, d+1)) ->
        [collocation residuals (nz d); end state (nz); phase increment (nq);
        phases relative to the interval start (nq (d+1)); rdot^T sigma rdot at the
        collocation points (d, purely kinematic only)]."""
        m, d, h, nz = self.m, self.d, self.h, self.nz
        w = ca.SX.sym("w", 4 * m + nz * (d + 1))
        R0, R1, V0, V1 = w[:m], w[m:2 * m], w[2 * m:3 * m], w[3 * m:4 * m]
        Z = ca.reshape(w[4 * m:], nz, d + 1)
        c0, c1, c2, c3 = hermite_coefficients(R0, R1, V0, V1, h)
        res, rates, kin = [], [], []
        for j in range(1, d + 1):
            s = self.tau[j] * h
            r = c0 + s * (c1 + s * (c2 + s * c3))
            rd = c1 + s * (2 * c2 + 3 * s * c3)
            zdot, qdot = self.f(r, rd, Z[:, j])
            rates.append(qdot)
            res.append(h * zdot - sum(self.Cc[i, j] * Z[:, i] for i in range(d + 1)))
            if self.kin_residual is not None:
                kin.append(self.kin_residual(r, rd))
        end = sum(self.Dc[i] * Z[:, i] for i in range(d + 1))
        dQ = h * sum(self.Bint[l] * rates[l] for l in range(d))
        rel = [ca.SX.zeros(self.nq)] + [h * sum(self.Aint[j, l] * rates[l] for l in range(d)) for j in range(d)]
        out = ca.vertcat(*res, end, dQ, *rel, *kin)
        sizes = [nz * d, nz, self.nq, self.nq * (d + 1), len(kin)]
        self._aux_slices = np.cumsum([0] + sizes)
        return ca.Function("interval", [w], [out])

    def _aux_part(self, a, which):
        names = ["res", "end", "dQ", "rel", "kin"]
        i = names.index(which)
        return a[int(self._aux_slices[i]):int(self._aux_slices[i + 1])]

    def _collocation(self):
        N, d, C, h = self.N, self.d, self.C, self.h
        red = self.red
        self.interval = self._interval_function()
        n_out = int(self._aux_slices[-1])
        self._aux, self._aux_w, self._aux_index, self._kin_aux = [], [], [], []
        Q = ca.SX.zeros(self.nq)  # phases at the start of the current interval
        self._records = []  # (c, k, a, Q) of every interval, for the path points (_points)
        for c in range(C):
            for k in range(N):
                k1 = (k + 1) % N
                Zk = self.Z[c][k]
                w = ca.vertcat(self.R[:, k], self.R[:, k1], self.V[:, k], self.V[:, k1], ca.vec(Zk))
                a = ca.SX.sym(f"a_{c}_{k}", n_out)
                self._aux.append(a)
                self._aux_w.append(w)
                self._aux_index.append(np.concatenate([self._pos[("R", k)], self._pos[("R", k1)], self._pos[("V", k)],
                                                       self._pos[("V", k1)], self._pos[("Z", c, k)]]))
                if c == 0:
                    self._kin_aux.append(self._aux_part(a, "kin"))
                self._add("collocation", self._aux_part(a, "res"), 0.0, 0.0, linear=True)
                self._records.append((c, k, a, Q))
                Q = Q + self._aux_part(a, "dQ")
                if k + 1 < N:
                    nxt = self.Z[c][k + 1][:, 0]
                elif c + 1 < C:
                    nxt = self.Z[c + 1][0][:, 0]
                else:
                    nxt = self.Zend
                self._add("continuity", self._aux_part(a, "end") - nxt, 0.0, 0.0, linear=True)
                if k + 1 == N:
                    self._cycle_ends.append(ca.vertcat(nxt, Q))
        self.Zfull_end = self._cycle_ends[-1]
        if not self.kinematic:  # eta(0) = ln h(r(0)); rho = h p needs h at the start
            self._add("initial state", self.Z[0][0][1, 0] - ca.log(red.h(self.R[:, 0])), 0.0, 0.0)

    @property
    def _points(self) -> list:
        """(cycle, k, j, t, r, rdot, rddot, z with phases) at every point of every interval,
        symbolic: for custom constraints and costs and the planner's keep-out, built on first
        use (most NLPs never need them)."""
        if not hasattr(self, "_points_list"):
            out = []
            d, h, N = self.d, self.h, self.N
            for c, k, a, Q in self._records:
                rel = ca.reshape(self._aux_part(a, "rel"), self.nq, d + 1)
                Zk = self.Z[c][k]
                t0 = (c * N + k) * h
                for j in range(d + 1):
                    r, rd, rdd = self.base(k, self.tau[j] * h)
                    out.append((c, k, j, t0 + self.tau[j] * h, r, rd, rdd, ca.vertcat(Zk[:, j], Q + rel[:, j])))
            self._points_list = out
        return self._points_list

    def state_at_cycle_end(self, c):
        """Symbolic fiber state (core states and phases) at the end of cycle c (0-based)."""
        return self._cycle_ends[c]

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
                for k in range(0, N // 2 + 1):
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

    def _next_knots(self):
        """(r_{k+1}, rdot_{k+1}) as (m, N) SX matrices, column k for interval k (closing onto
        knot 0)."""
        R, V = self.R, self.V
        return ca.horzcat(R[:, 1:], R[:, :1]), ca.horzcat(V[:, 1:], V[:, :1])

    def _pieces(self):
        """The cubic pieces of the base curve as (m, N) SX matrices, column k on interval k:
        (c0, c1, c2, c3) of r = c0 + c1 s + c2 s^2 + c3 s^3 in the local time s, built with
        whole-matrix operations (one per coefficient, not one per interval)."""
        if not hasattr(self, "_piece_matrices"):
            R1, V1 = self._next_knots()
            self._piece_matrices = hermite_coefficients(self.R, R1, self.V, V1, self.h)
        return self._piece_matrices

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
        """The named symbolic signals custom constraints and costs receive."""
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
            f += self._param_sym["effort"] * self.effort_expression() / self.T
        for cost in p.costs:
            if cost.where == "end":
                f += cost.weight * _scalar(cost.fn(self._end_signals()), cost.name)
            else:
                total = 0
                for (c, k, j, t, r, rd, rdd, zz) in self._points:
                    if self.Bc[j]:
                        total += self.Bc[j] * self.h * _scalar(cost.fn(self.signals(t, r, rd, rdd, zz)), cost.name)
                f += cost.weight * total
        return f

    def effort_expression(self):
        """Integral of |rddot|^2 over one period, exact for the piecewise-linear rddot:
        h/3 (a^2 + a b + b^2) per interval and joint, a and b its end values."""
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
                            c, kk, j, t, r, rd, rdd, z = self._points[k * (self.d + 1)]
                            self._relation(con, con.fn(self.signals(t, P, rd, rdd, z)))
                    continue
                for (c, k, j, t, r, rd, rdd, z) in self._points:
                    self._relation(con, con.fn(self.signals(t, r, rd, rdd, z)))
                self._relation(con, con.fn(self._end_signals()))
            elif con.where == "start":
                c, k, j, t, r, rd, rdd, z = self._points[0]
                self._relation(con, con.fn(self.signals(t, r, rd, rdd, z)))
            else:
                self._relation(con, con.fn(self._end_signals()))

    def _affine_in_r(self, con) -> bool:
        """Does the constraint depend on the base configuration alone, affinely?"""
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
        """The four Bernstein control points (m,) of the cubic base piece on interval k."""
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

    # -- numeric helpers ------------------------------------------------------------------
    @property
    def knot_times(self) -> np.ndarray:
        return np.arange(self.N) * self.h

    def point_times(self) -> np.ndarray:
        """Times of every (cycle, interval, tau_j) point, shape (C, N, d + 1)."""
        c = np.arange(self.C)[:, None, None]
        k = np.arange(self.N)[None, :, None]
        return (c * self.N + k + self.tau[None, None, :]) * self.h

    def guess_from_gait(self, gait, problem=None) -> np.ndarray:
        """Decision vector from a gait: knots sampled from it (time-scaled to the period),
        fiber states integrated along the resulting Hermite curve with the NLP's own ODE from
        ``problem``'s rho0 (default: the problem the transcription was built for)."""
        scale = gait.period / self.T
        tk = self.knot_times
        Rk = gait.r(tk * scale)
        Vk = gait.rdot(tk * scale) * scale
        return self.guess_from_knots(Rk, Vk, problem)

    def guess_from_knots(self, Rk, Vk, problem=None) -> np.ndarray:
        herm = HermiteGait(np.append(self.knot_times, self.T), Rk, Vk, name="guess")
        times = self.point_times()
        flat = np.unique(np.append(times.ravel(), self.C * self.T))
        rho0 = float((problem or self.problem).rho0)
        Zs = self._integrate_fiber(herm, flat, rho0)
        lookup = {round(float(t), 12): Zs[i] for i, t in enumerate(flat)}
        parts = []
        for k in range(self.N):
            parts += [Rk[k], Vk[k]]
            for c in range(self.C):
                block = np.array([lookup[round(float(t), 12)] for t in times[c, k]])  # (d+1, nz)
                parts.append(block.ravel())  # column-major (nz, d+1) == row-major (d+1, nz)
        parts.append(lookup[round(self.C * self.T, 12)])
        return np.concatenate(parts)

    def _integrate_fiber(self, gait, times, rho0):
        t = ca.SX.sym("t")
        r, rd, _ = gait.function(t)
        z = ca.SX.sym("z", self.nz)
        z0 = np.zeros(self.nz)
        if not self.kinematic:
            z0[0] = rho0
            z0[1] = math.log(float(self.red.h(gait.r([0.0])[0])))
        F = ca.integrator("guess", "cvodes", {"t": t, "x": z, "ode": self.f(r, rd, z)[0]}, 0.0, list(times[1:]),
                          {"abstol": 1e-10, "reltol": 1e-10, "linear_multistep_method": "adams",
                           "max_num_steps": 100000})
        try:
            with watch():
                out = np.array(F(x0=z0)["xf"].full()).T
        except RuntimeError as exc:
            reraise(exc)  # an interrupt inside CVODES stops the solve; a failed guess does not
            out = np.tile(z0, (len(times) - 1, 1))
        out = np.vstack([z0, out])
        return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)

    def unpack(self, x) -> dict:
        """Named arrays from a decision vector."""
        x = np.asarray(x, dtype=float).ravel()
        N, C, d, nz, m = self.N, self.C, self.d, self.nz, self.m
        R = np.zeros((N, m))
        V = np.zeros((N, m))
        Z = np.zeros((C, N, d + 1, nz))
        pos = 0
        for k in range(N):
            R[k] = x[pos:pos + m]; pos += m
            V[k] = x[pos:pos + m]; pos += m
            for c in range(C):
                Z[c, k] = x[pos:pos + nz * (d + 1)].reshape(d + 1, nz); pos += nz * (d + 1)
        Zend = x[pos:pos + nz]
        P = self.phases(x)  # (nq, C N (d+1) + 1)
        phases = P[:, :-1].T.reshape(C, N, d + 1, self.nq)
        full = np.concatenate([Z, phases], axis=3)
        return {"r": R, "rdot": V, "z": full, "z_end": np.concatenate([Zend, P[:, -1]])}

    def mapped_nlp(self) -> dict:
        """The same NLP with the interval function *mapped* over the C N intervals (one CasADi
        map node in an MX graph) instead of inlined in one SX graph: equal functions, but
        nlpsol builds it in a few hundredths of a second where the inlined graph takes tenths
        (measured at N = 60: 0.03 against 0.43 s; the iterates are identical). For use with
        :meth:`derivative_functions` and :meth:`objective_gradient`, which supply every
        derivative IPOPT asks for, so CasADi never differentiates the mapped graph.

        Returns
        -------
        dict
            ``{"x", "f", "g"}`` MX expressions for :func:`casadi.nlpsol`.
        """
        X = ca.MX.sym("x", self.x.numel())
        Pm = ca.MX.sym("p", self.P.numel())
        idx = np.asarray(self._aux_index)  # (C N, len(w)): where each interval's input w sits in x
        W = ca.reshape(X[idx.ravel().tolist()], idx.shape[1], idx.shape[0])  # column i: interval i's w
        A = self.interval.map(idx.shape[0])(W)  # (len(a), C N): the stacked interval outputs, in aux order
        g = ca.Function("G", [self.x, self.aux, self.P], [self._G])(X, ca.vec(A), Pm)
        f = ca.Function("f", [self.x, self.P], [self._f_x])(X, Pm)  # f reads few intervals: a small graph
        return {"x": X, "f": f, "g": g, "p": Pm}

    def objective_gradient(self) -> ca.Function:
        """(x, p) -> (f, grad f), from the objective's own SX graph (nlpsol's ``grad_f``)."""
        f = self._f_x
        return ca.Function("grad_f", [self.x, self.P], [f, ca.gradient(f, self.x)], ["x", "p"],
                           ["f", "grad_f_x"])

    @property
    def derivatives(self) -> dict:
        """:meth:`derivative_functions`, built once."""
        if not hasattr(self, "_derivatives"):
            self._derivatives = self.derivative_functions()
        return self._derivatives

    def derivative_functions(self) -> dict:
        """Exact first and second derivatives assembled interval by interval.

        The NLP is G(x, a) with a = A(x) the stacked interval outputs. When G and f are
        affine in a with constant coefficients (everything but custom terms on the phases),
        J = G_x + G_a A_x and H = L_xx + sum_k P_k^T Hess(mu_k^T A_k)(w_k) P_k with
        mu = dL/da constant in x. One interval is differentiated symbolically (in SX), its
        derivative functions are mapped over the intervals and the results scattered into
        the sparse Jacobian and Hessian (in MX): building takes a fraction of a second
        instead of the seconds CasADi needs for the whole inlined graph, and evaluating costs
        the same. Returns the ``jac_g`` and ``hess_lag`` options for :func:`casadi.nlpsol`,
        or {} when the structure does not hold (CasADi's own derivatives are then used).
        """
        x, a, G, f, P = self.x, self.aux, self._G, self._f, self.P
        ng, nx = G.numel(), x.numel()
        lam_f = ca.SX.sym("lam_f")
        lam_g = ca.SX.sym("lam_g", ng)
        L = lam_f * f + ca.dot(lam_g, G)
        mu = ca.gradient(L, a)
        # L_xx from the rows not affine in (x, a) alone: most of G is collocation, continuity
        # and limits, and differentiating it twice costs more than all the rest
        nonlinear = np.flatnonzero(~np.concatenate(self._g_linear)) if self._g_linear else np.zeros(0, int)
        L_nl = lam_f * f + ca.dot(lam_g[nonlinear.tolist()], G[nonlinear.tolist()])
        Gx, Ga, Lxx = ca.jacobian(G, x), ca.jacobian(G, a), ca.hessian(L_nl, x)[0]
        xa = ca.vertcat(x, a)
        # (the parameters p may enter anywhere: they are constants during a solve)
        if (ca.jacobian(mu, xa).nnz() or ca.depends_on(Ga, xa) or ca.depends_on(Gx, a)
                or ca.depends_on(Lxx, a)):
            return {}
        nint = len(self._aux_w)
        w = ca.SX.sym("w", self.interval.size1_in(0))
        out = self.interval(w)
        n_out, nw = out.numel(), w.numel()
        Jw = ca.jacobian(out, w)
        idx = np.array(self._aux_index)  # (nint, nw) positions of each interval's w in x

        # Jacobian, point by point as well: d out / d w = sum_j M_j^T Jphi(p_j) T_j + K with
        # K constant (the collocation and continuity terms linear in Z)
        Hp_fn, Hp_sp, Jp_fn, Jp_sp = self._point_derivatives()
        T, M = self._point_maps()
        n_pts = self.d * nint
        K = self._constant_jacobian(Jw, w, Jp_fn, Jp_sp, T, M)
        jr_, jc_ = (np.array(v) for v in Jp_sp.get_triplet())
        n_jp = jr_.size
        a_rows, a_cols, a_ents, a_coefs = [], [], [], []
        for j in range(self.d):
            Mt, Tj = M[j].T, T[j]
            for e in range(n_jp):
                os_, us = np.flatnonzero(Mt[:, jr_[e]]), np.flatnonzero(Tj[jc_[e]])
                for o in os_:
                    for u in us:
                        a_rows.append(np.arange(nint) * n_out + o)
                        a_cols.append(idx[:, u])
                        a_ents.append((j * nint + np.arange(nint)) * n_jp + e)
                        a_coefs.append(np.full(nint, Mt[o, jr_[e]] * Tj[jc_[e], u]))
        kr, kc = np.nonzero(K)
        for o, u in zip(kr, kc):  # the constant part multiplies a trailing 1
            a_rows.append(np.arange(nint) * n_out + o)
            a_cols.append(idx[:, u])
            a_ents.append(np.full(nint, n_pts * n_jp))
            a_coefs.append(np.full(nint, K[o, u]))
        a_rows, a_cols = np.concatenate(a_rows), np.concatenate(a_cols)
        a_ents, a_coefs = np.concatenate(a_ents), np.concatenate(a_coefs)
        n_ax = n_out * nint
        akeys, ainv = np.unique(a_cols * n_ax + a_rows, return_inverse=True)
        ax_sp = ca.Sparsity.triplet(n_ax, nx, (akeys % n_ax).tolist(), (akeys // n_ax).tolist())
        SJ = ca.DM.triplet(ainv.tolist(), a_ents.tolist(), ca.DM(a_coefs), akeys.size, n_pts * n_jp + 1)
        # Hessian, point by point: the interval's only non-linearity is phi(p_j) at its
        # collocation points, p_j = (r, rdot, z)(tau_j) = T_j w with constant T_j, so
        # Hess_w = sum_j T_j^T Hess(nu_j^T phi)(p_j) T_j; the T_j coefficients go into the
        # constant scatter matrix S, and only the small point Hessian is evaluated
        hr, hc = (np.array(v) for v in Hp_sp.get_triplet())
        rows, cols, ents, coefs = [], [], [], []
        n_hp = hr.size
        for j in range(self.d):
            Tj = T[j]
            for e in range(n_hp):
                us, vs = np.flatnonzero(Tj[hr[e]]), np.flatnonzero(Tj[hc[e]])
                for u in us:
                    for v in vs:
                        xr, xc = idx[:, u], idx[:, v]
                        keep = np.flatnonzero(xr <= xc)
                        rows.append(xr[keep])
                        cols.append(xc[keep])
                        ents.append((j * nint + keep) * n_hp + e)
                        coefs.append(np.full(keep.size, Tj[hr[e], u] * Tj[hc[e], v]))
        Lxx_triu = ca.triu(Lxx)
        rr, rc = (np.array(v, dtype=int) for v in Lxx_triu.sparsity().get_triplet())
        rows = np.concatenate(rows + [rr])
        cols = np.concatenate(cols + [rc])
        ents = np.concatenate(ents + [n_pts * n_hp + np.arange(rr.size)])
        coefs = np.concatenate(coefs + [np.ones(rr.size)])
        keys, inv = np.unique(cols * nx + rows, return_inverse=True)
        h_sp = ca.Sparsity.triplet(nx, nx, (keys % nx).tolist(), (keys // nx).tolist())
        # (DM.triplet places each value at its own (row, col); DM(sparsity, values) would
        # take the values in sorted column-major order instead)
        S = ca.DM.triplet(inv.tolist(), ents.tolist(), ca.DM(coefs), keys.size, n_pts * n_hp + rr.size)

        xm = ca.MX.sym("x", nx)
        pm = ca.MX.sym("p", P.numel())
        lfm, lgm = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
        W = ca.reshape(xm[idx.ravel().tolist()], nw, nint)
        # g through the mapped interval function, like mapped_nlp (not the inlined graph)
        g_m = ca.Function("G", [x, a, P], [G])(xm, ca.vec(self.interval.map(nint)(W)), pm)
        Gx_fn = ca.Function("Gx", [x, P], [Gx])
        if ca.depends_on(Ga, P):  # e.g. the kino-dynamic fraction weighs the phases
            Ga_m = ca.Function("Ga", [P], [Ga])(pm)
        else:
            Ga_m = ca.DM(ca.Function("Ga", [], [Ga])()["o0"])
        mu_fn = ca.Function("mu", [lam_f, lam_g, P], [mu])
        Lxx_fn = ca.Function("Lxx", [x, lam_f, lam_g, P], [ca.vertcat(*Lxx_triu.nonzeros())])

        pts = ca.horzcat(*[ca.mtimes(ca.DM(T[j]), W) for j in range(self.d)])
        Jnz = ca.vec(Jp_fn.map(n_pts)(pts))
        A_x = ca.MX(ax_sp, ca.mtimes(SJ, ca.vertcat(Jnz, 1.0)))
        J = Gx_fn(xm, pm) + ca.mtimes(Ga_m, A_x)
        MU = ca.reshape(mu_fn(lfm, lgm, pm), n_out, nint)
        nus = ca.horzcat(*[ca.mtimes(ca.DM(M[j]), MU) for j in range(self.d)])
        Hnz = ca.vec(Hp_fn.map(n_pts)(pts, nus))
        H = ca.MX(h_sp, ca.mtimes(S, ca.vertcat(Hnz, Lxx_fn(xm, lfm, lgm, pm))))
        return {
            "jac_g": ca.Function("jac_g", [xm, pm], [g_m, J], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("hess_lag", [xm, pm, lfm, lgm], [H], ["x", "p", "lam_f", "lam_g"],
                                    ["triu_hess_gamma_x_x"]),
        }

    def _point_function(self):
        m, nz = self.m, self.nz
        p = ca.SX.sym("p", 2 * m + nz)
        zdot, qdot = self.f(p[:m], p[m:2 * m], p[2 * m:])
        kin = [self.kin_residual(p[:m], p[m:2 * m])] if self.kin_residual is not None else []
        return p, ca.vertcat(zdot, qdot, *kin)

    def _point_derivatives(self):
        """The point function phi(p) = (zdot, qdot, rdot^T sigma rdot) of p = (r, rdot, z)
        differentiated: (Function (p, nu) -> nonzeros of Hess(nu^T phi), its sparsity,
        Function p -> nonzeros of d phi / d p, its sparsity), compiled (:mod:`.compiled`).

        phi depends on the system and the family alone (not on N, the period or the problem's
        numbers), so the pair is built once per system and family and shared by every
        transcription of them in the process: a plan's phases, a sweep's points."""
        memo = self.red.__dict__.setdefault("_point_derivatives", {})
        key = (self.kinematic, self.kin_residual is not None, compiled_enabled())
        if key not in memo:
            p, phi = self._point_function()
            nu = ca.SX.sym("nu", phi.numel())
            Hp = ca.hessian(ca.dot(nu, phi), p)[0]
            Hp_fn = ca.Function("point_hessian", [p, nu], [_cse(ca.vertcat(*Hp.nonzeros()))])
            Jp = ca.jacobian(phi, p)
            Jp_fn = ca.Function("point_jacobian", [p], [_cse(ca.vertcat(*Jp.nonzeros()))])
            # these two small functions are evaluated at every collocation point each iteration
            Hp_fn, Jp_fn = compile_functions([Hp_fn, Jp_fn])
            memo[key] = (Hp_fn, Hp.sparsity(), Jp_fn, Jp.sparsity())
        return memo[key]

    def _constant_jacobian(self, Jw, w, Jp_fn, Jp_sp, T, M) -> np.ndarray:
        """K = d out / d w - sum_j M_j^T Jphi(p_j) T_j, which is constant; checked at two points."""
        J_fn = ca.Function("J_interval", [w], [Jw])
        rng = np.random.default_rng(7)
        Ks = []
        for _ in range(2):
            w0 = 0.3 * rng.standard_normal(w.numel())
            Jfull = np.array(J_fn(w0).full())
            nonlin = sum(M[j].T @ np.array(ca.DM(Jp_sp, Jp_fn(T[j] @ w0)).full()) @ T[j] for j in range(self.d))
            Ks.append(Jfull - nonlin)
        if np.max(np.abs(Ks[0] - Ks[1])) > 1e-9 * max(1.0, np.max(np.abs(Ks[0]))):
            raise RuntimeError("interval Jacobian decomposition failed: the linear part is not constant")
        K = Ks[0]
        K[np.abs(K) < 1e-14] = 0.0
        return K

    def _point_maps(self):
        """The linear maps of the point function's inputs and multipliers: (T_j with
        p_j = T_j w, M_j with nu_j = M_j mu), j = 1..d."""
        m, nz, nq, d, h = self.m, self.nz, self.nq, self.d, self.h
        kin = [True] if self.kin_residual is not None else []
        n_phi = nz + nq + len(kin)  # zdot, qdot and the kinematic residual
        # the linear maps w -> p_j and mu -> nu_j
        w = ca.SX.sym("w", self.interval.size1_in(0))
        R0, R1, V0, V1 = w[:m], w[m:2 * m], w[2 * m:3 * m], w[3 * m:4 * m]
        Z = ca.reshape(w[4 * m:], nz, d + 1)
        c0, c1, c2, c3 = hermite_coefficients(R0, R1, V0, V1, h)
        T = []
        for j in range(1, d + 1):
            s = self.tau[j] * h
            pj = ca.vertcat(c0 + s * (c1 + s * (c2 + s * c3)), c1 + s * (2 * c2 + 3 * s * c3), Z[:, j])
            T.append(np.array(ca.Function("T", [w], [ca.jacobian(pj, w)])(np.zeros(w.numel())).full()))
        sl = self._aux_slices
        n_out = int(sl[-1])
        M = []
        for l in range(d):
            Ml = np.zeros((n_phi, n_out))
            Ml[:nz, sl[0] + l * nz:sl[0] + (l + 1) * nz] = h * np.eye(nz)  # res_l = h zdot_l - ...
            Ml[nz:nz + nq, sl[2]:sl[3]] += h * self.Bint[l] * np.eye(nq)  # dQ
            for jj in range(1, d + 1):  # rel column jj (column 0 is zero)
                start = sl[3] + jj * nq
                Ml[nz:nz + nq, start:start + nq] += h * self.Aint[jj - 1, l] * np.eye(nq)
            if kin:
                Ml[nz + nq, sl[4] + l] = 1.0
            M.append(Ml)
        return T, M

    def phases(self, x) -> np.ndarray:
        """The phases I_GEO, I_DYN at every path point and at the end of the motion, (nq,
        C N (d+1) + 1), from a decision vector: each interval's phases relative to its start
        (from the interval function, evaluated for all intervals at once) plus the sum of the
        increments of the intervals before it."""
        if not hasattr(self, "_interval_map"):
            self._interval_map = self.interval.map(len(self._aux_index))
        x = np.asarray(x, dtype=float).ravel()
        idx = np.asarray(self._aux_index)  # (C N, len(w))
        A = np.array(self._interval_map(x[idx].T).full())  # (len(a), C N)
        sl, nq, d = self._aux_slices, self.nq, self.d
        dQ = A[int(sl[2]):int(sl[3])]  # (nq, C N)
        rel = A[int(sl[3]):int(sl[4])].reshape(d + 1, nq, -1)  # column-major (nq, d + 1) per interval
        start = np.cumsum(dQ, axis=1) - dQ  # phases at each interval's start
        pts = start[None, :, :] + rel  # (d + 1, nq, C N)
        cols = pts.transpose(1, 2, 0).reshape(nq, -1)  # interval by interval, point by point
        return np.hstack([cols, np.sum(dQ, axis=1, keepdims=True)])


def _integration_matrices(points):
    """For collocation points tau_1..tau_d: A[j, l] = integral_0^tau_j of the l-th Lagrange
    polynomial on those points, B[l] = integral_0^1 -- a quadrature state's collocated values."""
    d = len(points)
    A = np.zeros((d, d))
    B = np.zeros(d)
    for l in range(d):
        p = np.poly1d([1.0])
        for j in range(d):
            if j != l:
                p *= np.poly1d([1.0, -points[j]]) / (points[l] - points[j])
        P = np.polyint(p)
        B[l] = P(1.0)
        for j in range(d):
            A[j, l] = P(points[j])
    return A, B


def _cse(expr):
    """Common-subexpression elimination (CasADi >= 3.6; ~15 % fewer instructions here)."""
    return ca.cse(expr) if hasattr(ca, "cse") else expr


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

