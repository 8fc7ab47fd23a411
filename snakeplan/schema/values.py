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
#: Largest objective weight (effort, target_weights): beyond it the weighted term swamps
#: every other one by more than the optimizer's precision.
MAX_WEIGHT = 1e6
#: Largest seed of the random starts (a signed 64-bit integer: every file and RNG holds it).
MAX_SEED = 2**63 - 1
#: Magnitude bound (and unit) of each box of :class:`Limits`.
BOX_BOUNDS = {"alpha": (MAX_ANGLE, "rad"), "alpha_dot": (MAX_RATE, "rad/s"), "alpha_ddot": (MAX_ACCELERATION, "rad/s^2")}



def is_finite(value) -> bool:
    """Whether ``value`` is a finite real number (not a bool, not a string)."""
    if isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond the float range
        return False


def check_real(value, what: str, low: float, high: float, unit: str = "", open_low: bool = False) -> float:
    """``value`` as a float in [low, high] (``(low, high]`` if ``open_low``); else an
    InputError: a number, finite (NaN and infinities), in range (an integer beyond the float
    range is out of range, not "not finite")."""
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
    """``value`` as a tuple of ``n`` floats (an int beyond the float range: inf), or None if
    it is not ``n`` numbers."""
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
    """(index 0..2 of x, y, theta, sign +-1) of an objective's main direction.

    Parameters
    ----------
    maximize : str or None
        ``"x"``, ``"-theta"``, ...; when given, it decides.
    target : sequence of 3 numbers, or None
        Otherwise the target's largest component (by magnitude, the first of equals) and
        its sign (+1 for 0).
    """
    if maximize is not None:
        return DIRECTIONS.index(maximize.lstrip("-")), (-1.0 if maximize.startswith("-") else 1.0)
    t = [float(v) for v in target]
    i = max(range(3), key=lambda j: abs(t[j]))
    return i, (1.0 if t[i] >= 0 else -1.0)


def check_box(value, what: str, bound: float, unit: str):
    """A box: one (low, high) pair for every base variable, or one pair per base variable."""
    if value is None:
        return None
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, (list, tuple)) for v in value):
        if len(value) > MAX_ROBOT_ITEMS:
            raise InputError(f"{what} has {len(value)} pairs, more than {MAX_ROBOT_ITEMS} (snakeplan's bound on "
                             "the base variables of a robot)")
        return tuple(check_pair(v, f"{what}[{i}]", bound, unit) for i, v in enumerate(value))
    return check_pair(value, what, bound, unit)


def box_bounds(box, m: int, what: str = "box"):
    """(low (m,), high (m,)) of a box given as one [low, high] pair for every base variable
    or as m such pairs (None for None); any other shape is an :class:`InputError` naming
    ``what``."""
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
    """``rest_at`` as floats: at most MAX_ROBOT_ITEMS finite angles within MAX_ANGLE."""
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
    """``period`` (s) as a float, if a finite number in [MIN_PERIOD, MAX_PERIOD]."""
    if not is_finite(period) or not (MIN_PERIOD <= float(period) <= MAX_PERIOD):
        raise input_error(source, key, f"must be finite and in [{MIN_PERIOD:g}, {MAX_PERIOD:g}] s, got {shown(period)}")
    return float(period)


def check_sizes(intervals, degree, cycles, starts, source="", keys=("intervals", "degree", "cycles", "starts")):
    """Check the sizes of a problem against :mod:`snakeplan.bounds` before anything is built:
    each in its range, and the intervals the NLP would transcribe (N times the cycles).

    Returns
    -------
    tuple of int
        (intervals, degree, cycles, starts), integral floats made ints.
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
