"""Run a sweep: continuation over the grid on Dask (or serially), resumable, with files and a table.

Folder layout (``DIR``)::

    sweep.json            what was swept (problem data, axes, settings): the sweep's identity
    sweep.csv             the table (see :mod:`snakeplan.sweep.table`); sweep.parquet with pyarrow
    points/p0003.json     the point's solution file (snakeplan.solution/1, verified, with a
                          "sweep" block: values, status, attempts); failed solves are written too
    points/p0003.iterate.npz   the NLP iterate and multipliers, for warm-starting its neighbours
    points/p0003.failed.json   instead of the solution file when a point has no solution to write

A point is finished once its ``.json`` (or ``.failed.json``) file exists and was made from
the same point problem; rerunning the same sweep into the same folder skips finished points
and continues the others from the files. A folder holding a different sweep is refused.

Execution: every point is one task ``solve_point(task, parent)``; the parent's result is the
task's input, so Dask runs the continuation tree (see :class:`SweepGrid`) with as much
parallelism as its branches allow. After the tree, each failed point is retried from every
other solved neighbour. A serial sweep runs the same tasks in the same order in this process,
so both give the same results.
"""

from __future__ import annotations

import copy
import logging
import os
import time
import uuid
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, SnakeplanError
from ..files import atomic_path
from ..solution import problem_sha256
from .grid import Axis, SweepGrid, parse_vary
from .point import build_problem, point_data, solve_point
from .table import pending_row, row_from_result, write_parquet, write_table

SCHEMA = "snakeplan.sweep/1"
POINT_SCHEMA = "snakeplan.sweep-point/1"  # the record of a point with no solution to write
MANIFEST, TABLE, PARQUET, POINTS = "sweep.json", "sweep.csv", "sweep.parquet", "points"
FINISHED = ("solved", "unverified", "failed")
#: The table is rewritten after every this many solved points (and at the end).
TABLE_EVERY = 10
#: The return status of a point whose task raised (its worker died twice): recorded, but not
#: finished, so a rerun solves it again.
CRASHED = "Worker_Error"


@dataclass
class SweepProgress:
    """What a progress callback receives after each point (resumed points included)."""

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
    grid : SweepGrid
    rows : list of dict
        The table rows in grid (C) order.
    solved : list of str
        Points solved in this run (the rest were finished before: ``skipped``).
    skipped : list of str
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
        return next(r for r in self.rows if r["point"] == point)

    @property
    def failures(self) -> list[str]:
        return [r["point"] for r in self.rows if r["status"] == "failed"]

    @property
    def iterations(self) -> int:
        """IPOPT iterations of all points (all attempts)."""
        return sum(int(r.get("iterations") or 0) for r in self.rows)

    @property
    def table(self) -> Path:
        return self.directory / TABLE


def _base_data(problem, overrides=None):
    """(data, source, name) of a named problem, a problem file or problem data (a dict),
    with ``overrides`` ({dotted key: value}) applied."""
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


class _Folder:
    """The sweep folder: manifest, point files, iterates."""

    def __init__(self, directory: Path):
        self.dir = Path(directory)
        self.points = self.dir / POINTS

    def solution(self, pid: str) -> Path:
        return self.points / f"{pid}.json"

    def record(self, pid: str) -> Path:
        return self.points / f"{pid}.failed.json"

    def iterate(self, pid: str) -> Path:
        return self.points / f"{pid}.iterate.npz"

    def open(self, manifest: dict) -> None:
        """Create the folder, or check it holds this same sweep."""
        from ..solution import load_json, save_json

        path = self.dir / MANIFEST
        try:
            if path.exists():
                old = load_json(path, SCHEMA)
                if old.get("sha256") != manifest["sha256"]:
                    what = ", ".join(a["key"] for a in old.get("axes", [])) or "unknown axes"
                    raise InputError(f"{self.dir}: holds a different sweep ({old.get('problem', {}).get('name', '?')}"
                                     f" over {what}); give another -o folder or delete this one")
                self.points.mkdir(exist_ok=True)  # a resumed folder whose points/ was deleted
                return
            if self.dir.exists() and (not self.dir.is_dir() or any(self.dir.iterdir())):
                raise InputError(f"{self.dir}: exists and is not a sweep folder (no {MANIFEST}); give an empty "
                                 "or new folder")
            self.points.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{self.dir}: cannot use as the sweep folder ({exc.strerror or exc})") from None
        save_json(path, manifest)

    def finished(self, pid: str, sha: str):
        """(table row, sweep block) of a point finished from the same point problem, or None."""
        from ..solution import load_json

        for path, schema in ((self.solution(pid), None), (self.record(pid), POINT_SCHEMA)):
            if path.exists():
                block = (load_json(path, schema) if schema else load_json(path)).get("sweep", {})
                row = block.get("row", {})
                # a worker that died is not the point's result: solve it again
                if block.get("sha256") == sha and row.get("status") in FINISHED \
                        and row.get("return_status") != CRASHED:
                    return row, block
                return None  # made from another point problem, or never finished: solve again
        return None

    def warm(self, pid: str) -> dict:
        """What a neighbour continues from: the point's solution file and its NLP iterate."""
        from ..solution import load_json

        data = load_json(self.solution(pid))
        data.pop("sweep", None)
        warm = {"id": pid, "solution": data, "x": None, "lam_x": None, "lam_g": None}
        if self.iterate(pid).exists():
            with np.load(self.iterate(pid)) as z:
                warm.update(x=z["x"], lam_x=z["lam_x"], lam_g=z["lam_g"])
        return warm

    def write(self, task: dict, result: dict, neighbours_tried=()) -> dict:
        """Write a point's files; returns its table row."""
        from ..solution import save_json

        pid = task["id"]
        sol = result["solution"]
        file = f"{POINTS}/{pid}.json" if sol is not None else ""
        row = row_from_result(result, file)
        block = {"id": pid, "index": list(task["index"]), "values": task["values"], "sha256": task["sha256"],
                 "attempts": result["attempts"], "neighbours_tried": list(neighbours_tried), "row": row}
        own = result["warm"] is not None and result["warm"].get("id") == pid
        if own and result["warm"].get("x") is not None:
            with atomic_path(self.iterate(pid), ".npz") as tmp, open(tmp, "wb") as fh:
                w = result["warm"]
                np.savez(fh, x=np.asarray(w["x"]), lam_x=np.asarray(w["lam_x"]), lam_g=np.asarray(w["lam_g"]))
        if sol is not None:
            try:
                save_json(self.solution(pid), {**sol, "sweep": block})
            except SnakeplanError as exc:  # NaN/Inf in the last iterate: keep the record, not the file
                row = {**row, "file": "", "message": f"{row.get('message') or ''} (no solution file: {exc})".strip()}
                block["row"] = row
                sol = None
            else:
                self.record(pid).unlink(missing_ok=True)
        if sol is None:
            save_json(self.record(pid), {"schema": POINT_SCHEMA, "sweep": block})
            self.solution(pid).unlink(missing_ok=True)  # an older file of this point is not its result
            if not own:
                self.iterate(pid).unlink(missing_ok=True)
        return row


def _child(task: dict, parent: dict | None) -> dict:
    """The task of a point: continue from the parent's result (its ``warm`` entry)."""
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
    """A result whose attempts, iterations and solve time include earlier attempts."""
    attempts = list(old_attempts) + result["attempts"]
    return {**result, "attempts": attempts, "iterations": sum(a["iterations"] for a in attempts),
            "solve_time": sum(a["solve_time"] for a in attempts)}


def _is_ref(arg) -> bool:
    return isinstance(arg, tuple) and len(arg) == 2 and arg[0] == "result-of"


class _Executor:
    """Runs jobs serially in this process or on a Dask client, yielding results as they finish."""

    def __init__(self, workers: int, scheduler: str | None, client):
        self.client, self.cluster, self.own = client, None, False
        self.workers = 0
        if client is None and scheduler is None and workers == 0:
            return
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise SnakeplanError("sweeps on several workers run on Dask: pip install 'dask[distributed]' "
                                 "(or snakeplan[sweep]); --workers 0 runs serially without it") from None
        if client is None:
            if scheduler is not None:
                try:
                    client = Client(scheduler, timeout="20s")
                except (OSError, TimeoutError) as exc:
                    raise SnakeplanError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
                except (ValueError, TypeError) as exc:
                    raise InputError(f"--scheduler {scheduler!r} is not a Dask scheduler address "
                                     f"(tcp://HOST:PORT): {exc}") from None
            else:
                # one single-threaded process per worker: CasADi and IPOPT hold the GIL
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=logging.ERROR)
                client = Client(self.cluster)
            self.own = True
        self.client = client
        self.workers = max(len(client.nthreads()), 1)

    def close(self):
        if self.own:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()

    def run(self, jobs):
        """Run ``jobs``, a list of (pid, fn, args) in dependency order where an argument
        ``("result-of", pid)`` stands for an earlier job's result. Yields (pid, result) as
        jobs finish. On Dask a job that raised (e.g. its worker died twice) yields
        ``{"error": message}`` and the jobs continuing from it get None instead of its result."""
        if self.client is None:
            waiting = Counter(a[1] for _, _, args in jobs for a in args if _is_ref(a))
            done = {}
            for pid, fn, args in jobs:
                res = fn(*[done[a[1]] if _is_ref(a) else a for a in args])
                for a in args:  # keep a result only while a later job continues from it
                    if _is_ref(a):
                        waiting[a[1]] -= 1
                        if not waiting[a[1]]:
                            done.pop(a[1], None)
                if waiting[pid]:
                    done[pid] = res
                yield pid, res
            return
        from dask.distributed import as_completed

        # a job is submitted once the job it continues from has finished, with that job's
        # future if it succeeded and None (a cold start) if it raised: a dependency on a
        # failed future would fail the child too
        tag = uuid.uuid4().hex[:8]
        waiting, names, futures = {}, {}, {}
        ready = []
        for job in jobs:
            refs = [a[1] for a in job[2] if _is_ref(a)]
            (waiting.setdefault(refs[0], []) if refs else ready).append(job)
        queue = as_completed()

        def submit(job, parent=None):
            pid, fn, args = job
            fut = self.client.submit(fn, *[parent if _is_ref(a) else a for a in args],
                                     key=f"snakeplan-{pid}-{tag}", pure=False, retries=1)
            names[fut.key], futures[pid] = pid, fut
            queue.add(fut)

        for job in ready:
            submit(job)
        try:
            for fut in queue:
                pid = names[fut.key]
                try:
                    res, ok = fut.result(), True
                except Exception as exc:  # a worker died twice, or the task could not be shipped
                    res, ok = {"error": f"{type(exc).__name__}: {exc}"}, False
                for job in waiting.pop(pid, []):
                    submit(job, fut if ok else None)
                futures.pop(pid, None)
                yield pid, res
        finally:
            for fut in futures.values():
                fut.cancel()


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
    folder = _Folder(directory)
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

    executor = _Executor((os.cpu_count() or 1) if workers is None else int(workers), scheduler, client)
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


def load_sweep(directory) -> tuple[dict, list[dict]]:
    """(manifest, table rows) of a sweep folder."""
    from ..solution import load_json
    from .table import read_table

    d = Path(directory)
    if not (d / MANIFEST).exists():
        raise InputError(f"{d}: not a sweep folder (no {MANIFEST})")
    if not (d / TABLE).exists():
        raise InputError(f"{d}: the sweep has no table yet ({TABLE})")
    return load_json(d / MANIFEST, SCHEMA), read_table(d / TABLE)
