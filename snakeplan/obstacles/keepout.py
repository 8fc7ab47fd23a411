"""The NLP's keep-out rows: one obstacle, a margin and a point or a link as one constraint row.

:func:`keep_out_row` returns a row and its lower bound, ``row >= lower bound`` keeping the
point or the segment (a link of the robot's drawing) at least the margin from the obstacle:
for a disc the squared distance from the centre, compared with (radius + margin)^2, which is
smooth at the centre too; for a polygon the smooth lower bound of the distance of
:meth:`~snakeplan.obstacles.shapes.Polygon.point_row` or
:meth:`~snakeplan.obstacles.shapes.Polygon.segment_row`, compared with the margin. The rows
are CasADi expressions by default, numpy values with ``lib=numpy``; the multiphase NLP
(:func:`snakeplan.ocp.multiphase.keep_out_rows`) adds them along a phase.
"""

from __future__ import annotations

from .shapes import Disc


def keep_out_row(obstacle, margin: float, point=None, segment=None, lib=None):
    """Return (expression, lower bound) of one keep-out row of the NLP.

    ``expression >= lower bound`` keeps ``point`` (2-vector) or ``segment`` ((a, b), two
    2-vectors) at least ``margin`` (m) from the obstacle. For a disc the expression is the
    squared distance from the centre and the bound (radius + margin)^2, smooth at the centre
    too; for a polygon it is the smooth lower bound of the distance and the bound ``margin``.

    Parameters
    ----------
    obstacle : Disc or Polygon
        The obstacle.
    margin : float
        The clearance to keep (m).
    point : sequence of 2 floats or CasADi expressions, optional
        The point (x, y) (m); used when ``segment`` is None.
    segment : (a, b), optional
        A segment, its ends two 2-vectors (m).
    lib : module, optional
        ``casadi`` (default) or ``numpy``.

    Returns
    -------
    expression : float or casadi.SX
        The row (m^2 for a disc, m for a polygon).
    bound : float
        Its lower bound (m^2 for a disc, m for a polygon).
    """
    import casadi as ca

    lib = ca if lib is None else lib
    if isinstance(obstacle, Disc):  # the squared distance: smooth at the centre too
        bound = (obstacle.radius + margin) ** 2
    else:
        bound = margin
    return (obstacle.point_row(point, lib) if segment is None else obstacle.segment_row(*segment, lib)), bound
