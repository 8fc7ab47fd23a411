"""Obstacles in the plane: discs, axis-aligned boxes and convex polygons.

Each shape gives what the planner needs of it:

* its **exact signed distance** to points (numpy; negative inside), for the start and goal
  checks and the corridor search (:mod:`snakeplan.planning.corridor`);
* **keep-out rows** for the NLP (CasADi): an expression that is a *lower bound* of the
  distance from a point, or from a segment (a link of the robot's drawing), to the shape,
  smooth enough for IPOPT, so that ``row >= margin`` keeps the point or link at least
  ``margin`` away.

One module each, every one importing only from those before it in this list:

- :mod:`~snakeplan.obstacles.smooth`: the smooth lower bounds of max and min (log-sum-exp)
  of the polygons' rows, and their :data:`SHARPNESS`;
- :mod:`~snakeplan.obstacles.shapes`: :class:`Disc` and :class:`Polygon` (a box is a polygon
  made by ``Polygon.from_box``): their checks, exact signed distances and the terms of the
  keep-out rows, whose derivation and accuracy its docstring gives;
- :mod:`~snakeplan.obstacles.keepout`: :func:`keep_out_row`, one row of the NLP and its
  lower bound;
- :mod:`~snakeplan.obstacles.forms`: the data form in problem and plan files and the
  ``--obstacle`` form on the command line, :func:`from_data` and :func:`from_text`;
- :mod:`~snakeplan.obstacles.clearance`: :func:`signed_distance` and
  :func:`footprint_clearance`, a robot's exact closest approach (links sampled every
  :data:`LINK_SPACING`).
"""

from .clearance import LINK_SPACING, footprint_clearance, signed_distance
from .forms import from_data, from_text
from .keepout import keep_out_row
from .shapes import Disc, Polygon
from .smooth import SHARPNESS

__all__ = ["LINK_SPACING", "SHARPNESS", "Disc", "Polygon", "footprint_clearance", "from_data", "from_text",
           "keep_out_row", "signed_distance"]
