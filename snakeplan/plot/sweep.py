"""The picture of a sweep: the objective's measure over the grid, family and failures marked.

The objective's measure over the grid, the measured family as colour and marker, failed
points marked (a line for one axis, a heat map for two); or, for a sweep over the work
budget, the Pareto picture of :mod:`snakeplan.plot.pareto`.
"""

from __future__ import annotations

import math
from itertools import product

import numpy as np

from ..errors import InputError
from ._common import new_figure

#: Marker and colour of each measured family (and of points without one).
FAMILY_STYLE = {
    "kinematic": ("o", "tab:blue"),
    "dynamic": ("s", "tab:orange"),
    "kinodynamic": ("^", "tab:green"),
    "none": ("D", "tab:gray"),
}
#: Failed points: a red cross (on the line's baseline, or over the heat map cell).
FAILED_STYLE = ("x", "crimson")
#: At most this many panels for sweeps of more than two axes (one per combination of the rest).
MAX_PANELS = 16


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _positions(values):
    """Return the plot positions and tick labels of an axis: the values if numeric, else 0, 1, 2..."""
    if _numeric(values):
        return np.asarray(values, dtype=float), None
    return np.arange(len(values), dtype=float), [str(v) for v in values]


def _style(row):
    return FAMILY_STYLE.get(row.get("family") or "none", FAMILY_STYLE["none"])


def _line(ax, axis, rows, label):
    x, ticks = _positions(axis["values"])
    y = np.array([r["motion"] if r["status"] in ("solved", "unverified") and r["motion"] is not None else np.nan
                  for r in rows])
    ax.plot(x, y, "-", color="0.6", lw=1.0, zorder=1)
    seen = set()
    for xi, yi, r in zip(x, y, rows):
        if r["status"] in ("solved", "unverified") and np.isfinite(yi):
            marker, colour = _style(r)
            fam = r.get("family") or "none"
            ax.plot([xi], [yi], marker, color=colour, ms=8, mfc=colour if r["status"] == "solved" else "none",
                    label=fam if fam not in seen else None, zorder=3, gid=f"point:{r['point']}:{fam}")
            seen.add(fam)
    finite = y[np.isfinite(y)]
    base = float(np.min(finite)) if finite.size else 0.0
    failed = [(xi, r) for xi, r in zip(x, rows) if r["status"] == "failed"]
    if failed:
        ax.plot([f[0] for f in failed], [base] * len(failed), FAILED_STYLE[0], color=FAILED_STYLE[1], ms=10, mew=2.5,
                label="failed", zorder=4, gid="failed")
    pending = [xi for xi, r in zip(x, rows) if r["status"] == "pending"]
    if pending:
        ax.plot(pending, [base] * len(pending), "|", color="0.3", ms=12, label="not solved yet", gid="pending")
    ax.set_xlabel(axis["key"])
    ax.set_ylabel(label)
    if ticks:
        ax.set_xticks(x, ticks)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def _heat(fig, ax, ax0, ax1, rows, label):
    """Draw a heat map of the motion over axes (ax0 along x, ax1 along y); rows in C order over (ax0, ax1)."""
    x, xt = _positions(ax0["values"])
    y, yt = _positions(ax1["values"])
    n0, n1 = len(x), len(y)
    Z = np.full((n1, n0), np.nan)
    for k, r in enumerate(rows):
        i, j = divmod(k, n1)
        if r["status"] in ("solved", "unverified") and r["motion"] is not None:
            Z[j, i] = r["motion"]
    X, Y = np.meshgrid(np.arange(n0), np.arange(n1))
    mesh = ax.pcolormesh(X, Y, np.ma.masked_invalid(Z), shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=label)
    seen = set()
    for k, r in enumerate(rows):
        i, j = divmod(k, n1)
        if r["status"] == "failed":
            ax.plot([i], [j], FAILED_STYLE[0], color=FAILED_STYLE[1], ms=11, mew=2.5,
                    label="failed" if "failed" not in seen else None, gid="failed")
            seen.add("failed")
        elif r["status"] in ("solved", "unverified"):
            marker, colour = _style(r)
            fam = r.get("family") or "none"
            ax.plot([i], [j], marker, color="white", mec=colour, mew=2, ms=7,
                    label=fam if fam not in seen else None, gid=f"point:{r['point']}:{fam}")
            seen.add(fam)
    ax.set_xticks(np.arange(n0), xt or [f"{v:g}" for v in x])
    ax.set_yticks(np.arange(n1), yt or [f"{v:g}" for v in y])
    ax.set_xlabel(ax0["key"])
    ax.set_ylabel(ax1["key"])
    if seen:
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=4, frameon=False)


def sweep(manifest: dict, rows: list[dict], *, pareto: bool | None = None):
    """Draw a sweep (``manifest, rows = snakeplan.sweep.load_sweep(folder)``).

    One axis: the objective's measure against the value, each point marked by its measured
    family (hollow: converged but not verified), failed points as red crosses on the baseline.
    Two axes: a heat map over the grid with family markers and red crosses. More axes: one
    heat map of the first two per combination of the others (at most MAX_PANELS). The Pareto
    picture instead (:func:`snakeplan.plot.pareto.pareto`: the objective's measure against the
    positive work per cycle, the non-dominated front joined) for a sweep over the work budget
    ``limits.work`` alone, or for any sweep with ``pareto=True``.

    Parameters
    ----------
    manifest : dict
        The sweep's manifest: ``axes`` (a list of {``key``, ``values``}), ``motion`` (what the
        table's motion column measures, the axis label) and ``problem`` (its ``name``).
    rows : list of dict
        The sweep table, one row per grid point in C order over the axes (the first axis
        varies slowest), with ``point``, ``status`` (solved, unverified, failed, pending),
        ``family``, ``motion`` (m or rad) and, for the Pareto picture, ``work_per_cycle`` (J).
    pareto : bool, optional
        Draw the Pareto picture (True) or the picture over the grid (False); default: the
        Pareto picture exactly when the only varied key is ``limits.work``.

    Returns
    -------
    matplotlib.figure.Figure
        One axes for one sweep axis (or the Pareto picture), else one heat map per
        combination of the axes after the first two; points carry the gid
        ``point:ID:FAMILY``, failed points ``failed``.

    Raises
    ------
    InputError
        The table's rows do not match the grid, more than MAX_PANELS panels are needed, or
        (Pareto picture) no solved point has a work per cycle.
    """
    from . import pareto as pictures  # (pareto draws with this module's family styles)

    axes = manifest["axes"]
    label = manifest.get("motion", "objective")
    name = manifest.get("problem", {}).get("name", "sweep")
    shape = [len(a["values"]) for a in axes]
    if len(rows) != int(np.prod(shape)):
        raise InputError(f"the sweep table has {len(rows)} rows for a grid of {int(np.prod(shape))} points")
    if pictures.wants_pareto(manifest) if pareto is None else pareto:
        return pictures.pareto(manifest, rows)
    n_fail = sum(r["status"] == "failed" for r in rows)
    title = f"{name}: {len(rows)} points, {n_fail} failed"
    if len(axes) == 1:
        fig = new_figure(7.0, 4.2)
        ax = fig.add_subplot()
        _line(ax, axes[0], rows, label)
        ax.set_title(title, fontsize=10)
        return fig
    rest = [range(n) for n in shape[2:]]
    combos = list(product(*rest))
    if len(combos) > MAX_PANELS:
        raise InputError(f"a sweep over {len(axes)} axes needs {len(combos)} panels; at most {MAX_PANELS} are drawn")
    cols = min(len(combos), 4)
    nrows = math.ceil(len(combos) / cols)
    fig = new_figure(5.6 * cols, 4.2 * nrows)
    block = shape[0] * shape[1]
    stride = int(np.prod(shape[2:])) if shape[2:] else 1
    for p, combo in enumerate(combos):
        ax = fig.add_subplot(nrows, cols, p + 1)
        off = int(np.ravel_multi_index(combo, shape[2:])) if shape[2:] else 0
        sub = [rows[k * stride + off] for k in range(block)]  # C order: the first two axes vary slowest
        _heat(fig, ax, axes[0], axes[1], sub, label)
        extra = ", ".join(f"{a['key']} = {a['values'][i]}" for a, i in zip(axes[2:], combo))
        ax.set_title(title + (f"\n{extra}" if extra else ""), fontsize=9)
    return fig
