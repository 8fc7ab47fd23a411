"""Verification of a solution file: an independent re-simulation, so a file is a certificate.

:func:`verify` rebuilds the system from the file alone (its name and parameters), takes the
stored base curve (the collocation data: knots of the periodic cubic Hermite spline) and never
uses the NLP or its discretisation. It re-integrates the reduced equations with scipy's
``solve_ivp`` (DOP853, tight tolerances) and, where the system has one, the full unreduced
Lagrange-d'Alembert model, and checks:

* ``finite``: no NaN or Inf in the stored data;
* ``closure``: the stored samples start and end on the same base point (r and rdot);
* ``limits``: joint, rate (and acceleration) limits on a dense grid (20 points per interval);
* ``singularity margin``: the keep-out radius around the singular configurations, dense grid;
* ``family``: the certificate of the requested family on the dense re-simulation, and the
  stored family label equals the measured one;
* ``displacement``, ``phases``, ``samples``: the stored numbers agree with the re-simulation;
* ``models``: the reduced and the full model agree;
* ``problem``: with ``against``, the file's problem hash equals that of the given problem.

Every tolerance is named (:class:`VerifyTolerances`) and written into the report.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from . import lie
from .errors import InputError
from .gaits import HermiteGait
from .solution import SCHEMA, load_json, problem_sha256, system_from_data
from .simulate import classify, FamilyTolerances

#: Points per collocation interval of the dense grid for limits and margins (>= 10x nodes).
DENSE_PER_INTERVAL = 20

#: solve_ivp tolerances of the re-simulations.
IVP_RTOL, IVP_ATOL = 1e-11, 1e-12


@dataclass(frozen=True)
class VerifyTolerances:
    """Named tolerances of :func:`verify` (units: rad, rad/s, m, scaled momentum)."""

    closure: float = 1e-9       # |r(end) - r(0)|, |rdot(end) - rdot(0)| of the samples
    limits: float = 1e-7        # excess over a joint, rate or acceleration limit
    margin: float = 5e-4        # shortfall of the singularity keep-out radius
    rho: float = 1e-4           # purely kinematic: max |rho| on the re-simulation
    geo: float = 1e-3           # purely dynamic: max |I_GEO| on the re-simulation
    dyn: float = 1e-3           # a phase counts as non-zero above this
    displacement: float = 1e-4  # stored vs re-simulated net displacement
    phases: float = 1e-4        # stored vs re-simulated I_GEO, I_DYN
    samples: float = 1e-4       # stored vs re-simulated samples (pose, rho, base)
    models: float = 1e-6        # reduced vs full model pose (DOP853 at 1e-11: ~1e-7 over 3 m)

    @classmethod
    def with_overrides(cls, items: dict) -> "VerifyTolerances":
        names = [f.name for f in cls.__dataclass_fields__.values()]
        values = {}
        for k, v in items.items():
            if k not in names:
                raise InputError(f"unknown tolerance {k!r}; valid: {', '.join(names)}")
            try:
                values[k] = float(v)
            except (TypeError, ValueError):
                raise InputError(f"tolerance {k} must be a number, got {v!r}") from None
            if not values[k] > 0:
                raise InputError(f"tolerance {k} must be > 0, got {v!r}")
        return cls(**values)


@dataclass
class Check:
    name: str
    passed: bool
    worst: float
    tolerance: float
    detail: str = ""


@dataclass
class VerificationReport:
    """The checks, the verdict and whether the solver had converged."""

    file: str
    checks: list[Check] = field(default_factory=list)
    converged: bool = True
    tolerances: VerifyTolerances = field(default_factory=VerifyTolerances)

    @property
    def verified(self) -> bool:
        return all(c.passed for c in self.checks)

    def add(self, name, worst, tolerance, passed=None, detail=""):
        ok = (worst <= tolerance) if passed is None else bool(passed)
        self.checks.append(Check(name, ok and math.isfinite(worst), float(worst), float(tolerance), detail))

    def as_dict(self) -> dict:
        return {"verified": self.verified, "converged": self.converged,
                "checks": [asdict(c) for c in self.checks], "tolerances": asdict(self.tolerances)}

    def lines(self) -> list[str]:
        out = []
        for c in self.checks:
            mark = "pass" if c.passed else "FAIL"
            out.append(f"  {mark}  {c.name:<20} worst {c.worst:.2e}  (tolerance {c.tolerance:.1e})"
                       + (f"  {c.detail}" if c.detail else ""))
        return out


def _hermite_from(col: dict, period: float) -> HermiteGait:
    r = np.asarray(col["r"], dtype=float)
    rd = np.asarray(col["rdot"], dtype=float)
    breaks = np.append(np.asarray(col["grid"], dtype=float), period)
    return HermiteGait(breaks, r, rd, name="stored-curve")


def box_bounds(box, m: int, what: str):
    """(low (m,), high (m,)) of a stored box: one [low, high] for every base variable, or
    one pair per base variable."""
    a = np.asarray(box, dtype=float)
    if a.ndim == 1 and a.shape == (2,):
        return np.full(m, a[0]), np.full(m, a[1])
    if a.shape != (m, 2):
        raise InputError(f"{what}: expected [low, high] or {m} such pairs, got {box!r}")
    return a[:, 0], a[:, 1]


def _finite(obj) -> bool:
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite(v) for v in obj)
    if isinstance(obj, float):
        return math.isfinite(obj)
    return True


def _rhs_function(system, gait, full: bool):
    """One CasADi Function (t, y) -> ydot of the model along the stored curve, so that each
    solve_ivp step costs one call (the integrator is scipy's; the model is the system's)."""
    import casadi as ca

    t = ca.SX.sym("t")
    r, rd, rdd = gait.function(t)
    if full:
        y = ca.SX.sym("y", 6)
        gdd, _ = system.full_model.fiber_acceleration(ca.vertcat(y[:3], r), ca.vertcat(y[3:], rd), rdd)
        ydot = ca.vertcat(y[3:], gdd)
    else:
        red = system.reduced
        n_p = red.n_p
        y = ca.SX.sym("y", n_p + 10)
        rho_dot, eta_dot, xi, xg, xd = red.path_rhs(r, rd, y[:n_p], y[n_p])
        ydot = ca.vertcat(rho_dot, eta_dot, *lie.body_to_world_rate(y[n_p + 3], xi, ca), xg, xd)
    F = ca.Function("ydot", [t, y], [ydot])
    # a FunctionBuffer call skips the per-call numpy -> DM conversions (~90 -> ~13 us a call;
    # solve_ivp makes ~15 000 calls per model and cycle at these tolerances)
    if not hasattr(F, "buffer"):  # CasADi older than the low-overhead call interface
        return lambda tt, yy: np.array(F(tt, yy).full()).ravel()
    buf, call = F.buffer()
    t_in, y_in, out = np.zeros(1), np.zeros(y.numel()), np.zeros(ydot.numel())
    buf.set_arg(0, memoryview(t_in))
    buf.set_arg(1, memoryview(y_in))
    buf.set_res(0, memoryview(out))

    def rhs(tt, yy):
        t_in[0] = tt
        y_in[:] = yy
        call()
        return out.copy()

    rhs.buffer = buf  # keep the buffer alive as long as the right-hand side
    return rhs


def _reduced_ivp(system, gait, t_end, rho0):
    red = system.reduced
    r0 = gait.r([0.0])[0]
    eta0 = math.log(float(red.h(r0))) if red.scaled else 0.0
    y0 = np.concatenate([np.full(red.n_p, rho0), [eta0], np.zeros(9)])
    return solve_ivp(_rhs_function(system, gait, False), (0.0, t_end), y0, method="DOP853", rtol=IVP_RTOL,
                     atol=IVP_ATOL, dense_output=True)


def _full_ivp(system, gait, t_end, rho0):
    fm, red = system.full_model, system.reduced
    r0, rd0 = gait.r([0.0])[0], gait.rdot([0.0])[0]
    p0 = np.full(red.n_p, rho0) / (float(red.h(r0)) if red.scaled else 1.0)
    gd0 = np.array(fm.initial_fiber_velocity(np.concatenate([np.zeros(3), r0]), rd0, p0).full()).ravel()
    return solve_ivp(_rhs_function(system, gait, True), (0.0, t_end), np.concatenate([np.zeros(3), gd0]),
                     method="DOP853", rtol=IVP_RTOL, atol=IVP_ATOL, dense_output=True)


def verify(path, against=None, tol: VerifyTolerances | None = None, full_model: bool = True) -> VerificationReport:
    """Verify a solution file (see the module docstring). ``against`` is a Problem."""
    tol = tol or VerifyTolerances()
    data = load_json(path)
    rep = VerificationReport(str(path), tolerances=tol)
    plan = data.get("plan") if data.get("requested_family") == "plan" else None
    if plan is not None and not data.get("status", {}).get("success", False):
        rep.converged = False
        rep.add("goal", math.inf, 0.0, passed=False, detail=str(plan.get("message", "no plan")))
        return rep
    try:
        prob, col, smp = data["problem"], data["collocation"], data["samples"]
        T, C = float(data["period"]), int(data["cycles"])
        system = system_from_data(data, path)
        rho0 = float(prob["gait"]["rho0"])
        fam_req = data["requested_family"]
        lim = prob["limits"]
        rep.converged = bool(data["status"]["success"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{path}: not a complete {SCHEMA} file ({type(exc).__name__}: {exc})") from None

    rep.add("finite", 0.0 if _finite(data) else math.inf, 0.0, passed=_finite(data))
    try:
        gait = _hermite_from(col, T)
    except InputError as exc:
        raise InputError(f"{path}: collocation data: {exc}") from None
    names = list(system.base_names)
    st = np.asarray(smp["t"], dtype=float)
    R_s = np.column_stack([np.asarray(smp[n], dtype=float) for n in names])
    RD_s = np.column_stack([np.asarray(smp[f"{n}_dot"], dtype=float) for n in names])
    close = max(float(np.max(np.abs(R_s[-1] - R_s[0]))), float(np.max(np.abs(RD_s[-1] - RD_s[0]))))
    rep.add("closure", close, tol.closure)

    # limits and keep-out on a dense grid of the stored curve
    n_int = len(col["grid"])
    td = np.linspace(0.0, T, n_int * DENSE_PER_INTERVAL + 1)
    Rd, RDd, RDDd = gait.sample(td)
    m = len(names)
    excess = -math.inf
    for key, values in (("alpha", Rd), ("alpha_dot", RDd), ("alpha_ddot", RDDd)):
        if lim.get(key):  # one [low, high] for every base variable, or one per base variable
            lo, hi = box_bounds(lim[key], m, f"{path}: limits.{key}")
            excess = max(excess, float(np.max(values - hi)), float(np.max(lo - values)))
    rep.add("limits", max(excess, 0.0), tol.limits)
    margin = float(lim.get("singularity_margin", 0.0))
    if margin > 0:
        from .analysis import keep_out_points

        pts = keep_out_points(system, margin, float(np.min(Rd)), float(np.max(Rd)))
        d = min((float(np.min(np.linalg.norm(Rd - s, axis=1))) for s in pts), default=math.inf)
        rep.add("singularity margin", max(margin - d, 0.0), tol.margin,
                detail=f"closest {d:.4f} rad" if math.isfinite(d) else "none within the margin of the curve")

    # the independent re-simulation
    red_sol = _reduced_ivp(system, gait, C * T, rho0)
    if not red_sol.success:
        rep.add("re-simulation", math.inf, 0.0, passed=False, detail=red_sol.message)
        return rep
    n_p = system.reduced.n_p
    tt = np.linspace(0.0, C * T, C * n_int * DENSE_PER_INTERVAL + 1)
    Y = red_sol.sol(tt)
    rho = Y[:n_p].T
    pose_end = red_sol.y[n_p + 1:n_p + 4, -1]
    I_geo, I_dyn = red_sol.y[n_p + 4:n_p + 7, -1], red_sol.y[n_p + 7:n_p + 10, -1]
    rho_max = float(np.max(np.abs(rho))) if rho.size else 0.0
    measured = classify(rho_max, I_geo, I_dyn, FamilyTolerances(rho=tol.rho, geo=tol.geo, dyn=tol.dyn))
    if plan is not None:
        _check_plan_phases(rep, plan, red_sol, n_p, tol)
    else:
        _check_family(rep, data, prob, fam_req, rho_max, I_geo, I_dyn, measured, tol)
    disp = lie.relative(np.zeros(3), pose_end)
    stored_disp = np.array([data["displacement"][k] for k in ("x", "y", "theta")], dtype=float)
    rep.add("displacement", float(np.max(np.abs(stored_disp - disp))), tol.displacement)
    ph = max(float(np.max(np.abs(np.asarray(data["phases"]["I_geo"]) - I_geo))),
             float(np.max(np.abs(np.asarray(data["phases"]["I_dyn"]) - I_dyn))))
    rep.add("phases", ph, tol.phases)
    Ys = red_sol.sol(st)
    sim = {"x": Ys[n_p + 1], "y": Ys[n_p + 2], "theta": Ys[n_p + 3], "rho": Ys[0] if n_p else np.zeros_like(st)}
    Rg, RDg, _ = gait.sample(np.mod(st, T))
    worst_s = max(float(np.max(np.abs(np.asarray(smp[k], dtype=float) - sim[k]))) for k in sim)
    worst_s = max(worst_s, float(np.max(np.abs(R_s - Rg))), float(np.max(np.abs(RD_s - RDg))))
    rep.add("samples", worst_s, tol.samples)
    if full_model and system.has_full_model:
        full = _full_ivp(system, gait, C * T, rho0)
        if not full.success:
            rep.add("models", math.inf, tol.models, passed=False, detail=full.message)
        else:
            Pf = full.sol(tt)[:3]
            Pr = Y[n_p + 1:n_p + 4]
            rep.add("models", float(np.max(np.abs(Pf - Pr))), tol.models, detail="reduced vs full unreduced model")
    if plan is not None:
        start, goal = np.asarray(plan["start"], dtype=float), np.asarray(plan["goal"], dtype=float)
        ends = {"reduced": pose_end}
        if full_model and system.has_full_model and full.success:
            ends["full"] = full.y[:3, -1]
        for label, end in ends.items():
            world = lie.compose(start, end)
            err = lie.pose_error(world, goal)
            rep.add(f"goal ({label} model)", err, float(plan["tolerance"]),
                    detail=f"final pose ({world[0]:+.5f}, {world[1]:+.5f}, {world[2]:+.5f})")
        if plan.get("obstacles"):
            world = lie.compose(start, Y[n_p + 1:n_p + 4])  # (3, n): the body frame on the dense grid
            points, what = [world[:2]], "the body origin"
            if plan.get("keep_out") == "wheels" and system.robot is not None:
                # the wheel contact points c_w(r), body frame, placed by the body's world pose
                Rt, _, _ = gait.sample(np.mod(tt, T))
                Cw = system.robot.drawing(Rt)["wheel_contacts"]  # (n, nw, 2)
                points += [lie.compose(world, (Cw[:, j, 0], Cw[:, j, 1], 0.0))[:2] for j in range(Cw.shape[1])]
                what = f"the body origin and {Cw.shape[1]} wheels"
            gap = min(float(np.min(np.hypot(px - ox, py - oy) - rad))
                      for ox, oy, rad in plan["obstacles"] for px, py in points)
            rep.add("obstacles", max(-gap, 0.0), 0.0, detail=f"closest approach of {what} {gap:+.4f} m")
        bounds = [ph["t_start"] for ph in plan["phases"]] + [plan["phases"][-1]["t_end"]]
        _, RDj, _ = gait.sample(np.mod(np.asarray(bounds, dtype=float), T))
        rep.add("junctions", float(np.max(np.abs(RDj))), tol.closure, detail="phases meet at rest")
    if against is not None:
        from .solution import problem_to_dict

        mine = data.get("problem_sha256")
        theirs = problem_sha256(problem_to_dict(against))
        rep.add("problem", 0.0 if mine == theirs else 1.0, 0.0, passed=mine == theirs,
                detail="up to date" if mine == theirs else "stale: the problem changed since this file was written")
    return rep


def _check_family(rep, data, prob, fam_req, rho_max, I_geo, I_dyn, measured, tol):
    """The family certificate of a single gait."""
    i, sgn = _direction(prob["objective"])
    if fam_req == "kinematic":
        worst, ok, detail = rho_max, rho_max <= tol.rho, "max |rho|"
    elif fam_req == "dynamic":
        worst = float(np.max(np.abs(I_geo)))
        ok = worst <= tol.geo and float(np.max(np.abs(I_dyn))) > tol.dyn
        detail = f"max |I_GEO|; max |I_DYN| = {np.max(np.abs(I_dyn)):.3g}"
    elif fam_req == "kinodynamic":
        f = float(prob["gait"]["kinodynamic_fraction"])
        geo, dyn = sgn * I_geo[i], sgn * I_dyn[i]
        tot = geo + dyn
        short = max(f * tot - geo, f * tot - dyn, -tot, 0.0)
        worst, ok = short, short <= tol.phases and abs(geo) > tol.dyn and abs(dyn) > tol.dyn
        detail = f"I_GEO {geo:+.3g}, I_DYN {dyn:+.3g} along {['x', 'y', 'theta'][i]}"
    else:
        worst, ok, detail = 0.0, True, "free: family as measured"
    label_ok = data.get("family") == measured
    rep.add("family", worst, tol.rho if fam_req == "kinematic" else tol.geo if fam_req == "dynamic" else tol.phases,
            passed=ok and label_ok, detail=f"{detail}; measured {measured}, file says {data.get('family')}")


def _check_plan_phases(rep, plan, red_sol, n_p, tol):
    """Each phase of a plan is measured, over its own time window, to be of its family."""
    ftol = FamilyTolerances(rho=tol.rho, geo=tol.geo, dyn=tol.dyn)
    bad, worst = [], 0.0
    for k, ph in enumerate(plan["phases"]):
        t0, t1 = float(ph["t_start"]), float(ph["t_end"])
        tt = np.linspace(t0, t1, 400 * int(ph["cycles"]) + 1)
        Y = red_sol.sol(tt)
        rho = float(np.max(np.abs(Y[:n_p]))) if n_p else 0.0
        geo = Y[n_p + 4:n_p + 7, -1] - Y[n_p + 4:n_p + 7, 0]
        dyn = Y[n_p + 7:n_p + 10, -1] - Y[n_p + 7:n_p + 10, 0]
        measured = classify(rho, geo, dyn, ftol)
        if ph["family"] == "kinematic":
            worst = max(worst, rho)
        if measured != ph["family"]:
            bad.append(f"phase {k + 1} is {measured}, not {ph['family']}")
    rep.add("family", worst, tol.rho, passed=not bad,
            detail="; ".join(bad) or f"{len(plan['phases'])} phase(s) measured as planned (max |rho| of kinematic ones)")


def _direction(objective: dict) -> tuple[int, float]:
    axes = ("x", "y", "theta")
    if objective.get("maximize"):
        m = objective["maximize"]
        return axes.index(m.lstrip("-")), (-1.0 if m.startswith("-") else 1.0)
    t = [float(v) for v in objective["target"]]
    i = max(range(3), key=lambda j: abs(t[j]))
    return i, (1.0 if t[i] >= 0 else -1.0)
