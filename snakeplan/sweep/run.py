"""Run a sweep: continuation over the grid on Dask (or serially), resumable, with files and a table.

Every point is one task ``solve_point(task, parent)``; the parent's result is the task's
input, so the executor (:mod:`snakeplan.sweep.executor`) runs the continuation tree (see
:class:`~snakeplan.sweep.grid.SweepGrid`) with as much parallelism as its branches allow.
After the tree, each failed point is retried from every other solved neighbour. A serial
sweep runs the same tasks in the same order in this process, so both give the same results.
The folder (:mod:`snakeplan.sweep.store`) holds the files; rerunning the same sweep into the
same folder skips finished points and continues the others from the files.
"""

from __future__ import annotations

import copy
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..solution import problem_sha256
from .executor import make_executor
from .grid import Axis, SweepGrid, parse_vary
from .point import build_problem, point_data, solve_point
from .store import CRASHED, PARQUET, SCHEMA, TABLE, SweepFolder
from .table import pending_row, write_parquet, write_table

#: The table is rewritten after every this many solved points (and at the end).
TABLE_EVERY = 10
@dataclass
class SweepProgress:
    """What a progress callback receives after each point (resumed points included).

    Attributes
    ----------
    done : int
        Points finished so far, resumed ones included (a retry does not count again).
    total : int
        Points of the grid.
    failures : int
        Points whose row's status is ``failed`` so far.
    elapsed : float
        Seconds since the sweep started.
    remaining : float or None
        Estimated seconds left: the points not done at the mean time per point solved in
        this run (None before the first solve).
    row : dict
        The point's table row (:func:`snakeplan.sweep.table.row_from_result`).
    resumed : bool
        The point was finished before (read from the folder, not solved).
    retry : bool
        The row is a retry of a failed point from its other solved neighbours.
    """

    done: int
    total: int
    failures: int
    elapsed: float
    remaining: float | None  # estimated seconds left (None before the first solve)
    row: dict
    resumed: bool = False
    retry: bool = False


@dataclass
class SweepResult:
    """A finished (or interrupted) sweep.

    Attributes
    ----------
    directory : Path
        The sweep folder.
    grid : SweepGrid
        The grid swept.
    rows : list of dict
        The table rows in grid (C) order (``pending`` for points not solved yet).
    solved : list of str
        Points solved in this run (the rest were finished before: ``skipped``).
    skipped : list of str
        Points finished before this run, read from the folder.
    wall_time : float
        Seconds of this run.
    workers : int
        Dask workers used (0: serial in this process).
    """

    directory: Path
    grid: SweepGrid
    rows: list = field(default_factory=list)
    solved: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    wall_time: float = 0.0
    workers: int = 0

    def row(self, point: str) -> dict:
        """Return the table row of a point.

        Parameters
        ----------
        point : str
            The point's name (``p0003``).

        Returns
        -------
        dict
            Its row.

        Raises
        ------
        StopIteration
            If the sweep has no such point.
        """
        return next(r for r in self.rows if r["point"] == point)

    @property
    def failures(self) -> list[str]:
        """The points that failed.

        Returns
        -------
        list of str
            The names of the points whose status is ``failed``, in grid order.
        """
        return [r["point"] for r in self.rows if r["status"] == "failed"]

    @property
    def iterations(self) -> int:
        """IPOPT iterations of all points (all attempts).

        Returns
        -------
        int
            The sum over the rows (0 for a row without iterations).
        """
        return sum(int(r.get("iterations") or 0) for r in self.rows)

    @property
    def table(self) -> Path:
        """The sweep's CSV table.

        Returns
        -------
        Path
            ``sweep.csv`` in the sweep folder.
        """
        return self.directory / TABLE


def _base_data(problem, overrides=None):
    """Return (data, source, name) of a named problem, a problem file or problem data (a dict).

    With ``overrides`` ({dotted key: value}) applied.
    """
    from ..problems import load_problem_data, set_key

    if isinstance(problem, dict):
        data, source, name = copy.deepcopy(problem), "<problem data>", str(problem.get("name", "custom"))
        for key, value in (overrides or {}).items():
            set_key(data, key, value, source)
    else:
        data, source, name = load_problem_data(problem, overrides)
    if "goal" in data:
        raise InputError(f"{source}: a planning problem (it has a [goal] table); sweeps solve gait problems")
    return data, source, str(data.get("name", name))


def _motion_label(problem) -> str:
    obj = problem.objective
    if obj.target is not None:
        return "distance to the target pose"
    idx, sign = obj.direction
    what = ("x", "y", "theta")[idx]
    unit = "rad" if idx == 2 else "m"
    per = " per cycle" if (obj.per_cycle or problem.cycles == 1) else f" over {problem.cycles} cycles"
    return f"net {'-' if sign < 0 else ''}{what}{per} ({unit})"


def _child(task: dict, parent: dict | None) -> dict:
    """Solve the task of a point, continuing from the parent's result (its ``warm`` entry)."""
    return solve_point(task, parent.get("warm") if parent else None)


def _retry(task: dict, warms: list) -> dict:
    """Retry a failed point from each solved neighbour in turn (warm starts only)."""
    attempts, result = [], None
    for warm in warms:
        result = solve_point({**task, "retry": False}, warm)
        attempts += result["attempts"]
        if result["status"] != "failed":
            break
    return {**result, "attempts": attempts}


def _merge(old_attempts: list, result: dict) -> dict:
    """Return a result whose attempts, iterations and solve time include earlier attempts."""
    attempts = list(old_attempts) + result["attempts"]
    return {**result, "attempts": attempts, "iterations": sum(a["iterations"] for a in attempts),
            "solve_time": sum(a["solve_time"] for a in attempts)}


def _crashed(task: dict, message: str) -> dict:
    return {"id": task["id"], "index": list(task["index"]), "values": task["values"], "status": "failed",
            "return_status": CRASHED, "message": message, "attempts": [], "iterations": 0,
            "solve_time": 0.0, "wall_time": 0.0, "solution": None, "warm": None}


def run_sweep(problem, vary, directory, *, workers: int | None = None, scheduler: str | None = None, client=None,
              overrides: dict | None = None, continuation: bool = True, verify: bool = True, jit: bool = False, retry: bool = True,
              progress=None) -> SweepResult:
    """Solve a problem over a grid of problem-file values.

    Parameters
    ----------
    problem : str, Path or dict
        A named problem, a problem file, or problem-file data.
    vary : list of str or Axis
        ``KEY=START:STOP:COUNT`` or ``KEY=v1,v2,...`` (see :func:`parse_vary`); several make a
        Cartesian grid whose first axis gives the continuation lines.
    directory : path
        The sweep folder (created; a folder of the same sweep is resumed).
    workers : int, optional
        Processes of an in-process Dask ``LocalCluster`` (default: the CPU count); 0 runs
        serially in this process, without Dask.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://HOST:PORT``) instead of a LocalCluster.
    client : dask.distributed.Client, optional
        An existing client (instead of ``workers`` and ``scheduler``).
    overrides : dict, optional
        {dotted key: value} set in the problem before the grid (as ``snakeplan solve --set``).
    continuation : bool
        Warm-start every point from its parent in the continuation tree (else all start cold).
    verify : bool
        Verify every converged point independently (reduced and full model re-simulation).
    jit : bool
        Compile the point derivatives to C. Off by default: over the system's parameters every
        value is a new point function, and compiling it (~1.4 s) costs more than a warm start's
        few iterations save (values of limits, targets or weights share one built NLP).
    retry : bool
        Retry a failed point with a fresh multi-start, then from its other solved neighbours.
    progress : callable, optional
        Called with a :class:`SweepProgress` after each point.

    Returns
    -------
    SweepResult
        Also when interrupted (KeyboardInterrupt propagates after the table is written).

    Raises
    ------
    InputError
        If the problem is a planning problem or not valid, a ``vary`` argument or the grid
        is not valid, a point's problem is not valid (the message names the point and its
        values; every point is built before anything is solved or written), or the folder
        holds another sweep or cannot be used.
    SnakeplanError
        If the sweep runs on Dask and Dask is not installed, or the scheduler cannot be
        reached.
    """
    t_start = time.perf_counter()
    data, source, name = _base_data(problem, overrides)
    axes = [a if isinstance(a, Axis) else parse_vary(a) for a in vary]
    grid = SweepGrid(axes)

    # every point problem is built (strictly validated) before anything is solved or written
    tasks, labels = {}, set()
    for index in grid.indices():
        pid = grid.point_id(index)
        values = grid.values(index)
        task = {"id": pid, "index": index, "values": values, "problem": point_data(data, values, source),
                "source": source, "name": name, "verify": bool(verify), "jit": bool(jit), "retry": bool(retry)}
        try:
            prob = build_problem(task)
            prob.build_system()
            labels.add(_motion_label(prob))
        except InputError as exc:
            from ..errors import shown

            where = ", ".join(f"{k} = {shown(v, 40)}" for k, v in values.items())
            raise InputError(f"sweep point {pid} ({where}): {exc}") from None
        task["sha256"] = problem_sha256(task["problem"])
        tasks[pid] = task

    manifest = {
        "schema": SCHEMA,
        "problem": {"source": source, "name": name, "data": data},
        "axes": [{"key": a.key, "values": list(a.values)} for a in axes],
        "settings": {"continuation": bool(continuation), "verify": bool(verify), "retry": bool(retry)},
        # what the table's motion column measures (each point along its own objective)
        "motion": labels.pop() if len(labels) == 1 else "net displacement along each point's objective (m or rad)",
        "points": grid.size,
    }
    # the identity: what was solved, not where the problem file was read from
    manifest["sha256"] = problem_sha256({"problem": {"name": name, "data": data}, "axes": manifest["axes"],
                                         "settings": manifest["settings"]})
    folder = SweepFolder(directory)
    folder.open(manifest)

    order = [grid.point_id(ix) for ix in grid.order()]
    parent = {grid.point_id(ix): (grid.point_id(grid.parent(ix)) if grid.parent(ix) is not None else None)
              for ix in grid.indices()}
    rows = {pid: pending_row(pid, tasks[pid]["values"]) for pid in tasks}
    blocks = {}  # pid -> attempts and neighbours tried so far
    source_of = {}  # pid -> the solved point its children continue from (itself, or passed through)
    result = SweepResult(Path(directory), grid)
    done = 0

    def report(pid, resumed=False, retried=False):
        nonlocal done
        done += 0 if retried else 1
        if progress is not None:
            elapsed = time.perf_counter() - t_start
            left = (grid.size - done) * elapsed / len(result.solved) if result.solved else None
            failures = sum(r["status"] == "failed" for r in rows.values())
            progress(SweepProgress(done, grid.size, failures, elapsed, left, rows[pid], resumed, retried))

    for pid in order:  # finished before: skip, and remember what their children continue from
        got = folder.finished(pid, tasks[pid]["sha256"])
        if got is None:
            continue
        rows[pid], blocks[pid] = got
        result.skipped.append(pid)
        source_of[pid] = pid if rows[pid]["status"] != "failed" else source_of.get(parent[pid])
        report(pid, resumed=True)

    executor = make_executor((os.cpu_count() or 1) if workers is None else int(workers), scheduler, client)
    result.workers = executor.workers
    try:
        jobs = []
        skipped = set(result.skipped)
        for pid in order:
            if pid in skipped:
                continue
            par = parent[pid] if continuation else None
            if par is None:
                arg = None
            elif par in skipped:
                src = source_of.get(par)
                arg = {"warm": folder.warm(src) if src else None}
            else:
                arg = ("result-of", par)
            jobs.append((pid, _child, [tasks[pid], arg]))
        for pid, res in executor.run(jobs):
            if "error" in res:
                res = _crashed(tasks[pid], res["error"])
            rows[pid] = folder.write(tasks[pid], res)
            blocks[pid] = {"attempts": res["attempts"], "neighbours_tried": []}
            source_of[pid] = pid if res["status"] != "failed" else source_of.get(parent[pid])
            result.solved.append(pid)
            if len(result.solved) % TABLE_EVERY == 0:  # long sweeps: a current table even if killed
                write_table(folder.dir / TABLE, [rows[grid.point_id(ix)] for ix in grid.indices()], grid.keys)
            report(pid)

        # a point still failed: retry from each solved neighbour it has not continued from
        # yet, again while a round solves something (a solved point is a new neighbour)
        while retry and continuation:
            jobs, tried = [], {}
            for index in grid.indices():
                pid = grid.point_id(index)
                if rows[pid]["status"] != "failed":
                    continue
                block = blocks.get(pid, {})
                used = set(block.get("neighbours_tried", []))
                used |= {a["start"].split()[-1] for a in block.get("attempts", [])
                         if a["start"].startswith("warm start from ")}
                fresh = [n for n in map(grid.point_id, grid.neighbours(index))
                         if n not in used and rows[n]["status"] != "failed"]
                if fresh:
                    tried[pid] = sorted(used) + fresh
                    jobs.append((pid, _retry, [tasks[pid], [folder.warm(n) for n in fresh]]))
            healed = 0
            for pid, res in executor.run(jobs):
                crashed = "error" in res
                if crashed:  # the neighbours were not tried: do not record them as tried
                    res = _crashed(tasks[pid], res["error"])
                    tried[pid] = blocks.get(pid, {}).get("neighbours_tried", [])
                res = _merge(blocks.get(pid, {}).get("attempts", []), res)
                rows[pid] = folder.write(tasks[pid], res, neighbours_tried=tried[pid])
                blocks[pid] = {"attempts": res["attempts"], "neighbours_tried": tried[pid]}
                healed += res["status"] != "failed"
                report(pid, retried=True)
            if not healed:
                break
    finally:
        result.rows = [rows[grid.point_id(ix)] for ix in grid.indices()]
        write_table(folder.dir / TABLE, result.rows, grid.keys)  # before the cluster goes: an interrupt
        write_parquet(folder.dir / PARQUET, result.rows, grid.keys)  # while closing loses nothing
        executor.close()
        result.wall_time = time.perf_counter() - t_start
    return result


