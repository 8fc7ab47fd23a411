"""The sweep table: one row per grid point, written as CSV (and Parquet when pyarrow is there).

Columns, in order: ``point``, one column per varied key (named by the key), then
:data:`RESULT_COLUMNS`. Points not solved yet (an interrupted sweep) have status
``pending``; no point is ever left out.
"""

from __future__ import annotations

import csv
import json
import math

from ..files import atomic_path

#: Result columns (after ``point`` and the varied keys) and their meaning.
RESULT_COLUMNS = {
    "status": "solved (converged and verified, or converged with --no-verify), unverified, failed, or pending",
    "return_status": "IPOPT's return status of the kept attempt",
    "verified": "independent verification passed (empty: not verified)",
    "family": "measured gait family (kinematic, dynamic, kinodynamic, ...)",
    "motion": "the objective's measure: net displacement along the maximized direction (m or rad; "
              "per cycle if the objective is), or the distance to the target",
    "work_per_cycle": "positive mechanical work per cycle (J): the solution's work (the integral of "
                      "max(tau_i rdot_i, 0), summed over the joints) over its cycles",
    "x": "net displacement x over the cycles (m)",
    "y": "net displacement y (m)",
    "theta": "net rotation (rad)",
    "I_geo_x": "geometric phase, body x (m)", "I_geo_y": "geometric phase, body y (m)",
    "I_geo_theta": "geometric phase, theta (rad)",
    "I_dyn_x": "dynamic phase, body x (m)", "I_dyn_y": "dynamic phase, body y (m)",
    "I_dyn_theta": "dynamic phase, theta (rad)",
    "rho_max": "max |rho| along the motion",
    "iterations": "IPOPT iterations of all attempts",
    "attempts": "solves tried (warm start, fresh multi-start, neighbours)",
    "start": "the attempt kept, e.g. 'warm start from p0003'",
    "solve_time_s": "IPOPT wall time of all attempts (s)",
    "wall_time_s": "time of the point: build, solves, verification (s)",
    "objective": "NLP objective value of the kept attempt",
    "message": "why a point failed or is unverified",
    "file": "solution file, relative to the sweep folder",
}

_INTS = {"iterations", "attempts"}
_FLOATS = {"motion", "work_per_cycle", "x", "y", "theta", "I_geo_x", "I_geo_y", "I_geo_theta", "I_dyn_x", "I_dyn_y",
           "I_dyn_theta", "rho_max", "solve_time_s", "wall_time_s", "objective"}
_DIRS = ("x", "y", "theta")


def columns(keys) -> list[str]:
    """Return the table's columns.

    Parameters
    ----------
    keys : sequence of str
        The varied keys, in axis order.

    Returns
    -------
    list of str
        ``point``, the keys, then :data:`RESULT_COLUMNS`.
    """
    return ["point", *keys, *RESULT_COLUMNS]


def row_from_result(result: dict, file: str | None) -> dict:
    """Return a table row (point, varied values, results) from a :func:`solve_point` result.

    Parameters
    ----------
    result : dict
        The point's result (:func:`snakeplan.sweep.point.solve_point`).
    file : str or None
        The solution file, relative to the sweep folder (None or ``""``: none).

    Returns
    -------
    dict
        ``point``, the point's value of each varied key and the :data:`RESULT_COLUMNS`
        (None where the result has no value; the phases split into ``I_geo_x`` ...).
    """
    row = {"point": result["id"], **result["values"]}
    row.update(
        status=result["status"], return_status=result["return_status"], verified=result.get("verified"),
        family=result.get("family"), motion=result.get("motion"), work_per_cycle=result.get("work_per_cycle"),
        x=result.get("x"), y=result.get("y"), theta=result.get("theta"),
        **{f"I_geo_{d}": v for d, v in zip(_DIRS, result.get("I_geo") or [None] * 3)},
        **{f"I_dyn_{d}": v for d, v in zip(_DIRS, result.get("I_dyn") or [None] * 3)},
        rho_max=result.get("rho_max"), iterations=result.get("iterations", 0), attempts=len(result.get("attempts", [])),
        start=result.get("start", ""), solve_time_s=result.get("solve_time", 0.0),
        wall_time_s=result.get("wall_time", 0.0), objective=result.get("objective"),
        message=result.get("message", ""), file=file or "",
    )
    return row


def pending_row(point: str, values: dict) -> dict:
    """Return the row of a point not solved yet.

    Parameters
    ----------
    point : str
        The point's name (``p0003``).
    values : dict
        {dotted key: value} of the point.

    Returns
    -------
    dict
        The row with status ``pending`` and every other result column None.
    """
    return {"point": point, **values, "status": "pending", **{k: None for k in list(RESULT_COLUMNS)[1:]}}


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    if isinstance(v, (list, tuple)):
        return json.dumps(list(v))
    return str(v)


def write_table(path, rows: list[dict], keys) -> None:
    """Write the CSV table atomically.

    A header of :func:`columns`, then one line per row; None and non-finite floats are
    empty cells, booleans ``true``/``false``, lists their JSON text.

    Parameters
    ----------
    path : str or path-like
        The CSV file.
    rows : list of dict
        The rows, in grid order.
    keys : sequence of str
        The varied keys.
    """
    cols = columns(keys)
    with atomic_path(path, ".csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for row in rows:
            w.writerow([_cell(row.get(c)) for c in cols])


def write_parquet(path, rows: list[dict], keys) -> bool:
    """Write the table as Parquet if pyarrow is installed, atomically, and return whether it did.

    List values of varied keys (e.g. a [low, high] box) are stored as their JSON text.

    Parameters
    ----------
    path : str or path-like
        The Parquet file.
    rows : list of dict
        The rows, in grid order.
    keys : sequence of str
        The varied keys.

    Returns
    -------
    bool
        False when pyarrow is not installed (nothing written).
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    cols = columns(keys)
    data = {}
    for c in cols:
        vals = [row.get(c) for row in rows]
        if c in keys and any(isinstance(v, (list, tuple)) for v in vals):
            vals = [json.dumps(list(v)) if isinstance(v, (list, tuple)) else v for v in vals]
        data[c] = vals
    with atomic_path(path, ".parquet") as tmp:
        pq.write_table(pa.table(data), tmp)
    return True


def _parse_value(text: str):
    """Return a varied key's cell: JSON (numbers, booleans, lists) where it parses, else the string."""
    if text == "":
        return None
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def read_table(path) -> list[dict]:
    """Return the rows of a sweep CSV with typed cells (numbers, booleans, None for empty).

    Integer and float result columns are numbers, ``verified`` a boolean, the other result
    columns and ``point`` strings; a varied key's cell is its JSON value where it parses
    (numbers, booleans, lists), else the string.

    Parameters
    ----------
    path : str or path-like
        The CSV file (:func:`write_table`).

    Returns
    -------
    list of dict
        The rows, in file order.
    """
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for row in rows:
        typed = {}
        for k, v in row.items():
            if k in _INTS:
                typed[k] = int(v) if v else None
            elif k in _FLOATS:
                typed[k] = float(v) if v else None
            elif k == "verified":
                typed[k] = {"true": True, "false": False}.get(v)
            elif k in RESULT_COLUMNS or k == "point":
                typed[k] = v if v else None
            else:
                typed[k] = _parse_value(v)
        out.append(typed)
    return out
