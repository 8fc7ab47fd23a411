"""The Pareto picture of a sweep: the objective's measure against the positive work per cycle.

Each solved point of a sweep table is a gait that moves ``motion`` (the objective's measure,
e.g. m per cycle along x) for ``work_per_cycle`` (J of positive mechanical work per cycle).
The picture shows them by measured family, as the sweep picture does, and joins the
non-dominated ones (:func:`pareto_front`: no other point moves as far for less work, or
further for as little) by a line. It is what :func:`snakeplan.plot.sweep` draws for a sweep
over the work budget :data:`WORK_KEY` alone, and for any sweep with ``pareto=True``
(``snakeplan plot sweep DIR --pareto``, e.g. over ``objective.effort``).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ._common import new_figure
from .sweep import FAMILY_STYLE

#: The problem key of the bound on the positive mechanical work per cycle (J).
WORK_KEY = "limits.work"
#: The x axis of the picture.
WORK_LABEL = "positive work per cycle (J)"
#: Statuses of the points that are drawn (failed and pending points are left out).
DRAWN = ("solved", "unverified")


def wants_pareto(manifest: dict) -> bool:
    """Return whether a sweep's own picture is the Pareto picture: its only axis is :data:`WORK_KEY`.

    Parameters
    ----------
    manifest : dict
        The sweep's manifest (its ``axes``, a list of {``key``, ``values``}).

    Returns
    -------
    bool
        True for a one-axis sweep over the work budget.
    """
    return [a["key"] for a in manifest.get("axes", [])] == [WORK_KEY]


def minimizes(manifest: dict) -> bool:
    """Return whether the table's ``motion`` is to be made small (the distance to a target pose).

    Parameters
    ----------
    manifest : dict
        The sweep's manifest (its ``motion``: what the motion column measures).

    Returns
    -------
    bool
        True when ``motion`` is a distance to a target, False for a displacement to maximize.
    """
    return str(manifest.get("motion", "")).startswith("distance")


def pareto_front(cost, gain, *, maximize: bool = True) -> np.ndarray:
    """Return the indices of the non-dominated points, in order of increasing cost.

    Point k is dominated when another point j costs no more and gains no less, and is better
    in one of the two (cost_j <= cost_k and gain_j >= gain_k, one of them strict). Equal
    points dominate neither, so both are on the front. Points with a non-finite cost or gain
    are left out.

    Parameters
    ----------
    cost : (n,) array_like
        What is to be small, e.g. the positive work per cycle (J).
    gain : (n,) array_like
        What is to be large, e.g. the displacement per cycle (m); small if ``maximize`` is False.
    maximize : bool
        Whether a larger gain is better (False: smaller, e.g. a distance to a target).

    Returns
    -------
    (k,) ndarray of int
        Indices into ``cost``, sorted by increasing cost (and, among equal costs, by
        decreasing gain); along them the gain increases strictly, except between equal points.

    Raises
    ------
    InputError
        ``cost`` and ``gain`` are not one-dimensional of the same length.
    """
    cost = np.asarray(cost, dtype=float)
    gain = np.asarray(gain, dtype=float)
    if cost.ndim != 1 or cost.shape != gain.shape:
        raise InputError(f"cost and gain must be 1-D of one length; got shapes {cost.shape} and {gain.shape}")
    if not maximize:
        gain = -gain
    ok = np.flatnonzero(np.isfinite(cost) & np.isfinite(gain))
    order = ok[np.lexsort((-gain[ok], cost[ok]))]  # cost ascending, then gain descending
    front, best, best_cost = [], -math.inf, math.nan
    for k in order:
        if gain[k] > best:  # more than every cheaper point (and every equally cheap one before it)
            front.append(k)
            best, best_cost = gain[k], cost[k]
        elif gain[k] == best and cost[k] == best_cost:  # equal to the front point before it
            front.append(k)
    return np.asarray(front, dtype=int)


def _value_text(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def pareto(manifest: dict, rows: list[dict]):
    """Draw the objective's measure of a sweep's points against their positive work per cycle.

    Solved points (hollow: converged but not verified) are marked by their measured family as
    in :func:`snakeplan.plot.sweep`; failed and pending points are left out (counted in the
    title). The non-dominated points (:func:`pareto_front`, least work for the most motion;
    for a distance to a target, the least distance) are joined by a line. For a one-axis
    sweep each point is labelled with its value of the varied key.

    Parameters
    ----------
    manifest : dict
        The sweep's manifest: ``axes``, ``motion`` (the label of the table's motion column)
        and ``problem`` (its ``name``).
    rows : list of dict
        The sweep table (``point``, ``status``, ``family``, ``motion``, ``work_per_cycle`` and
        the varied keys).

    Returns
    -------
    matplotlib.figure.Figure
        One axes: points with gid ``point:ID:FAMILY``, the front (gid ``front``) with the
        points in order of increasing work.

    Raises
    ------
    InputError
        Solved points are there but none has a work per cycle (a table written before the
        ``work_per_cycle`` column).
    """
    label = manifest.get("motion", "objective")
    name = manifest.get("problem", {}).get("name", "sweep")
    axes = manifest.get("axes", [])
    solved = [r for r in rows if r.get("status") in DRAWN and r.get("motion") is not None]
    drawn = [r for r in solved if r.get("work_per_cycle") is not None
             and math.isfinite(r["work_per_cycle"]) and math.isfinite(r["motion"])]
    if solved and not drawn:
        raise InputError("the sweep table has no work per cycle (column work_per_cycle) for its solved points; "
                         "it was written before the column existed: rerun the sweep into a new folder")
    fig = new_figure(7.0, 4.6)
    ax = fig.add_subplot()
    work = np.array([r["work_per_cycle"] for r in drawn], dtype=float)
    motion = np.array([r["motion"] for r in drawn], dtype=float)
    front = pareto_front(work, motion, maximize=not minimizes(manifest))
    if front.size:
        ax.plot(work[front], motion[front], "-", color="k", lw=1.2, zorder=2, gid="front",
                label="non-dominated front")
    seen = set()
    for w, d, r in zip(work, motion, drawn):
        fam = r.get("family") or "none"
        marker, colour = FAMILY_STYLE.get(fam, FAMILY_STYLE["none"])
        ax.plot([w], [d], marker, color=colour, ms=8, mfc=colour if r["status"] == "solved" else "none",
                label=fam if fam not in seen else None, zorder=3, gid=f"point:{r['point']}:{fam}")
        seen.add(fam)
        if len(axes) == 1 and axes[0]["key"] in r:
            key = axes[0]["key"]
            ax.annotate(f"{key.rsplit('.', 1)[-1]} {_value_text(r[key])}", (w, d), xytext=(5, -9),
                        textcoords="offset points", fontsize=7, color="0.3")
    if not drawn:
        ax.text(0.5, 0.5, "no solved point to draw", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel(WORK_LABEL)
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    if drawn:
        ax.legend(fontsize=8, loc="best")
    left_out = len(rows) - len(drawn)
    n_fail = sum(r.get("status") == "failed" for r in rows)
    varied = ", ".join(a["key"] for a in axes)
    out = [f"{n_fail} failed"] if n_fail else []
    out += [f"{left_out - n_fail} pending or without work"] if left_out > n_fail else []
    out = f" ({', '.join(out)}: left out)" if out else ""
    ax.set_title(f"{name}: {label} against work, over {varied}\n{len(drawn)} of {len(rows)} points drawn{out}; "
                 f"{front.size} on the front", fontsize=9)
    return fig
