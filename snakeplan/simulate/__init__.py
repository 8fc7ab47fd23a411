"""Evaluate a gait: integrate the reduced equations (or the full model) along a base curve.

:func:`evaluate` drives the base along a :class:`~snakeplan.gaits.Gait` for a number of
cycles and returns a :class:`Motion`: the fiber motion, the scaled momentum, the geometric
and dynamic phases, the net displacement and the measured gait family.

- :mod:`~snakeplan.simulate.motion`: :class:`Motion`, :class:`Displacement`, the gait
  family (:func:`classify`, :class:`FamilyTolerances`, :data:`FAMILIES`);
- :mod:`~snakeplan.simulate.regularity`: singular configurations along a gait
  (:func:`check_regular`, :func:`regularity_along`, :func:`golden_minimum`);
- :mod:`~snakeplan.simulate.integration`: :func:`evaluate`, the reduced and full
  integrations (CVODES) and their tolerances, :func:`line_integral_A`.
"""

from .integration import (
    ATOL,
    FULL_ATOL,
    FULL_FALLBACK_TOL,
    FULL_RTOL,
    RTOL,
    SAMPLES_PER_CYCLE,
    evaluate,
    line_integral_A,
)
from .motion import DEFAULT_FAMILY_TOL, FAMILIES, Displacement, FamilyTolerances, Motion, classify
from .regularity import REFINE_REGULARITY, SINGULAR_REGULARITY, check_regular, golden_minimum, regularity_along

__all__ = [
    "ATOL",
    "DEFAULT_FAMILY_TOL",
    "FAMILIES",
    "FULL_ATOL",
    "FULL_FALLBACK_TOL",
    "FULL_RTOL",
    "REFINE_REGULARITY",
    "RTOL",
    "SAMPLES_PER_CYCLE",
    "SINGULAR_REGULARITY",
    "Displacement",
    "FamilyTolerances",
    "Motion",
    "check_regular",
    "classify",
    "evaluate",
    "golden_minimum",
    "line_integral_A",
    "regularity_along",
]
