"""One gait in detail: its curve over a height function and its time histories.

The curve over the height function of its main direction and the time histories of r, rho,
xi and the accumulated phases I_GEO / I_DYN.
"""

from __future__ import annotations

import numpy as np

from .. import analysis
from ..errors import InputError
from ._common import (
    DIRECTION_UNITS,
    DIRECTIONS,
    curve_over_base,
    new_figure,
    signed_mesh,
)


def main_direction(mo) -> int:
    """Return the index (0 x, 1 y, 2 theta) of the body direction with the largest net phase.

    The net phase of direction i is |I_GEO^i + I_DYN^i| (m or rad) at the motion's end.

    Parameters
    ----------
    mo : Motion
        The motion (its ``I_geo`` and ``I_dyn``, each (3,): m, m, rad).

    Returns
    -------
    int
        0, 1 or 2.
    """
    return int(np.argmax(np.abs(mo.I_geo + mo.I_dyn)))


def gait(system, mo, *, direction: str | None = None, grid: int = 81, label: str | None = None):
    """Draw the gait of a motion over one height function, with its time histories.

    The curve panel shows one period of the base curve over F^i of ``direction``, in a box
    around the curve, with I_GEO^i and I_DYN^i in its title; the time histories are r (rad),
    rho, xi (m/s, m/s, rad/s) and the accumulated phases (m, m, rad), against t (s).

    Parameters
    ----------
    system : MixedSystem
        The system the motion ran on.
    mo : Motion
        E.g. ``evaluate(system, gait)`` or ``Solution.motion``.
    direction : {"x", "y", "theta"}, optional
        Whose height function is drawn under the curve; default :func:`main_direction`.
    grid : int
        Points per base axis of the height function.
    label : str, optional
        Name of the gait in the figure's title; default the motion's gait name.

    Returns
    -------
    matplotlib.figure.Figure
        Axes ``curve`` (only for two-dimensional bases), ``r``, ``rho``, ``xi``, ``phases``
        (solid I_GEO, dashed I_DYN, per body direction), all against time.

    Raises
    ------
    InputError
        ``direction`` is not one of x, y, theta, or (two-dimensional bases) ``grid`` is out
        of its bounds.
    """
    if direction is not None and direction not in DIRECTIONS:
        raise InputError(f"unknown direction {direction!r}; choose one of {', '.join(DIRECTIONS)}")
    i = DIRECTIONS.index(direction) if direction else main_direction(mo)
    fig = new_figure(14, 7.5)
    planar = system.m == 2
    gs = fig.add_gridspec(4, 2 if planar else 1, width_ratios=[1.1, 1.4] if planar else None)
    col = 1 if planar else 0
    ax_r, ax_rho, ax_xi, ax_ph = (fig.add_subplot(gs[k, col]) for k in range(4))
    for ax in (ax_r, ax_rho, ax_xi):
        ax.sharex(ax_ph)
        ax.tick_params(labelbottom=False)
    if planar:
        ax_c = fig.add_subplot(gs[:, 0])
        ax_c.set_gid("curve")
        _curve_panel(fig, ax_c, system, mo, i, grid)
    t = mo.t
    for j in range(system.m):
        ax_r.plot(t, mo.r[:, j], label=system.base_names[j])
    ax_r.set_ylabel("r (rad)")
    ax_r.legend(fontsize=7, loc="upper right")
    if mo.rho.shape[1]:
        for j in range(mo.rho.shape[1]):
            ax_rho.plot(t, mo.rho[:, j], color="tab:purple")
        ax_rho.axhline(0.0, color="0.5", lw=0.6)
    else:
        ax_rho.text(0.5, 0.5, "no momentum variable (principally kinematic)", ha="center", va="center",
                    transform=ax_rho.transAxes)
    ax_rho.set_ylabel("rho")
    for j, name in enumerate(DIRECTIONS):
        ax_xi.plot(t, mo.xi[:, j], label=f"xi_{name} ({DIRECTION_UNITS[j]}/s)")
    ax_xi.set_ylabel("xi")
    ax_xi.legend(fontsize=7, loc="upper right", ncol=3)
    for j, name in enumerate(DIRECTIONS):
        line, = ax_ph.plot(t, mo.I_geo_t[:, j], label=f"I_GEO {name}")
        ax_ph.plot(t, mo.I_dyn_t[:, j], "--", color=line.get_color(), label=f"I_DYN {name}")
    ax_ph.set_ylabel("phases (m, rad)")
    ax_ph.set_xlabel("t (s)")
    ax_ph.legend(fontsize=7, loc="upper left", ncol=3)
    for ax, gid in ((ax_r, "r"), (ax_rho, "rho"), (ax_xi, "xi"), (ax_ph, "phases")):
        ax.set_gid(gid)
        ax.grid(alpha=0.3)
    d = mo.displacement
    fig.suptitle(f"{label or mo.gait} on {system.name} ({mo.model} model): {mo.family}; per {mo.cycles} cycle(s) "
                 f"x = {d.x:+.4f} m, y = {d.y:+.4f} m, theta = {d.theta:+.4f} rad", fontsize=10)
    return fig


def _curve_panel(fig, ax, system, mo, i, grid):
    per = (mo.t.size - 1) // max(mo.cycles, 1)
    c = mo.r[:per + 1]
    span = np.ptp(c, axis=0)
    pad = np.maximum(0.25 * span, 0.15)
    bounds = [(c[:, k].min() - pad[k], c[:, k].max() + pad[k]) for k in range(2)]
    R1, R2, pts = analysis.base_grid(system, grid, bounds)
    Z = analysis.height_functions(system, pts)[:, i].reshape(R1.shape)
    mesh = signed_mesh(ax, R1, R2, Z)
    fig.colorbar(mesh, ax=ax, shrink=0.8, location="bottom").set_label(f"F{i + 1} ({DIRECTIONS[i]})")
    curve_over_base(ax, system, c, bounds)
    ax.plot(*c[0], "o", color="k", ms=5)
    ax.set_title(f"gait over F{i + 1} ({DIRECTIONS[i]}); I_GEO{i + 1} = {mo.I_geo[i]:+.4f}, "
                 f"I_DYN{i + 1} = {mo.I_dyn[i]:+.4f}", fontsize=9)
