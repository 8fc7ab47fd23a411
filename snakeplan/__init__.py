"""snakeplan: gait planning for mixed non-holonomic locomoting robots."""

__version__ = "0.1.0"

from . import systems
from .errors import InputError, SnakeplanError, SingularConfigurationError
from .mechanics import Body, MixedSystem, PlanarRobot, ReducedDynamics, Wheel

__all__ = [
    "Body", "InputError", "MixedSystem", "PlanarRobot", "ReducedDynamics",
    "SingularConfigurationError", "SnakeplanError", "Wheel", "systems", "__version__",
]
