"""The parts of a gait design problem: what the gait should achieve and under which limits.

:class:`Objective` (maximize a displacement or reach a target, with the effort weight),
:class:`Limits` (the boxes on the base curve, the singularity margin, the bound on the
momentum), and the user's :class:`CustomConstraint` and :class:`CustomCost`, which
:meth:`~snakeplan.schema.problem.Problem.subject_to` and
:meth:`~snakeplan.schema.problem.Problem.add_cost` make. Each is frozen and checked on
construction; :class:`~snakeplan.schema.problem.Problem` (:mod:`snakeplan.schema.problem`)
holds them.

Units: radians and seconds for the base, metres and radians for the fiber.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import InputError, shown
from .values import (
    BOX_BOUNDS,
    EFFORT_KINDS,
    MAX_MARGIN,
    MAX_POWER,
    MAX_RHO,
    MAX_WEIGHT,
    MAX_SMOOTHING,
    MAX_WORK,
    MAXIMIZE,
    MIN_SMOOTHING,
    as_numbers,
    box_bounds,
    check_box,
    check_real,
    main_direction,
)


@dataclass(frozen=True)
class Objective:
    """What the gait should achieve.

    Frozen and checked on construction; the constructor takes the attributes below as
    keywords (all have defaults). Exactly one of ``maximize`` and ``target`` is set: with
    neither, ``maximize`` becomes ``"x"``.

    Attributes
    ----------
    maximize : str or None
        ``"x"``, ``"y"`` or ``"theta"`` (optionally prefixed ``"-"``): maximize the net
        world-frame displacement along it (m or rad). Default ``"x"`` unless a target is given.
    target : (3,) tuple of float or None
        Reach this net displacement (x, y, theta) instead (m, m, rad); three finite numbers,
        stored as floats.
    target_mode : str
        ``"equality"`` (a constraint) or ``"least_squares"`` (weighted by ``target_weights``).
    target_weights : (3,) tuple of float
        Weights of the squared errors of x, y and theta in ``"least_squares"`` mode (the cost
        is sum_i w_i (displacement_i - target_i)^2), each in [0, MAX_WEIGHT] = [0, 1e6];
        default (1, 1, 1).
    per_cycle : bool
        Maximize the displacement per cycle (True) or over all cycles.
    effort : float
        Weight of the effort term, in [0, MAX_WEIGHT] = [0, 1e6]; default 0.01. Besides
        making optima well posed it keeps the optimizer from exploiting the discretisation:
        with effort 0, "maximize x" finds knot-scale wiggles the collocation mispredicts
        (3e-3 at N = 40, not shrinking with N); with 0.1 the error is 2e-5 at N = 40.
    effort_kind : str
        What the effort term measures over one period T: ``"accel"`` (the default), (1/T)
        integral |rddot|^2 dt ((rad/s^2)^2); ``"torque"``, (1/T) integral |tau|^2 dt
        ((N m)^2), the joint torques of the reduced model; ``"work"``, the positive
        mechanical work per cycle (J), smoothed by ``work_smoothing``.
    work_smoothing : float
        eps (W) of the smooth positive part (x + sqrt(x^2 + eps^2)) / 2 the NLP integrates
        for the positive work (effort_kind ``"work"`` and ``limits.work``), in
        [1e-6, 1e3]; default 0.01. The smoothed work per cycle exceeds the exact one by at
        most m T eps / 2 (0.063 J for two joints at T = 2 pi); smaller values are closer to
        the kink IPOPT must cross (on the snakeboard's forward gait 1e-3 W took more than
        3000 iterations where 0.01 W took 77).

    Raises
    ------
    InputError
        When both ``maximize`` and ``target`` are given, ``maximize`` is not one of x, y,
        theta (optionally negated), ``target`` is not three finite numbers, ``target_mode``
        or ``effort_kind`` is unknown, or ``effort`` or ``target_weights`` is not finite or out of its range.
    """

    maximize: str | None = None
    target: tuple[float, float, float] | None = None
    target_mode: str = "equality"
    target_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    per_cycle: bool = True
    effort: float = 0.01
    effort_kind: str = "accel"
    work_smoothing: float = 0.01

    def __post_init__(self):
        """Check the fields and store them converted (see the class's Raises)."""
        if self.maximize is None and self.target is None:
            object.__setattr__(self, "maximize", "x")  # the default objective
        if self.maximize is not None and self.target is not None:
            raise InputError("an objective needs exactly one of 'maximize' and 'target'")
        if self.maximize is not None and self.maximize not in MAXIMIZE:
            raise InputError(f"objective maximize must be one of x, y, theta (optionally '-'), got {shown(self.maximize)}")
        if self.target is not None:
            t = as_numbers(self.target, 3)
            if t is None or not all(math.isfinite(v) for v in t):
                raise InputError(f"objective target must be three finite numbers (x, y, theta), got {shown(self.target)}")
            object.__setattr__(self, "target", t)
        if self.target_mode not in ("equality", "least_squares"):
            raise InputError(f"objective target_mode must be 'equality' or 'least_squares', got {shown(self.target_mode)}")
        check_real(self.effort, "objective effort", 0.0, MAX_WEIGHT)
        if self.effort_kind not in EFFORT_KINDS:
            raise InputError(f"objective effort_kind must be one of {', '.join(EFFORT_KINDS)}, "
                             f"got {shown(self.effort_kind)}")
        object.__setattr__(self, "work_smoothing", check_real(self.work_smoothing, "objective work_smoothing",
                                                              MIN_SMOOTHING, MAX_SMOOTHING, "W"))
        w = as_numbers(self.target_weights, 3)
        if w is None or not all(math.isfinite(v) and 0.0 <= v <= MAX_WEIGHT for v in w):
            raise InputError(f"objective target_weights must be three finite numbers in [0, {MAX_WEIGHT:g}], "
                             f"got {shown(self.target_weights)}")
        object.__setattr__(self, "target_weights", w)

    @property
    def direction(self) -> tuple[int, float]:
        """Index and sign of the main direction: for kino-dynamic constraints.

        The direction of ``maximize`` if set, else the target's largest component
        (:func:`~snakeplan.schema.values.main_direction`).

        Returns
        -------
        index : int
            0, 1 or 2 for x, y, theta.
        sign : float
            +1.0 or -1.0.
        """
        return main_direction(self.maximize, self.target)


@dataclass(frozen=True)
class Limits:
    """Limits on the base curve and the momentum.

    Frozen and checked on construction; the constructor takes the attributes below as
    keywords (all have defaults). Every box is a pair (low, high) with low < high, stored as
    floats; the number of pairs of a per-joint box is checked against the system when it is
    built (:meth:`Problem.build_system`, :meth:`bounds`).

    Attributes
    ----------
    alpha : (low, high) or ((low, high), ...)
        Box on the base variables (rad), held on the whole curve: one pair for every base
        variable, or one pair per base variable (in the system's base order); within
        [-MAX_ANGLE, MAX_ANGLE] = [-10, 10]. Required; default (-1.2, 1.2).
    alpha_dot : (low, high) or ((low, high), ...)
        Box on the base rates (rad/s), likewise; within [-1e3, 1e3]. Required; default
        (-2, 2).
    alpha_ddot : (low, high), ((low, high), ...) or None
        Box on the base accelerations (rad/s^2), likewise; within [-1e6, 1e6]. None (the
        default): no bound.
    singularity_margin : float
        Keep-out radius (rad) around the system's singular configurations, in [0, pi]; 0
        keeps out of none. Default 0.2.
    rho_max : float or None
        Bound on |rho| at the collocation points, in (0, 1e6]; None (the default): no bound.
    torque : (low, high), ((low, high), ...) or None
        Box on the joint torques (N m; N for a prismatic base variable) the reduced model
        gives at the collocation points, one pair for every joint or one per joint; within
        [-1e6, 1e6]. None (the default): no bound.
    power : float or None
        Bound on the magnitude of the total mechanical power sum_i tau_i rdot_i (W) at the
        collocation points, in (0, 1e9]; None (the default): no bound.
    work : float or None
        Budget of positive mechanical work per cycle (J), in (0, 1e9]: the smoothed positive
        work (an upper bound of the exact one) is held below it. None (the default): no
        budget.

    Raises
    ------
    InputError
        When a box is not a pair (or pairs) of finite numbers with low < high within its
        bound, has more than MAX_ROBOT_ITEMS pairs, ``alpha`` or ``alpha_dot`` is None, or
        ``singularity_margin``, ``rho_max``, ``power`` or ``work`` is out of its range.
    """

    alpha: tuple[float, float] = (-1.2, 1.2)
    alpha_dot: tuple[float, float] = (-2.0, 2.0)
    alpha_ddot: tuple[float, float] | None = None
    singularity_margin: float = 0.2
    rho_max: float | None = None
    torque: tuple[float, float] | None = None
    power: float | None = None
    work: float | None = None

    def __post_init__(self):
        """Check the boxes and bounds and store them converted (see the class's Raises)."""
        for key, (bound, unit) in BOX_BOUNDS.items():
            object.__setattr__(self, key, check_box(getattr(self, key), f"limits.{key}", bound, unit))
        if self.alpha is None or self.alpha_dot is None:
            raise InputError("limits.alpha and limits.alpha_dot are required: maximizing motion needs limits")
        check_real(self.singularity_margin, "limits.singularity_margin", 0.0, MAX_MARGIN, "rad")
        if self.rho_max is not None:
            check_real(self.rho_max, "limits.rho_max", 0.0, MAX_RHO, open_low=True)
        if self.power is not None:
            object.__setattr__(self, "power", check_real(self.power, "limits.power", 0.0, MAX_POWER, "W", open_low=True))
        if self.work is not None:
            object.__setattr__(self, "work", check_real(self.work, "limits.work", 0.0, MAX_WORK, "J", open_low=True))

    def bounds(self, key: str, m: int):
        """Return the bounds (low, high) of the box ``key`` for a base of m variables.

        Parameters
        ----------
        key : str
            ``"alpha"`` (rad), ``"alpha_dot"`` (rad/s), ``"alpha_ddot"`` (rad/s^2) or
            ``"torque"`` (N m).
        m : int
            Number of base variables of the system.

        Returns
        -------
        tuple of two (m,) ndarray, or None
            (low, high) of every base variable, in the box's unit; None for an unset
            alpha_ddot or torque.

        Raises
        ------
        InputError
            When a per-joint box does not have m pairs (``limits.KEY gives K boxes; the
            system has M base variables``).
        """
        return box_bounds(getattr(self, key), m, f"limits.{key}")


@dataclass(frozen=True)
class CustomConstraint:
    """A user constraint: ``fn(signals)`` returns a CasADi relation (<=, >=, ==).

    Made by :meth:`Problem.subject_to`, which checks ``where`` and ``name``.

    Attributes
    ----------
    fn : callable
        Receives the symbolic signals by name (see :meth:`Problem.subject_to`) and returns a
        CasADi relation.
    name : str
        Group name used in reports.
    where : str
        ``"path"`` (every collocation point and knot), ``"start"`` or ``"end"``.
    """

    fn: Callable
    name: str
    where: str = "path"


@dataclass(frozen=True)
class CustomCost:
    """A user cost term: ``fn(signals)`` returns a scalar CasADi expression.

    Made by :meth:`Problem.add_cost`, which checks ``where``.

    Attributes
    ----------
    fn : callable
        Receives the symbolic signals by name (see :meth:`Problem.subject_to`) and returns a
        scalar CasADi expression.
    weight : float
        Factor of the term in the NLP's objective.
    name : str
        Name of the term in reports.
    where : str
        ``"integral"`` (integrated over the motion) or ``"end"`` (at its end).
    """

    fn: Callable
    weight: float
    name: str
    where: str = "integral"
