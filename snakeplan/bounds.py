"""Bounds on every size that a file or a flag can set.

A problem or solution file is untrusted input: a number in it must not be able to make
snakeplan allocate memory or run for hours before it says anything. Each size is checked
against its bound here, before anything is allocated, with a one-line :class:`InputError`
naming the source, the key and the bound. The bounds are far above what any gait needs
(the named problems use N <= 120, 1-3 cycles); they exist to refuse absurd requests at once.
"""

from __future__ import annotations

from .errors import input_error, shown

#: Collocation intervals N of one cycle.
MAX_INTERVALS = 2000
#: Cycles of a motion (evaluate, verify, a transcribed problem).
MAX_CYCLES = 1000
#: Intervals the NLP transcribes in all (N times the transcribed cycles): the NLP has about
#: 60 variables per interval at degree 3, so 20 000 intervals are ~1.2 million variables.
MAX_TRANSCRIBED_INTERVALS = 20_000
#: Collocation polynomial degree.
MAX_DEGREE = 9
#: Extra random starts of one solve.
MAX_STARTS = 100
#: Cycles of one phase of a motion plan.
MAX_PLAN_CYCLES = 1000
#: Largest allowed final pose error of a plan (m and rad): a plan file's tolerance is what
#: verify holds its goal to, so a file must not be able to claim any goal with a huge one.
MAX_PLAN_TOLERANCE = 0.1
#: Largest |x|, |y| of a plan's start, goal or obstacle (m): far beyond any planned motion,
#: small enough that every cycle estimate stays a finite integer.
MAX_POSE = 1e4
#: Obstacles of one plan (each adds a path constraint at every collocation point).
MAX_OBSTACLES = 100
#: Vertices of one convex polygon obstacle (each adds a term to every keep-out row).
MAX_POLYGON_VERTICES = 64
#: Points per axis of a picture's base-space grid.
MAX_GRID = 1000
#: Frames of an animation.
MAX_FRAMES = 2000
#: Characters, nesting depth and nodes of one expression (gait, robot geometry, --goal).
MAX_EXPRESSION_CHARS = 10_000
MAX_EXPRESSION_DEPTH = 64
MAX_EXPRESSION_NODES = 5_000
#: Bytes of a solution/plan (JSON) file read: the largest a solve can write (MAX_CYCLES cycles of
#: 400 samples of a dozen signals, plus the collocation data) is a few tens of MB.
MAX_FILE_BYTES = 256 * 2**20
#: Bytes of a problem (TOML) file read: the named problems are 1-2 kB, a robot table a few kB.
MAX_PROBLEM_BYTES = 2**20
#: Nesting depth of a JSON document.
MAX_JSON_DEPTH = 32
#: Tables and lists ('{' and '[') a file may hold, counted in its text before it is parsed
#: (a parsed empty table or list costs ~40-60 bytes for its 2 bytes of text: 10 million
#: ``{}`` took 1.6 GB). The largest legitimate file is a plan of MAX_CYCLES cycles of
#: MAX_INTERVALS knots (the schema's grid bound): one list per knot row of ``r`` and
#: ``rdot``, 2 * MAX_INTERVALS * MAX_CYCLES = 4e6. A solution holds fewer: one row per
#: state (at most 64) and transcribed interval, 64 * MAX_TRANSCRIBED_INTERVALS = 1.3e6, plus
#: two per knot. Everything else (tables, phases, obstacles, samples, a sweep block, a robot
#: table) is a few per key: 100 000 is generous. At the bound, parsing takes ~0.4 GB.
MAX_JSON_CONTAINERS = 2 * MAX_INTERVALS * MAX_CYCLES + 100_000
#: Points of one sweep grid (each is a gait solve).
MAX_SWEEP_POINTS = 10_000
#: Dense samples of one stored motion (400 per cycle, DESIGN §5).
MAX_SAMPLES = 400 * MAX_CYCLES + 1


def check_count(value, bound: int, key: str, source="", low: int = 0):
    """Return ``value`` as an int in ``[low, bound]``, else raise an InputError naming the key and the bound.

    The value in the message is cut to one short line: a file may hold an integer of a
    million digits, or a huge list where a count belongs. A float with a whole value counts as
    that integer.

    Parameters
    ----------
    value : object
        The count, as read from the file or flag.
    bound : int
        The largest allowed value (one of this module's bounds).
    key : str
        The key or flag that set the value.
    source : str or path-like
        The file (or other source) of the value; ``""`` for none.
    low : int
        The smallest allowed value.

    Returns
    -------
    int
        The count.

    Raises
    ------
    InputError
        When ``value`` is not an integer (a bool is not one, a float with a whole value is), or
        is below ``low`` or above ``bound``.
    """
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise input_error(source, key, f"must be an integer, got {shown(value)}")
    if value < low:
        raise input_error(source, key, f"must be >= {low}, got {shown(value)}")
    if value > bound:
        raise input_error(source, key, f"must be <= {bound} (snakeplan's bound on this size), got {shown(value)}")
    return value
