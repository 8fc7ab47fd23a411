"""The group SE(2): poses g = (x, y, theta) and left-trivialised body velocities.

Conventions (DESIGN §3): the body velocity is xi = g^-1 g_dot,
``xi1 = cos(th) xdot + sin(th) ydot``, ``xi2 = -sin(th) xdot + cos(th) ydot``, ``xi3 = thdot``.
All functions accept numpy arrays; :func:`compose` and :func:`body_to_world_rate` also accept
CasADi expressions.
"""

from __future__ import annotations

import numpy as np


def compose(g, h, lib=np):
    """Return the group product g h of two poses, each ``(x, y, theta)``; shapes (3,) -> (3,).

    ``lib`` is ``numpy`` (an array) or ``casadi`` (a 3 x 1 expression, for poses that are
    NLP expressions).

    Parameters
    ----------
    g, h : (3,) array_like or casadi expression
        Poses (m, m, rad).
    lib : module
        ``numpy`` or ``casadi``.

    Returns
    -------
    (3,) ndarray or (3, 1) casadi expression
        The pose g h: h's displacement applied in g's frame (m, m, rad).
    """
    x, y, th = g[0], g[1], g[2]
    c, s = lib.cos(th), lib.sin(th)
    out = [x + c * h[0] - s * h[1], y + s * h[0] + c * h[1], th + h[2]]
    return np.array(out) if lib is np else lib.vertcat(*out)


def inverse(g, lib=np):
    """Return the group inverse g^-1 of a pose ``(x, y, theta)`` (``lib`` as for :func:`compose`).

    The inverse takes g back to the identity: g g^-1 = (0, 0, 0).

    Parameters
    ----------
    g : (3,) array_like or casadi expression
        The pose (m, m, rad).
    lib : module
        ``numpy`` or ``casadi``.

    Returns
    -------
    (3,) ndarray or (3, 1) casadi expression
        The pose g^-1 (m, m, rad).
    """
    x, y, th = g[0], g[1], g[2]
    c, s = lib.cos(th), lib.sin(th)
    out = [-c * x - s * y, s * x - c * y, -th]
    return np.array(out) if lib is np else lib.vertcat(*out)


def relative(g0, g1, lib=np):
    """Return the displacement g0^-1 g1 that takes pose g0 to pose g1 (left invariant).

    The displacement is expressed in g0's frame, so that g0 (g0^-1 g1) = g1.

    Parameters
    ----------
    g0, g1 : (3,) array_like or casadi expression
        Poses (m, m, rad).
    lib : module
        ``numpy`` or ``casadi`` (as for :func:`compose`).

    Returns
    -------
    (3,) ndarray or (3, 1) casadi expression
        The displacement (m, m, rad).
    """
    return compose(inverse(g0, lib), g1, lib)


def body_to_world_rate(theta, xi, lib=np):
    """Return the world-frame rates (xdot, ydot, thdot) from the body velocity ``xi`` at heading ``theta``.

    The inverse of :func:`world_to_body_rate`: the body velocity rotated by theta.

    Parameters
    ----------
    theta : float or casadi.SX
        Heading (rad).
    xi : sequence of 3
        Body velocity (m/s, m/s, rad/s).
    lib : module
        ``numpy`` or ``casadi`` (for its ``cos``/``sin``).

    Returns
    -------
    tuple of 3
        (xdot, ydot, thdot) (m/s, m/s, rad/s).
    """
    c, s = lib.cos(theta), lib.sin(theta)
    return (c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2])


def world_to_body_rate(theta, gdot, lib=np):
    """Return the body velocity xi from world-frame rates (xdot, ydot, thdot) at heading ``theta``.

    xi = g^-1 g_dot with the conventions of the module docstring.

    Parameters
    ----------
    theta : float or casadi.SX
        Heading (rad).
    gdot : sequence of 3
        World-frame rates (m/s, m/s, rad/s).
    lib : module
        ``numpy`` or ``casadi`` (for its ``cos``/``sin``).

    Returns
    -------
    tuple of 3
        The body velocity (xi1, xi2, xi3) (m/s, m/s, rad/s).
    """
    c, s = lib.cos(theta), lib.sin(theta)
    return (c * gdot[0] + s * gdot[1], -s * gdot[0] + c * gdot[1], gdot[2])


def pose_error(g, h) -> float:
    """Return max(distance between the positions (m), |heading difference| wrapped to (-pi, pi] (rad)).

    One number for "how far is g from h", with metres and radians weighted alike.

    Parameters
    ----------
    g, h : (3,) array_like
        Poses (m, m, rad).

    Returns
    -------
    float
        The larger of the two errors (m or rad).
    """
    g, h = np.asarray(g, dtype=float), np.asarray(h, dtype=float)
    return float(max(np.hypot(g[0] - h[0], g[1] - h[1]), abs(float(wrap_angle(g[2] - h[2])))))


def wrap_angle(a):
    """Return the angle(s) wrapped to (-pi, pi].

    Elementwise, a - 2 pi k with the whole number k that brings a into the interval.

    Parameters
    ----------
    a : float or array_like
        Angles (rad).

    Returns
    -------
    float or ndarray
        The wrapped angles (rad), of the shape of ``a``.
    """
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


#: Below this |theta| the exponential and logarithm use their Taylor series (the closed forms
#: divide by theta); the series' first omitted term is ~ theta^4 / 120 relative.
_SMALL_ANGLE = 1e-4


def _V(w):
    """Return the 2x2 matrix V(w) with exp(v, w) = (V(w) v, w).

    V(w) = [[a, -b], [b, a]], a = sin w / w, b = (1 - cos w) / w.
    """
    if abs(w) < _SMALL_ANGLE:
        a, b = 1.0 - w * w / 6.0, w / 2.0 - w**3 / 24.0
    else:
        a, b = np.sin(w) / w, (1.0 - np.cos(w)) / w
    return np.array([[a, -b], [b, a]])


def exp(v):
    """Return the group exponential of a twist ``(vx, vy, w)``; shape (3,) -> (3,).

    The exponential is the pose reached after unit time at constant body velocity v. Below
    |w| = 1e-4 the closed form is replaced by its Taylor series (it divides by w).

    Parameters
    ----------
    v : (3,) array_like
        The twist (m, m, rad).

    Returns
    -------
    (3,) ndarray
        The pose (m, m, rad).
    """
    v = np.asarray(v, dtype=float)
    return np.concatenate([_V(v[2]) @ v[:2], [v[2]]])


def log(g):
    """Return the group logarithm: the twist whose exponential is the pose ``g``; shape (3,) -> (3,).

    The angle is taken in (-pi, pi] (the principal branch).

    Parameters
    ----------
    g : (3,) array_like
        The pose (m, m, rad).

    Returns
    -------
    (3,) ndarray
        The twist (vx, vy, w) (m, m, rad), w in (-pi, pi].
    """
    g = np.asarray(g, dtype=float)
    w = float(wrap_angle(g[2]))
    return np.concatenate([np.linalg.solve(_V(w), g[:2]), [w]])


def power(g, n, lib=np):
    """Return g^n for a pose g and a whole number n >= 0, in closed form (any n at the cost of one).

    The heading turns by n theta and the translation is the geometric sum
    sum_(j < n) R(j theta) t = R((n - 1) theta / 2) t sin(n theta / 2) / sin(theta / 2): no
    repeated product, so ``n`` may be an NLP parameter (``lib = casadi``) and the expression's
    size does not grow with it. The ratio tends to n where sin(theta / 2) -> 0; below
    _SMALL_ANGLE its Taylor series n (1 - (n^2 - 1) x^2 / 6) is used (first omitted term
    ~ (n x)^4 / 120 relative, x = theta / 2). Exact only for headings away from 2 pi k, k != 0
    (a full turn per cycle), where the closed form divides 0 by 0 too: snakeplan's cycles turn
    by less than pi.

    Parameters
    ----------
    g : (3,) array_like or casadi expression
        The pose (m, m, rad).
    n : int or casadi expression
        The power, a whole number >= 0.
    lib : module
        ``numpy`` or ``casadi`` (as for :func:`compose`).

    Returns
    -------
    (3,) ndarray or (3, 1) casadi expression
        The pose g^n (m, m, rad).

    Raises
    ------
    ValueError
        With ``lib = numpy``, when n is not a whole number >= 0.
    """
    x, y, th = g[0], g[1], g[2]
    if lib is np:
        x, y, th, n = float(x), float(y), float(th), float(n)
        if n != int(n) or n < 0:
            raise ValueError(f"power needs a whole number n >= 0, got {n}")
    half = th / 2
    s_half = lib.sin(half)
    small = n * (1 - (n * n - 1) * half * half / 6)
    if lib is np:
        ratio = small if abs(s_half) < _SMALL_ANGLE else np.sin(n * half) / s_half
    else:
        safe = lib.if_else(lib.fabs(s_half) < _SMALL_ANGLE, _SMALL_ANGLE, s_half)  # no 0/0 in either branch
        ratio = lib.if_else(lib.fabs(s_half) < _SMALL_ANGLE, small, lib.sin(n * half) / safe)
    phi = (n - 1) * half
    c, s = lib.cos(phi), lib.sin(phi)
    out = [ratio * (c * x - s * y), ratio * (s * x + c * y), n * th]
    return np.array(out) if lib is np else lib.vertcat(*out)


def root(g, n: int):
    """Return the pose d with d^n = g on the principal branch: exp(log(g) / n).

    The n-th root with the heading of d in (-pi / n, pi / n].

    Parameters
    ----------
    g : (3,) array_like
        The pose (m, m, rad).
    n : int
        The root's order, > 0.

    Returns
    -------
    (3,) ndarray
        The pose d (m, m, rad).
    """
    return exp(log(g) / float(n))
