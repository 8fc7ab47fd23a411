"""Verification of a solution file: an independent re-simulation, so a file is a certificate.

:func:`verify` reads the file as untrusted input (:func:`snakeplan.files.load_json` bounds its size
and nesting, :func:`snakeplan.structure.check_structure` every type and size), rebuilds the system
from the file alone (its name and parameters, or its robot table), evaluates the stored base
curve itself (the periodic cubic Hermite spline through the collocation knots) and never
uses the optimizer or its discretisation. It re-integrates the reduced equations and,
where the system has one, the full unreduced Lagrange-d'Alembert model with scipy's
``solve_ivp`` (DOP853, rtol 1e-11, atol 1e-12), both models in one integration per knot
interval, each held to the tolerances on its own (:mod:`snakeplan.verification.resimulation`).
Every number the file stores is either checked, with a named tolerance
(:class:`VerifyTolerances`), or informational; docs/verification.md lists each key and its
check.

Plans (``requested_family == "plan"``) are verified the same way along the whole plan, plus
their goal, obstacles, junctions and each phase's family (:mod:`snakeplan.verification.plans`).

A malformed file is an :class:`~snakeplan.errors.InputError` before any work; any other file
gives a report. The checks run under ``np.errstate(all="ignore")``: a value that overflows
is a non-finite worst, which fails its check (no RuntimeWarning escapes). Warnings of the
system's construction (a momentum that cannot be scaled) become notes of the report.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping

import numpy as np

from .. import lie, systems
from ..errors import InputError, input_error
from ..files import load_json, parse_json
from ..schema.values import box_bounds, main_direction
from ..simulate import classify
from ..solution import (
    SCHEMA,
    Solution,
    problem_sha256,
)
from ..structure import POSE, check_structure
from . import energy, plans
from .report import Check, VerificationReport, VerifyTolerances  # noqa: F401  (re-exported)
from .curve import (
    DENSE_PER_INTERVAL,
    Curve,
    check_gait_constraints,
    check_limits,
    check_margin,
    dense_times,
    effort,
    worst,
)
from .resimulation import Resimulation, reduced_ivp, resimulate


def _finite(obj) -> bool:
    stack = [obj]
    while stack:  # iterative: the depth is bounded by load_json, the breadth is not
        o = stack.pop()
        if isinstance(o, dict):
            stack.extend(o.values())
        elif isinstance(o, list):
            stack.extend(o)
        elif isinstance(o, float) and not math.isfinite(o):
            return False
    return True


def verify(source, against=None, tol: VerifyTolerances | None = None, full_model: bool = True) -> VerificationReport:
    """Verify a solution or plan file (see the module docstring and docs/verification.md).

    Parameters
    ----------
    source : str, os.PathLike, dict or Solution
        A file's path; or the data of one (a dict, as :meth:`Solution.to_dict` and
        :func:`snakeplan.planning.plan_to_dict` give it), checked exactly as the JSON file it
        would be written as; or a :class:`~snakeplan.solution.Solution` (its
        :meth:`~snakeplan.solution.Solution.to_dict`).
    against : Problem, optional
        Check that the file was made from this problem (not stale): the ``problem`` check
        compares the file's ``problem_sha256`` with the hash of ``against.to_dict()``.
    tol : VerifyTolerances, optional
        The named tolerances of the checks; default ``VerifyTolerances()``.
    full_model : bool
        Also re-simulate the full unreduced model (where the system has one).

    Returns
    -------
    VerificationReport
        Every check with its worst value and tolerance, the verdict (``verified``), whether
        the solver had converged, and the warnings of rebuilding the system as notes. A
        failed plan has one failed ``goal`` check; a curve that is not finite, or a reduced
        model that cannot be integrated, ends the report with a failed ``curve`` or
        ``re-simulation`` check.

    Raises
    ------
    InputError
        The file cannot be read or is malformed (``FILE: key KEY: reason``): nothing is
        integrated then.
    """
    tol = tol or VerifyTolerances()
    data, path = _document(source)
    layout = check_structure(data, path)
    rep = VerificationReport(str(path), tolerances=tol)
    rep.converged = bool(data["status"]["success"])
    if layout.kind == "failed plan":
        rep.add("goal", math.inf, 0.0, passed=False, detail=str(data["plan"].get("message", "no plan")))
        return rep
    with warnings.catch_warnings(record=True) as caught:  # the system's words go into the report
        warnings.simplefilter("always")
        system = systems.from_data(data, path)
        if layout.kind != "empty plan":
            system.reduced  # noqa: B018 (built here: it warns when rho cannot be scaled)
    rep.notes += list(dict.fromkeys(str(w.message) for w in caught))
    with np.errstate(all="ignore"):
        return _checks(rep, data, layout, system, path, against, tol, full_model)


def _document(source) -> tuple[dict, str]:
    """Return (the parsed document, its name in messages) of a path, a dict or a Solution.

    Data in memory goes through the JSON text it would be saved as, so that it meets every
    check a file meets (size, depth, NaN, duplicate keys cannot occur in a dict, the schema).
    """
    if isinstance(source, Solution):
        name, data = f"<solution {source.problem.name}>", source.to_dict()
    elif isinstance(source, Mapping):
        name, data = "<solution data>", source
    else:
        return load_json(source, SCHEMA), str(source)
    try:
        text = json.dumps(data, allow_nan=True)
    except (TypeError, ValueError, RecursionError) as exc:
        raise InputError(f"{name}: not JSON data ({type(exc).__name__}: {_one_line(exc)})") from None
    return parse_json(text, name, SCHEMA), name


def _one_line(exc) -> str:
    return " ".join(str(exc).split())[:200]


def _checks(rep, data, layout, system, path, against, tol, full_model) -> VerificationReport:
    m = _check_base(data, layout, system, path)
    finite = _finite(data)
    rep.add("finite", 0.0 if finite else math.inf, 0.0, passed=finite)
    plan = layout.kind in ("plan", "empty plan")
    _consistency(rep, data, system, tol, plan)
    if layout.kind == "empty plan":
        plans.check_empty(rep, data)
        _against(rep, data, against)
        return rep

    prob, col = data["problem"], data["collocation"]
    T, C, n_int = float(data["period"]), int(data["cycles"]), layout.intervals
    curve = Curve(col["grid"], col["r"], col["rdot"], T)
    _check_closure(rep, data, layout, C * T, tol)
    _check_violations(rep, data, tol)
    if not curve.finite:
        gap = float(np.min(np.diff(curve.breaks)))
        rep.add("curve", math.inf, 0.0, passed=False, detail=f"the knots give a cubic that is not finite (knots "
                f"{gap:.3g} s apart); nothing was re-simulated")
        return rep
    r_lo, r_hi = check_limits(rep, curve, prob, m, n_int, tol)
    check_margin(rep, system, curve, prob["limits"], n_int, r_lo, r_hi, tol)
    check_gait_constraints(rep, curve, prob, tol)
    sim, gap = _resimulate(data, system, curve, C, n_int, full_model and system.has_full_model, plan)
    if sim is None:
        rep.add("re-simulation", math.inf, 0.0, passed=False, detail=gap)
        return rep
    rho_max = prob["limits"].get("rho_max")
    if rho_max is not None:
        rep.add("rho limit", max(sim.rho_dense - float(rho_max), 0.0), tol.rho_limit,
                detail=f"max |rho| {sim.rho_dense:.6g} on the dense re-simulation, limit {rho_max:g}")
    if plan:
        plans.check_phases(rep, data, sim, tol)
    else:
        _check_family(rep, data, prob, sim, tol)
    disp = _check_stored(rep, data, layout, sim, curve, tol)
    if energy.stores_torques(data, system.base_names):
        energy.check_torques(rep, data, system, sim, curve, tol)
    energy_effort = None if plan else energy.check_energy_limits(rep, data, system, sim, curve, n_int, tol)
    pred = np.array([data["predicted"]["displacement"][k] for k in POSE], dtype=float)
    if plan:
        plans.check_predicted(rep, data, pred, disp)
    else:
        rep.add("predicted", float(np.max(np.abs(pred - disp))), tol.prediction,
                detail="the NLP's displacement vs the re-simulation (snakeplan solve's tolerance)")
    _check_objective(rep, data, curve, pred, tol, plan, energy_effort)
    if sim.full is not None:
        if not sim.full.success:
            rep.add("models", math.inf, tol.models, passed=False, detail=sim.full.message)
        else:
            rep.add("models", sim.models, tol.models, detail="reduced vs full unreduced model")
    if plan:
        plans.check_goal(rep, data, sim, gap, curve, tol)
    _against(rep, data, against)
    return rep


def _resimulate(data, system, curve, C, n_int, full_model, plan):
    """Return (Resimulation, Obstacles or None) of the stored curve over its cycles.

    The reduced (and full) model, reduced to what the checks read on the dense grid; (None,
    the integrator's message) when the reduced model cannot be integrated.
    """
    rho0 = float(data["problem"]["gait"]["rho0"])
    t_end = C * curve.period
    # both models in one integration (resimulation.resimulate), or the reduced one alone
    red, full = (resimulate(system, curve, t_end, rho0, C * n_int) if full_model
                 else (reduced_ivp(system, curve, t_end, rho0, C * n_int), None))
    if not red.success:
        return None, red.message
    n_p = system.reduced.n_p
    sim = Resimulation(red, full, n_p, red.y[n_p + 1:n_p + 4, -1], red.y[n_p + 4:n_p + 7, -1],
                       red.y[n_p + 7:n_p + 10, -1])
    gap = plans.Obstacles(data, system, curve) if plan else None
    for tt in dense_times(t_end, C * n_int * DENSE_PER_INTERVAL + 1):  # one pass, piece by piece
        Y = sim.at(tt)
        if n_p:
            sim.rho_dense = worst(sim.rho_dense, np.max(np.abs(Y[:n_p])))
        if full is not None and full.success:
            sim.models = worst(sim.models, np.max(np.abs(full.sol(tt)[:3] - Y[n_p + 1:n_p + 4])))
        if gap is not None:
            gap.add(tt, Y[n_p + 1:n_p + 4])
    return sim, gap


def _check_closure(rep, data, layout, t_end, tol):
    """Check that the stored samples span the motion and end where they start (r and rdot)."""
    smp = data["samples"]
    st = smp["t"]
    series = [smp[k] for n in layout.base_names for k in (n, f"{n}_dot")]
    close = worst(*(abs(float(v[-1]) - float(v[0])) for v in series))
    spans = max(abs(st[0]), abs(st[-1] - t_end)) <= tol.closure * max(1.0, t_end)
    rep.add("closure", close if spans else math.inf, tol.closure,
            detail="" if spans else f"the samples span [{st[0]:g}, {st[-1]:g}] s, not the motion [0, {t_end:g}] s")


def _check_stored(rep, data, layout, sim, curve, tol) -> np.ndarray:
    """Check the stored results against the re-simulation: displacement, phases, max |rho|, samples.

    Returns the re-simulated displacement (3,).
    """
    n_p, smp = sim.n_p, data["samples"]
    disp = lie.relative(np.zeros(3), sim.pose_end)
    stored = np.array([data["displacement"][k] for k in POSE], dtype=float)
    rep.add("displacement", float(np.max(np.abs(stored - disp))), tol.displacement)
    ph = worst(np.max(np.abs(np.asarray(data["phases"]["I_geo"]) - sim.I_geo)),
               np.max(np.abs(np.asarray(data["phases"]["I_dyn"]) - sim.I_dyn)))
    rep.add("phases", ph, tol.phases)
    st = np.asarray(smp["t"], dtype=float)
    Ys = sim.at(st)
    rho_s = float(np.max(np.abs(Ys[:n_p]))) if n_p else 0.0
    rep.add("rho_max_abs", abs(float(data["rho_max_abs"]) - rho_s), tol.rho_max_abs,
            detail=f"re-simulated max |rho| {rho_s:.6g} at the {len(st)} stored sample times")
    resim = {"x": Ys[n_p + 1], "y": Ys[n_p + 2], "theta": Ys[n_p + 3], "rho": Ys[0] if n_p else np.zeros_like(st)}
    err = worst(*(np.max(np.abs(np.asarray(smp[k], dtype=float) - resim[k])) for k in resim))
    R, RD, _ = curve.sample(st)  # the base samples lie on the stored curve
    for j, n in enumerate(layout.base_names):
        err = worst(err, np.max(np.abs(np.asarray(smp[n]) - R[:, j])),
                    np.max(np.abs(np.asarray(smp[f"{n}_dot"]) - RD[:, j])))
    rep.add("samples", err, tol.samples)
    return disp


def _check_base(data, layout, system, path) -> int:
    """Check that the file's arrays are stored for the system's base variables and its boxes fit them.

    Returns the system's number of base variables m.
    """
    m = system.m
    if layout.base_names and list(layout.base_names) != list(system.base_names):
        raise input_error(path, "collocation.base_names", f"{list(layout.base_names)} but the system "
                          f"{system.name!r} has the base {list(system.base_names)}")
    lim = data["problem"]["limits"]
    for key in ("alpha", "alpha_dot", "alpha_ddot"):
        if lim.get(key) is not None:
            try:
                box_bounds(lim[key], m, key)
            except InputError:
                raise input_error(path, f"problem.limits.{key}", f"must be [low, high] or {m} such pairs "
                                  f"(one per base variable of {system.name!r}), got {lim[key]!r}") from None
    rest = data["problem"]["gait"].get("rest_at")
    if rest is not None and len(rest) != m:
        raise input_error(path, "problem.gait.rest_at", f"must have {m} values, got {len(rest)}")
    return m


def _check_violations(rep, data, tol):
    """Check that a converged solve's residuals (``violations``) are within the feasibility tolerance.

    They are the solve's own residuals, per constraint group; an unconverged one's are its
    last iterate's (not checked).
    """
    if not data["status"]["success"]:
        return
    v = data["violations"]
    name = max(v, key=lambda k: float(v[k])) if v else None
    rep.add("violations", float(v[name]) if v else 0.0, tol.feasibility,
            detail=f"the NLP's residuals; largest: {name}" if v else "none stored (a plan's phases are "
                                                                       "checked by their re-simulation)")


def _check_family(rep, data, prob, sim, tol):
    """Check the requested family's certificate of a single gait, and the stored label."""
    I_geo, I_dyn, rho_max = sim.I_geo, sim.I_dyn, sim.rho_dense
    geo_max, dyn_max = float(np.max(np.abs(I_geo))), float(np.max(np.abs(I_dyn)))
    measured = classify(rho_max, I_geo, I_dyn, tol.family())
    fam_req = data["requested_family"]
    if fam_req == "kinematic":
        worst, limit, ok, detail = rho_max, tol.rho, rho_max <= tol.rho, "max |rho|"
    elif fam_req == "dynamic":
        worst, limit = geo_max, tol.geo
        ok = worst <= tol.geo and dyn_max > tol.dyn
        detail = f"max |I_GEO|; max |I_DYN| = {dyn_max:.3g}"
    elif fam_req == "kinodynamic":
        i, sgn = main_direction(prob["objective"].get("maximize"), prob["objective"].get("target"))
        f = float(prob["gait"]["kinodynamic_fraction"])
        geo, dyn = sgn * I_geo[i], sgn * I_dyn[i]
        tot = geo + dyn
        worst, limit = max(f * tot - geo, f * tot - dyn, -tot, 0.0), tol.phases
        ok = worst <= tol.phases and abs(geo) > tol.dyn and abs(dyn) > tol.dyn
        detail = f"I_GEO {geo:+.3g}, I_DYN {dyn:+.3g} along {POSE[i]} (fraction {f:g})"
    else:
        worst, limit, ok, detail = 0.0, tol.rho, True, "free: any family"
    label = data["family"]
    if label != measured:
        lw, ll, why = plans.label_reason(label, rho_max, geo_max, dyn_max, tol.family())
        if ok:  # the line shows what makes the label wrong
            worst, limit = lw, ll
        detail = f"label {label!r} but measured {measured!r}: {why}; requested {fam_req}: {detail}"
    else:
        detail = f"{detail}; measured {measured}, as labelled"
    rep.add("family", worst, limit, passed=ok and label == measured, detail=detail)


def _check_objective(rep, data, curve, pred, tol, plan, energy_effort=None):
    """Check the stored objective, recomputed as the NLP makes it (ocp.rows.ProblemRows._objective).

    The displacement term from the NLP's own displacement (``predicted``, itself checked
    against the re-simulation) plus the effort: (1/T) integral |rddot|^2 over one period,
    exactly, or the torque or work effort ``energy_effort`` recomputed on the dense
    re-simulation (then the tolerance is ``energy_objective``: the NLP integrates its own
    collocated torques by quadrature). A plan's objective, and one with custom costs, are not
    recomputed (the check passes, saying so).
    """
    stored = float(data["objective"])
    prob = data["problem"]
    skip = ("a plan's objective is the sum of its phases' NLP objectives, whose effort weights the file "
            "does not store: not recomputed") if plan else \
        (f"{len(prob['costs'])} custom cost(s) (stored by name only): not recomputed") if prob["costs"] else ""
    if skip:
        rep.add("objective", 0.0, tol.objective, passed=True, detail=skip)
        return
    o, C, T = prob["objective"], int(data["cycles"]), curve.period
    f = 0.0
    if o["maximize"] is not None:
        i, sgn = main_direction(o.get("maximize"), o.get("target"))
        f -= sgn * pred[i] / (C if o["per_cycle"] else 1)
    elif o["target_mode"] == "least_squares":
        f += float(np.sum(np.asarray(o["target_weights"], dtype=float) * (pred - np.asarray(o["target"])) ** 2))
    kind = o.get("effort_kind", "accel")
    if kind == "accel":
        f += float(o["effort"]) * effort(curve) / T
        limit, source = tol.objective, "the stored curve"
    else:
        value, band = energy_effort
        f += float(o["effort"]) * value
        # a smoothed work effort lies in [f, f + effort * band]: its distance from that band
        high = f + float(o["effort"]) * band
        err = max(f - stored, stored - high, 0.0) / max(1.0, abs(f))
        rep.add("objective", err, tol.energy_objective,
                detail=f"recomputed {f:.12g} from the {kind} effort on the dense re-simulation and the predicted "
                       f"displacement" + (f" (the smoothed work lies up to {high - f:.3g} above it)" if band else "")
                       + "; relative distance")
        return
    rep.add("objective", abs(stored - f) / max(1.0, abs(f)), limit,
            detail=f"recomputed {f:.12g} from {source} and the predicted displacement (relative error)")


def _consistency(rep, data, system, tol, plan):
    """Check that the file agrees with itself.

    The problem's hash, the system and gait it names, the collocation it says it used, the
    predictions it derives from the NLP's end state (a plan: :func:`plans.consistency`).
    """
    bad, worst = [], 0.0

    def same(what, a, b):
        nonlocal worst
        if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
            d = abs(float(a) - float(b)) / max(1.0, abs(float(b)))
            worst = max(worst, d)
            if d > tol.consistency:
                bad.append(f"{what} {a!r} vs {b!r}")
        elif a != b:
            worst = math.inf
            bad.append(f"{what} {a!r} vs {b!r}")

    prob = data["problem"]
    same("problem_sha256", data["problem_sha256"], problem_sha256(prob))
    ps, fs = prob["system"], data["system"]
    same("system.name", fs["name"], ps["name"])
    same("system.robot", fs.get("robot"), ps.get("robot"))
    for k, v in ps["params"].items():
        same(f"system.params.{k}", system.params.get(k) if hasattr(system, "params") else None, v)
    if plan:
        plans.consistency(data, same)
    else:
        g, tr, col = prob["gait"], prob["transcription"], data["collocation"]
        same("period", data["period"], g["period"])
        same("cycles", data["cycles"], g["cycles"])
        same("requested_family", data["requested_family"], g["family"])
        N = len(col["grid"])
        same("collocation intervals", N, tr["intervals"])
        same("collocation.degree", col["degree"], tr["degree"])
        same("collocation.points", col["points"], tr["scheme"])
        T = float(data["period"])
        grid_err = float(np.max(np.abs(np.asarray(col["grid"]) - np.arange(N) * T / N))) / max(1.0, T)
        same("collocation.grid (uniform, k T / N)", grid_err, 0.0)
        z = dict(zip(col["state_names"], col["z_end"]))
        pred = data["predicted"]
        for k in POSE:
            same(f"predicted.displacement.{k}", pred["displacement"][k], z[k])
        for i in (1, 2, 3):
            same(f"predicted.I_geo[{i - 1}]", pred["I_geo"][i - 1], z[f"I_geo{i}"])
            same(f"predicted.I_dyn[{i - 1}]", pred["I_dyn"][i - 1], z.get(f"I_dyn{i}", 0.0))
        rho = col["states"].get("rho")
        same("predicted.rho_max_abs", pred["rho_max_abs"],
             float(np.max(np.abs(np.asarray(rho, dtype=float)))) if rho is not None else 0.0)
    rep.add("consistency", worst, tol.consistency, passed=not bad,
            detail="; ".join(bad[:4]) + (f" (and {len(bad) - 4} more)" if len(bad) > 4 else "")
            if bad else "hash, system, plan table, phases and legs agree" if plan
            else "hash, system, gait, collocation and predictions agree")


def _against(rep, data, against):
    if against is None:
        return
    mine = data.get("problem_sha256")
    theirs = problem_sha256(against.to_dict())
    rep.add("problem", 0.0 if mine == theirs else 1.0, 0.0, passed=mine == theirs,
            detail="up to date" if mine == theirs else "stale: the problem changed since this file was written")


