"""A motion plan in the plane: path, robot at the phase boundaries, obstacles and goal.

The path of the body origin, the robot at the start, at every phase boundary and at the
goal, the obstacles and the goal pose.
"""

from __future__ import annotations

import math

import numpy as np

from .. import lie
from ._common import new_figure
from .robot import draw_robot, robot_size

#: Colours of consecutive phases.
PHASE_COLOURS = ("tab:green", "tab:blue", "tab:purple", "tab:orange", "tab:brown")


def plan(system, data: dict):
    """Draw a plan file's contents.

    The contents are those of ``planning.plan_to_dict``: samples from g(0) = identity, the
    ``plan`` table with start, goal, phases and obstacles. The samples are moved to the world
    by the start pose; the robot at a phase boundary is drawn at the sample nearest in time,
    the last one in black; the goal is a star with an arrow along its heading, and the title
    gives the final pose error (:func:`snakeplan.lie.pose_error`).

    Parameters
    ----------
    system : MixedSystem
        The plan's system (a planar robot, for the drawing).
    data : dict
        The plan file's data: ``samples`` (``t`` (s), ``x``, ``y`` (m), ``theta`` (rad) and
        one column per base variable (rad)), ``plan`` (``start`` and ``goal`` poses (m, m,
        rad), ``phases`` with ``t_start``, ``t_end`` (s), ``cycles``, ``family``, and the
        optional ``obstacles`` in their data form) and ``problem`` (its ``name``). The plan
        has at least one phase.

    Returns
    -------
    matplotlib.figure.Figure
        One axes: the trace per phase (gid ``phase-k``), the robot at each phase boundary
        (tags ``boundary-k``), obstacles (gid ``obstacle``), the goal (gid ``goal``).

    Raises
    ------
    InputError
        The system has no planar robot to draw.
    """
    pl = data["plan"]
    smp = data["samples"]
    start = np.asarray(pl["start"], dtype=float)
    t = np.asarray(smp["t"], dtype=float)
    rel = np.column_stack([smp["x"], smp["y"], smp["theta"]])
    world = np.array([lie.compose(start, g) for g in rel])
    R = np.column_stack([smp[n] for n in system.base_names])
    fig = new_figure(7.5, 6.5)
    ax = fig.subplots()
    size = robot_size(system, R[0])
    bounds = [ph["t_start"] for ph in pl["phases"]] + [pl["phases"][-1]["t_end"]]
    for k, ph in enumerate(pl["phases"]):
        sel = (t >= ph["t_start"] - 1e-12) & (t <= ph["t_end"] + 1e-12)
        ax.plot(world[sel, 0], world[sel, 1], color=PHASE_COLOURS[k % len(PHASE_COLOURS)], lw=1.6, gid=f"phase-{k + 1}",
                label=f"phase {k + 1}: {ph['cycles']} x {ph['family']}")
    for k, tb in enumerate(bounds):
        i = int(np.argmin(np.abs(t - tb)))
        last = k == len(bounds) - 1
        draw_robot(ax, system, R[i], world[i], color="k" if last else "0.45", alpha=1.0 if last else 0.6,
                   size=size, tag=f"boundary-{k}")
    for ob in pl.get("obstacles", []):
        ax.add_patch(obstacle_patch(ob))
    goal = np.asarray(pl["goal"], dtype=float)
    L = 0.6 * size
    ax.annotate("", xy=(goal[0] + L * math.cos(goal[2]), goal[1] + L * math.sin(goal[2])), xytext=goal[:2],
                arrowprops={"arrowstyle": "->", "color": "crimson", "lw": 2})
    ax.plot(goal[0], goal[1], "*", color="crimson", ms=14, gid="goal", label="goal")
    end = world[-1]
    err = lie.pose_error(end, goal)
    ax.set_title(f"{data['problem'].get('name', 'plan')}: {len(pl['phases'])} phase(s), "
                 f"{sum(p['cycles'] for p in pl['phases'])} cycles, {t[-1]:.1f} s; final pose error {err:.1e}",
                 fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return fig


def obstacle_patch(ob):
    """Return a patch (gid ``obstacle``) of an obstacle's data form.

    The data form is [x, y, radius], {disc = ...}, {box = [x_min, y_min, x_max, y_max]} or
    {polygon = [[x, y], ...]} (m), as in :mod:`snakeplan.obstacles`; it is not validated here.

    Parameters
    ----------
    ob : list or dict
        The obstacle's data form.

    Returns
    -------
    matplotlib.patches.Patch
        A grey, half-transparent Circle (disc) or Polygon (box, polygon).
    """
    from matplotlib.patches import Circle, Polygon

    style = {"color": "0.5", "alpha": 0.5, "gid": "obstacle"}
    if isinstance(ob, dict):
        (kind, v), = ob.items()
        if kind == "box":
            x0, y0, x1, y1 = v
            return Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], closed=True, **style)
        if kind == "polygon":
            return Polygon([tuple(q) for q in v], closed=True, **style)
        ob = v
    return Circle((ob[0], ob[1]), ob[2], **style)
