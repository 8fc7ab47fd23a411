"""One point of a sweep: build its problem, solve it (warm, then fresh), verify it.

:func:`solve_point` is what runs on a Dask worker (or in this process for a serial sweep). It
takes plain data and returns plain data, writes nothing outside its own temporary folder and
never raises for a bad point: a point that cannot be built, solved or verified comes back
``failed`` with the reason, so that the sweep records it instead of dropping it.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import replace

import numpy as np

from ..errors import InputError, SnakeplanError

#: Extra seeded random starts of the fresh multi-start a failed point is retried with.
RETRY_STARTS = 3


def point_data(base: dict, values: dict, source: str) -> dict:
    """Return the problem-file data of a point: the base data with the point's values set.

    A number given for a ``[low, high]`` key (``limits.alpha``, ``limits.alpha_dot``,
    ``limits.alpha_ddot``) sets the symmetric box ``[-|v|, |v|]`` (an integer too large for
    a float stays an integer, for the problem's own check to refuse with its key).

    Parameters
    ----------
    base : dict
        The sweep's problem-file data (not changed: the point's data is a deep copy).
    values : dict
        {dotted key: value} of the point.
    source : str
        The problem's source, named in errors (with ``: --vary``).

    Returns
    -------
    dict
        The point's problem-file data (not validated yet: :func:`build_problem`).

    Raises
    ------
    InputError
        If a key is not valid for its table (:func:`snakeplan.problems.set_key`).
    """
    from ..problems import TYPES, set_key
    from ..schema.keys import _BOX

    data = copy.deepcopy(base)
    for key, value in values.items():
        if TYPES.get(key) == _BOX and isinstance(value, (int, float)) and not isinstance(value, bool):
            # a number v means [-v, v]; an integer too large for a float stays as given, for the
            # problem's own check to refuse with its key
            value = [-abs(value), abs(value)] if isinstance(value, int) else [-abs(float(value)), abs(float(value))]
        set_key(data, key, value, source=f"{source}: --vary")
    return data


def build_problem(task: dict):
    """Return the point's :class:`Problem` (strictly validated, like any problem file).

    Parameters
    ----------
    task : dict
        The point's task (see :func:`solve_point`): its ``problem`` data, ``source``,
        ``id``, ``values`` and ``name``.

    Returns
    -------
    Problem
        The problem, named ``<name>-<id>``.

    Raises
    ------
    InputError
        If the point's data is not a valid problem (the message names the source, the point
        and its values).
    """
    from ..errors import shown
    from ..problems import problem_from_dict

    label = ", ".join(f"{k} = {shown(v, 40)}" for k, v in task["values"].items())
    problem = problem_from_dict(task["problem"], f"{task['source']} [{task['id']}: {label}]",
                                default_name=task["name"])
    return problem.replace(name=f"{task['name']}-{task['id']}")


def _warm_guess(warm: dict):
    """Return a previous point's solution as a guess, with its iterate and multipliers.

    So that IPOPT starts primal-dual from it when the NLP layout matches (see
    :meth:`~snakeplan.schema.problem.Problem.layout_key`).
    """
    from ..solution import Solution

    guess = Solution.from_data(warm["solution"], f"point {warm['id']}")
    if warm.get("x") is not None:
        guess = replace(guess, **{k: np.asarray(warm[k], dtype=float) for k in ("x", "lam_x", "lam_g")})
    return guess


def _measure(problem, data: dict | None) -> dict:
    """Return the table values of a solved point (None where there is no solution file)."""
    out = {"family": None, "x": None, "y": None, "theta": None, "motion": None, "work_per_cycle": None,
           "rho_max": None, "I_geo": [None] * 3, "I_dyn": [None] * 3}
    if data is None:
        return out
    d = data["displacement"]
    out.update(family=data["family"], x=d["x"], y=d["y"], theta=d["theta"], rho_max=data["rho_max_abs"],
               I_geo=data["phases"]["I_geo"], I_dyn=data["phases"]["I_dyn"])
    if data.get("work") is not None:  # the positive mechanical work over the stored motion (J)
        out["work_per_cycle"] = float(data["work"]) / max(int(data["cycles"]), 1)
    obj = problem.objective
    disp = np.array([d["x"], d["y"], d["theta"]])
    scale = 1.0 / problem.cycles if (obj.per_cycle and problem.cycles > 1) else 1.0
    if obj.target is not None:
        out["motion"] = float(np.linalg.norm(disp - np.asarray(obj.target, dtype=float)))
    else:
        idx, sign = obj.direction
        out["motion"] = float(sign * disp[idx] * scale)
    return out


def _finite_or_none(obj):
    """Return the same data with every NaN or infinite float replaced by None."""
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_or_none(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def solve_point(task: dict, warm: dict | None = None) -> dict:
    """Solve, retry and verify one point.

    Parameters
    ----------
    task : dict
        ``id``, ``index``, ``values`` ({key: value}), ``problem`` (problem-file data with the
        values set), ``source``, ``name``, ``verify`` (bool), ``jit`` (bool), ``retry`` (bool).
    warm : dict or None
        The ``warm`` entry of the parent's result: the solution to continue from (``id``,
        ``solution`` data, ``x``, ``lam_x``, ``lam_g``), or None for a cold start.

    Returns
    -------
    dict
        ``status`` (``solved``: converged and verified; ``unverified``: converged, verification
        failed; ``failed``), ``return_status``, ``iterations`` (all attempts), ``attempts``
        (label, status, iterations, solve time of each), ``solution`` (file data, or None),
        the measured values (see :func:`_measure`), ``wall_time`` (s), and ``warm``: what the
        children continue from (this point's solution if it converged, else ``warm`` itself).
    """
    from ..ocp import compiled, solve

    t0 = time.perf_counter()
    out = {"id": task["id"], "index": list(task["index"]), "values": dict(task["values"]), "attempts": [],
           "solution": None, "warm": warm}
    try:
        problem = build_problem(task)
    except (InputError, SnakeplanError) as exc:
        out.update(status="failed", return_status="Invalid_Problem", message=str(exc), iterations=0, solve_time=0.0,
                   wall_time=time.perf_counter() - t0, **_measure(None, None))
        return out

    tries = []
    if warm is not None:
        # the warm attempt is the continuation alone: random starts would replace its result
        tries.append((f"warm start from {warm['id']}", lambda: problem.replace(guess=_warm_guess(warm), starts=0)))
    else:
        tries.append(("cold start", lambda: problem))
    if task.get("retry", True) and (warm is not None or problem.starts < RETRY_STARTS):
        tries.append(("fresh multi-start", lambda: problem.replace(starts=max(problem.starts, RETRY_STARTS))))

    sol, message = None, ""
    with compiled.jit(bool(task.get("jit", False))):
        for label, make in tries:
            try:
                s = solve(make())
            except (InputError, SnakeplanError) as exc:  # e.g. a guess that crosses a singular configuration
                out["attempts"].append({"start": label, "return_status": "Exception", "iterations": 0,
                                        "solve_time": 0.0, "message": str(exc)})
                message = str(exc)
                continue
            out["attempts"].append({"start": label, "return_status": s.return_status, "iterations": s.iterations,
                                    "solve_time": s.solve_time})
            if sol is None or (s.success and not sol.success):
                sol = replace(s, start=label)
            if s.success:
                break

    data = None
    verified = None
    if sol is not None:
        try:
            data = sol.to_dict()
        except SnakeplanError as exc:  # the last iterate cannot be re-simulated: no file, but a row
            message = f"the solution could not be re-simulated ({exc})"
            sol = replace(sol, success=False, detail=message)
    if data is not None and sol.success and task.get("verify", True):
        from ..verification import verify

        report = verify(data)  # (checked as the file it is written as)
        data["verification"] = {**data.get("verification", {}), **report.as_dict()}
        verified = report.verified
        if not verified:
            message = "verification failed: " + ", ".join(c.name for c in report.checks if not c.passed)

    if data is not None:
        # IPOPT's NaN objective after an exception, or an infinite worst of a re-simulation
        # that failed, would make the file unwritable: they are recorded as missing (null)
        data["objective"] = _finite_or_none(data.get("objective"))
        data["verification"] = _finite_or_none(data.get("verification", {}))
    success = sol is not None and sol.success
    if sol is not None and not success and not message:
        worst = ", ".join(f"{k} ({v:.1e})" for k, v in sol.most_violated()) or "none"
        message = f"{sol.return_status}; most violated: {worst}"
    status = "failed" if not success else ("unverified" if verified is False else "solved")
    out.update(
        status=status,
        return_status=sol.return_status if sol is not None else "Exception",
        message=message if status != "solved" else "",
        start=sol.start if sol is not None else "",
        iterations=sum(a["iterations"] for a in out["attempts"]),
        solve_time=sum(a["solve_time"] for a in out["attempts"]),
        objective=sol.objective if sol is not None and math.isfinite(sol.objective) else None,
        verified=verified,
        solution=data,
        # a failed point's file keeps its last iterate, but the table does not report it as a gait
        **_measure(problem, data if success else None),
    )
    if success:
        out["warm"] = {"id": task["id"], "solution": data, "x": sol.x, "lam_x": sol.lam_x, "lam_g": sol.lam_g}
    out["wall_time"] = time.perf_counter() - t0
    return out
