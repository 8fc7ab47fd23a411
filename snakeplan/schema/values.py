"""The values of a gait design problem: names, bounds and the checks every value passes.

Each check takes an untrusted value (from a file, ``--set`` or Python) and returns it
converted, or raises an :class:`~snakeplan.errors.InputError` that names the value and the
reason (not a number, not finite, out of its range, the wrong length); the bounds are those
of a sensible problem for these robots, said with each constant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..bounds import (
    MAX_CYCLES,
    MAX_DEGREE,
    MAX_INTERVALS,
    MAX_STARTS,
    MAX_TRANSCRIBED_INTERVALS,
    check_count,
)
from ..errors import InputError, input_error, shown
from ..systems.custom import MAX_ROBOT_ITEMS

FAMILIES = ("kinematic", "dynamic", "kinodynamic", "free")
SCHEMES = ("radau", "legendre")
DIRECTIONS = ("x", "y", "theta")
#: The values of Objective.maximize: a direction, optionally negated.
MAXIMIZE = DIRECTIONS + tuple("-" + d for d in DIRECTIONS)
WHERE_CONSTRAINT = ("path", "start", "end")
WHERE_COST = ("integral", "end")

#: Range of the period T (s). The transcription's steps are T / N and its effort term scales as
#: T^-4: at T = 1e-9 s every number overflows and IPOPT stops on "NaN or Inf" only after the
#: whole solve; at 1 ms with the default rate box the base barely moves (an amplitude of a
#: few mrad) and IPOPT fails cleanly. Above 1e4 s (almost 3 h a cycle) the momentum decays
#: long before a cycle ends, and no gait of these robots is that slow.
MIN_PERIOD, MAX_PERIOD = 1e-3, 1e4

#: Bounds of the limits (and of the configurations a problem names), so that an absurd box is
#: refused with its key instead of failing deep in the solve ("Fourier coefficients must be
#: finite" for a joint box of [-1e308, 1e308]). The base variables are angles: a joint box, a
#: rest configuration or a plan junction beyond 10 rad (more than 1.5 turns) means nothing to
#: these robots (the named problems use 1.2). Rates up to 1e3 rad/s and accelerations up to
#: 1e6 rad/s^2 are far beyond any gait (the named problems use 2 rad/s) and keep every
#: transcribed number well inside the float range, as does rho_max <= 1e6 (rho0 need only be
#: finite: with a huge one IPOPT reports diverging iterates, which a sweep records).
#: The singularity keep-out radius is at most pi (beyond it every configuration is excluded).
MAX_ANGLE = 10.0
MAX_RATE = 1e3
MAX_ACCELERATION = 1e6
MAX_MARGIN = math.pi
MAX_RHO = 1e6
#: Joint torques up to 1e6 N m, power up to 1e9 W and work up to 1e9 J per cycle: far beyond
#: any robot these models describe (the named problems' torques are a few N m), and well
#: inside the float range once squared in an effort term.
MAX_TORQUE = 1e6
MAX_POWER = 1e9
MAX_WORK = 1e9
#: The effort measures of Objective.effort_kind: the base accelerations (rad/s^2), the joint
#: torques (N m) or the positive mechanical work (J).
EFFORT_KINDS = ("accel", "torque", "work")
#: Range of the smoothing eps (W) of the positive work: below 1e-6 W the kink is as sharp as
#: the unsmoothed one in double precision; above 1e3 W the smoothing dominates any robot here.
MIN_SMOOTHING, MAX_SMOOTHING = 1e-6, 1e3
#: Largest objective weight (effort, target_weights): beyond it the weighted term swamps
#: every other one by more than the optimizer's precision.
MAX_WEIGHT = 1e6
#: Largest seed of the random starts (a signed 64-bit integer: every file and RNG holds it).
MAX_SEED = 2**63 - 1
#: Magnitude bound (and unit) of each box of :class:`Limits`.
BOX_BOUNDS = {"alpha": (MAX_ANGLE, "rad"), "alpha_dot": (MAX_RATE, "rad/s"), "alpha_ddot": (MAX_ACCELERATION, "rad/s^2"),
              "torque": (MAX_TORQUE, "N m")}



def is_finite(value) -> bool:
    """Return whether ``value`` is a finite real number.

    A bool is not one. The test is ``math.isfinite(float(value))``: whatever ``float``
    cannot convert (``None``, a list) is not one, nor is an integer beyond the float range
    (OverflowError), nor NaN or an infinity.

    Parameters
    ----------
    value : object
        The untrusted value.

    Returns
    -------
    bool
        True for a finite number.

    Notes
    -----
    A string that ``float`` parses (``"1.5"``, also bytes such as ``b"2"``) passes as its
    number, so :func:`check_period` takes ``"2.0"`` for 2.0 s.
    """
    if isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond the float range
        return False


def check_real(value, what: str, low: float, high: float, unit: str = "", open_low: bool = False) -> float:
    """Return ``value`` as a float in [low, high] (``(low, high]`` if ``open_low``).

    Otherwise raise an InputError that says which test failed: a number (a bool is not
    one), finite (NaN and infinities), in range (an integer beyond the float range is out of
    range, not "not finite").

    Parameters
    ----------
    value : object
        The untrusted value: an int, a float or a numpy number.
    what : str
        The value's name in the message (e.g. ``"objective effort"``).
    low, high : float
        The range, in the unit ``unit``.
    unit : str
        The unit shown after the range in the message (``"rad"``); ``""`` for none.
    open_low : bool
        Whether ``low`` itself is excluded.

    Returns
    -------
    float
        The value, in the unit ``unit``.

    Raises
    ------
    InputError
        ``WHAT must be a number``, ``WHAT must be finite`` or ``WHAT must be in [LOW, HIGH] UNIT``,
        with the value shown.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{what} must be a number, got {shown(value)}")
    if isinstance(value, (float, np.floating)) and not math.isfinite(value):
        raise InputError(f"{what} must be finite, got {shown(value)}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not (low < x if open_low else low <= x) or not x <= high:
        raise InputError(f"{what} must be in {'(' if open_low else '['}{low:g}, {high:g}]{' ' + unit if unit else ''}, "
                         f"got {shown(value)}")
    return x


def as_numbers(value, n: int) -> tuple | None:
    """Return ``value`` as a tuple of ``n`` floats, or None if it is not ``n`` numbers.

    A string, bytes, a mapping or anything without a length is not; nor is an entry that is a
    bool or not an int, float or numpy number. An int beyond the float range becomes inf (or
    -inf); NaN and infinities are kept (the caller checks them).

    Parameters
    ----------
    value : object
        The untrusted sequence.
    n : int
        The number of entries it must have.

    Returns
    -------
    tuple of float or None
        The ``n`` numbers, or None.
    """
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__") or len(value) != n:
        return None
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            return None
        try:
            out.append(float(v))
        except OverflowError:  # an integer beyond the float range
            out.append(math.inf if v > 0 else -math.inf)
    return tuple(out)


def check_pair(value, what: str, bound: float, unit: str) -> tuple[float, float] | None:
    """Return the pair (low, high) ``value`` as floats, or None for None.

    The pair must be two entries ``float`` converts, finite, with low < high, and within
    [-bound, bound].

    Parameters
    ----------
    value : (2,) sequence of float or None
        The untrusted pair [low, high].
    what : str
        The pair's name in the message (e.g. ``"limits.alpha[1]"``).
    bound : float
        Largest magnitude of low and high, in ``unit``.
    unit : str
        The unit of the pair (``"rad"``, ``"rad/s"``, ``"rad/s^2"``), shown in the message.

    Returns
    -------
    (float, float) or None
        (low, high) in ``unit``.

    Raises
    ------
    InputError
        When ``value`` is not a pair of numbers, is not finite, has low >= high or lies
        outside [-bound, bound] (an integer beyond the float range lies outside).
    """
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a pair [low, high], got {shown(value)}") from None
    except OverflowError:
        raise InputError(f"{what} must lie within [{-bound:g}, {bound:g}] {unit}, got {shown(value)}") from None
    if math.isnan(lo) or math.isnan(hi) or not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"{what} must be finite, got [{lo:g}, {hi:g}]")
    if not (lo < hi):
        raise InputError(f"{what} must have low < high, got [{lo:g}, {hi:g}]")
    if not (-bound <= lo and hi <= bound):
        raise InputError(f"{what} must lie within [{-bound:g}, {bound:g}] {unit}, got [{lo:g}, {hi:g}]")
    return (lo, hi)


def main_direction(maximize, target) -> tuple[int, float]:
    """Return the index and sign of an objective's main direction.

    ``maximize`` decides when given; otherwise the direction is the target's largest
    component (by magnitude, the first of equals) with its sign (+1 for 0).

    Parameters
    ----------
    maximize : str or None
        ``"x"``, ``"-theta"``, ...; when given, it decides.
    target : (3,) sequence of float or None
        The target displacement (x, y, theta) (m, m, rad), read when ``maximize`` is None.

    Returns
    -------
    index : int
        0, 1 or 2 for x, y, theta.
    sign : float
        +1.0 or -1.0.
    """
    if maximize is not None:
        return DIRECTIONS.index(maximize.lstrip("-")), (-1.0 if maximize.startswith("-") else 1.0)
    t = [float(v) for v in target]
    i = max(range(3), key=lambda j: abs(t[j]))
    return i, (1.0 if t[i] >= 0 else -1.0)


def check_box(value, what: str, bound: float, unit: str):
    """Return a checked box: one (low, high) pair for every base variable, or one pair per base variable.

    A list or tuple whose entries are all lists or tuples is one pair per base variable (at
    most MAX_ROBOT_ITEMS of them, each checked by :func:`check_pair` and named
    ``WHAT[i]``); anything else is one pair for every base variable. The number of pairs is
    checked against the system's base later (:func:`box_bounds`).

    Parameters
    ----------
    value : (2,) or (k, 2) sequence of float, or None
        The untrusted box.
    what : str
        The box's key in messages (``"limits.alpha"``).
    bound : float
        Largest magnitude of every bound, in ``unit`` (:data:`BOX_BOUNDS`).
    unit : str
        The box's unit (``"rad"``, ``"rad/s"``, ``"rad/s^2"``).

    Returns
    -------
    (float, float), tuple of (float, float), or None
        The pair, the k pairs, or None for None.

    Raises
    ------
    InputError
        When there are more than MAX_ROBOT_ITEMS pairs, or a pair fails :func:`check_pair`.
    """
    if value is None:
        return None
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, (list, tuple)) for v in value):
        if len(value) > MAX_ROBOT_ITEMS:
            raise InputError(f"{what} has {len(value)} pairs, more than {MAX_ROBOT_ITEMS} (snakeplan's bound on "
                             "the base variables of a robot)")
        return tuple(check_pair(v, f"{what}[{i}]", bound, unit) for i, v in enumerate(value))
    return check_pair(value, what, bound, unit)


def box_bounds(box, m: int, what: str = "box"):
    """Return the bounds (low, high) of a box for a base of ``m`` variables.

    The box is one [low, high] pair for every base variable or m such pairs; any other shape
    is an :class:`InputError` naming ``what``.

    Parameters
    ----------
    box : (2,) or (m, 2) array_like, or None
        The box (in the unit of its key: rad, rad/s or rad/s^2).
    m : int
        Number of base variables of the system.
    what : str
        The box's name in messages (``"limits.alpha"``).

    Returns
    -------
    tuple of two (m,) ndarray, or None
        (low, high): the bounds of every base variable; None for a None box.

    Raises
    ------
    InputError
        When the box is neither one pair nor m pairs (``gives K boxes; the system has M base
        variables`` for a wrong number of pairs).
    """
    if box is None:
        return None
    try:
        a = np.asarray(box, dtype=float)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape == (2,):
        return np.full(m, a[0]), np.full(m, a[1])
    if a.ndim == 2 and a.shape[1] == 2 and a.shape[0] >= 1:
        if a.shape[0] != m:
            raise InputError(f"{what} gives {a.shape[0]} boxes; the system has {m} base variables")
        return a[:, 0].copy(), a[:, 1].copy()
    raise InputError(f"{what}: expected [low, high] or {m} such pairs, got {shown(box)}")


def check_rest(value) -> tuple:
    """Return ``rest_at`` as floats: at most MAX_ROBOT_ITEMS finite angles within MAX_ANGLE.

    Parameters
    ----------
    value : (m,) sequence of float
        The untrusted rest configuration (rad), one angle per base variable; the count is
        checked against the system's m when the system is built
        (:meth:`~snakeplan.schema.problem.Problem.build_system`).

    Returns
    -------
    tuple of float
        The configuration (rad).

    Raises
    ------
    InputError
        When it has more than MAX_ROBOT_ITEMS values, is not a non-empty list of numbers, is
        not finite or lies outside [-MAX_ANGLE, MAX_ANGLE] rad.
    """
    n = len(value) if hasattr(value, "__len__") and not isinstance(value, (str, bytes, Mapping)) else -1
    if n > MAX_ROBOT_ITEMS:
        raise InputError(f"rest_at has {n} values, more than {MAX_ROBOT_ITEMS} (snakeplan's bound on the base "
                         "variables of a robot)")
    rest = as_numbers(value, n) if n > 0 else None
    if rest is None:
        raise InputError(f"rest_at must be a non-empty list of numbers, got {shown(value)}")
    if not all(math.isfinite(v) for v in rest):
        raise InputError(f"rest_at must be finite, got {shown(value)}")
    if not all(abs(v) <= MAX_ANGLE for v in rest):
        raise InputError(f"rest_at must lie within [{-MAX_ANGLE:g}, {MAX_ANGLE:g}] rad, got {shown(value)}")
    return rest


def check_period(period, key: str = "period", source="") -> float:
    """Return ``period`` (s) as a float, if a finite number in [MIN_PERIOD, MAX_PERIOD].

    Parameters
    ----------
    period : object
        The untrusted period T (s); the test is :func:`is_finite`.
    key : str
        The key or flag in the message (``"gait.period"``, ``"--period"``).
    source : str or path-like
        The file (or other source) of the value; ``""`` for none.

    Returns
    -------
    float
        T (s).

    Raises
    ------
    InputError
        ``SOURCE: key KEY: must be finite and in [0.001, 10000] s``, with the value.
    """
    if not is_finite(period) or not (MIN_PERIOD <= float(period) <= MAX_PERIOD):
        raise input_error(source, key, f"must be finite and in [{MIN_PERIOD:g}, {MAX_PERIOD:g}] s, got {shown(period)}")
    return float(period)


def check_sizes(intervals, degree, cycles, starts, source="", keys=("intervals", "degree", "cycles", "starts")):
    """Check the sizes of a problem against :mod:`snakeplan.bounds` before anything is built.

    Each is checked in its range (:func:`snakeplan.bounds.check_count`), and so are the
    intervals the NLP would transcribe (N times the cycles, at most MAX_TRANSCRIBED_INTERVALS).

    Parameters
    ----------
    intervals : int
        Collocation intervals N per cycle, in [4, MAX_INTERVALS].
    degree : int
        Polynomial degree, in [1, MAX_DEGREE].
    cycles : int
        Number of cycles, in [1, MAX_CYCLES].
    starts : int
        Extra random starts, in [0, MAX_STARTS].
    source : str or path-like
        The file (or other source) of the values; ``""`` for none.
    keys : (4,) tuple of str
        The keys of intervals, degree, cycles and starts in messages.

    Returns
    -------
    tuple of int
        (intervals, degree, cycles, starts), integral floats made ints.

    Raises
    ------
    InputError
        When a size is not an integer or is out of its range, or N times the cycles is more
        than MAX_TRANSCRIBED_INTERVALS (named by the intervals' key, with the NLP's estimated
        number of variables).
    """
    k_n, k_d, k_c, k_s = keys
    n = check_count(intervals, MAX_INTERVALS, k_n, source, low=4)
    d = check_count(degree, MAX_DEGREE, k_d, source, low=1)
    c = check_count(cycles, MAX_CYCLES, k_c, source, low=1)
    s = check_count(starts, MAX_STARTS, k_s, source, low=0)
    if n * c > MAX_TRANSCRIBED_INTERVALS:
        # ~15 (degree + 1) variables per transcribed interval: 60 at degree 3 (bounds.py)
        raise input_error(source, k_n, f"{n} intervals x {c} cycles = {n * c} transcribed intervals (about "
                                       f"{15 * (d + 1) * n * c:,} NLP variables) is more than snakeplan's bound of "
                                       f"{MAX_TRANSCRIBED_INTERVALS}: use fewer intervals or cycles")
    return n, d, c, s
