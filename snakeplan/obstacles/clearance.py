"""Exact clearance: signed distances from points, and a robot's footprint, to the obstacles.

:func:`signed_distance` gives the exact signed distances (negative inside) of points to every
obstacle, from each shape's ``distance``; :func:`footprint_clearance` the closest approach of a
robot at a sequence of poses to the obstacles -- its body origin and, by ``keep_out``, its
wheels' contact points and the links of its drawing, each link sampled every
:data:`LINK_SPACING` or closer and bounded below by the samples. The planner checks each
phase's motion against every obstacle with it (:mod:`snakeplan.planning.phases`).
"""

from __future__ import annotations

import math

import numpy as np

from .. import lie


def signed_distance(obstacles, points) -> np.ndarray:
    """Return the (n_obstacles, n) exact signed distances (m) from points (n, 2).

    Parameters
    ----------
    obstacles : sequence of Disc or Polygon
        The obstacles.
    points : (n, 2) or (2,) array_like
        Points (x, y) (m).

    Returns
    -------
    (n_obstacles, n) ndarray
        Signed distance of each point to each obstacle (m); negative inside.
    """
    return np.array([ob.distance(points) for ob in obstacles]).reshape(len(obstacles), -1)


#: Spacing (m) of the points a link is sampled at by :func:`footprint_clearance`.
LINK_SPACING = 0.005


def footprint_clearance(obstacles, poses, r=None, robot=None, keep_out: str = "origin") -> float:
    """Return the closest approach (m; negative: inside) of a robot to the obstacles.

    The robot is at world poses ``poses`` (n, 3) with base configurations ``r`` (n, m): the
    approach of its body origin, and by ``keep_out`` of its wheels' contact points
    (``wheels``) and links (``body``) of ``robot``'s drawing. Points are exact; a link is
    sampled every LINK_SPACING or closer and the distance, 1-Lipschitz along it, bounded
    below by the samples' least minus half the spacing.

    Parameters
    ----------
    obstacles : sequence of Disc or Polygon
        The obstacles.
    poses : (n, 3) array_like
        World poses (x, y, theta) of the body frame (m, m, rad).
    r : (n, m) array_like, optional
        Base configurations at the poses (rad or m, as the robot's base variables are);
        needed unless ``keep_out`` is ``"origin"``.
    robot : PlanarRobot, optional
        The robot whose drawing gives the wheels and links; without it only the body origin
        is checked.
    keep_out : {"origin", "wheels", "body"}
        What is kept out: the body origin; and the wheels' contact points; and the links too.

    Returns
    -------
    float
        The closest approach (m); ``math.inf`` without obstacles or poses.
    """
    P = np.asarray(poses, dtype=float).reshape(-1, 3)
    if not obstacles or not len(P):
        return math.inf

    def world(B):  # body-frame points (n, k, 2) -> world points (n * k, 2)
        x, y, _ = lie.compose(P.T[:, :, None], (B[..., 0], B[..., 1], np.zeros(B.shape[:-1])))
        return np.column_stack([x.ravel(), y.ravel()])

    groups = [(P[:, :2], 0.0)]
    if keep_out != "origin" and robot is not None:
        d = robot.drawing(np.asarray(r, dtype=float).reshape(len(P), -1))
        groups.append((world(d["wheel_contacts"]), 0.0))
        if keep_out == "body" and d["links"].size:
            L = d["links"]  # (n, nl, 2, 2)
            length = float(np.max(np.linalg.norm(L[:, :, 1] - L[:, :, 0], axis=-1)))
            k = max(2, math.ceil(length / LINK_SPACING) + 1)
            u = np.linspace(0.0, 1.0, k)[None, None, :, None]
            S = L[:, :, None, 0] + u * (L[:, :, None, 1] - L[:, :, None, 0])  # (n, nl, k, 2)
            groups.append((world(S.reshape(len(P), -1, 2)), 0.5 * length / (k - 1)))
    return min(float(np.min(ob.distance(Q))) - slack for ob in obstacles for Q, slack in groups)
