"""The plan file: a plan problem as plain data and a plan in the solution format.

A plan problem as plain data (:func:`plan_problem_to_dict`), a plan in the solution format
(:func:`plan_to_dict`), written atomically (:func:`save_plan`).
"""

from __future__ import annotations

import numpy as np

from .. import lie
from .._version import __version__
from ..files import write_json
from ..results import Certified, failed_target, write_certified
from ..solution import SCHEMA, problem_sha256
from ..solution_file import motion_samples
from .problem import PlanProblem
from .result import Plan


def plan_problem_to_dict(pp: PlanProblem) -> dict:
    """Return the plan problem as plain data: the base problem and its ``goal`` table.

    The base problem's tables (:meth:`~snakeplan.schema.problem.Problem.to_dict`) under the
    plan's name, and a ``goal`` table of the plan's fields (the goal pose as ``pose``,
    obstacles as their data forms, ``junction`` None for the default).

    Parameters
    ----------
    pp : PlanProblem
        The plan problem.

    Returns
    -------
    dict
        JSON-ready data.
    """
    d = pp.base.to_dict()
    d["name"] = pp.name
    d["goal"] = {"pose": list(pp.goal), "start": list(pp.start), "families": list(pp.families),
                 "max_cycles": int(pp.max_cycles), "tolerance": float(pp.tolerance), "strategy": pp.strategy,
                 "obstacles": [o.to_data() for o in pp.obstacles], "clearance": float(pp.clearance),
                 "keep_out": pp.keep_out, "refine": bool(pp.refine),
                 "junction": None if pp.junction is None else [float(v) for v in pp.junction]}
    return d


def plan_to_dict(pl: Plan) -> dict:
    """Return a plan in the solution format (DESIGN §5), as data.

    The whole plan is one closed base curve (collocation = its Hermite knots), sampled and
    re-simulated from g(0) = identity; the ``plan`` table adds the start and goal poses and
    the phases. An unsuccessful plan has no curve: status, message and what was tried (and
    so has the empty plan of a start that is the goal).

    Parameters
    ----------
    pl : Plan
        The plan.

    Returns
    -------
    dict
        The data of a ``snakeplan.solution/1`` file with ``requested_family`` ``"plan"``
        and a ``plan`` table.
    """
    pp = pl.problem
    prob = plan_problem_to_dict(pp)
    plan_tab = {"goal": list(pp.goal), "start": list(pp.start), "tolerance": float(pp.tolerance),
                "strategy": pl.strategy, "message": pl.message, "tried": list(pl.tried),
                "obstacles": [o.to_data() for o in pp.obstacles], "clearance": float(pp.clearance),
                "keep_out": pp.keep_out, "refinement": pl.refinement, "phases": []}
    out = {"schema": SCHEMA, "snakeplan_version": __version__, "problem": prob, "problem_sha256": problem_sha256(prob),
           "system": {"name": pl.system.name, "params": dict(pl.system.params),
                      **({"robot": pp.base.robot} if pp.base.robot is not None else {})},
           "status": {"success": pl.success, "return_status": "Solve_Succeeded" if pl.success else "Not_Reachable",
                      "iterations": pl.iterations, "solve_time_s": pl.solve_time, "start": pl.strategy},
           "requested_family": "plan", "plan": plan_tab}
    if not pl.success or not pl.phases:  # failed, or the empty plan: no curve to store
        return out
    gait = pl.to_gait()
    m = pl.motion(start=(0.0, 0.0, 0.0))  # the file's samples start from g(0) = identity
    R, RD, _ = gait.sample(np.mod(m.t, gait.period))
    samples = motion_samples(m, pl.system.base_names, R, RD)
    for p in pl.phases:
        s = p.solution
        plan_tab["phases"].append({"family": p.family, "cycles": p.cycles, "period": p.period,
                                   "t_start": p.t_start, "t_end": p.t_start + p.duration,
                                   "leg": p.leg.tolist(), "pose_start": p.pose_start.tolist(),
                                   "iterations": s.iterations, "return_status": s.return_status})
    rel = lie.relative(np.array(pp.start), pl.predicted_final)
    out.update({
        "objective": float(sum(p.solution.objective for p in pl.phases)),
        "period": gait.period, "cycles": 1, "family": m.family,
        "phases": {"I_geo": m.I_geo.tolist(), "I_dyn": m.I_dyn.tolist()},
        "displacement": m.displacement.as_dict(), "rho_max_abs": m.rho_max_abs, "work": m.work,
        "predicted": {"displacement": dict(zip(("x", "y", "theta"), rel.tolist()))},
        "violations": {},
        "collocation": {"form": "closed cubic Hermite base (the phases' knots, each repeated per cycle)",
                        "grid": gait.breaks[:-1].tolist(), "base_names": list(pl.system.base_names),
                        "r": gait.knot_r.tolist(), "rdot": gait.knot_rdot.tolist()},
        "samples": samples,
    })
    return out


def save_plan(pl: Plan, path) -> None:
    """Write the plan file atomically (NaN/Inf refused).

    Parameters
    ----------
    pl : Plan
        The plan (:func:`plan_to_dict`).
    path : str or os.PathLike
        The JSON file to write.

    Raises
    ------
    InputError
        If the target may not be written (:func:`snakeplan.files.write_json`).
    SnakeplanError
        If a value is NaN or Inf.
    """
    write_json(path, plan_to_dict(pl))


def certify_plan(pl, out: str, *, force: bool = False, inputs=(), verify_it: bool = True, verifier=None,
                 data: dict | None = None) -> Certified:
    """Write a plan and verify the file, as :func:`snakeplan.results.certify` does for a gait solution.

    A successful plan is written through a temporary file that is verified before it is put
    in place (:func:`snakeplan.results.write_certified`); a plan that reached no goal is
    written marked failed, never over a successful file
    (:func:`snakeplan.results.failed_target`).

    Parameters
    ----------
    pl : Plan
        The result of :func:`snakeplan.planning.plan`.
    out : str
        The output path asked for.
    force : bool
        Replace a link or a file of another kind at ``out`` (as for
        :func:`snakeplan.results.certify`).
    inputs : sequence of str
        Files the command read, which ``out`` must not replace.
    verify_it : bool
        Verify the written file independently.
    verifier : Verifier, optional
        A verification process started with the command (else the file is verified in this
        process).
    data : dict, optional
        ``plan_to_dict(pl)``, when the caller has it already.

    Returns
    -------
    Certified
        A plan that reached no goal is written marked failed (``failure`` says why) and not
        verified.

    Raises
    ------
    InputError
        If the target may not be written (:func:`snakeplan.files.write_json`).
    SnakeplanError
        If a value is NaN or Inf.
    """
    data = plan_to_dict(pl) if data is None else data
    if not pl.success:
        out = failed_target(out)
        write_json(out, data, force=force, inputs=inputs)
        return Certified(str(out), None, f"{pl.message}; wrote {out} (marked failed)")
    report = write_certified(out, data, force=force, inputs=inputs, verify_it=verify_it, verifier=verifier)
    return Certified(str(out), report, None)
