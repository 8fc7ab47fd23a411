"""Optimal control of gaits: problems, their direct-collocation transcription, solving."""

from .problem import CustomConstraint, CustomCost, Limits, Objective, Problem
from .solve import solve
from .transcription import Transcription

__all__ = ["CustomConstraint", "CustomCost", "Limits", "Objective", "Problem", "Transcription", "solve"]
