"""The group SE(2): poses g = (x, y, theta) and left-trivialised body velocities.

Conventions (DESIGN §3): the body velocity is xi = g^-1 g_dot,
``xi1 = cos(th) xdot + sin(th) ydot``, ``xi2 = -sin(th) xdot + cos(th) ydot``, ``xi3 = thdot``.
All functions accept numpy arrays; :func:`body_to_world_rate` also accepts CasADi expressions.
"""

from __future__ import annotations

import numpy as np


def compose(g, h):
    """Group product g h of two poses, each ``(x, y, theta)``; shapes (3,) -> (3,)."""
    x, y, th = g
    c, s = np.cos(th), np.sin(th)
    return np.array([x + c * h[0] - s * h[1], y + s * h[0] + c * h[1], th + h[2]])


def inverse(g):
    """Group inverse g^-1 of a pose ``(x, y, theta)``."""
    x, y, th = g
    c, s = np.cos(th), np.sin(th)
    return np.array([-c * x - s * y, s * x - c * y, -th])


def relative(g0, g1):
    """The displacement g0^-1 g1 that takes pose g0 to pose g1 (left invariant)."""
    return compose(inverse(g0), g1)


def body_to_world_rate(theta, xi, lib=np):
    """World-frame rates (xdot, ydot, thdot) from the body velocity ``xi`` at heading ``theta``.

    Parameters
    ----------
    theta : float or casadi.SX
        Heading (rad).
    xi : sequence of 3
        Body velocity (m/s, m/s, rad/s).
    lib : module
        ``numpy`` or ``casadi`` (for its ``cos``/``sin``).
    """
    c, s = lib.cos(theta), lib.sin(theta)
    return (c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2])


def world_to_body_rate(theta, gdot, lib=np):
    """Body velocity xi from world-frame rates (xdot, ydot, thdot) at heading ``theta``."""
    c, s = lib.cos(theta), lib.sin(theta)
    return (c * gdot[0] + s * gdot[1], -s * gdot[0] + c * gdot[1], gdot[2])


def wrap_angle(a):
    """Angle(s) wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)
