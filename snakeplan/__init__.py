"""snakeplan: gait planning for mixed non-holonomic locomoting robots.

The public API::

    import snakeplan as sp
    board = sp.systems.variable_inertia_snakeboard(L=0.5)
    motion = sp.evaluate(board, sp.gaits.table1("kinodynamic-1"), cycles=3)
    print(motion.displacement, motion.family)
"""

__version__ = "0.1.0"

from . import analysis, gaits, lie, systems
from .errors import (GaitNotClosedError, InputError, IntegrationError, SingularConfigurationError,
                     SnakeplanError)
from .gaits import ExpressionGait, FourierGait, Gait, HermiteGait, PiecewiseCubicGait, SplineGait
from .mechanics import Body, Link, MixedSystem, PlanarRobot, ReducedDynamics, Wheel
from .ocp import Limits, Objective, Problem, solve
from .problems import load_problem
from .simulate import Displacement, FamilyTolerances, Motion, classify, evaluate
from .solution import Solution

__all__ = [
    "Body", "Displacement", "ExpressionGait", "FamilyTolerances", "FourierGait", "Gait", "GaitNotClosedError",
    "InputError", "IntegrationError", "Link", "MixedSystem", "Motion", "PlanarRobot", "ReducedDynamics",
    "SingularConfigurationError", "SnakeplanError", "SplineGait", "HermiteGait", "PiecewiseCubicGait", "Wheel", "__version__", "analysis",
    "classify", "evaluate", "gaits", "lie", "systems", "Limits", "Objective", "Problem", "Solution", "load_problem", "solve",
]
