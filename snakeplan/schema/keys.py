"""The schema of a ``snakeplan.problem/1`` file: its tables, keys, types, lengths and ranges.

The schema holds the file's tables and keys, the type of every value, the length of every
list and the range of every number.

A problem file (and ``--set``) is untrusted: :func:`check_value` checks one value by its key
before anything is built, in this order, so that a hostile value costs nothing and the
message gives the real reason:

1. the length of a list, before its entries are looked at (``gait.rest_at`` of ten million
   entries is refused from its length);
2. the type and shape (``must be a list of numbers``);
3. every number finite (``nan``, ``inf`` and ``1e400`` are "must be finite", not a type
   error) and within its range (an integer beyond the float range is out of range).

Every message names the key (``key gait.rest_at[3]: ...``) and shows the value cut to one
short line (:func:`~snakeplan.errors.shown`). What depends on the system (a list of one
value per base variable) is checked once the system is known (:mod:`snakeplan.problems`).
"""

from __future__ import annotations

import math
import sys

from .. import obstacles
from ..bounds import MAX_OBSTACLES, MAX_PLAN_TOLERANCE, MAX_POLYGON_VERTICES, MAX_POSE
from ..errors import InputError, input_error, shown
from ..systems.custom import MAX_ROBOT_ITEMS
from .values import (
    BOX_BOUNDS,
    FAMILIES,
    MAX_ANGLE,
    MAX_MARGIN,
    MAX_RHO,
    MAX_SEED,
    MAX_WEIGHT,
    MAXIMIZE,
    SCHEMES,
)

SCHEMA = "snakeplan.problem/1"

#: Valid keys of every table (the top level is "").
KEYS = {
    "": ("schema", "name", "description", "system", "gait", "objective", "limits", "transcription", "solver", "goal"),
    "system": ("name", "params", "robot"),
    "gait": ("family", "period", "cycles", "rho0", "steady", "retrace", "kinodynamic_fraction", "rest_at"),
    "objective": ("maximize", "target", "target_mode", "target_weights", "per_cycle", "effort"),
    "limits": ("alpha", "alpha_dot", "alpha_ddot", "singularity_margin", "rho_max"),
    "transcription": ("intervals", "degree", "scheme"),
    "solver": ("starts", "seed", "ipopt"),
    "goal": ("pose", "start", "families", "max_cycles", "tolerance", "strategy", "obstacles", "clearance", "junction",
             "keep_out", "refine"),
}

_NUMBER = "a number"
_INT = "an integer"
_BOOL = "true or false"
_STR = "a string"
_PAIR = "a pair [low, high] of numbers"
_BOX = "a pair [low, high] of numbers, or one such pair per base variable"
_TRIPLE = "three numbers [x, y, theta]"
_TABLE = "a table"
_STRINGS = "a list of strings"
_NUMBERS = "a list of numbers"
_OBSTACLES = ("a list of obstacles: [x, y, radius], {disc = [x, y, radius]}, "
              "{box = [x_min, y_min, x_max, y_max]} or {polygon = [[x, y], ...]}")

#: Expected type of every leaf key.
TYPES = {
    "schema": _STR, "name": _STR, "description": _STR,
    "system.name": _STR, "system.params": _TABLE, "system.robot": _TABLE,
    "gait.family": _STR, "gait.period": _NUMBER, "gait.cycles": _INT, "gait.rho0": _NUMBER, "gait.steady": _BOOL,
    "gait.retrace": _BOOL, "gait.kinodynamic_fraction": _NUMBER, "gait.rest_at": _NUMBERS,
    "objective.maximize": _STR, "objective.target": _TRIPLE, "objective.target_mode": _STR,
    "objective.target_weights": _TRIPLE, "objective.per_cycle": _BOOL, "objective.effort": _NUMBER,
    "limits.alpha": _BOX, "limits.alpha_dot": _BOX, "limits.alpha_ddot": _BOX,
    "limits.singularity_margin": _NUMBER, "limits.rho_max": _NUMBER,
    "transcription.intervals": _INT, "transcription.degree": _INT, "transcription.scheme": _STR,
    "solver.starts": _INT, "solver.seed": _INT, "solver.ipopt": _TABLE,
    "goal.pose": _TRIPLE, "goal.start": _TRIPLE, "goal.families": _STRINGS, "goal.max_cycles": _INT,
    "goal.tolerance": _NUMBER, "goal.strategy": _STR, "goal.obstacles": _OBSTACLES, "goal.clearance": _NUMBER,
    "goal.junction": _NUMBERS, "goal.keep_out": _STR, "goal.refine": _BOOL,
}

#: Gait families a plan may list (each at most once).
PLAN_FAMILY_COUNT = 3

#: Most entries of each list key (a box: of its pairs). One value per base variable: at most
#: a robot's MAX_ROBOT_ITEMS base variables here, exactly the system's m once it is known.
LENGTHS = {
    "gait.rest_at": MAX_ROBOT_ITEMS, "goal.junction": MAX_ROBOT_ITEMS,
    "limits.alpha": MAX_ROBOT_ITEMS, "limits.alpha_dot": MAX_ROBOT_ITEMS, "limits.alpha_ddot": MAX_ROBOT_ITEMS,
    "goal.families": PLAN_FAMILY_COUNT, "goal.obstacles": MAX_OBSTACLES,
}

#: Range of the numbers of each key (each entry of a list): (low, high, unit, low excluded,
#: high excluded). The integer keys have theirs in snakeplan.bounds (check_sizes), the period
#: its range in snakeplan.schema.values (check_period).
RANGES = {
    "gait.rho0": (-sys.float_info.max, sys.float_info.max, "", False, False),  # finite
    "gait.kinodynamic_fraction": (0.0, 0.5, "", False, True),
    "gait.rest_at": (-MAX_ANGLE, MAX_ANGLE, "rad", False, False),
    "objective.target": (-MAX_POSE, MAX_POSE, "(m, m, rad)", False, False),
    "objective.target_weights": (0.0, MAX_WEIGHT, "", False, False),
    "objective.effort": (0.0, MAX_WEIGHT, "", False, False),
    **{f"limits.{k}": (-bound, bound, unit, False, False) for k, (bound, unit) in BOX_BOUNDS.items()},
    "limits.singularity_margin": (0.0, MAX_MARGIN, "rad", False, False),
    "limits.rho_max": (0.0, MAX_RHO, "", True, False),
    "goal.pose": (-MAX_POSE, MAX_POSE, "(m, m, rad)", False, False),
    "goal.start": (-MAX_POSE, MAX_POSE, "(m, m, rad)", False, False),
    "goal.tolerance": (0.0, MAX_PLAN_TOLERANCE, "m and rad", True, False),
    "goal.clearance": (0.0, MAX_POSE, "m", False, False),
    "goal.junction": (-MAX_ANGLE, MAX_ANGLE, "rad", False, False),
    "goal.obstacles": (-MAX_POSE, MAX_POSE, "m", False, False),  # the centre; the radius below
}
#: Range of an obstacle's radius (m).
RADIUS = (0.0, MAX_POSE, "m", True, False)
#: The values a string key takes: (what a wrong one is called, the values). A plan's
#: strategy and keep_out are checked against snakeplan.planning's own lists when it loads.
CHOICES = {
    "gait.family": ("family", FAMILIES),
    "transcription.scheme": ("scheme", SCHEMES),
    "objective.maximize": (None, MAXIMIZE),
    "objective.target_mode": (None, ("equality", "least_squares")),
}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _shape(value, kind) -> bool:
    """Return whether ``value`` has the type and shape of ``kind`` (numbers of any magnitude)."""
    if kind in (_NUMBER, _INT):
        return _is_number(value) and (kind == _NUMBER or isinstance(value, int))
    if kind == _BOOL:
        return isinstance(value, bool)
    if kind == _STR:
        return isinstance(value, str)
    if kind == _TABLE:
        return isinstance(value, dict)
    if not isinstance(value, list):
        return False
    if kind == _STRINGS:
        return all(isinstance(v, str) for v in value)
    if kind == _NUMBERS:
        return all(_is_number(v) for v in value)
    if kind == _OBSTACLES:
        return all(_shape(v, _TRIPLE) or _obstacle_shape(v) for v in value)
    if kind == _BOX:
        return _shape(value, _PAIR) or (bool(value) and all(_shape(v, _PAIR) for v in value))
    return len(value) == (2 if kind == _PAIR else 3) and all(_is_number(v) for v in value)


def _obstacle_shape(v) -> bool:
    """Return whether ``v`` has the shape of an obstacle given as a table.

    The tables are {disc = [3 numbers]}, {box = [4 numbers]} or {polygon = [[x, y], ... at
    least 3, at most MAX_POLYGON_VERTICES]}.
    """
    if not (isinstance(v, dict) and len(v) == 1):
        return False
    (kind, data), = v.items()
    if kind == "disc":
        return _shape(data, _TRIPLE)
    if kind == "box":
        return _shape(data, _NUMBERS) and len(data) == 4
    return (kind == "polygon" and isinstance(data, list) and 3 <= len(data) <= MAX_POLYGON_VERTICES
            and all(_shape(q, _PAIR) for q in data))


def describe_range(rng) -> str:
    """Return a range of :data:`RANGES` as text, e.g. ``[0, 0.5)`` or ``(0, 0.1] m and rad``.

    Parameters
    ----------
    rng : (5,) tuple
        (low, high, unit, low excluded, high excluded): two floats, a str (``""`` for no
        unit) and two bools.

    Returns
    -------
    str
        The interval with ``(`` / ``)`` for an excluded end and ``[`` / ``]`` for an included
        one, followed by the unit if any.
    """
    low, high, unit, open_low, open_high = rng
    return f"{'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}{' ' + unit if unit else ''}"


def _number(v, key, source, rng, shown_as=None, name="") -> float:
    """Return ``v`` as a float: finite and within ``rng``.

    Otherwise raise an InputError naming ``key`` (and ``name``, the entry's meaning) that
    shows ``shown_as`` (default: ``v``).
    """
    low, high, _, open_low, open_high = rng
    got = shown_as if shown_as is not None else shown(v)
    if isinstance(v, float) and not math.isfinite(v):
        raise input_error(source, key, f"{name}must be finite, got {got}")
    try:
        x = float(v)
    except OverflowError:  # an integer beyond the float range
        x = math.inf if v > 0 else -math.inf
    if x < low or x > high or (open_low and x == low) or (open_high and x == high):
        raise input_error(source, key, f"{name}must be in {describe_range(rng)}, got {got}")
    return x


def check_choice(key, value, label, choices, source="") -> None:
    """Check that ``value`` is one of ``choices``.

    Parameters
    ----------
    key : str
        The dotted key in the message (``"gait.family"``).
    value : object
        The untrusted value.
    label : str or None
        What a wrong value is called (``"family"``): the message is then ``unknown LABEL 'v';
        valid: ...``; None gives ``must be one of ..., got 'v'``.
    choices : tuple of str
        The valid values.
    source : str or path-like
        The file (or other source) of the value; ``""`` for none.

    Raises
    ------
    InputError
        When ``value`` is not one of ``choices``.
    """
    if value not in choices:
        reason = f"unknown {label} {shown(value)}; valid: " if label else f"must be one of {', '.join(choices)}, got "
        raise input_error(source, key, reason + (", ".join(choices) if label else shown(value)))


def check_value(key: str, value, source="") -> None:
    """Check the value of the leaf ``key`` (a dotted key of :data:`TYPES`).

    In the order of the module docstring: its length (:data:`LENGTHS`), its type and shape
    (:data:`TYPES`), then that each number is finite and in :data:`RANGES`. Besides, a
    plan's ``goal.families`` lists each family at most once, a string key of
    :data:`CHOICES` takes one of its values, ``solver.seed`` is in [0, 2**63), and an obstacle
    given as a table passes :func:`snakeplan.obstacles.from_data` (convex, within MAX_POSE).

    Parameters
    ----------
    key : str
        The dotted leaf key (``"gait.rest_at"``), one of :data:`TYPES`.
    value : object
        The untrusted value as read from the file or ``--set``.
    source : str or path-like
        The file (or other source) of the value; ``""`` for none.

    Raises
    ------
    InputError
        When a test fails: the message names the key (and the entry, ``key
        gait.rest_at[3]``), the reason and the value, cut to one short line.
    KeyError
        When ``key`` is not a key of :data:`TYPES` (a caller's error, not the file's).
    """
    kind = TYPES[key]
    bound = LENGTHS.get(key)
    if bound is not None and isinstance(value, list) and len(value) > bound:
        what = "pairs" if kind == _BOX and value and isinstance(value[0], list) else "entries"
        why = {"goal.families": f"the {PLAN_FAMILY_COUNT} plan families, each once",
               "goal.obstacles": "snakeplan's bound on the obstacles of a plan"}.get(
            key, "snakeplan's bound on the base variables of a robot")
        raise input_error(source, key, f"has {len(value)} {what}, more than {bound} ({why})")
    if not _shape(value, kind):
        raise input_error(source, key, f"must be {kind}, got {shown(value)}")
    if key == "goal.families":
        for i, f in enumerate(value):
            if f in value[:i]:
                raise input_error(source, key, f"lists {shown(f)} twice, got {shown(value)}")
        return
    if key in CHOICES:
        check_choice(key, value, *CHOICES[key], source)
    if key == "solver.seed" and not 0 <= value <= MAX_SEED:
        raise input_error(source, key, f"must be >= 0 and < 2**63, got {shown(value)}")
    rng = RANGES.get(key)
    if rng is None:
        return
    if kind == _NUMBER:
        _number(value, key, source, rng)
    elif kind == _OBSTACLES:
        for i, ob in enumerate(value):
            if isinstance(ob, dict):  # a box or polygon: its own checks (convex, within MAX_POSE)
                try:
                    obstacles.from_data(ob)
                except InputError as exc:
                    raise input_error(source, f"{key}[{i}]", str(exc)) from None
                continue
            for v in ob[:2]:
                _number(v, f"{key}[{i}]", source, rng, shown(ob), name="the centre ")
            _number(ob[2], f"{key}[{i}]", source, RADIUS, shown(ob), name="the radius ")
    elif kind == _BOX:
        pairs = [(key, value)] if _shape(value, _PAIR) else [(f"{key}[{i}]", p) for i, p in enumerate(value)]
        for where, (low, high) in pairs:
            for v in (low, high):
                _number(v, where, source, rng, shown([low, high]))
            if not low < high:
                raise input_error(source, where, f"must have low < high, got {shown([low, high])}")
    elif kind == _NUMBERS:
        for i, v in enumerate(value):
            _number(v, f"{key}[{i}]", source, rng)
    else:  # a triple
        for v in value:
            _number(v, key, source, rng, shown(value))
