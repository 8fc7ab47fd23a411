"""The schema of a ``snakeplan.problem/1`` file: its tables, keys, types, lengths and ranges.

Every key is declared once, in :data:`DECLARATION` (a :class:`Key` each: its type, unit,
default, meaning, range, length and choices). The loader's tables (:data:`KEYS`,
:data:`TYPES`, :data:`LENGTHS`, :data:`RANGES`, :data:`CHOICES`) and the key tables of
problems/README.md (:func:`markdown_table`; a test checks they are current) come from it.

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
from dataclasses import dataclass

from .. import obstacles
from ..bounds import MAX_OBSTACLES, MAX_PLAN_TOLERANCE, MAX_POLYGON_VERTICES, MAX_POSE
from ..errors import InputError, input_error, shown
from ..systems.custom import MAX_ROBOT_ITEMS
from .values import (
    BOX_BOUNDS,
    EFFORT_KINDS,
    FAMILIES,
    MAX_ANGLE,
    MAX_MARGIN,
    MAX_POWER,
    MAX_RHO,
    MAX_SEED,
    MAX_WEIGHT,
    MAX_SMOOTHING,
    MAX_WORK,
    MAXIMIZE,
    MIN_SMOOTHING,
    SCHEMES,
)

SCHEMA = "snakeplan.problem/1"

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

#: Gait families a plan may list (each at most once).
PLAN_FAMILY_COUNT = 3


@dataclass(frozen=True)
class Key:
    """One key of a problem file: everything the loader checks and the documentation says.

    Attributes
    ----------
    name : str
        The dotted key (``"gait.period"``; a top-level key has no dot).
    kind : str
        The type and shape of its value, in words (``"a number"``, ``"a list of numbers"``...).
    unit : str
        The unit of its numbers, for the documentation (``""`` for none).
    default : str
        Its default as the documentation says it (the value is the dataclass field's).
    meaning : str
        What it does (markdown, one line).
    range : (5,) tuple or None
        (low, high, unit, low excluded, high excluded) of its numbers (each entry of a list).
        The integer keys have theirs in :mod:`snakeplan.bounds` (check_sizes), the period in
        :mod:`snakeplan.schema.values` (check_period).
    length : int or None
        Most entries of a list (a box: of its pairs). One value per base variable: at most a
        robot's MAX_ROBOT_ITEMS base variables here, exactly the system's m once it is known.
    choices : (str or None, tuple of str) or None
        The values a string key takes, and what a wrong one is called. A plan's strategy and
        keep_out are checked against snakeplan.planning's own lists when it loads.
    """

    name: str
    kind: str
    unit: str
    default: str
    meaning: str
    range: tuple | None = None
    length: int | None = None
    choices: tuple | None = None


def _box_range(key: str) -> tuple:
    bound, unit = BOX_BOUNDS[key]
    return (-bound, bound, unit, False, False)


#: The keys of a ``snakeplan.problem/1`` file, in the order of its documentation: the one
#: declaration the loader's tables below, ``--set``, the sweep's point problems and the key
#: tables of problems/README.md (:func:`markdown_table`) come from.
DECLARATION = (
    Key('schema', _STR, '', 'required',
        'must be `"snakeplan.problem/1"`'),
    Key('name', _STR, '', 'file name',
        'problem name'),
    Key('description', _STR, '', '`""`',
        'one line, shown by `snakeplan list`'),
    Key('system.name', _STR, '', 'required',
        'a built-in system (`snakeplan systems`)'),
    Key('system.params', _TABLE, 'SI', "the system's defaults",
        'e.g. `{ m = 1.0, R = 1.0, L = 0.5 }`; each finite and > 0'),
    Key('system.robot', _TABLE, '', 'none',
        'a robot defined in the file (then `name` is its name and `params` go inside it): `base` (list of at most 64 base-variable names: ASCII identifiers of at most 100 characters), `params` (numbers the expressions may use, named likewise), `bodies` (tables: `name`, `mass` kg, `inertia` kg m^2, `position` [2 expressions] m, `orientation` expression rad), `wheels` (tables: `name`, `contact` [2 expressions] m, `heading` expression rad: the rolling direction), `links` (drawing only: `start`, `end`). See `custom-unequal-snake-x.toml`.'),
    Key('gait.family', _STR, '', '`"kinematic"`',
        "`kinematic`, `dynamic`, `kinodynamic` or `free` (requested; the solution's family is measured)", choices=("family", FAMILIES)),
    Key('gait.period', _NUMBER, 's', '2 pi',
        'T, in [0.001, 10000]'),
    Key('gait.cycles', _INT, '', '1',
        'cycles the motion is optimized over, in [1, 1000]; intervals x cycles <= 20000'),
    Key('gait.rho0', _NUMBER, 'scaled momentum', '0',
        'rho(0), finite', range=(-sys.float_info.max, sys.float_info.max, "", False, False)),
    Key('gait.steady', _BOOL, '', 'false',
        'also require rho(T) = rho(0) (every cycle repeats the first)'),
    Key('gait.retrace', _BOOL, '', 'false',
        'dynamic family: time-reversal symmetry r(T - t) = r(t) instead of I_GEO(T) = 0'),
    Key('gait.kinodynamic_fraction', _NUMBER, '', '0.1',
        'kino-dynamic family: each part at least this fraction of their sum, in [0, 0.5)', range=(0.0, 0.5, "", False, True)),
    Key('gait.rest_at', _NUMBERS, 'rad', 'none',
        'start and end the gait at rest at this configuration (one value per base variable, inside the joint box `[limits] alpha`): r(0) = rest_at, rdot(0) = 0', range=(-MAX_ANGLE, MAX_ANGLE, "rad", False, False), length=MAX_ROBOT_ITEMS),
    Key('objective.maximize', _STR, '', '`"x"`',
        '`x`, `y` or `theta`, optionally `-x` ...: net world-frame displacement per cycle', choices=(None, MAXIMIZE)),
    Key('objective.target', _TRIPLE, 'm, m, rad', 'none',
        'reach this net displacement instead of maximizing; each in [-1e4, 1e4]', range=(-MAX_POSE, MAX_POSE, "(m, m, rad)", False, False)),
    Key('objective.target_mode', _STR, '', '`"equality"`',
        'or `"least_squares"`', choices=(None, ("equality", "least_squares"))),
    Key('objective.target_weights', _TRIPLE, '', '[1, 1, 1]',
        'weights of the least-squares target, each in [0, 1e6]', range=(0.0, MAX_WEIGHT, "", False, False)),
    Key('objective.per_cycle', _BOOL, '', 'true',
        'maximize per cycle (true) or over all cycles'),
    Key('objective.effort', _NUMBER, '', '0.01',
        'weight of the effort term `effort_kind`, in [0, 1e6]', range=(0.0, MAX_WEIGHT, "", False, False)),
    Key('objective.effort_kind', _STR, '', '`"accel"`',
        'the effort: `accel`, (1/T) integral of \\|rddot\\|^2 ((rad/s^2)^2); `torque`, (1/T) integral of \\|tau\\|^2 ((N m)^2); `work`, the positive mechanical work per cycle (J), smoothed to be C^2 (see docs/energy.md)', choices=(None, EFFORT_KINDS)),
    Key('objective.work_smoothing', _NUMBER, 'W', '0.01',
        'eps of the smooth positive part (x + sqrt(x^2 + eps^2))/2 of each joint power in the positive work (`effort_kind = "work"`, `limits.work`): the smoothed work per cycle exceeds the exact one by at most m T eps / 2; in [1e-6, 1e3]', range=(MIN_SMOOTHING, MAX_SMOOTHING, "W", False, False)),
    Key('limits.alpha', _BOX, 'rad', '[-1.2, 1.2]',
        'box on every base variable, on the whole curve; or one `[low, high]` per base variable, e.g. `[[-1.2, 1.2], [-0.5, 0.7]]`; within [-10, 10] (the base variables are angles)', range=_box_range("alpha"), length=MAX_ROBOT_ITEMS),
    Key('limits.alpha_dot', _BOX, 'rad/s', '[-2, 2]',
        'box on every base rate, on the whole curve (or one pair per base variable); within [-1e3, 1e3]', range=_box_range("alpha_dot"), length=MAX_ROBOT_ITEMS),
    Key('limits.alpha_ddot', _BOX, 'rad/s^2', 'none',
        'box on every base acceleration (or one pair per base variable); within [-1e6, 1e6]', range=_box_range("alpha_ddot"), length=MAX_ROBOT_ITEMS),
    Key('limits.singularity_margin', _NUMBER, 'rad', '0.2',
        'keep-out radius around the singular configurations, in [0, pi]', range=(0.0, MAX_MARGIN, "rad", False, False)),
    Key('limits.rho_max', _NUMBER, 'scaled momentum', 'none',
        'bound on \\|rho\\|, in (0, 1e6]', range=(0.0, MAX_RHO, "", True, False)),
    Key('limits.torque', _BOX, 'N m', 'none',
        'box on every joint torque of the model, at the collocation points and checked on the dense full-model grid (or one pair per joint); within [-1e6, 1e6]', range=_box_range("torque"), length=MAX_ROBOT_ITEMS),
    Key('limits.power', _NUMBER, 'W', 'none',
        'bound on \\|total mechanical power\\| sum_i tau_i rdot_i, in (0, 1e9]', range=(0.0, MAX_POWER, "W", True, False)),
    Key('limits.work', _NUMBER, 'J', 'none',
        'budget of positive mechanical work per cycle, in (0, 1e9]', range=(0.0, MAX_WORK, "J", True, False)),
    Key('transcription.intervals', _INT, '', '60',
        'collocation intervals N, in [4, 2000]'),
    Key('transcription.degree', _INT, '', '3',
        'collocation degree, 1..9'),
    Key('transcription.scheme', _STR, '', '`"radau"`',
        'or `"legendre"`', choices=("scheme", SCHEMES)),
    Key('solver.starts', _INT, '', '0',
        'extra seeded random starts, in [0, 100]'),
    Key('solver.seed', _INT, '', '0',
        'seed of the random starts, in [0, 2^63)'),
    Key('solver.ipopt', _TABLE, '', '{}',
        'IPOPT options, e.g. `{ max_iter = 300 }`: only those [listed below](#solver-ipopt-the-allowed-ipopt-options); `--set solver.ipopt.max_iter=300` sets one'),
    Key('goal.pose', _TRIPLE, 'm, m, rad', 'required',
        'goal pose (x, y, theta), world frame, each in [-1e4, 1e4]; the heading is reached modulo 2 pi', range=(-MAX_POSE, MAX_POSE, "(m, m, rad)", False, False)),
    Key('goal.start', _TRIPLE, 'm, m, rad', '[0, 0, 0]',
        'start pose, each in [-1e4, 1e4]', range=(-MAX_POSE, MAX_POSE, "(m, m, rad)", False, False)),
    Key('goal.families', _STRINGS, '', 'all three',
        'allowed gait families of the phases, each at most once: `kinematic`, `dynamic`, `kinodynamic`', length=PLAN_FAMILY_COUNT),
    Key('goal.max_cycles', _INT, '', '40',
        'most cycles of one phase, in [1, 1000]'),
    Key('goal.tolerance', _NUMBER, 'm and rad', '1e-3',
        'allowed final pose error, checked on the full unreduced model, in (0, 0.1]', range=(0.0, MAX_PLAN_TOLERANCE, "m and rad", True, False)),
    Key('goal.strategy', _STR, '', '`"auto"`',
        '`direct` (one phase), `turn-move-turn`, `corridor` (legs along a corridor around the obstacles, found by OMPL), or `auto` (`corridor` when an obstacle is on the straight line, else direct, then turn-move-turn)'),
    Key('goal.obstacles', _OBSTACLES, 'm', '[]',
        'at most 100 obstacles: a disc `[x, y, radius]` (or `{disc = [x, y, radius]}`), an axis-aligned box `{box = [x_min, y_min, x_max, y_max]}`, a convex polygon `{polygon = [[x1, y1], [x2, y2], ...]}` (3 to 64 vertices, either orientation); every coordinate in [-1e4, 1e4], a radius in (0, 1e4]', range=(-MAX_POSE, MAX_POSE, "m", False, False), length=MAX_OBSTACLES),
    Key('goal.clearance', _NUMBER, 'm', '0.05',
        'extra distance from the obstacles at the collocation points, in [0, 1e4]', range=(0.0, MAX_POSE, "m", False, False)),
    Key('goal.junction', _NUMBERS, 'rad', 'box centre',
        'the configuration where phases meet at rest (one value per base variable, inside the joint box)', range=(-MAX_ANGLE, MAX_ANGLE, "rad", False, False), length=MAX_ROBOT_ITEMS),
    Key('goal.keep_out', _STR, '', '`"origin"`',
        "what keeps out of the obstacles: `origin` (the body origin), `wheels` (the body origin and every wheel's contact point) or `body` (also every link of the robot's drawing)"),
    Key('goal.refine', _BOOL, '', 'true',
        'refine a plan of several phases jointly in one NLP: the least total effort with only the composed displacement fixed, and fewer cycles where the phases can share the motion (`snakeplan plan --no-refine` turns it off)'),
)

#: Valid keys of every table (the top level is ""): the top-level keys and the tables, in order.
KEYS = {"": tuple(dict.fromkeys(k.name.split(".")[0] for k in DECLARATION))}
for _k in DECLARATION:
    if "." in _k.name:
        _table, _leaf = _k.name.split(".")
        KEYS[_table] = (*KEYS.get(_table, ()), _leaf)
del _k
#: Expected type of every leaf key.
TYPES = {k.name: k.kind for k in DECLARATION}
#: Most entries of each list key.
LENGTHS = {k.name: k.length for k in DECLARATION if k.length is not None}
#: Range of the numbers of each key.
RANGES = {k.name: k.range for k in DECLARATION if k.range is not None}
#: Range of an obstacle's radius (m).
RADIUS = (0.0, MAX_POSE, "m", True, False)
#: The values a string key takes: (what a wrong one is called, the values).
CHOICES = {k.name: k.choices for k in DECLARATION if k.choices is not None}


def markdown_table(table: str | None = None, exclude: str | None = None) -> str:
    """Return the documentation's table of the keys, generated from :data:`DECLARATION`.

    Parameters
    ----------
    table : str, optional
        Only the keys of this table (``"goal"``); default: every key.
    exclude : str, optional
        Leave out the keys of this table.

    Returns
    -------
    str
        A markdown table (header, rule, one row per key), as problems/README.md holds it.
    """
    rows = ["| key | unit | default | meaning |", "| --- | --- | --- | --- |"]
    for k in DECLARATION:
        head = k.name.split(".")[0] if "." in k.name else ""
        if (table is not None and head != table) or (exclude is not None and head == exclude):
            continue
        name = f"`[{head}] {k.name.split('.')[1]}`" if head else f"`{k.name}`"
        rows.append(f"| {name} | {k.unit} | {k.default} | {k.meaning} |".replace("|  |", "| |"))
    return "\n".join(rows)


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
