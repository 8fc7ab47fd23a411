"""Symbolic reduction of a system on SE(2) x M to the paper's equations (3)-(5) and (9)-(10).

Everything here is derived from the blocks of eq. (1) and (2) with CasADi SX; nothing is
specific to a robot.

* Allowed directions Omega(r): a basis of the null space of omega_xi (for k = 2 the cross
  product w1 x w2 of its rows, unnormalised, DESIGN §3).
* Reconstruction (3): with K = [omega_xi; Omega^T I] (3 x 3),
  xi = -A rdot + Gamma p, A = K^-1 [omega_r; Omega^T IA], Gamma = K^-1 [0; 1].
* Momentum p = Omega^T dl/dxi = Omega^T (I xi + IA rdot), eq. (4).
* Momentum evolution from the Euler-Poincare-d'Alembert equations: the constraint forces
  lie in the row space of omega_xi, so Omega^T (d/dt mu - ad*_xi mu) = 0 with
  mu = dl/dxi, i.e. p_dot = (dOmega/dt)^T mu + Omega^T ad*_xi mu. For one momentum this is
  the quadratic form (5), whose coefficients sigma_pp, sigma_p_rdot, sigma_rdot_rdot are read
  off as exact second derivatives.
* Integrating factor: grad(ln h) = -sigma_p_rdot, h(0) = 1, exists when
  curl(sigma_p_rdot) = 0 (errata §4.7). ln h is the line integral along the straight segment
  from r = 0, by Gauss-Legendre quadrature (spectrally accurate for the analytic integrand).
  Then rho = h p, Gamma_bar = Gamma / h, Sigma_bar = h sigma_rdot_rdot and
  rho_dot = rdot^T Sigma_bar rdot, eq. (10).

When the integrating factor cannot exist (sigma_pp != 0 or a curl), a warning says so and the
momentum variable is the unscaled p (h = 1); every later tool works with it unchanged.
"""

from __future__ import annotations

import warnings
from functools import cached_property

import casadi as ca
import numpy as np

from .full_model import null_basis, null_basis_1

#: Gauss-Legendre nodes for the line integral of ln h along the segment from r = 0 (error
#: ~ 1e-15 where that segment keeps > ~1 rad from the singular configurations, as it does
#: for gaits inside the joint limits; behind a singular configuration it is not resolved,
#: and :func:`snakeplan.analysis.integrating_factor` uses graded composite panels instead).
H_QUADRATURE_NODES = 24

#: Relative tolerance for the symbolic identities checked when the system is built.
IDENTITY_RTOL = 1e-9


def _ad_star(xi, mu):
    """ad*_xi mu on se(2) for left-trivialised velocities (Euler-Poincare sign)."""
    return ca.vertcat(xi[2] * mu[1], -xi[2] * mu[0], xi[1] * mu[0] - xi[0] * mu[1])


def _inv3(K):
    """Inverse and determinant of a 3 x 3 SX matrix by the adjugate (compact expressions)."""
    det = ca.det(K)
    adj = ca.SX.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            rows = [a for a in range(3) if a != j]
            cols = [b for b in range(3) if b != i]
            minor = K[rows[0], cols[0]] * K[rows[1], cols[1]] - K[rows[0], cols[1]] * K[rows[1], cols[0]]
            adj[i, j] = (-1) ** (i + j) * minor
    return adj / det, det


class ReducedDynamics:
    """The reduced equations of motion of a system, as CasADi Functions of the base.

    Derived once, symbolically, from the system's blocks (see the module docstring). Every
    Function takes r and rdot of shape (m,) and p and rho of shape (n_p,), n_p = 3 - k; xi is
    the body velocity (m/s, m/s, rad/s). With one momentum variable (n_p = 1) the constructor
    computes the coefficients of eq. (5) and the integrating factor; otherwise, or when the
    integrating factor cannot exist, rho is the unscaled p.

    Parameters
    ----------
    system : MixedSystem
        The system to reduce (its blocks, base symbol r and number of constraints k).
    h_nodes : int
        Gauss-Legendre nodes of the line integral of ln h (:data:`H_QUADRATURE_NODES`).

    Attributes
    ----------
    system : MixedSystem
        The reduced system.
    m, k, n_p : int
        Dimension of the base, number of constraints and number of momentum variables.
    expr : dict of str to casadi.SX
        The symbolic expressions behind the Functions (``Omega``, ``K``, ``K_det``, ``A``,
        ``Gamma``, ``xi``, ``pdot``, ``h``, ``Gamma_bar``, ``Sigma_bar`` and, for one momentum,
        ``sigma_pp``, ``sigma_p_rdot``, ``sigma_rdot_rdot``).
    Omega : casadi.Function
        r -> (3, n_p): allowed directions (basis of the null space of omega_xi).
    A : casadi.Function
        r -> (3, m): local form of the (mixed non-holonomic) connection.
    Gamma : casadi.Function
        r -> (3, n_p): Gamma = K^-1 [0; 1], the momentum part of the reconstruction (3).
    momentum : casadi.Function
        (r, xi, rdot) -> p (n_p,).
    pdot : casadi.Function
        (r, rdot, p) -> p_dot (n_p,): the momentum evolution equation.
    reconstruction : casadi.Function
        (r, rdot, p) -> xi (3,): eq. (3), xi = -A rdot + Gamma p.
    sigma_pp, sigma_p_rdot, sigma_rdot_rdot : casadi.Function
        r -> (1, 1), (1, m), (m, m): coefficients of eq. (5) (one momentum only).
    curl_sigma_p_rdot : casadi.Function
        r -> (m (m - 1) / 2,): d sigma_j / d r_i - d sigma_i / d r_j for i < j (one momentum
        only).
    h : casadi.Function
        r -> scalar: integrating factor, h(0) = 1 (identically 1 when unscaled).
    Gamma_bar, Sigma_bar : casadi.Function
        r -> (3, n_p), (m, m); Sigma_bar is None when n_p != 1.
    rhs : casadi.Function
        (r, rdot, rho) -> (rho_dot (n_p,), xi (3,)): the reduced ODE (9)-(10).
    K, K_det : casadi.Function
        r -> (3, 3), scalar: K = [omega_xi; Omega^T I] and its determinant; K is singular
        exactly where the reconstruction is.
    regularity : casadi.Function
        r -> scalar: |det K| / (product of K's row norms), in [0, 1]; 0 at singular
        configurations.
    constraint_minors : casadi.Function or None
        r -> (minors, d minors / dr), or None when k = 0. The k x k minors of omega_xi vanish
        exactly where the constraints lose rank: det omega_xi (1,) for k = 3, the components
        of Omega (3,) for k = 2, omega_xi^T (3,) for k = 1; the Jacobian is (count, m).
    height : casadi.Function or None
        r -> (3,): height functions F^i = dA^i_1/dr2 - dA^i_2/dr1 (m = 2 only, else None).
    scaled : bool
        Whether rho = h p (True) or the momentum is the unscaled p (False).
    scaling_note : str
        Why, in one sentence.

    Raises
    ------
    InputError
        When the system's constraint rows are dependent (:attr:`MixedSystem.k
        <snakeplan.mechanics.system.MixedSystem.k>`).

    Warns
    -----
    UserWarning
        When n_p = 1 but sigma_pp = 0 or curl(sigma_p_rdot) = 0 fails (relative residual above
        :data:`IDENTITY_RTOL`): no integrating factor h(r) exists and rho is the unscaled p.
    """

    def __init__(self, system, h_nodes: int = H_QUADRATURE_NODES):
        self.system = system
        self.m = m = system.m
        self.k = k = system.k
        self.n_p = n_p = 3 - k
        r = system.r
        b = system.blocks
        I, IA, w_xi, w_r = b["I"], b["IA"], b["omega_xi"], b["omega_r"]
        rd = ca.SX.sym("rdot", m)
        p = ca.SX.sym("p", n_p)
        xi_s = ca.SX.sym("xi", 3)
        self._r, self._rd, self._p = r, rd, p

        # allowed directions and the reconstruction
        if k == 1:
            from .full_model import _least_aligned_axes

            Om = null_basis_1(w_xi, _least_aligned_axes(w_xi, r))
        else:
            Om = null_basis(w_xi)
        K = ca.vertcat(w_xi, Om.T @ I)
        Kinv, Kdet = _inv3(K)
        A = Kinv @ ca.vertcat(w_r, Om.T @ IA)
        Gam = Kinv @ ca.vertcat(ca.SX.zeros(k, n_p), ca.SX.eye(n_p))
        xi = -A @ rd + Gam @ p
        mu = I @ xi + IA @ rd
        Om_dot = ca.horzcat(*[ca.jacobian(Om[:, j], r) @ rd for j in range(n_p)]) if n_p else ca.SX.zeros(3, 0)
        pdot = Om_dot.T @ mu + Om.T @ _ad_star(xi, mu) if n_p else ca.SX.zeros(0, 1)
        self.expr = {"Omega": Om, "K": K, "K_det": Kdet, "A": A, "Gamma": Gam, "xi": xi, "pdot": pdot}

        F = ca.Function
        self.Omega = F("Omega", [r], [Om], ["r"], ["Omega"])
        self.A = F("A", [r], [A], ["r"], ["A"])
        self.Gamma = F("Gamma", [r], [Gam], ["r"], ["Gamma"])
        self.K = F("K", [r], [K], ["r"], ["K"])
        # k x k minors of omega_xi: all vanish exactly where the constraints lose rank
        # (for k = 2 they are the components of Omega); with their Jacobian, for root finding
        if k == 0:
            self.constraint_minors = None
        else:
            phi = ca.det(w_xi) if k == 3 else (Om if k == 2 else w_xi.T)
            self.constraint_minors = F("constraint_minors", [r], [phi, ca.jacobian(phi, r)], ["r"], ["minors", "jac"])
        self.K_det = F("K_det", [r], [Kdet], ["r"], ["det_K"])
        # Hadamard ratio |det K| / prod of K's row norms: in [0, 1], 0 exactly where K is
        # singular, scale-free, and far cheaper than a condition number along dense samples
        row_norms = [ca.norm_2(K[i, :]) for i in range(3)]
        self.regularity = F("regularity", [r], [ca.fabs(Kdet) / (row_norms[0] * row_norms[1] * row_norms[2])],
                            ["r"], ["hadamard_ratio"])
        self.momentum = F("momentum", [r, xi_s, rd], [Om.T @ (I @ xi_s + IA @ rd)], ["r", "xi", "rdot"], ["p"])
        self.pdot = F("pdot", [r, rd, p], [pdot], ["r", "rdot", "p"], ["pdot"])
        self.reconstruction = F("reconstruction", [r, rd, p], [xi], ["r", "rdot", "p"], ["xi"])
        if m == 2:
            dA1 = ca.jacobian(A[:, 0], r)
            dA2 = ca.jacobian(A[:, 1], r)
            height = dA1[:, 1] - dA2[:, 0]
            self.height = F("height", [r], [height], ["r"], ["F"])
        else:
            self.height = None

        self.scaled = False
        self.scaling_note = ""
        if n_p == 1:
            self._momentum_coefficients(r, rd, p, pdot)
            self._integrating_factor(r, h_nodes)
        else:
            self.scaling_note = (
                f"{n_p} momentum variables: the scaled momentum needs exactly one (l - k = 1); "
                "rho is the unscaled momentum p"
            )
            self._unscaled(r, rd, p, pdot)

    # -- one momentum: eq. (5) and the integrating factor ---------------------------------
    def _momentum_coefficients(self, r, rd, p, pdot):
        zero = {"rd": ca.SX.zeros(self.m), "p": ca.SX.zeros(1)}

        def at_zero(e):
            return ca.substitute([e], [rd, p], [zero["rd"], zero["p"]])[0]

        s_pp = at_zero(0.5 * ca.hessian(pdot, p)[0])
        s_prd = at_zero(ca.jacobian(ca.jacobian(pdot, p), rd))
        s_rdrd = at_zero(0.5 * ca.hessian(pdot, rd)[0])
        self.expr.update({"sigma_pp": s_pp, "sigma_p_rdot": s_prd, "sigma_rdot_rdot": s_rdrd})
        F = ca.Function
        self.sigma_pp = F("sigma_pp", [r], [s_pp], ["r"], ["sigma_pp"])
        self.sigma_p_rdot = F("sigma_p_rdot", [r], [s_prd], ["r"], ["sigma_p_rdot"])
        self.sigma_rdot_rdot = F("sigma_rdot_rdot", [r], [s_rdrd], ["r"], ["sigma_rdot_rdot"])
        # curl of the 1-form sigma_p_rdot: d sigma_j / d r_i - d sigma_i / d r_j, i < j
        J = ca.jacobian(s_prd.T, r)  # J[j, i] = d sigma_j / d r_i
        curl = [J[j, i] - J[i, j] for i in range(self.m) for j in range(i + 1, self.m)]
        self.curl_sigma_p_rdot = F("curl_sigma_p_rdot", [r], [ca.vertcat(*curl) if curl else ca.SX.zeros(0, 1)])
        self._dsigma = F("dsigma", [r], [J])

    def identity_residuals(self, points=None) -> dict:
        """Return the largest relative residuals of sigma_pp = 0 and curl(sigma_p_rdot) = 0.

        Evaluated at seeded generic points of the base box (or ``points``, shape (n, m)),
        each relative to the size of the quantities it is made of: sigma_pp relative to the
        sum of the largest entries of sigma_rdot_rdot and sigma_p_rdot, the curl relative to the largest
        derivative of sigma_p_rdot. The integrating factor exists when both are below
        :data:`IDENTITY_RTOL`.

        Parameters
        ----------
        points : (n, m) array_like, optional
            Base points (rad or m); default 9 points of
            :meth:`~snakeplan.mechanics.system.MixedSystem.generic_points`.

        Returns
        -------
        dict of str to float
            ``sigma_pp`` and ``curl_sigma_p_rdot`` (dimensionless; the curl is 0 for m = 1), or
            an empty dict when the system does not have exactly one momentum variable.
        """
        if self.n_p != 1:
            return {}
        pts = self.system.generic_points(9) if points is None else np.atleast_2d(points)
        spp, curl = 0.0, 0.0
        for r in pts:
            s_pp = abs(float(self.sigma_pp(r)))
            scale = np.abs(self.sigma_rdot_rdot(r).full()).max() + np.abs(self.sigma_p_rdot(r).full()).max()
            spp = max(spp, s_pp / max(scale, 1e-300))
            if self.m > 1:
                c = np.abs(self.curl_sigma_p_rdot(r).full()).max()
                cscale = np.abs(self._dsigma(r).full()).max()
                curl = max(curl, c / max(cscale, 1e-300))
        return {"sigma_pp": spp, "curl_sigma_p_rdot": curl}

    def _integrating_factor(self, r, nodes):
        res = self.identity_residuals()
        if res["sigma_pp"] > IDENTITY_RTOL or res["curl_sigma_p_rdot"] > IDENTITY_RTOL:
            why = (
                f"sigma_pp = 0 fails (relative {res['sigma_pp']:.1e})"
                if res["sigma_pp"] > IDENTITY_RTOL
                else f"curl(sigma_p_rdot) = 0 fails (relative {res['curl_sigma_p_rdot']:.1e})"
            )
            self.scaling_note = (
                f"system {self.system.name!r}: no integrating factor h(r) exists because {why}; "
                "rho is the unscaled momentum p"
            )
            warnings.warn(self.scaling_note, stacklevel=3)
            self._unscaled(r, self._rd, self._p, self.expr["pdot"])
            return
        s_fn = self.sigma_p_rdot
        x, w = np.polynomial.legendre.leggauss(nodes)
        s_nodes, w = 0.5 * (x + 1.0), 0.5 * w  # on [0, 1]
        ln_h = 0
        for s, wt in zip(s_nodes, w):
            ln_h -= wt * (s_fn(float(s) * r) @ r)
        h = ca.exp(ln_h)
        self.scaled = True
        self.scaling_note = "rho = h(r) p with grad(ln h) = -sigma_p_rdot, h(0) = 1"
        self._finish(r, h, self.expr["Gamma"] / h, h * self.expr["sigma_rdot_rdot"])

    def _unscaled(self, r, rd, p, pdot):
        self.scaled = False
        h = ca.SX.ones(1)
        # Sigma_bar exists only for one momentum variable (eq. (5) is a scalar equation)
        self._finish(r, h, self.expr["Gamma"], self.expr.get("sigma_rdot_rdot"))

    def _finish(self, r, h, Gbar, Sbar):
        rd, p = self._rd, self._p
        F = ca.Function
        self.expr.update({"h": h, "Gamma_bar": Gbar, "Sigma_bar": Sbar})
        self.h = F("h", [r], [h], ["r"], ["h"])
        self.Gamma_bar = F("Gamma_bar", [r], [Gbar], ["r"], ["Gamma_bar"])
        self.Sigma_bar = None if Sbar is None else F("Sigma_bar", [r], [Sbar], ["r"], ["Sigma_bar"])
        rho = ca.SX.sym("rho", self.n_p)
        if self.scaled:
            rho_dot = rd.T @ Sbar @ rd
        else:
            rho_dot = ca.substitute(self.expr["pdot"], p, rho)
        xi = -self.expr["A"] @ rd + Gbar @ rho
        self.rhs = F("reduced_rhs", [r, rd, rho], [rho_dot, xi], ["r", "rdot", "rho"], ["rho_dot", "xi"])

    def mapped(self, name: str, n: int) -> ca.Function:
        """Return ``getattr(self, name).map(n)``, cached: building a map costs more than a call.

        One map per ``(name, n)`` serves every evaluation along n samples at once, e.g. of
        :attr:`A` or :attr:`regularity` along a gait.

        Parameters
        ----------
        name : str
            Name of a Function attribute, e.g. ``"rhs"``.
        n : int
            Number of evaluations the map makes at once (columns of its inputs).

        Returns
        -------
        casadi.Function
            The mapped Function, the same object for the same ``(name, n)``.
        """
        cache = self.__dict__.setdefault("_maps", {})
        if (name, n) not in cache:
            cache[(name, n)] = getattr(self, name).map(n)
        return cache[(name, n)]

    # -- the same dynamics with ln h carried along the path --------------------------------
    @cached_property
    def _path(self):
        """Symbols and expressions of the dynamics with eta = ln h carried along the path."""
        r, rd = self._r, self._rd
        rho = ca.SX.sym("rho", self.n_p)
        eta = ca.SX.sym("eta")
        A, Gam = self.expr["A"], self.expr["Gamma"]
        xi_geo = -A @ rd
        if self.scaled:
            hval = ca.exp(eta)
            rho_dot = hval * (rd.T @ self.expr["sigma_rdot_rdot"] @ rd)
            eta_dot = -(self.expr["sigma_p_rdot"] @ rd)
            xi_dyn = Gam @ rho / hval
        else:
            rho_dot = ca.substitute(self.expr["pdot"], self._p, rho)
            eta_dot = ca.SX.zeros(1)
            xi_dyn = Gam @ rho
        return [r, rd, rho, eta], rho_dot, eta_dot, xi_geo, xi_dyn

    @cached_property
    def path_rhs(self):
        """(r, rdot, rho, eta) -> (rho_dot, eta_dot, xi, xi_geo, xi_dyn) with eta = ln h.

        Along a motion, ln h can be integrated exactly instead of by quadrature:
        d(ln h)/dt = -sigma_p_rdot rdot. The simulator uses this form (cheaper, and exact up
        to the integrator's tolerance); :attr:`rhs` is the same ODE with h(r) by quadrature.
        xi = xi_geo + xi_dyn, with xi_geo = -A rdot and xi_dyn = Gamma rho / h (Gamma rho and
        eta_dot = 0 when unscaled).

        Returns
        -------
        casadi.Function
            Inputs r (m,), rdot (m,), rho (n_p,), eta (scalar); outputs rho_dot (n_p,),
            eta_dot (scalar), xi, xi_geo, xi_dyn (3,) each (m/s, m/s, rad/s).
        """
        args, rho_dot, eta_dot, xi_geo, xi_dyn = self._path
        return ca.Function(
            "path_rhs", args, [rho_dot, eta_dot, xi_geo + xi_dyn, xi_geo, xi_dyn],
            ["r", "rdot", "rho", "eta"], ["rho_dot", "eta_dot", "xi", "xi_geo", "xi_dyn"],
        )

    @cached_property
    def path_xi(self):
        """(r, rdot, rho, eta) -> xi, the reconstruction part of :attr:`path_rhs` alone.

        The body velocity xi = xi_geo + xi_dyn of :attr:`path_rhs`, without the rates of rho
        and eta: for samples of a motion whose rho and eta are known.

        Returns
        -------
        casadi.Function
            Inputs as for :attr:`path_rhs`; output xi (3,) (m/s, m/s, rad/s).
        """
        args, _, _, xi_geo, xi_dyn = self._path
        return ca.Function("path_xi", args, [xi_geo + xi_dyn], ["r", "rdot", "rho", "eta"], ["xi"])
