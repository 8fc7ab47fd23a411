"""One gait in detail: its curve over a height function and its time histories.

The curve over the height function of its main direction (for two base variables; else a
note that says why there is none) and the time histories of r, rho, xi, the accumulated
phases I_GEO / I_DYN, the joint torques tau_i and the mechanical power with the positive
work per cycle.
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

#: The time-history panels, top to bottom, by their axes' gid: the joints' side (angles,
#: torques, power), then the fiber's (momentum, body velocity, phases).
HISTORIES = ("r", "tau", "power", "rho", "xi", "phases")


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


def work_per_cycle(mo) -> tuple[float, np.ndarray]:
    """Return the positive mechanical work per cycle of a motion, total and per joint.

    Parameters
    ----------
    mo : Motion
        The motion (its ``positive_work`` over all its ``cycles``).

    Returns
    -------
    total : float
        J per cycle: the motion's ``work`` over its cycles.
    per_joint : (m,) ndarray
        J per cycle, joint by joint (the integral of max(tau_i rdot_i, 0) over the cycles).
    """
    per_joint = np.asarray(mo.positive_work, dtype=float) / max(mo.cycles, 1)
    return float(np.sum(per_joint)), per_joint


def gait(system, mo, *, direction: str | None = None, grid: int = 81, label: str | None = None):
    """Draw the gait of a motion over one height function, with its time histories.

    The curve panel shows one period of the base curve over F^i of ``direction``, in a box
    around the curve, with I_GEO^i and I_DYN^i in its title; the height functions are those
    of a two-dimensional base, so for a system with m != 2 base variables the panel is a note
    saying so (with the net phases of the main direction). The time histories are r (rad),
    the joint torques tau_i (N m, one line per base variable), the power (W: the total
    sum_i tau_i rdot_i and each joint's tau_i rdot_i, with the positive work per cycle (J) in
    its title), rho, xi (m/s, m/s, rad/s) and the accumulated phases (m, m, rad).

    Parameters
    ----------
    system : MixedSystem
        The system the motion ran on.
    mo : Motion
        E.g. ``evaluate(system, gait)`` or ``Solution.motion``.
    direction : {"x", "y", "theta"}, optional
        Whose height function is drawn under the curve; default :func:`main_direction`.
    grid : int
        Points per base axis of the height function (two-dimensional bases).
    label : str, optional
        Name of the gait in the figure's title; default the motion's gait name.

    Returns
    -------
    matplotlib.figure.Figure
        Axes ``curve`` (the gait over F^i, or for m != 2 the note) and the time histories
        :data:`HISTORIES` (``r``; ``tau``: lines with gid ``tau:NAME``; ``power``: the
        total, gid ``power``, and each joint's, gid ``power:NAME``; ``rho``; ``xi``;
        ``phases``: solid I_GEO, dashed I_DYN), all against time.

    Raises
    ------
    InputError
        ``direction`` is not one of x, y, theta, or (two-dimensional bases) ``grid`` is out
        of its bounds.
    """
    if direction is not None and direction not in DIRECTIONS:
        raise InputError(f"unknown direction {direction!r}; choose one of {', '.join(DIRECTIONS)}")
    i = DIRECTIONS.index(direction) if direction else main_direction(mo)
    planar = system.m == 2
    fig = new_figure(14, 11)
    gs = fig.add_gridspec(len(HISTORIES), 2, width_ratios=[1.1, 1.4] if planar else [0.55, 1.6])
    axes = {gid: fig.add_subplot(gs[k, 1]) for k, gid in enumerate(HISTORIES)}
    ax_c = fig.add_subplot(gs[:, 0])
    ax_c.set_gid("curve")
    if planar:
        _curve_panel(fig, ax_c, system, mo, i, grid)
    else:
        _no_curve_panel(ax_c, system, mo, i)
    bottom = axes[HISTORIES[-1]]
    for gid, ax in axes.items():
        ax.set_gid(gid)
        ax.grid(alpha=0.3)
        if ax is not bottom:
            ax.sharex(bottom)
            ax.tick_params(labelbottom=False)
    _kinematics_panels(axes, system, mo)
    _torque_panel(axes["tau"], system, mo)
    _power_panel(axes["power"], system, mo)
    bottom.set_xlabel("t (s)")
    d = mo.displacement
    fig.suptitle(f"{label or mo.gait} on {system.name} ({mo.model} model): {mo.family}; per {mo.cycles} cycle(s) "
                 f"x = {d.x:+.4f} m, y = {d.y:+.4f} m, theta = {d.theta:+.4f} rad", fontsize=10)
    return fig


def _kinematics_panels(axes, system, mo):
    """Draw r, rho, xi and the accumulated phases against time."""
    t = mo.t
    ax_r, ax_rho, ax_xi, ax_ph = (axes[k] for k in ("r", "rho", "xi", "phases"))
    for j in range(system.m):
        ax_r.plot(t, mo.r[:, j], label=system.base_names[j])
    ax_r.set_ylabel("r (rad)")
    ax_r.legend(fontsize=7, loc="upper right", ncol=min(system.m, 4))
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
    ax_ph.legend(fontsize=7, loc="upper left", ncol=3)


def _no_torques(ax, what):
    ax.text(0.5, 0.5, f"no {what}: the motion carries no joint torques", ha="center", va="center",
            transform=ax.transAxes)


def _torque_panel(ax, system, mo):
    """Draw the torque of each base joint (N m) against time, one line per base variable."""
    ax.set_ylabel("tau (N m)")
    if mo.tau is None:
        _no_torques(ax, "torques")
        return
    for j, name in enumerate(system.base_names):
        ax.plot(mo.t, mo.tau[:, j], label=name, gid=f"tau:{name}")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.legend(fontsize=7, loc="upper right", ncol=min(system.m, 4))
    ax.set_title(f"joint torques; max |tau| = {np.max(np.abs(mo.tau)):.4g} N m", fontsize=8, loc="left")


def _power_panel(ax, system, mo):
    """Draw the total power sum tau_i rdot_i and each joint's tau_i rdot_i (W); W+ per cycle in the title."""
    ax.set_ylabel("power (W)")
    if mo.tau is None:
        _no_torques(ax, "power")
        return
    total, per_joint = work_per_cycle(mo)
    for j, name in enumerate(system.base_names):
        ax.plot(mo.t, mo.tau[:, j] * mo.rdot[:, j], lw=0.8, ls=":", label=f"tau rdot {name}", gid=f"power:{name}")
    ax.plot(mo.t, mo.power, color="k", lw=1.4, label="total sum tau_i rdot_i", gid="power")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.legend(fontsize=7, loc="upper right", ncol=system.m + 1)
    joints = ", ".join(f"{n} {w:.4g}" for n, w in zip(system.base_names, per_joint))
    mean = f" (mean of {mo.cycles})" if mo.cycles > 1 else ""
    ax.set_title(f"positive work per cycle{mean}: {total:.4g} J ({joints}); "
                 "W+ = sum_i integral of max(tau_i rdot_i, 0) dt", fontsize=8, loc="left")


def _no_curve_panel(ax, system, mo, i):
    """Say why there is no height-function picture (m != 2), with the main direction's phases."""
    ax.set_axis_off()
    names = ", ".join(system.base_names)
    ax.set_title(f"no height-function picture ({system.m} base variables)", fontsize=9)
    ax.text(0.5, 0.55,
            f"The height-function picture is for two base variables:\n"
            f"F{i + 1} ({DIRECTIONS[i]}) is a function over a plane of (r1, r2).\n"
            f"{system.name} has m = {system.m} ({names}).\n\n"
            f"I_GEO{i + 1} = {mo.I_geo[i]:+.4f}, I_DYN{i + 1} = {mo.I_dyn[i]:+.4f} ({DIRECTION_UNITS[i]})",
            ha="center", va="center", fontsize=9, transform=ax.transAxes, wrap=True, gid="note")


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
