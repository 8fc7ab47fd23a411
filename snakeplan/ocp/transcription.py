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

The collocation's numbers are :mod:`snakeplan.ocp.collocation`; the symbolic points of the
motion (:class:`~snakeplan.ocp.points.CollocationPoint`) :mod:`snakeplan.ocp.points`; a
decision vector built from a gait and read back in numbers :mod:`snakeplan.ocp.iterate`;
the rows a problem adds (family, limits, objective, custom terms) and its numbers
:mod:`snakeplan.ocp.rows`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import lie
from ..errors import InputError
from ..gaits import hermite_coefficients
from .collocation import _integration_matrices, collocation_coefficients
from .derivatives import derivative_functions
from .energy import EnergyRows
from .iterate import Iterates
from .points import PathPoints
from .rows import ProblemRows


@dataclass
class Group:
    """A named block of constraints g[start:stop] with bounds [lb, ub].

    The rows of one ``_add``, or of consecutive ones of the same name; the violation reports
    give the largest violation per name.

    Attributes
    ----------
    name : str
        The block's name, as in the violation reports.
    start, stop : int
        Its rows g[start:stop].
    """

    name: str
    start: int
    stop: int


class Transcription(PathPoints, Iterates, ProblemRows, EnergyRows):
    """The NLP of a :class:`~snakeplan.schema.problem.Problem` on a built system.

    The variables are the base curve's knots and the core fiber states at every node; the
    constraints and the objective are written on auxiliary symbols that stand for each
    interval's collocation outputs (see the module docstring). One transcription serves every
    problem of its structure; a problem's numbers come from :meth:`bounds`.

    Parameters
    ----------
    problem : Problem
        The problem it is built for.
    system : MixedSystem
        The built system (``problem.build_system()``).

    Attributes
    ----------
    nlp : dict
        ``{"x", "f", "g", "p"}`` SX expressions for :func:`casadi.nlpsol`.
    lbx, ubx, lbg, ubg : numpy arrays
        The bounds of the problem it was built for: (n_x,), (n_x,), (n_g,), (n_g,).
    groups : list of Group
        Named constraint blocks, for reports.
    state_names : list of str
        Names of the fiber states z.
    kinematic : bool
        Purely kinematic (the family, or a system without one momentum): rho is not a state.
    N, d, C, m : int
        Intervals per cycle, collocation degree, cycles, base dimension.
    T, h : float
        The period and the interval length T / N (s).
    tau : (d + 1,) ndarray
        The collocation nodes of an interval, tau_0 = 0.
    nz, nq : int
        Numbers of core fiber states (NLP variables) and of phases (expressions).
    x : casadi.SX
        The decision vector (n_x, 1), interval by interval (keeps the KKT matrix banded).
    ng : int
        Number of constraint rows n_g.

    Raises
    ------
    InputError
        If the family needs one momentum and the system has none, if ``rho0`` is not 0
        without one, if ``rest_at`` does not have m values, if a box of ``limits`` does not
        fit the m base variables, or if a custom cost does not return a scalar or a custom
        constraint a relation.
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

        self._g, self._g_bounds, self.g_linear, self.groups = [], [], [], []
        self._ng = 0
        self._declare_parameters()
        self._cycle_ends = []
        self._collocation()
        self._family_constraints()
        self._limits()
        self._energy_limits()
        f = self._objective()
        self._custom_constraints()
        self.x = x
        # constraints and objective are built on auxiliary symbols standing for the outputs of
        # each interval's collocation; substituting the interval functions gives the NLP
        self.G_xa = ca.vertcat(*self._g) if self._g else ca.SX.zeros(0, 1)
        self.f_xa = ca.SX(f)
        self.aux = ca.vertcat(*self._aux)
        self.ng = self.G_xa.numel()
        self._last_bounds = None  # (problem, its bounds): a solve asks again for its Solution
        b = self.bounds(problem)
        self.lbx, self.ubx, self.lbg, self.ubg = b["lbx"], b["ubx"], b["lbg"], b["ubg"]

    @property
    def _A(self):
        """The interval outputs a as SX expressions of x, every interval inlined.

        Tenths of a second to build; only the inlined NLP needs it.
        """
        if not hasattr(self, "_A_expr"):
            self._A_expr = ca.vertcat(*[self.interval(w) for w in self.aux_w])
        return self._A_expr

    @property
    def nlp(self) -> dict:
        """The NLP as one SX graph, every interval inlined.

        ``{"x", "f", "g", "p"}``: for CasADi's own derivatives (when
        :func:`~snakeplan.ocp.derivatives.derivative_functions` cannot assemble them) and for
        the joint NLP of a plan. Built on first use; a solve with assembled derivatives uses
        :func:`~snakeplan.ocp.derivatives.mapped_nlp` instead.

        Returns
        -------
        dict
            The decision vector ``x`` (n_x, 1), the objective ``f``, the constraints ``g``
            (n_g, 1) and the parameters ``p`` (n_p, 1), as SX.
        """
        if not hasattr(self, "_nlp"):
            g, f = ca.Function("G", [self.x, self.aux, self.P], [self.G_xa, self.f_xa])(self.x, self._A, self.P)
            self._nlp = {"x": self.x, "f": f, "g": g, "p": self.P}
        return self._nlp

    @property
    def f_x(self):
        """The objective as an expression of x and p.

        f reads the interval outputs only through custom terms on the phases; then those
        intervals are inlined.

        Returns
        -------
        casadi.SX
            The scalar objective.
        """
        if not hasattr(self, "_objective_x"):
            self._objective_x = self.nlp["f"] if ca.depends_on(self.f_xa, self.aux) else self.f_xa
        return self._objective_x

    @property
    def derivatives(self) -> dict:
        """The exact derivatives of this transcription's NLP, built once.

        :func:`snakeplan.ocp.derivatives.derivative_functions` of this transcription (``{}``
        when they cannot be assembled: CasADi's own are used then).

        Returns
        -------
        dict
            nlpsol's ``jac_g`` and ``hess_lag`` options, or ``{}``.
        """
        if not hasattr(self, "_derivatives"):
            self._derivatives = derivative_functions(self)
        return self._derivatives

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
        """Return the symbolic (r, rdot, rddot) on interval k at local time s, exact Hermite cubic.

        r = c0 + s (c1 + s (c2 + s c3)) with the coefficients of the interval's end knots
        (:func:`~snakeplan.gaits.hermite_coefficients`, cached per interval): the same
        polynomials as :class:`~snakeplan.gaits.HermiteGait`.

        Parameters
        ----------
        k : int
            The interval, 0..N-1 (the last closes onto knot 0).
        s : float or casadi.SX
            Local time (s) in [0, h].

        Returns
        -------
        r : (m, 1) casadi.SX
            The base configuration (rad).
        rd : (m, 1) casadi.SX
            The base rates (rad/s).
        rdd : (m, 1) casadi.SX
            The base accelerations (rad/s^2).
        """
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
        """Add the constraint rows lb <= expr <= ub.

        ``lb`` is a number or array, or a function of the problem returning (lb, ub) (then
        ``ub`` is None): the problem's numbers (limits). ``linear``: affine in the decision
        variables and the interval outputs, so the rows add nothing to L_xx
        (:func:`~snakeplan.ocp.derivatives.derivative_functions` leaves them out of its Hessian;
        its test against CasADi's full Hessian would catch a wrong flag).
        """
        expr = ca.vec(ca.SX(expr))
        n = expr.numel()
        if n == 0:
            return
        start = self._ng
        self._ng += n
        self._g.append(expr)
        self._g_bounds.append((n, lb if callable(lb) else (lb, ub)))
        self.g_linear.append(np.full(n, bool(linear)))
        if self.groups and self.groups[-1].name == name and self.groups[-1].stop == start:
            self.groups[-1].stop = start + n
        else:
            self.groups.append(Group(name, start, start + n))

    def _interval_function(self):
        """Build the function of one interval in SX.

        w = (r_k, r_k+1, rdot_k, rdot_k+1, vec Z (nz, d+1)) ->
        [collocation residuals (nz d); end state (nz); phase increment (nq);
        phases relative to the interval start (nq (d+1)); rdot^T sigma rdot at the
        collocation points (d, purely kinematic only)].
        """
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
        self.aux_slices = np.cumsum([0] + sizes)
        return ca.Function("interval", [w], [out])

    def _aux_part(self, a, which):
        names = ["res", "end", "dQ", "rel", "kin"]
        i = names.index(which)
        return a[int(self.aux_slices[i]):int(self.aux_slices[i + 1])]

    def _collocation(self):
        N, C = self.N, self.C
        red = self.red
        self.interval = self._interval_function()
        n_out = int(self.aux_slices[-1])
        self._aux, self.aux_w, self.aux_index, self._kin_aux = [], [], [], []
        Q = ca.SX.zeros(self.nq)  # phases at the start of the current interval
        self._records = []  # (c, k, a, Q) of every interval, for the path points (points)
        for c in range(C):
            for k in range(N):
                k1 = (k + 1) % N
                Zk = self.Z[c][k]
                w = ca.vertcat(self.R[:, k], self.R[:, k1], self.V[:, k], self.V[:, k1], ca.vec(Zk))
                a = ca.SX.sym(f"a_{c}_{k}", n_out)
                self._aux.append(a)
                self.aux_w.append(w)
                self.aux_index.append(np.concatenate([self._pos[("R", k)], self._pos[("R", k1)], self._pos[("V", k)],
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

    def _next_knots(self):
        """Return (r_{k+1}, rdot_{k+1}) as (m, N) SX matrices, column k for interval k.

        The last column closes onto knot 0.
        """
        R, V = self.R, self.V
        return ca.horzcat(R[:, 1:], R[:, :1]), ca.horzcat(V[:, 1:], V[:, :1])

    def _pieces(self):
        """Return the cubic pieces of the base curve as (m, N) SX matrices, column k on interval k.

        (c0, c1, c2, c3) of r = c0 + c1 s + c2 s^2 + c3 s^3 in the local time s, built with
        whole-matrix operations (one per coefficient, not one per interval).
        """
        if not hasattr(self, "_piece_matrices"):
            R1, V1 = self._next_knots()
            self._piece_matrices = hermite_coefficients(self.R, R1, self.V, V1, self.h)
        return self._piece_matrices
