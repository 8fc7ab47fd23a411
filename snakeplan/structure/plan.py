"""The structure of a plan file's ``plan`` table and its problem's ``goal`` table.

Poses within MAX_POSE, obstacles in their data form (:mod:`snakeplan.obstacles`), a
tolerance in (0, MAX_PLAN_TOLERANCE], the phases with their families, cycles and times;
:func:`obstacle_shape` gives an obstacle's exact geometry (shapely), which the verification
of a plan measures against.
"""

from __future__ import annotations

from ..bounds import (
    MAX_CYCLES,
    MAX_OBSTACLES,
    MAX_PLAN_CYCLES,
    MAX_PLAN_TOLERANCE,
    MAX_POLYGON_VERTICES,
    MAX_POSE,
)
from .reader import MAX_ANGLE, PLAN_FAMILIES, SEQUENCE, _kind

KEEP_OUT = ("origin", "wheels", "body")


def goal_structure(rd, goal) -> None:
    """Check the ``problem.goal`` table of a plan file.

    The goal and start poses within MAX_POSE, the tolerance in (0, MAX_PLAN_TOLERANCE], the
    obstacles in their data form, keep_out (:data:`KEEP_OUT`), the families (a list of
    names), max_cycles (1 to MAX_PLAN_CYCLES) and an optional junction (1 to 64 values within
    MAX_ANGLE, rad).

    Parameters
    ----------
    rd : _Reader
        The reader of the structure check (:mod:`snakeplan.structure.reader`), which names the
        file in its errors.
    goal : dict
        The ``problem.goal`` table.

    Raises
    ------
    InputError
        ``FILE: key KEY: reason`` for the first value of the wrong type, size or range.
    """
    _poses(rd, goal, "problem.goal", ("pose", "start"))
    rd.number(goal, "tolerance", "problem.goal", positive=True, high=MAX_PLAN_TOLERANCE)
    _obstacles(rd, goal, "problem.goal")
    rd.string(goal, "keep_out", "problem.goal", choices=KEEP_OUT)
    fams, key = rd.get(goal, "families", "problem.goal")
    if not (isinstance(fams, SEQUENCE) and all(isinstance(f, str) for f in fams)):
        rd.fail(key, f"must be a list of family names, got {_kind(fams)}")
    rd.integer(goal, "max_cycles", "problem.goal", low=1, high=MAX_PLAN_CYCLES)
    junction, key = rd.get(goal, "junction", "problem.goal", optional=True)
    if junction is not None:
        rd.series(junction, key, low=1, bound=64, high=MAX_ANGLE)

def plan_structure(rd, plan, success) -> list:
    """Check the ``plan`` table; return its phases (empty for a failed or an empty plan).

    Its optional message, and nothing more for a failed plan (``success`` false); else the goal
    and start poses within MAX_POSE, the tolerance in (0, MAX_PLAN_TOLERANCE], the obstacles,
    keep_out, and at most MAX_CYCLES phases (every phase has at least one cycle), each a
    table of family (PLAN_FAMILIES), cycles (1 to MAX_PLAN_CYCLES), period > 0, t_start >= 0,
    t_end > 0, leg and pose_start (3 numbers each).

    Parameters
    ----------
    rd : _Reader
        The reader of the structure check (:mod:`snakeplan.structure.reader`), which names the
        file in its errors.
    plan : dict
        The file's ``plan`` table.
    success : bool
        The file's ``status.success``.

    Returns
    -------
    list of dict
        The phases' tables (empty for a failed or an empty plan).

    Raises
    ------
    InputError
        ``FILE: key KEY: reason`` for the first value of the wrong type, size or range.
    """
    rd.string(plan, "message", "plan", optional=True)
    if not success:
        return []
    _poses(rd, plan, "plan", ("goal", "start"))
    rd.number(plan, "tolerance", "plan", positive=True, high=MAX_PLAN_TOLERANCE)
    _obstacles(rd, plan, "plan")
    rd.string(plan, "keep_out", "plan", choices=KEEP_OUT)
    v, key = rd.get(plan, "phases", "plan")
    if not isinstance(v, SEQUENCE):
        rd.fail(key, f"must be a list of tables, got {_kind(v)}")
    if len(v) > MAX_CYCLES:  # every phase has at least one cycle
        rd.fail(key, f"must have at most {MAX_CYCLES} phases, got {len(v)}")
    for i, p in enumerate(v):
        where = f"{key}[{i}]"
        if not isinstance(p, dict):
            rd.fail(where, f"must be a table, got {_kind(p)}")
        rd.string(p, "family", where, choices=PLAN_FAMILIES)
        rd.integer(p, "cycles", where, low=1, high=MAX_PLAN_CYCLES)
        rd.number(p, "period", where, positive=True)
        rd.number(p, "t_start", where, low=0.0)
        rd.number(p, "t_end", where, positive=True)
        rd.pose(p, "leg", where)
        rd.pose(p, "pose_start", where)
    return v

def _poses(rd, tab, where, names):
    """Check world poses (x, y, theta): each coordinate within MAX_POSE.

    MAX_POSE in m and rad: a heading beyond it would lose the goal's heading in rounding (at
    1e16 rad a float's step is 2 rad).
    """
    for name in names:
        rd.pose(tab, name, where, high=MAX_POSE)

def _obstacles(rd, tab, where):
    """Check the obstacles by their data form (:mod:`snakeplan.obstacles`) and return them.

    A disc [x, y, radius], or a table {disc = [x, y, radius]}, {box = [x_min, y_min, x_max,
    y_max]} or {polygon = [[x, y], ...]}; at most MAX_OBSTACLES, every coordinate within
    MAX_POSE, a radius > 0, a box with min < max, a polygon of 3 to MAX_POLYGON_VERTICES
    vertices that is simple (shapely).
    """
    v, key = rd.get(tab, "obstacles", where)
    if not isinstance(v, SEQUENCE):
        rd.fail(key, f"must be a list of obstacles, got {_kind(v)}")
    if len(v) > MAX_OBSTACLES:
        rd.fail(key, f"must have at most {MAX_OBSTACLES} obstacles (snakeplan's bound on this size), got {len(v)}")
    for i, ob in enumerate(v):
        at = f"{key}[{i}]"
        if isinstance(ob, dict):
            if len(ob) != 1 or next(iter(ob)) not in ("disc", "box", "polygon"):
                rd.fail(at, f"must be one of {{disc = ...}}, {{box = ...}}, {{polygon = ...}}, got keys {sorted(ob)}")
            (kind, data), = ob.items()
            at = f"{at}.{kind}"
        else:
            kind, data = "disc", ob
        if kind == "disc":
            rd.series(data, at, length=3, high=MAX_POSE)
            if not data[2] > 0:
                rd.fail(at, f"an obstacle's radius must be > 0, got {data[2]!r}")
        elif kind == "box":
            rd.series(data, at, length=4, high=MAX_POSE)
            if not (data[0] < data[2] and data[1] < data[3]):
                rd.fail(at, f"a box needs x_min < x_max and y_min < y_max, got {list(data)!r}")
        else:
            if not isinstance(data, SEQUENCE) or not 3 <= len(data) <= MAX_POLYGON_VERTICES:
                rd.fail(at, f"must be a list of 3 to {MAX_POLYGON_VERTICES} [x, y] vertices, got {_kind(data)}")
            for j, q in enumerate(data):
                rd.series(q, f"{at}[{j}]", length=2, high=MAX_POSE)
            if not obstacle_shape({kind: data}).is_valid:
                rd.fail(at, "must be a simple polygon with a positive area")
    return v

def obstacle_shape(ob):
    """Return an obstacle's data form as geometry.

    A box or polygon as its shapely region, a disc as its centre and radius (:class:`_Disc`:
    distances to it stay exact).

    Parameters
    ----------
    ob : list or dict
        The data form (:mod:`snakeplan.obstacles`, m): a disc [x, y, radius], or a table
        {disc = [x, y, radius]}, {box = [x_min, y_min, x_max, y_max]} or {polygon = [[x, y],
        ...]}.

    Returns
    -------
    shapely.Polygon or _Disc
        The region of a box or polygon, or the disc.
    """
    import shapely

    if isinstance(ob, dict):
        (kind, data), = ob.items()
        if kind == "box":
            return shapely.box(*data)
        if kind == "polygon":
            return shapely.Polygon(data)
        ob = data
    return _Disc(ob)

class _Disc:
    """A disc: its centre as a shapely point, its radius."""

    def __init__(self, data):
        import shapely

        self.centre, self.radius = shapely.Point(float(data[0]), float(data[1])), float(data[2])
