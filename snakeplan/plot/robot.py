"""The robot drawn to scale from its model, its motion in the plane (paper Fig. 4), animations."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..files import atomic_path
from ._common import check_picture_path, new_figure

#: Drawn wheel length as a fraction of the robot's size (its largest point distance from the
#: body origin at the drawn configuration).
WHEEL_FRACTION = 0.22


def world_drawing(system, r, pose) -> dict:
    """Return the robot's drawing geometry in the world frame.

    The body-frame drawing of the robot at ``r`` (``PlanarRobot.drawing``), rotated by theta
    and moved to (x, y).

    Parameters
    ----------
    system : MixedSystem
        Must have a planar robot (the built-in systems and problem-file robots do).
    r : (m,) ndarray
        Base configuration (rad or m, as the robot's base variables are).
    pose : (3,) ndarray
        World pose (x, y, theta) of the body frame (m, m, rad).

    Returns
    -------
    dict
        ``wheel_contacts`` (nw, 2) m, ``wheel_headings`` (nw,) rad, ``body_positions``
        (nb, 2) m, ``body_masses`` (nb,) kg, ``links`` (nl, 2, 2) m, ``origin`` (2,) m.

    Raises
    ------
    InputError
        The system has no planar robot, or ``r`` has not m values.
    """
    if system.robot is None:
        raise InputError(f"{system.name} has no planar robot to draw")
    d = system.robot.drawing(np.asarray(r, dtype=float))
    x, y, th = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    Rot = np.array([[c, -s], [s, c]])
    o = np.array([x, y])

    def place(p):
        return p @ Rot.T + o

    return {
        "wheel_contacts": place(d["wheel_contacts"][0]),
        "wheel_headings": d["wheel_headings"][0] + th,
        "body_positions": place(d["body_positions"][0]),
        "body_masses": d["body_masses"],
        "links": place(d["links"][0]),
        "origin": o,
    }


def robot_size(system, r) -> float:
    """Return the largest distance of a drawn point from the body origin at ``r`` (m).

    The drawn points are the wheels' contact points, the bodies and the links' ends. The size
    scales the drawn wheels, the goal arrow of a plan picture and the margins of an animation.

    Parameters
    ----------
    system : MixedSystem
        Must have a planar robot.
    r : (m,) ndarray
        Base configuration (rad or m, as the robot's base variables are).

    Returns
    -------
    float
        The size (m); 1.0 when the drawing has no point.

    Raises
    ------
    InputError
        The system has no planar robot, or ``r`` has not m values.
    """
    d = world_drawing(system, r, (0.0, 0.0, 0.0))
    pts = np.concatenate([d["wheel_contacts"], d["body_positions"], d["links"].reshape(-1, 2)])
    return float(np.max(np.linalg.norm(pts, axis=1))) if pts.size else 1.0


def draw_robot(ax, system, r, pose, *, color="k", alpha=1.0, size=None, tag="robot") -> list:
    """Draw the robot into ``ax``: links (lines), bodies (dots sized by mass) and wheels.

    Wheels are short bars along their rolling direction, centred on the contact point,
    WHEEL_FRACTION of ``size`` long. Wheels carry the gid ``"{tag}:wheel:{j}"``, so their
    midpoints can be read back; links carry ``"{tag}:link:{j}"`` and bodies
    ``"{tag}:body:{j}"``. Returns the artists.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes to draw into (world coordinates, m).
    system : MixedSystem
        Must have a planar robot.
    r : (m,) ndarray
        Base configuration (rad or m, as the robot's base variables are).
    pose : (3,) ndarray
        World pose (x, y, theta) of the body frame (m, m, rad).
    color : matplotlib colour
        Colour of the links and bodies (the wheels are red).
    alpha : float
        Opacity, 0 to 1.
    size : float, optional
        The robot's size (m) that scales the wheels; default :func:`robot_size` at ``r``.
    tag : str
        Prefix of the artists' gids.

    Returns
    -------
    list of matplotlib.lines.Line2D
        The artists drawn: links, bodies, wheels.

    Raises
    ------
    InputError
        The system has no planar robot, or ``r`` has not m values.
    """
    d = world_drawing(system, r, pose)
    size = size or robot_size(system, r)
    half = 0.5 * WHEEL_FRACTION * size
    artists = []
    for j, (a, b) in enumerate(d["links"]):
        artists += ax.plot([a[0], b[0]], [a[1], b[1]], color=color, alpha=alpha, lw=2.5, solid_capstyle="round",
                           gid=f"{tag}:link:{j}")
    masses = d["body_masses"]
    if masses.size:
        ms = 4 + 8 * np.sqrt(masses / max(masses.max(), 1e-12))
        for j, (p, s) in enumerate(zip(d["body_positions"], ms)):
            artists += ax.plot(p[0], p[1], "o", color=color, alpha=alpha, ms=float(s), gid=f"{tag}:body:{j}")
    for j, (c, h) in enumerate(zip(d["wheel_contacts"], d["wheel_headings"])):
        u = half * np.array([math.cos(h), math.sin(h)])
        artists += ax.plot([c[0] - u[0], c[0] + u[0]], [c[1] - u[1], c[1] + u[1]], color="tab:red", alpha=alpha,
                           lw=5, solid_capstyle="butt", gid=f"{tag}:wheel:{j}")
    return artists


def motion(systems, motions, *, labels=None, ncols: int | None = None, snapshots: str = "cycles"):
    """Draw motions in the plane: the trace of the body origin and the robot at start and end.

    Each motion gets its own panel (paper Fig. 4), the robot drawn to scale: faint grey at
    the start, black at the end.

    Parameters
    ----------
    systems : MixedSystem or sequence of MixedSystem
        One system for all motions, or one per motion.
    motions : Motion or sequence of Motion
        The motions to draw, each with its world poses (m, m, rad).
    labels : sequence of str, optional
        Panel titles (default the gait names).
    ncols : int, optional
        Panels per row (default up to 3).
    snapshots : {"cycles", "ends"}
        Also draw the robot faintly at each cycle boundary, or only at start and end.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per motion, titled with its label and net displacement; equal aspect.

    Raises
    ------
    InputError
        The numbers of systems and motions differ, or a system has no planar robot.
    """
    motions = [motions] if not isinstance(motions, (list, tuple)) else list(motions)
    systems = list(systems) if isinstance(systems, (list, tuple)) else [systems] * len(motions)
    if len(systems) != len(motions):
        raise InputError(f"{len(systems)} systems for {len(motions)} motions")
    labels = list(labels) if labels is not None else [m.gait for m in motions]
    n = len(motions)
    ncols = ncols or min(3, n)
    nrows = math.ceil(n / ncols)
    fig = new_figure(4.6 * ncols, 4.2 * nrows)
    axes = np.atleast_1d(fig.subplots(nrows, ncols)).ravel()
    for ax, system, mo, label in zip(axes, systems, motions, labels):
        _motion_panel(ax, system, mo, label, snapshots)
    for ax in axes[n:]:
        ax.set_axis_off()
    return fig


def _motion_panel(ax, system, mo, label, snapshots):
    size = robot_size(system, mo.r[0])
    ax.plot(mo.pose[:, 0], mo.pose[:, 1], color="tab:green", lw=1.6, gid="trace", label="body origin")
    if snapshots == "cycles" and mo.cycles > 1:
        per = (mo.t.size - 1) // mo.cycles
        for c in range(1, mo.cycles):
            k = c * per
            draw_robot(ax, system, mo.r[k], mo.pose[k], color="0.6", alpha=0.35, size=size, tag=f"cycle{c}")
    draw_robot(ax, system, mo.r[0], mo.pose[0], color="0.45", alpha=0.55, size=size, tag="start")
    draw_robot(ax, system, mo.r[-1], mo.pose[-1], color="k", size=size, tag="end")
    d = mo.displacement
    ax.set_title(f"{label} ({mo.family}, {mo.cycles} cycle{'s' if mo.cycles != 1 else ''})\n"
                 f"x = {d.x:+.3f} m, y = {d.y:+.3f} m, theta = {d.theta:+.3f} rad", fontsize=8.5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)


def animate(system, mo, path, *, frames: int = 60, fps: int = 20, dpi: int = 80, force: bool = False,
            inputs=()) -> str:
    """Write an animated GIF of a motion (pillow writer).

    The robot at ``frames`` evenly spaced times and the trace so far. Written atomically
    (``force``, ``inputs``: see :func:`snakeplan.files.check_output`); returns the path.

    Parameters
    ----------
    system : MixedSystem
        The motion's system; must have a planar robot.
    mo : Motion
        The motion to animate.
    path : str or os.PathLike
        The GIF file to write.
    frames : int
        Number of frames, 1 to ``bounds.MAX_FRAMES``.
    fps : int
        Frames per second.
    dpi : int
        Resolution (dots per inch).
    force : bool
        Replace a link or a file of another kind, write into a device (see
        :func:`snakeplan.files.check_output`).
    inputs : iterable of paths
        The command's input files, which are never written.

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    InputError
        ``frames`` out of its bounds, a path that is not a GIF or whose folder does not
        exist, a target :func:`snakeplan.files.check_output` refuses, or a system without
        a planar robot.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter

    from ..bounds import MAX_FRAMES, check_count

    check_count(frames, MAX_FRAMES, "--frames", "animation", low=1)
    check_picture_path(path, animation=True)
    fig = new_figure(5.5, 5.0)
    ax = fig.subplots()
    size = robot_size(system, mo.r[0])
    pad = 1.3 * size
    ax.set_xlim(mo.pose[:, 0].min() - pad, mo.pose[:, 0].max() + pad)
    ax.set_ylim(mo.pose[:, 1].min() - pad, mo.pose[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    idx = np.linspace(0, mo.t.size - 1, frames).round().astype(int)
    trace, = ax.plot([], [], color="tab:green", lw=1.5)
    drawn: list = []
    title = ax.set_title("")

    def frame(i):
        for a in drawn:
            a.remove()
        drawn.clear()
        k = idx[i]
        trace.set_data(mo.pose[:k + 1, 0], mo.pose[:k + 1, 1])
        drawn.extend(draw_robot(ax, system, mo.r[k], mo.pose[k], size=size))
        title.set_text(f"{mo.gait}: t = {mo.t[k]:.2f} s")
        return [trace, title, *drawn]

    anim = FuncAnimation(fig, frame, frames=frames, blit=False)
    with atomic_path(path, ".gif", force=force, inputs=inputs) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
    return str(path)
