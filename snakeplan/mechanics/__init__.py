"""Mechanics: systems, the planar builder, the reduction and the full unreduced model."""

from .full_model import FullModel
from .planar import Body, Link, PlanarRobot, Wheel
from .reduction import ReducedDynamics
from .system import MixedSystem
from .torques import joint_torques, kinetic_energy

__all__ = ["Body", "FullModel", "Link", "MixedSystem", "PlanarRobot", "ReducedDynamics", "Wheel", "joint_torques",
           "kinetic_energy"]
