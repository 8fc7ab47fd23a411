"""The shapes of obstacles in the plane: discs, axis-aligned boxes and convex polygons.

:class:`Disc` and :class:`Polygon` (a box is a polygon made by :meth:`Polygon.from_box`, which
keeps the box's data form) check their numbers when they are made and give what the planner
needs of a shape:

* its **exact signed distance** to points (numpy; negative inside), for the start and goal
  checks and the corridor search (:mod:`snakeplan.planning.corridor`);
* the terms of the NLP's **keep-out rows** (CasADi, :mod:`snakeplan.obstacles.keepout`): an
  expression that is a *lower bound* of the distance from a point, or from a segment (a link
  of the robot's drawing), to the shape, smooth enough for IPOPT.

For a disc the rows are exact: |p - c| - R for a point and the distance from the centre to
the segment (its closest point by a clamped projection; the squared distance to a convex set
is C1); the rows hold both squared, compared with (R + margin)^2
(:func:`~snakeplan.obstacles.keepout.keep_out_row`), which is smooth at the centre too. For a
convex polygon with outward unit normals n_i and supports c_i = max_v n_i . v:

* a point p is at distance >= max_i (n_i . p - c_i) (each half-plane contains the polygon),
  exact inside and on the edges' normal strips, a lower bound near the corners;
* a segment [a, b] is at distance >= the largest gap of the separating-axis test over the
  polygon's normals and the segment's normal u (projections onto a unit axis do not
  lengthen distances): n_i . {a, b} - c_i, and min_v u . v - u . a (and with -u).

max and min are replaced by the log-sum-exp bounds max_k(z) = (1/k) log sum exp(k z) -
log(m) / k <= max z and min_k(z) = -(1/k) log sum exp(-k z) <= min z
(:mod:`snakeplan.obstacles.smooth`), so every row stays a lower bound of the true distance.
At SHARPNESS = 200 / m, where one term dominates, a point row is conservative by at most
log(m) / 200 m (7 mm for a box) and a segment row by at most (log(m + 2) + log(max(m, 2))) /
200 m (12 mm for a box), less than the plan's clearance. Near a corner the bounds are the
mitred ones: at most 1 - 1/sqrt(2) of the distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..bounds import MAX_POLYGON_VERTICES, MAX_POSE
from ..errors import InputError
from .smooth import _softmax, _softmin

#: Guards the normalisation of a segment's direction (m^2).
_EPS2 = 1e-12


def _finite(values, what) -> tuple:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers, got {values!r}") from None
    if not all(math.isfinite(v) for v in out):
        raise InputError(f"{what} must be finite numbers, got {values!r}")
    if max(abs(v) for v in out) > MAX_POSE:
        raise InputError(f"{what} must lie within {MAX_POSE:g} m of the origin, got {values!r}")
    return out


@dataclass(frozen=True)
class Disc:
    """A disc: centre (x, y) (m) and radius (m).

    The values are checked and stored as floats when the disc is made.

    Attributes
    ----------
    x, y : float
        Centre (m), within MAX_POSE of the origin.
    radius : float
        Radius (m), > 0.

    Raises
    ------
    InputError
        A value that is not a finite number within MAX_POSE of the origin, or a radius <= 0.
    """

    x: float
    y: float
    radius: float

    def __post_init__(self):
        """Check the centre and the radius and store them as floats."""
        x, y, r = _finite((self.x, self.y, self.radius), "a disc's centre and radius")
        if not r > 0:
            raise InputError(f"a disc needs a positive radius, got {self.radius!r}")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "radius", r)

    def describe(self) -> str:
        """Return a short description for messages, e.g. ``disc centre (1, 2), radius 0.5``.

        Returns
        -------
        str
            The description.
        """
        return f"disc centre ({self.x:g}, {self.y:g}), radius {self.radius:g}"

    def to_data(self) -> list:
        """Return the disc's data form ``[x, y, radius]`` (m), as in problem and plan files.

        Returns
        -------
        list of float
            ``[x, y, radius]``.
        """
        return [self.x, self.y, self.radius]

    def extent(self) -> tuple:
        """Return the bounding box (x_min, y_min, x_max, y_max) (m).

        Returns
        -------
        tuple of float
            (x_min, y_min, x_max, y_max) (m).
        """
        return (self.x - self.radius, self.y - self.radius, self.x + self.radius, self.y + self.radius)

    def distance(self, points) -> np.ndarray:
        """Return the exact signed distance (m) from points (n, 2) or (2,); negative inside.

        Parameters
        ----------
        points : (n, 2) or (2,) array_like
            Points (x, y) (m).

        Returns
        -------
        (n,) ndarray
            |p - c| - R per point (m).
        """
        P = np.atleast_2d(np.asarray(points, dtype=float))
        return np.hypot(P[:, 0] - self.x, P[:, 1] - self.y) - self.radius

    def point_row(self, p, lib):
        """Return the squared distance from the centre to the point p (CasADi or numpy).

        :func:`keep_out_row` compares it with (radius + margin)^2; it is smooth at the centre too.

        Parameters
        ----------
        p : sequence of 2 floats or CasADi expressions
            The point (x, y) (m).
        lib : module
            ``casadi`` or ``numpy`` (unused: the row needs no function of it).

        Returns
        -------
        float or casadi.SX
            |p - c|^2 (m^2).
        """
        return (p[0] - self.x) ** 2 + (p[1] - self.y) ** 2

    def segment_row(self, a, b, lib):
        """Return the squared distance from the centre to the segment [a, b] (CasADi or numpy).

        The closest point of the segment is found by a clamped projection (the squared
        distance to a convex set is C1); _EPS2 guards a segment of zero length.

        Parameters
        ----------
        a, b : sequence of 2 floats or CasADi expressions
            The segment's ends (x, y) (m).
        lib : module
            ``casadi`` or ``numpy``: its ``fmin`` and ``fmax`` clamp the projection.

        Returns
        -------
        float or casadi.SX
            The squared distance (m^2).
        """
        ex, ey = b[0] - a[0], b[1] - a[1]
        t = ((self.x - a[0]) * ex + (self.y - a[1]) * ey) / (ex * ex + ey * ey + _EPS2)
        t = lib.fmin(lib.fmax(t, 0.0), 1.0)
        dx, dy = a[0] + t * ex - self.x, a[1] + t * ey - self.y
        return dx * dx + dy * dy


@dataclass(frozen=True)
class Polygon:
    """A convex polygon: vertices ((x, y), ...) (m), stored counter-clockwise.

    ``box`` is set for an axis-aligned box (x_min, y_min, x_max, y_max), which keeps its data
    form. The vertices are checked when the polygon is made: 3 to MAX_POLYGON_VERTICES finite
    pairs within MAX_POSE of the origin, no two consecutive ones equal, convex with a positive
    area; given clockwise, they are stored counter-clockwise.

    Attributes
    ----------
    vertices : tuple of (float, float)
        The vertices (m), counter-clockwise.
    box : (float, float, float, float) or None
        (x_min, y_min, x_max, y_max) (m) of a box made by :meth:`from_box`, else None.

    Raises
    ------
    InputError
        Vertices that are not such a convex polygon; the message says why.
    """

    vertices: tuple
    box: tuple | None = None

    def __post_init__(self):
        """Check the vertices and store them counter-clockwise as floats."""
        try:
            V = [tuple(v) for v in self.vertices]
        except TypeError:
            raise InputError(f"a polygon needs a list of [x, y] vertices, got {self.vertices!r}") from None
        if not 3 <= len(V) <= MAX_POLYGON_VERTICES:
            raise InputError(f"a polygon needs 3 to {MAX_POLYGON_VERTICES} vertices, got {len(V)}")
        if any(len(v) != 2 for v in V):
            raise InputError(f"a polygon's vertices are [x, y] pairs, got {self.vertices!r}")
        V = np.array([_finite(v, "a polygon's vertices") for v in V])
        scale = float(np.max(np.abs(V - V.mean(axis=0)))) or 1.0
        if np.any(np.hypot(*(np.roll(V, -1, axis=0) - V).T) <= 1e-9 * scale):
            raise InputError("a polygon has two equal consecutive vertices")
        area2 = float(np.sum(V[:, 0] * np.roll(V[:, 1], -1) - np.roll(V[:, 0], -1) * V[:, 1]))
        if area2 < 0:
            V = V[::-1].copy()  # clockwise: stored counter-clockwise
        e = np.roll(V, -1, axis=0) - V
        e_next = np.roll(e, -1, axis=0)
        cross = e[:, 0] * e_next[:, 1] - e[:, 1] * e_next[:, 0]
        # convex: no turn to the right, and the boundary winds once (a star turns left too)
        turns = np.arctan2(cross, np.sum(e * e_next, axis=1))
        if abs(area2) <= 1e-9 * scale**2 or np.any(cross < -1e-12 * scale**2) or abs(float(np.sum(turns)) - 2 * math.pi) > 1e-6:
            raise InputError(f"a polygon must be convex with a positive area, got {self.vertices!r}")
        object.__setattr__(self, "vertices", tuple((float(x), float(y)) for x, y in V))

    @classmethod
    def from_box(cls, bounds) -> Polygon:
        """Return the box (x_min, y_min, x_max, y_max) (m) as a polygon.

        Parameters
        ----------
        bounds : sequence of 4 floats
            (x_min, y_min, x_max, y_max) (m).

        Returns
        -------
        Polygon
            Its four corners counter-clockwise from (x_min, y_min), with ``box`` set.

        Raises
        ------
        InputError
            Not four finite numbers within MAX_POSE of the origin, or x_min >= x_max or
            y_min >= y_max.
        """
        if len(bounds) != 4:
            raise InputError(f"a box needs [x_min, y_min, x_max, y_max], got {bounds!r}")
        x0, y0, x1, y1 = _finite(bounds, "a box's [x_min, y_min, x_max, y_max]")
        if not (x1 > x0 and y1 > y0):
            raise InputError(f"a box needs x_min < x_max and y_min < y_max, got {list(bounds)!r}")
        return cls(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), box=(x0, y0, x1, y1))

    def describe(self) -> str:
        """Return a short description for messages: the box's intervals, or the vertex count.

        Returns
        -------
        str
            E.g. ``box [0, 1] x [2, 3]`` or ``polygon of 5 vertices from (0, 0)``.
        """
        if self.box is not None:
            return f"box [{self.box[0]:g}, {self.box[2]:g}] x [{self.box[1]:g}, {self.box[3]:g}]"
        return f"polygon of {len(self.vertices)} vertices from ({self.vertices[0][0]:g}, {self.vertices[0][1]:g})"

    def to_data(self) -> dict:
        """Return the polygon's data form, as in problem and plan files.

        Returns
        -------
        dict
            ``{"box": [x_min, y_min, x_max, y_max]}`` for a box, else
            ``{"polygon": [[x, y], ...]}`` (m).
        """
        if self.box is not None:
            return {"box": list(self.box)}
        return {"polygon": [list(v) for v in self.vertices]}

    def extent(self) -> tuple:
        """Return the bounding box (x_min, y_min, x_max, y_max) (m).

        Returns
        -------
        tuple of float
            (x_min, y_min, x_max, y_max) (m).
        """
        V = np.array(self.vertices)
        return (*V.min(axis=0), *V.max(axis=0))

    def halfplanes(self):
        """Return (normals (m, 2), supports (m,)): the polygon is {p : normals p <= supports}.

        One half-plane per edge, m being the number of vertices.

        Returns
        -------
        normals : (m, 2) ndarray
            Outward unit normals n_i of the edges.
        supports : (m,) ndarray
            c_i = max_v n_i . v (m).
        """
        V = np.array(self.vertices)
        e = np.roll(V, -1, axis=0) - V
        n = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
        return n, np.sum(n * V, axis=1)

    def distance(self, points) -> np.ndarray:
        """Return the exact signed distance (m) from points (n, 2) or (2,); negative inside.

        Outside, the distance to the nearest edge; inside, minus the distance to the boundary.

        Parameters
        ----------
        points : (n, 2) or (2,) array_like
            Points (x, y) (m).

        Returns
        -------
        (n,) ndarray
            The signed distances (m).
        """
        P = np.atleast_2d(np.asarray(points, dtype=float))
        V = np.array(self.vertices)
        n, c = self.halfplanes()
        inside = np.max(P @ n.T - c, axis=1)  # = -(distance to the boundary) inside
        a, e = V, np.roll(V, -1, axis=0) - V
        t = np.clip(np.einsum("nmk,mk->nm", P[:, None, :] - a[None], e) / np.sum(e * e, axis=1), 0.0, 1.0)
        closest = a[None] + t[..., None] * e[None]
        outside = np.min(np.linalg.norm(P[:, None, :] - closest, axis=2), axis=1)
        return np.where(inside > 0, outside, inside)

    def point_row(self, p, lib):
        """Return a smooth lower bound of the distance from the point p (see the module docstring).

        The smooth max of n_i . p - c_i over the edges, conservative by at most
        log(m) / SHARPNESS where one term dominates.

        Parameters
        ----------
        p : sequence of 2 floats or CasADi expressions
            The point (x, y) (m).
        lib : module
            ``casadi`` or ``numpy``: its ``fmax``, ``exp`` and ``log`` build the smooth max.

        Returns
        -------
        float or casadi.SX
            The lower bound (m).
        """
        n, c = self.halfplanes()
        return _softmax([n[i, 0] * p[0] + n[i, 1] * p[1] - c[i] for i in range(len(c))], lib)

    def segment_row(self, a, b, lib):
        """Return a smooth lower bound of the distance from the segment [a, b] (separating axes).

        The smooth max of the gaps of the separating-axis test over the polygon's normals and
        the segment's normal (see the module docstring).

        Parameters
        ----------
        a, b : sequence of 2 floats or CasADi expressions
            The segment's ends (x, y) (m).
        lib : module
            ``casadi`` or ``numpy``: its ``fmax``, ``sqrt``, ``exp`` and ``log`` build the row.

        Returns
        -------
        float or casadi.SX
            The lower bound (m).
        """
        n, c = self.halfplanes()
        gaps = [_softmin([n[i, 0] * q[0] + n[i, 1] * q[1] for q in (a, b)], lib) - c[i] for i in range(len(c))]
        ex, ey = b[0] - a[0], b[1] - a[1]
        norm = lib.sqrt(ex * ex + ey * ey + _EPS2)  # >= |b - a|: the axis is at most unit
        ux, uy = -ey / norm, ex / norm
        proj = [ux * vx + uy * vy for vx, vy in self.vertices]
        ua = ux * a[0] + uy * a[1]
        gaps.append(_softmin(proj, lib) - ua)
        gaps.append(ua - (-_softmin([-q for q in proj], lib)))  # u.a - max_v u.v, max <= -min(-.)
        return _softmax(gaps, lib)
