"""The gait design problem: a frozen description of what to optimize and under which limits.

A :class:`Problem` names a system, a gait family, a period, an objective and limits; it is
immutable, :meth:`Problem.replace` returns a changed copy, and :meth:`Problem.subject_to` /
:meth:`Problem.add_cost` return copies with a custom constraint or cost added.

Units: radians and seconds for the base, metres and radians for the fiber.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from ..bounds import MAX_CYCLES, MAX_DEGREE, MAX_INTERVALS, MAX_STARTS, MAX_TRANSCRIBED_INTERVALS, check_count
from ..errors import InputError, input_error
from .ipopt_options import check_ipopt_options

FAMILIES = ("kinematic", "dynamic", "kinodynamic", "free")
SCHEMES = ("radau", "legendre")
DIRECTIONS = ("x", "y", "theta")
WHERE_CONSTRAINT = ("path", "start", "end")
WHERE_COST = ("integral", "end")

#: Range of the period T (s). The transcription's steps are T / N and its effort term scales as
#: T^-4: at T = 1e-9 s every number overflows and IPOPT stops on "NaN or Inf" only after the
#: whole solve; at 1 ms with the default rate box the base barely moves (an amplitude of a
#: few mrad) and IPOPT fails cleanly. Above 1e4 s (almost 3 h a cycle) the momentum decays
#: long before a cycle ends, and no gait of these robots is that slow.
MIN_PERIOD, MAX_PERIOD = 1e-3, 1e4


def _finite(value) -> bool:
    """Whether ``value`` is a finite real number (not a bool, not a string)."""
    if isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def _pair(value, what: str) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a pair [low, high], got {value!r}") from None
    if not (lo < hi) or math.isnan(lo) or math.isnan(hi):
        raise InputError(f"{what} must have low < high, got [{lo:g}, {hi:g}]")
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"{what} must be finite, got [{lo:g}, {hi:g}]")
    return (lo, hi)


@dataclass(frozen=True)
class Objective:
    """What the gait should achieve.

    Attributes
    ----------
    maximize : str or None
        ``"x"``, ``"y"`` or ``"theta"`` (optionally prefixed ``"-"``): maximize the net
        world-frame displacement along it (m or rad). Default ``"x"`` unless a target is given.
    target : (x, y, theta) or None
        Reach this net displacement instead (m, m, rad).
    target_mode : str
        ``"equality"`` (a constraint) or ``"least_squares"`` (weighted by ``target_weights``).
    per_cycle : bool
        Maximize the displacement per cycle (True) or over all cycles.
    effort : float
        Weight of (1/T) integral |rddot|^2 dt over one period ((rad/s^2)^2), >= 0. Besides
        making optima well posed it keeps the optimizer from exploiting the discretisation:
        with effort 0, "maximize x" finds knot-scale wiggles the collocation mispredicts
        (3e-3 at N = 40, not shrinking with N); with 0.1 the error is 2e-5 at N = 40.
    """

    maximize: str | None = None
    target: tuple[float, float, float] | None = None
    target_mode: str = "equality"
    target_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    per_cycle: bool = True
    effort: float = 0.01

    def __post_init__(self):
        if self.maximize is None and self.target is None:
            object.__setattr__(self, "maximize", "x")  # the default objective
        if self.maximize is not None and self.target is not None:
            raise InputError("an objective needs exactly one of 'maximize' and 'target'")
        if self.maximize is not None and self.maximize.lstrip("-") not in DIRECTIONS:
            raise InputError(f"objective maximize must be one of x, y, theta (optionally '-'), got {self.maximize!r}")
        if self.target is not None:
            try:
                t = tuple(float(v) for v in self.target)
            except (TypeError, ValueError):
                raise InputError(f"objective target must be three numbers (x, y, theta), got {self.target!r}") from None
            if len(t) != 3 or not all(math.isfinite(v) for v in t):
                raise InputError(f"objective target must be three finite numbers (x, y, theta), got {self.target!r}")
            object.__setattr__(self, "target", t)
        if self.target_mode not in ("equality", "least_squares"):
            raise InputError(f"objective target_mode must be 'equality' or 'least_squares', got {self.target_mode!r}")
        if not (_finite(self.effort) and float(self.effort) >= 0.0):
            raise InputError(f"objective effort must be finite and >= 0, got {self.effort!r}")
        try:
            w = tuple(float(v) for v in self.target_weights)
        except (TypeError, ValueError):
            w = ()
        if len(w) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in w):
            raise InputError(f"objective target_weights must be three finite numbers >= 0, got {self.target_weights!r}")
        object.__setattr__(self, "target_weights", w)

    @property
    def direction(self) -> tuple[int, float]:
        """(index 0..2 of the main direction, its sign): for kino-dynamic constraints."""
        if self.maximize is not None:
            sign = -1.0 if self.maximize.startswith("-") else 1.0
            return DIRECTIONS.index(self.maximize.lstrip("-")), sign
        w = [abs(v) for v in self.target]
        i = max(range(3), key=lambda j: w[j])
        return i, (1.0 if self.target[i] >= 0 else -1.0)


def _box(value, what: str):
    """A box: one (low, high) pair for every base variable, or one pair per base variable."""
    if value is None:
        return None
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, (list, tuple)) for v in value):
        return tuple(_pair(v, f"{what}[{i}]") for i, v in enumerate(value))
    return _pair(value, what)


@dataclass(frozen=True)
class Limits:
    """Limits on the base curve and the momentum.

    Attributes
    ----------
    alpha : (low, high) or ((low, high), ...)
        Box on the base variables (rad), held on the whole curve: one pair for every base
        variable, or one pair per base variable (in the system's base order).
    alpha_dot : (low, high) or ((low, high), ...)
        Box on the base rates (rad/s), likewise.
    alpha_ddot : (low, high), ((low, high), ...) or None
        Box on the base accelerations (rad/s^2), likewise.
    singularity_margin : float
        Keep-out radius (rad) around the system's singular configurations, >= 0.
    rho_max : float or None
        Bound on |rho| at the collocation points.
    """

    alpha: tuple[float, float] = (-1.2, 1.2)
    alpha_dot: tuple[float, float] = (-2.0, 2.0)
    alpha_ddot: tuple[float, float] | None = None
    singularity_margin: float = 0.2
    rho_max: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "alpha", _box(self.alpha, "limits.alpha"))
        object.__setattr__(self, "alpha_dot", _box(self.alpha_dot, "limits.alpha_dot"))
        object.__setattr__(self, "alpha_ddot", _box(self.alpha_ddot, "limits.alpha_ddot"))
        if self.alpha is None or self.alpha_dot is None:
            raise InputError("limits.alpha and limits.alpha_dot are required: maximizing motion needs limits")
        if not (_finite(self.singularity_margin) and float(self.singularity_margin) >= 0.0):
            raise InputError(f"limits.singularity_margin must be finite and >= 0, got {self.singularity_margin!r}")
        if self.rho_max is not None and not (_finite(self.rho_max) and float(self.rho_max) > 0.0):
            raise InputError(f"limits.rho_max must be finite and > 0, got {self.rho_max!r}")

    def bounds(self, key: str, m: int):
        """(low, high), each of shape (m,), of the box ``key`` (alpha, alpha_dot or
        alpha_ddot) for a base of m variables; None for an unset alpha_ddot."""
        return box_bounds(getattr(self, key), m, f"limits.{key}")


def box_bounds(box, m: int, what: str = "box"):
    """(low (m,), high (m,)) of a box given as one pair or as one pair per base variable."""
    if box is None:
        return None
    a = np.asarray(box, dtype=float)
    if a.ndim == 1:
        return np.full(m, a[0]), np.full(m, a[1])
    if a.shape[0] != m:
        raise InputError(f"{what} gives {a.shape[0]} boxes; the system has {m} base variables")
    return a[:, 0].copy(), a[:, 1].copy()


@dataclass(frozen=True)
class CustomConstraint:
    """A user constraint: ``fn(signals)`` returns a CasADi relation (<=, >=, ==)."""

    fn: Callable
    name: str
    where: str = "path"


@dataclass(frozen=True)
class CustomCost:
    """A user cost term: ``fn(signals)`` returns a scalar CasADi expression."""

    fn: Callable
    weight: float
    name: str
    where: str = "integral"


def check_period(period, key: str = "period", source="") -> float:
    """``period`` (s) as a float, if a finite number in [MIN_PERIOD, MAX_PERIOD]."""
    if not _finite(period) or not (MIN_PERIOD <= float(period) <= MAX_PERIOD):
        raise input_error(source, key, f"must be finite and in [{MIN_PERIOD:g}, {MAX_PERIOD:g}] s, got {period!r}")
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


@dataclass(frozen=True)
class Problem:
    """A gait design problem (frozen; see :meth:`replace`).

    Attributes
    ----------
    system, params : str, mapping
        Registry name of the system and its parameters (defaults filled in when solving).
    robot : mapping or None
        A robot in the planar builder's data form (see :mod:`snakeplan.systems.custom`);
        then ``system`` is its name.
    family : str
        Requested gait family: ``kinematic``, ``dynamic``, ``kinodynamic`` or ``free``.
    period : float
        T (s), in [MIN_PERIOD, MAX_PERIOD] = [1e-3, 1e4].
    cycles : int
        Number of cycles the motion is optimized over, in [1, MAX_CYCLES].
    intervals, degree, scheme : int, int, str
        Collocation intervals N in [4, MAX_INTERVALS], polynomial degree in [1, MAX_DEGREE],
        ``radau`` or ``legendre`` points; N times the cycles is at most
        MAX_TRANSCRIBED_INTERVALS (see :mod:`snakeplan.bounds`).
    objective : Objective
    limits : Limits
    rho0 : float
        Initial scaled momentum.
    steady : bool
        Also require rho(T) = rho(0), so every cycle repeats the first exactly.
    retrace : bool
        Dynamic family: impose time-reversal symmetry r(T - t) = r(t) (zero area by
        construction) instead of I_GEO(T) = 0.
    kinodynamic_fraction : float
        Kino-dynamic family: each of I_GEO and I_DYN along the main direction must be at
        least this fraction of their sum (and of the same sign).
    rest_at : (m,) or None
        Start (and so end) the gait at rest at this configuration (rad): r(0) = rest_at,
        rdot(0) = 0, fixed as variable bounds. Motion plans join their phases there. The
        purely kinematic condition is then not imposed at t = T, where rdot = 0 makes it hold
        identically with a vanishing gradient (a degenerate constraint that stalls IPOPT).
    constraints, costs : tuple
        Custom constraints and costs (see :meth:`subject_to`, :meth:`add_cost`).
    guess : Gait, Solution or None
        Initial guess (a gait or a previous solution for a warm start).
    starts : int
        Extra seeded random Fourier starts, in [0, MAX_STARTS]; the best feasible solution is kept.
    seed : int
        Seed of the random starts, >= 0.
    solver : mapping
        IPOPT options (e.g. ``{"max_iter": 300, "tol": 1e-8}``), checked against the
        allowlist of :mod:`snakeplan.ocp.ipopt_options` (no option that names a file, a
        library or a callback); problem and solution files carry them.
    name, description : str
    unchecked_ipopt : mapping
        The escape hatch for trusted Python code: IPOPT options passed to IPOPT as given,
        after ``solver`` (so they win), without any check, e.g. ``{"linear_solver": "ma57",
        "hsllib": "/opt/hsl/libhsl.so"}``. They are never read from a file or ``--set`` and
        never written to one (problem, solution or plan files, the problem's hash), and they
        do not take part in equality: they tune how a problem is solved, not which problem.
    """

    system: str = "variable_inertia_snakeboard"
    params: Mapping[str, float] = field(default_factory=dict)
    robot: Mapping | None = None
    family: str = "kinematic"
    period: float = 2 * math.pi
    cycles: int = 1
    intervals: int = 60
    degree: int = 3
    scheme: str = "radau"
    objective: Objective = field(default_factory=Objective)
    limits: Limits = field(default_factory=Limits)
    rho0: float = 0.0
    steady: bool = False
    retrace: bool = False
    kinodynamic_fraction: float = 0.1
    rest_at: tuple | None = None
    constraints: tuple[CustomConstraint, ...] = ()
    costs: tuple[CustomCost, ...] = ()
    guess: object = None
    starts: int = 0
    seed: int = 0
    solver: Mapping[str, object] = field(default_factory=dict)
    name: str = "custom"
    description: str = ""
    unchecked_ipopt: Mapping[str, object] = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise InputError(f"unknown family {self.family!r}; valid: {', '.join(FAMILIES)}")
        if self.scheme not in SCHEMES:
            raise InputError(f"unknown scheme {self.scheme!r}; valid: {', '.join(SCHEMES)}")
        object.__setattr__(self, "period", check_period(self.period))
        for key, value in zip(("intervals", "degree", "cycles", "starts"),
                              check_sizes(self.intervals, self.degree, self.cycles, self.starts)):
            object.__setattr__(self, key, value)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"key seed: must be an integer >= 0, got {self.seed!r}")
        for key in ("name", "description"):
            text = getattr(self, key)
            if not isinstance(text, str):
                raise InputError(f"key {key}: must be a string, got {text!r}")
            try:
                text.encode("utf-8")
            except UnicodeEncodeError:  # a lone surrogate: no file or terminal can hold it
                raise InputError(f"key {key}: must be Unicode text, got {text!r}") from None
        if self.retrace and (self.intervals % 2):
            raise InputError("retrace needs an even number of intervals")
        if not (0.0 <= float(self.kinodynamic_fraction) < 0.5):
            raise InputError(f"kinodynamic_fraction must be in [0, 0.5), got {self.kinodynamic_fraction!r}")
        if not isinstance(self.objective, Objective):
            raise InputError("objective must be an Objective")
        if not isinstance(self.limits, Limits):
            raise InputError("limits must be Limits")
        if not math.isfinite(float(self.rho0)):
            raise InputError("rho0 must be finite")
        if self.rest_at is not None:
            try:
                rest = tuple(float(v) for v in self.rest_at)
            except (TypeError, ValueError):
                raise InputError(f"rest_at must be a list of numbers, got {self.rest_at!r}") from None
            if not all(math.isfinite(v) for v in rest):
                raise InputError(f"rest_at must be finite, got {self.rest_at!r}")
            object.__setattr__(self, "rest_at", rest)
        object.__setattr__(self, "params", dict(self.params))
        object.__setattr__(self, "solver", check_ipopt_options(self.solver))
        if not isinstance(self.unchecked_ipopt, Mapping) or not all(isinstance(k, str) for k in self.unchecked_ipopt):
            raise InputError("unchecked_ipopt must be a mapping of IPOPT option names to values")
        object.__setattr__(self, "unchecked_ipopt", dict(self.unchecked_ipopt))

    def build_system(self):
        """The system this problem is about: a built-in, or the robot given as data."""
        from .. import systems
        from ..systems.custom import robot_from_data

        if self.robot is not None:
            system = robot_from_data(self.system, dict(self.robot), source=self.name)
        else:
            system = systems.get(self.system, self.params)
        for key in ("alpha", "alpha_dot", "alpha_ddot"):  # per-joint boxes must match the base
            try:
                self.limits.bounds(key, system.m)
            except InputError as exc:
                raise InputError(f"problem {self.name}: {exc}") from None
        return system

    def replace(self, **changes) -> "Problem":
        """A copy with the given fields changed (validated again)."""
        return replace(self, **changes)

    def subject_to(self, fn: Callable, name: str, where: str = "path") -> "Problem":
        """A copy with the constraint ``fn(signals)`` added.

        Parameters
        ----------
        fn : callable
            Receives the symbolic signals by name (``s.alpha1``, ``s.alpha1_dot``,
            ``s.alpha1_ddot``, ..., ``s.rho``, ``s.x``, ``s.y``, ``s.theta``, ``s.t``,
            ``s.I_geo``, ``s.I_dyn``) and returns a CasADi relation, e.g.
            ``lambda s: s.alpha1 - s.alpha2 <= 1.5``.
        name : str
            Group name used in reports.
        where : str
            ``"path"`` (every collocation point and knot), ``"start"`` or ``"end"``.
        """
        if where not in WHERE_CONSTRAINT:
            raise InputError(f"where must be one of {', '.join(WHERE_CONSTRAINT)}, got {where!r}")
        if not name:
            raise InputError("a custom constraint needs a name")
        return replace(self, constraints=self.constraints + (CustomConstraint(fn, str(name), where),))

    def add_cost(self, fn: Callable, weight: float = 1.0, where: str = "integral", name: str = "custom cost") -> "Problem":
        """A copy with the cost ``weight * fn(signals)`` added (integrated over the motion, or
        at its end)."""
        if where not in WHERE_COST:
            raise InputError(f"where must be one of {', '.join(WHERE_COST)}, got {where!r}")
        return replace(self, costs=self.costs + (CustomCost(fn, float(weight), str(name), where),))
