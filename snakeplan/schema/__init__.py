"""The declaration of a gait design problem and of its ``snakeplan.problem/1`` file.

- :mod:`~snakeplan.schema.problem`: :class:`Problem`, frozen and checked on construction (its
  parts re-exported);
- :mod:`~snakeplan.schema.objective`: the problem's parts (:class:`Objective`,
  :class:`Limits`, custom constraints and costs), frozen and checked on construction;
- :mod:`~snakeplan.schema.values`: the names and bounds of a problem's values and the checks
  each passes (a number, finite, in range, of the right length);
- :mod:`~snakeplan.schema.keys`: the file's tables and keys, the type, length and range of
  every value, checked before anything is built;
- :mod:`~snakeplan.schema.ipopt`: the IPOPT options a file may set (an allowlist).

The optimizer (:mod:`snakeplan.ocp`), the solution files and the loaders of named problems
all read the problem from here; nothing here builds an NLP. ``solution-1.json`` is the
published JSON Schema of solution and plan files (:func:`snakeplan.solution.json_schema`).
"""

from .ipopt import check_ipopt_options
from .keys import SCHEMA, check_value
from .problem import CustomConstraint, CustomCost, Limits, Objective, Problem

__all__ = ["SCHEMA", "CustomConstraint", "CustomCost", "Limits", "Objective", "Problem", "check_ipopt_options",
           "check_value"]
