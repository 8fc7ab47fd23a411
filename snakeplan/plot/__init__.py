"""Pictures (matplotlib; a leaf: it reads results and returns figures, the core never imports it).

Kinds (the ``snakeplan plot KIND`` names):

``height``     the height functions F1..F3 over the base (paper Fig. 2 a-c)
``gamma``      the gamma functions G1..G3 (Fig. 2 d-f)
``delta-rho``  where Delta_rho < 0, and the two rho_dot = 0 direction fields (Fig. 3)
``motion``     the robot to scale at start and end and the trace of its origin (Fig. 4)
``gait``       a gait over the height function of its main direction (two base variables; else a
               note), with r, rho, xi, I_GEO, I_DYN, the joint torques and the power (work per cycle)
``plan``       a motion plan: its path, the robot at phase boundaries, obstacles and goal
``sweep``      a sweep: the objective's measure over the grid, family markers, failed points; or
               its Pareto picture against the work per cycle (:mod:`snakeplan.plot.pareto`)

Figures are created on the Agg canvas without pyplot, so nothing needs a display.
"""

from ._common import check_picture_path, save_figure
from .fields import delta_rho, gamma, height
from .gait import gait, main_direction
from .library import library
from .plan import obstacle_patch, plan
from .robot import animate, draw_robot, motion, world_drawing
from .sweep import sweep

#: The plot kinds of ``snakeplan plot``.
KINDS = ("height", "gamma", "delta-rho", "motion", "gait", "plan", "sweep")

__all__ = ["KINDS", "animate", "check_picture_path", "delta_rho", "draw_robot", "gait", "gamma", "height", "library", "main_direction",
           "motion", "obstacle_patch", "plan", "save_figure", "sweep", "world_drawing"]
