"""Optimal control of gaits: problems, their direct-collocation transcription, solving."""

from ..schema.problem import CustomConstraint, CustomCost, Limits, Objective, Problem
from .solve import clear_caches, solve
from .transcription import Transcription

__all__ = ["CustomConstraint", "CustomCost", "Limits", "Objective", "Problem", "Transcription", "clear_caches", "solve"]
