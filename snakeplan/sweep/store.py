"""The sweep folder: its manifest, the points' files and iterates, what is finished.

Layout (``DIR``)::

    sweep.json            what was swept (problem data, axes, settings): the sweep's identity
    sweep.csv             the table (see :mod:`snakeplan.sweep.table`); sweep.parquet with pyarrow
    points/p0003.json     the point's solution file (snakeplan.solution/1, verified, with a
                          "sweep" block: values, status, attempts); failed solves are written too
    points/p0003.iterate.npz   the NLP iterate and multipliers, for warm-starting its neighbours
    points/p0003.failed.json   instead of the solution file when a point has no solution to write

A point is finished once its ``.json`` (or ``.failed.json``) file exists and was made from
the same point problem; a folder holding a different sweep is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError, SnakeplanError
from ..files import atomic_path
from ..files import load_json, write_json
from ..solution import SCHEMA as SOLUTION_SCHEMA
from .table import read_table, row_from_result

SCHEMA = "snakeplan.sweep/1"
POINT_SCHEMA = "snakeplan.sweep-point/1"  # the record of a point with no solution to write
MANIFEST, TABLE, PARQUET, POINTS = "sweep.json", "sweep.csv", "sweep.parquet", "points"
FINISHED = ("solved", "unverified", "failed")
#: The return status of a point whose task raised (its worker died twice): recorded, but not
#: finished, so a rerun solves it again.
CRASHED = "Worker_Error"


class SweepFolder:
    """The sweep folder: manifest, point files, iterates.

    Parameters
    ----------
    directory : path
        The folder (see the module docstring for its layout).

    Attributes
    ----------
    dir : Path
        The folder.
    points : Path
        Its ``points`` folder.
    """

    def __init__(self, directory: Path):
        self.dir = Path(directory)
        self.points = self.dir / POINTS

    def solution(self, pid: str) -> Path:
        """Return the path of a point's solution file.

        Parameters
        ----------
        pid : str
            The point's name (``p0003``).

        Returns
        -------
        Path
            ``points/<pid>.json``.
        """
        return self.points / f"{pid}.json"

    def record(self, pid: str) -> Path:
        """Return the path of a point's record, written when it has no solution to write.

        Parameters
        ----------
        pid : str
            The point's name.

        Returns
        -------
        Path
            ``points/<pid>.failed.json``.
        """
        return self.points / f"{pid}.failed.json"

    def iterate(self, pid: str) -> Path:
        """Return the path of a point's NLP iterate and multipliers.

        Parameters
        ----------
        pid : str
            The point's name.

        Returns
        -------
        Path
            ``points/<pid>.iterate.npz``.
        """
        return self.points / f"{pid}.iterate.npz"

    def open(self, manifest: dict) -> None:
        """Create the folder, or check it holds this same sweep.

        A new folder gets ``points/`` and the manifest; a folder with a manifest of the same
        ``sha256`` is resumed (its ``points/`` made again if deleted).

        Parameters
        ----------
        manifest : dict
            The sweep's manifest (``sweep.json``), with its identity ``sha256``.

        Raises
        ------
        InputError
            If the folder holds a different sweep, exists and is not a sweep folder (a file,
            or a folder that is not empty and has no manifest), or cannot be created.
        """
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
        write_json(path, manifest)

    def finished(self, pid: str, sha: str):
        """Return (table row, sweep block) of a point finished from the same point problem, or None.

        A point is finished when its solution file (or record) was made from the same point
        problem, its status is ``solved``, ``unverified`` or ``failed``, and its worker did not
        die (return status CRASHED).

        Parameters
        ----------
        pid : str
            The point's name.
        sha : str
            The SHA-256 of the point's problem data.

        Returns
        -------
        tuple of (dict, dict) or None
            The point's table row and the file's ``sweep`` block; None when it is to be
            solved (again).
        """
        for path, schema in ((self.solution(pid), None), (self.record(pid), POINT_SCHEMA)):
            if path.exists():
                block = load_json(path, schema or SOLUTION_SCHEMA).get("sweep", {})
                row = block.get("row", {})
                # a worker that died is not the point's result: solve it again
                if block.get("sha256") == sha and row.get("status") in FINISHED \
                        and row.get("return_status") != CRASHED:
                    return row, block
                return None  # made from another point problem, or never finished: solve again
        return None

    def warm(self, pid: str) -> dict:
        """Return what a neighbour continues from: the point's solution file and its NLP iterate.

        Parameters
        ----------
        pid : str
            The point's name (a point with a solution file).

        Returns
        -------
        dict
            ``id``, ``solution`` (the file's data without its ``sweep`` block), and ``x``,
            ``lam_x``, ``lam_g`` (ndarray, or None without an iterate file): the ``warm``
            argument of :func:`snakeplan.sweep.point.solve_point`.
        """
        data = load_json(self.solution(pid), SOLUTION_SCHEMA)
        data.pop("sweep", None)
        warm = {"id": pid, "solution": data, "x": None, "lam_x": None, "lam_g": None}
        if self.iterate(pid).exists():
            with np.load(self.iterate(pid)) as z:
                warm.update(x=z["x"], lam_x=z["lam_x"], lam_g=z["lam_g"])
        return warm

    def write(self, task: dict, result: dict, neighbours_tried=()) -> dict:
        """Write a point's files and return its table row.

        The solution file with its ``sweep`` block (values, status, attempts, the row), or,
        when there is no solution (or it has NaN or Inf), the record instead; the NLP
        iterate when the point's own solution is what its neighbours continue from. Files of
        the point that are no longer its result are removed.

        Parameters
        ----------
        task : dict
            The point's task (``id``, ``index``, ``values``, ``sha256``).
        result : dict
            Its result (:func:`snakeplan.sweep.point.solve_point`).
        neighbours_tried : iterable of str
            The neighbours the point was retried from.

        Returns
        -------
        dict
            The point's table row (:func:`snakeplan.sweep.table.row_from_result`).
        """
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
                write_json(self.solution(pid), {**sol, "sweep": block})
            except SnakeplanError as exc:  # NaN/Inf in the last iterate: keep the record, not the file
                row = {**row, "file": "", "message": f"{row.get('message') or ''} (no solution file: {exc})".strip()}
                block["row"] = row
                sol = None
            else:
                self.record(pid).unlink(missing_ok=True)
        if sol is None:
            write_json(self.record(pid), {"schema": POINT_SCHEMA, "sweep": block})
            self.solution(pid).unlink(missing_ok=True)  # an older file of this point is not its result
            if not own:
                self.iterate(pid).unlink(missing_ok=True)
        return row


def load_sweep(directory) -> tuple[dict, list[dict]]:
    """Return (manifest, table rows) of a sweep folder.

    Parameters
    ----------
    directory : str or path-like
        The sweep folder.

    Returns
    -------
    manifest : dict
        The sweep's manifest (``sweep.json``).
    rows : list of dict
        The table's rows with typed cells (:func:`snakeplan.sweep.table.read_table`).

    Raises
    ------
    InputError
        If the folder has no manifest or no table yet, or the manifest is not valid.
    """
    d = Path(directory)
    if not (d / MANIFEST).exists():
        raise InputError(f"{d}: not a sweep folder (no {MANIFEST})")
    if not (d / TABLE).exists():
        raise InputError(f"{d}: the sweep has no table yet ({TABLE})")
    return load_json(d / MANIFEST, SCHEMA), read_table(d / TABLE)
