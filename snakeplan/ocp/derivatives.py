"""Exact first and second derivatives of a transcription's NLP, assembled interval by interval.

The NLP of :class:`~snakeplan.ocp.transcription.Transcription` is G(x, a) with a = A(x) the
stacked outputs of one interval function, evaluated on every interval. Its only non-linearity
is the point function phi(p) = (zdot, qdot, rdot^T sigma rdot) at the collocation points,
p = (r, rdot, z). So one point is differentiated symbolically (in SX, compiled:
:mod:`snakeplan.ocp.compiled`), mapped over the points, and scattered into the sparse Jacobian
and Hessian through constant matrices (in MX). :func:`derivative_functions` returns them as
nlpsol's ``jac_g`` and ``hess_lag``; :func:`mapped_nlp` and :func:`objective_gradient` give
the NLP and the gradient that go with them, so CasADi never differentiates the whole graph.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..gaits import hermite_coefficients
from .compiled import compile_functions
from .compiled import enabled as compiled_enabled
from .energy import energy_hessian, energy_jacobian


def mapped_nlp(tr) -> dict:
    """Build the transcription's NLP with the interval function mapped over its intervals.

    The same NLP with the interval function *mapped* over the C N intervals (one CasADi
    map node in an MX graph) instead of inlined in one SX graph: equal functions, but
    nlpsol builds it in a few hundredths of a second where the inlined graph takes tenths
    (measured at N = 60: 0.03 against 0.43 s; the iterates are identical). For use with
    :func:`derivative_functions` and :func:`objective_gradient`, which supply every
    derivative IPOPT asks for, so CasADi never differentiates the mapped graph.

    Parameters
    ----------
    tr : Transcription
        The transcription (:class:`~snakeplan.ocp.transcription.Transcription`) whose NLP it is.

    Returns
    -------
    dict
        ``{"x", "f", "g", "p"}`` MX expressions for :func:`casadi.nlpsol`: the decision
        vector x (n_x,), the objective f (scalar), the constraints g (n_g,) and the NLP
        parameters p (n_p,).
    """
    X = ca.MX.sym("x", tr.x.numel())
    Pm = ca.MX.sym("p", tr.P.numel())
    idx = np.asarray(tr.aux_index)  # (C N, len(w)): where each interval's input w sits in x
    W = ca.reshape(X[idx.ravel().tolist()], idx.shape[1], idx.shape[0])  # column i: interval i's w
    A = tr.interval.map(idx.shape[0])(W)  # (len(a), C N): the stacked interval outputs, in aux order
    g = ca.Function("G", [tr.x, tr.aux, tr.P], [tr.G_xa])(X, ca.vec(A), Pm)
    f = ca.Function("f", [tr.x, tr.P], [tr.f_x])(X, Pm)  # f reads few intervals: a small graph
    return {"x": X, "f": f, "g": g, "p": Pm}


def objective_gradient(tr) -> ca.Function:
    """Build nlpsol's ``grad_f``: (x, p) -> (f, grad f), from the objective's own SX graph.

    The option that goes with :func:`mapped_nlp`: the gradient comes from the SX graph of the
    transcription's ``f_x``, so CasADi never differentiates the mapped graph.

    Parameters
    ----------
    tr : Transcription
        The transcription whose objective ``f_x`` is differentiated.

    Returns
    -------
    casadi.Function
        Inputs ``x`` (n_x,) and ``p`` (n_p,); outputs ``f`` (scalar) and ``grad_f_x`` (n_x,).
    """
    f = tr.f_x
    return ca.Function("grad_f", [tr.x, tr.P], [f, ca.gradient(f, tr.x)], ["x", "p"],
                       ["f", "grad_f_x"])


def derivative_functions(tr) -> dict:
    """Assemble the exact first and second derivatives of the NLP interval by interval.

    The NLP is G(x, a) with a = A(x) the stacked interval outputs. When G and f are
    affine in a with constant coefficients (everything but custom terms on the phases),
    J = G_x + G_a A_x and H = L_xx + sum_k P_k^T Hess(mu_k^T A_k)(w_k) P_k with
    mu = dL/da constant in x. One interval is differentiated symbolically (in SX), its
    derivative functions are mapped over the intervals and the results scattered into
    the sparse Jacobian and Hessian (in MX): building takes a fraction of a second
    instead of the seconds CasADi needs for the whole inlined graph, and evaluating costs
    the same.

    Parameters
    ----------
    tr : Transcription
        The transcription (its ``G_xa``, ``f_xa``, ``aux``, ``interval`` and ``aux_index``).

    Returns
    -------
    dict
        The ``jac_g`` and ``hess_lag`` options for :func:`casadi.nlpsol`: ``jac_g`` maps
        (``x`` (n_x,), ``p``) to (``g`` (n_g,), ``jac_g_x`` (n_g, n_x)), ``hess_lag`` maps
        (``x``, ``p``, ``lam_f``, ``lam_g`` (n_g,)) to ``triu_hess_gamma_x_x`` (n_x, n_x),
        the upper triangle of the Lagrangian's Hessian. {} when the structure does not hold
        (CasADi's own derivatives are then used).

    Raises
    ------
    RuntimeError
        If the interval Jacobian's remainder K, checked at two random points, is not constant
        (an internal inconsistency, not bad input).
    """
    x, a, G, f, P = tr.x, tr.aux, tr.G_xa, tr.f_xa, tr.P
    ng, nx = G.numel(), x.numel()
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", ng)
    # the energy rows get their Jacobian and Hessian point by point (energy_jacobian,
    # energy_hessian): here they are zeros, which CasADi differentiates for nothing
    blocks = set(getattr(tr, "energy_blocks", ()))
    if blocks:
        G = ca.vertcat(*[ca.SX.zeros(g.numel()) if i in blocks else g for i, g in enumerate(tr._g)])
    f_nl = getattr(tr, "f_without_energy", f)
    L = lam_f * f_nl + ca.dot(lam_g, G)
    mu = ca.gradient(L, a)
    # L_xx from the rows not affine in (x, a) alone: most of G is collocation, continuity
    # and limits, and differentiating it twice costs more than all the rest
    nonlinear = np.flatnonzero(~np.concatenate(tr.g_linear)) if tr.g_linear else np.zeros(0, int)
    L_nl = lam_f * f_nl + ca.dot(lam_g[nonlinear.tolist()], G[nonlinear.tolist()])
    Gx, Ga, Lxx = ca.jacobian(G, x), ca.jacobian(G, a), ca.hessian(L_nl, x)[0]
    xa = ca.vertcat(x, a)
    # (the parameters p may enter anywhere: they are constants during a solve)
    if (ca.jacobian(mu, xa).nnz() or ca.depends_on(Ga, xa) or ca.depends_on(Gx, a)
            or ca.depends_on(Lxx, a)):
        return {}
    nint = len(tr.aux_w)
    w = ca.SX.sym("w", tr.interval.size1_in(0))
    out = tr.interval(w)
    n_out, nw = out.numel(), w.numel()
    Jw = ca.jacobian(out, w)
    idx = np.array(tr.aux_index)  # (nint, nw) positions of each interval's w in x

    # Jacobian, point by point as well: d out / d w = sum_j M_j^T Jphi(p_j) T_j + K with
    # K constant (the collocation and continuity terms linear in Z)
    Hp_fn, Hp_sp, Jp_fn, Jp_sp = _point_derivatives(tr)
    T, M = _point_maps(tr)
    n_pts = tr.d * nint
    K = _constant_jacobian(tr, Jw, w, Jp_fn, Jp_sp, T, M)
    jr_, jc_ = (np.array(v) for v in Jp_sp.get_triplet())
    n_jp = jr_.size
    a_rows, a_cols, a_ents, a_coefs = [], [], [], []
    for j in range(tr.d):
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
    for j in range(tr.d):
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
    g_m = ca.Function("G", [x, a, P], [tr.G_xa])(xm, ca.vec(tr.interval.map(nint)(W)), pm)
    Gx_fn = ca.Function("Gx", [x, P], [Gx])
    if ca.depends_on(Ga, P):  # e.g. the kino-dynamic fraction weighs the phases
        Ga_m = ca.Function("Ga", [P], [Ga])(pm)
    else:
        Ga_m = ca.DM(ca.Function("Ga", [], [Ga])()["o0"])
    mu_fn = ca.Function("mu", [lam_f, lam_g, P], [mu])
    Lxx_fn = ca.Function("Lxx", [x, lam_f, lam_g, P], [ca.vertcat(*Lxx_triu.nonzeros())])

    pts = ca.horzcat(*[ca.mtimes(ca.DM(T[j]), W) for j in range(tr.d)])
    Jnz = ca.vec(Jp_fn.map(n_pts)(pts))
    A_x = ca.MX(ax_sp, ca.mtimes(SJ, ca.vertcat(Jnz, 1.0)))
    J = Gx_fn(xm, pm) + ca.mtimes(Ga_m, A_x)
    e_rows, J_energy = energy_jacobian(tr, xm)
    if J_energy is not None:
        place = ca.DM.triplet(e_rows.tolist(), list(range(e_rows.size)), ca.DM.ones(e_rows.size), ng, e_rows.size)
        J = J + ca.mtimes(place, J_energy)
    MU = ca.reshape(mu_fn(lfm, lgm, pm), n_out, nint)
    nus = ca.horzcat(*[ca.mtimes(ca.DM(M[j]), MU) for j in range(tr.d)])
    Hnz = ca.vec(Hp_fn.map(n_pts)(pts, nus))
    H = ca.MX(h_sp, ca.mtimes(S, ca.vertcat(Hnz, Lxx_fn(xm, lfm, lgm, pm))))
    H_energy = energy_hessian(tr, xm, pm, lfm, lgm)
    if H_energy is not None:
        H = H + H_energy
    return {
        "jac_g": ca.Function("jac_g", [xm, pm], [g_m, J], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [xm, pm, lfm, lgm], [H], ["x", "p", "lam_f", "lam_g"],
                                ["triu_hess_gamma_x_x"]),
    }


def _point_function(tr):
    m, nz = tr.m, tr.nz
    p = ca.SX.sym("p", 2 * m + nz)
    zdot, qdot = tr.f(p[:m], p[m:2 * m], p[2 * m:])
    kin = [tr.kin_residual(p[:m], p[m:2 * m])] if tr.kin_residual is not None else []
    return p, ca.vertcat(zdot, qdot, *kin)


def _point_derivatives(tr):
    """Differentiate the point function phi(p) = (zdot, qdot, rdot^T sigma rdot), p = (r, rdot, z).

    Returns (Function (p, nu) -> nonzeros of Hess(nu^T phi), its sparsity, Function p ->
    nonzeros of d phi / d p, its sparsity), compiled (:mod:`.compiled`).

    phi depends on the system and the family alone (not on N, the period or the problem's
    numbers), so the pair is built once per system and family and shared by every
    transcription of them in the process: a plan's phases, a sweep's points.
    """
    memo = tr.red.__dict__.setdefault("_point_derivatives", {})
    key = (tr.kinematic, tr.kin_residual is not None, compiled_enabled())
    if key not in memo:
        p, phi = _point_function(tr)
        nu = ca.SX.sym("nu", phi.numel())
        Hp = ca.hessian(ca.dot(nu, phi), p)[0]
        Hp_fn = ca.Function("point_hessian", [p, nu], [_cse(ca.vertcat(*Hp.nonzeros()))])
        Jp = ca.jacobian(phi, p)
        Jp_fn = ca.Function("point_jacobian", [p], [_cse(ca.vertcat(*Jp.nonzeros()))])
        # these two small functions are evaluated at every collocation point each iteration
        Hp_fn, Jp_fn = compile_functions([Hp_fn, Jp_fn])
        memo[key] = (Hp_fn, Hp.sparsity(), Jp_fn, Jp.sparsity())
    return memo[key]


def _constant_jacobian(tr, Jw, w, Jp_fn, Jp_sp, T, M) -> np.ndarray:
    """Return K = d out / d w - sum_j M_j^T Jphi(p_j) T_j, which is constant; checked at two points."""
    J_fn = ca.Function("J_interval", [w], [Jw])
    rng = np.random.default_rng(7)
    Ks = []
    for _ in range(2):
        w0 = 0.3 * rng.standard_normal(w.numel())
        Jfull = np.array(J_fn(w0).full())
        nonlin = sum(M[j].T @ np.array(ca.DM(Jp_sp, Jp_fn(T[j] @ w0)).full()) @ T[j] for j in range(tr.d))
        Ks.append(Jfull - nonlin)
    if np.max(np.abs(Ks[0] - Ks[1])) > 1e-9 * max(1.0, np.max(np.abs(Ks[0]))):
        raise RuntimeError("interval Jacobian decomposition failed: the linear part is not constant")
    K = Ks[0]
    K[np.abs(K) < 1e-14] = 0.0
    return K


def _point_maps(tr):
    """Return the linear maps of the point function's inputs and multipliers.

    (T_j with p_j = T_j w, M_j with nu_j = M_j mu), j = 1..d.
    """
    m, nz, nq, d, h = tr.m, tr.nz, tr.nq, tr.d, tr.h
    kin = [True] if tr.kin_residual is not None else []
    n_phi = nz + nq + len(kin)  # zdot, qdot and the kinematic residual
    # the linear maps w -> p_j and mu -> nu_j
    w = ca.SX.sym("w", tr.interval.size1_in(0))
    R0, R1, V0, V1 = w[:m], w[m:2 * m], w[2 * m:3 * m], w[3 * m:4 * m]
    Z = ca.reshape(w[4 * m:], nz, d + 1)
    c0, c1, c2, c3 = hermite_coefficients(R0, R1, V0, V1, h)
    T = []
    for j in range(1, d + 1):
        s = tr.tau[j] * h
        pj = ca.vertcat(c0 + s * (c1 + s * (c2 + s * c3)), c1 + s * (2 * c2 + 3 * s * c3), Z[:, j])
        T.append(np.array(ca.Function("T", [w], [ca.jacobian(pj, w)])(np.zeros(w.numel())).full()))
    sl = tr.aux_slices
    n_out = int(sl[-1])
    M = []
    for l in range(d):
        Ml = np.zeros((n_phi, n_out))
        Ml[:nz, sl[0] + l * nz:sl[0] + (l + 1) * nz] = h * np.eye(nz)  # res_l = h zdot_l - ...
        Ml[nz:nz + nq, sl[2]:sl[3]] += h * tr.Bint[l] * np.eye(nq)  # dQ
        for jj in range(1, d + 1):  # rel column jj (column 0 is zero)
            start = sl[3] + jj * nq
            Ml[nz:nz + nq, start:start + nq] += h * tr.Aint[jj - 1, l] * np.eye(nq)
        if kin:
            Ml[nz + nq, sl[4] + l] = 1.0
        M.append(Ml)
    return T, M


def _cse(expr):
    """Eliminate common subexpressions (CasADi >= 3.6; ~15 % fewer instructions here)."""
    return ca.cse(expr) if hasattr(ca, "cse") else expr
