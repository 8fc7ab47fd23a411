"""A collision-free corridor around the obstacles: OMPL's geometric planner in the plane.

When the straight line from the start to the goal passes an obstacle closer than the plan's
clearance, the planner (:mod:`snakeplan.planning`, strategy ``corridor``) asks for a
corridor: a polyline of waypoints from the start to the goal whose every point keeps a
width from every obstacle. Each segment becomes a leg of the plan, solved as
a phase with the obstacles kept out at its collocation points; the joint refinement then
polishes all phases together.

The corridor is the set of points at least a width from every obstacle, the width chosen
by the planner (the robot's reach with a margin where the space allows, down to the
clearance of the body origin): the phases' NLP rows keep the wheels and links out wherever
the corridor is narrower than the robot.

OMPL (its PyPI package ``ompl``, the ``search`` extra) runs RRT-Connect in a box around the
start, the goal and the obstacles, with its random generator seeded (the same problem gives
the same corridor), then shortcuts the path (``simplifySolution``, then ``simplifyMax``).
Every segment of the result is checked again with exact geometry (OMPL checks states along
a motion at a fixed resolution, which could step over an obstacle's corner).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SnakeplanError

#: Extra width (m) beyond the robot's reach and the clearance: a gait's path wanders off
#: the chord between its cycle ends.
CORRIDOR_MARGIN = 0.1
#: Seconds OMPL may search for one corridor; attempts (each with its own seed).
SEARCH_SECONDS = 1.0
ATTEMPTS = 2
#: Joint-box samples per joint for the robot's reach.
REACH_SAMPLES = 9


def segment_clearance(obstacle, a, b) -> float:
    """Return the exact distance (m) from the segment [a, b] to the obstacle; <= 0 if they meet.

    Computed with shapely's exact geometry (a segment of one point is that point).

    Parameters
    ----------
    obstacle : snakeplan.obstacles.Disc or Polygon
        The obstacle.
    a, b : (2,) ndarray
        The segment's ends (x, y) (m).

    Returns
    -------
    float
        The distance (m): for a disc, from the segment to its centre less its radius; for a
        polygon, 0 when they meet.
    """
    import shapely

    from ..obstacles import Disc

    line = shapely.LineString([tuple(a), tuple(b)]) if np.any(a != b) else shapely.Point(tuple(a))
    if isinstance(obstacle, Disc):
        return float(shapely.distance(line, shapely.Point(obstacle.x, obstacle.y))) - obstacle.radius
    return float(shapely.distance(line, shapely.Polygon(obstacle.vertices)))


def reach(system, limits, keep_out: str) -> float:
    """Return the robot's reach (m): how far its wheels or links get from the body origin.

    0 for ``origin`` (or a system without a robot drawing); else the largest distance from
    the body origin of a wheel contact (``wheels``) or of a wheel contact or link end
    (``body``) over a grid of the joint box (REACH_SAMPLES values per joint).

    Parameters
    ----------
    system : MixedSystem
        The system (its ``robot`` drawing, None for none).
    limits : Limits
        The limits whose joint box (``alpha``) is sampled.
    keep_out : str
        ``origin``, ``wheels`` or ``body`` (:data:`snakeplan.planning.KEEP_OUT`).

    Returns
    -------
    float
        The reach (m), >= 0.
    """
    if keep_out == "origin" or system.robot is None:
        return 0.0
    lo, hi = limits.bounds("alpha", system.m)
    axes = [np.linspace(a, b, REACH_SAMPLES) for a, b in zip(lo, hi)]
    R = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, system.m)
    d = system.robot.drawing(R)
    pts = [d["wheel_contacts"].reshape(len(R), -1, 2)]
    if keep_out == "body":
        pts.append(d["links"].reshape(len(R), -1, 2))
    P = np.concatenate(pts, axis=1)
    return float(np.max(np.linalg.norm(P, axis=2))) if P.size else 0.0


def blocked(start, goal, obstacles, width: float) -> list:
    """Return the obstacles (1-based indices) that the straight segment start -> goal passes closer than ``width``.

    Parameters
    ----------
    start, goal : (2,) or (3,) array_like
        The poses or points; only x, y (m) are used.
    obstacles : sequence of snakeplan.obstacles.Disc or Polygon
        The obstacles.
    width : float
        The distance (m) the segment must keep (:func:`segment_clearance`).

    Returns
    -------
    list of int
        The 1-based indices of the obstacles nearer the segment than ``width``, in order.
    """
    a, b = np.asarray(start[:2], dtype=float), np.asarray(goal[:2], dtype=float)
    return [k + 1 for k, ob in enumerate(obstacles) if segment_clearance(ob, a, b) < width]


def corridor(start, goal, obstacles, width: float, seed: int = 0):
    """Find waypoints from start to goal whose segments keep at least ``width`` from every obstacle.

    OMPL's RRT-Connect in a box around the start, the goal and the obstacles (padded by
    2 width plus the larger of 1 m and a quarter of the widest obstacle's extent), ATTEMPTS
    attempts of SEARCH_SECONDS each with the seeds ``seed`` + 1, ``seed`` + 2, ...; the path
    is shortcut, and every segment of it is checked again with exact geometry
    (:func:`segment_clearance`).

    Parameters
    ----------
    start, goal : (2,) or (3,) array_like
        The poses or points; only x, y (m) are used.
    obstacles : sequence of snakeplan.obstacles.Disc or Polygon
        The obstacles (at least one).
    width : float
        The distance (m) every point of the corridor keeps from every obstacle.
    seed : int
        The seed of OMPL's random generator (the same problem gives the same corridor).

    Returns
    -------
    (K + 1, 2) ndarray or None
        The waypoints (x, y) (m), the first the start's and the last the goal's; None if the
        start or the goal is nearer an obstacle than ``width`` or OMPL found none in its
        time.

    Raises
    ------
    SnakeplanError
        OMPL is not installed (the one-line hint names the extra).
    """
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        raise SnakeplanError("planning around an obstacle on the straight line needs OMPL: "
                             "pip install 'snakeplan[search]'") from None
    a, b = np.asarray(start[:2], dtype=float), np.asarray(goal[:2], dtype=float)
    ext = np.array([ob_.extent() for ob_ in obstacles] + [(*a, *a), (*b, *b)])
    pad = 2.0 * width + max(1.0, 0.25 * float(np.max(ext[:, 2:] - ext[:, :2])))
    lo, hi = ext[:, :2].min(axis=0) - pad, ext[:, 2:].max(axis=0) + pad

    def clear(x, y):
        p = np.array([[x, y]])
        return all(float(o.distance(p)[0]) >= width for o in obstacles)

    if not (clear(*a) and clear(*b)):  # the start or the goal is nearer an obstacle than that
        return None
    ou.setLogLevel(ou.LOG_NONE)
    for attempt in range(ATTEMPTS):
        ou.RNG.setSeed(int(seed) + attempt + 1)
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        for i in range(2):
            bounds.setLow(i, float(lo[i]))
            bounds.setHigh(i, float(hi[i]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(lambda s: clear(s[0], s[1]))
        # states checked along a motion every ~width / 4 (a fraction of the box's extent)
        si.setStateValidityCheckingResolution(max(1e-4, min(0.05, 0.25 * max(width, 0.02)
                                                            / float(np.max(hi - lo)))))
        si.setup()
        s0, s1 = si.allocState(), si.allocState()
        s0[0], s0[1], s1[0], s1[1] = float(a[0]), float(a[1]), float(b[0]), float(b[1])
        ss = og.SimpleSetup(si)
        ss.setStartAndGoalStates(s0, s1)
        ss.setPlanner(og.RRTConnect(si))
        if not ss.solve(SEARCH_SECONDS) or not ss.haveExactSolutionPath():
            continue
        ss.simplifySolution()
        path = ss.getSolutionPath()
        og.PathSimplifier(si).simplifyMax(path)  # shortcut to near the shortest (measured: 1.31 -> 1.26 m)
        W = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
        W[0], W[-1] = a, b
        if all(min(segment_clearance(o, W[i], W[i + 1]) for o in obstacles) >= width
               for i in range(len(W) - 1)):
            return W
    return None


def waypoint_poses(W, start_heading: float, goal_heading: float) -> np.ndarray:
    """Return poses at the waypoints, the heading turned in proportion to the length travelled.

    The heading turns from the start's to the goal's (the shorter way round) in proportion
    to the length travelled, so each leg turns a little and its path stays near its chord;
    it ends at the goal's heading modulo 2 pi.

    Parameters
    ----------
    W : (K + 1, 2) ndarray
        The waypoints (x, y) (m).
    start_heading, goal_heading : float
        The headings (rad) at the first and the last waypoint.

    Returns
    -------
    (K + 1, 3) ndarray
        The poses (x, y, theta) (m, m, rad) at the waypoints.
    """
    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)]) / max(float(np.sum(seg)), 1e-300)
    turn = math.remainder(goal_heading - start_heading, 2 * math.pi)
    th = start_heading + s * turn  # ends at the goal's heading modulo 2 pi
    return np.column_stack([W, th])
