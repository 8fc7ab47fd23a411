"""The plan problem: take the robot from a start pose to a goal pose, from a file with a ``[goal]`` table.

The plan problem (:class:`PlanProblem`: the poses, the families its phases may use, the
obstacles and the clearance, the strategy, what keeps out of the obstacles), read from a
problem file with a ``[goal]`` table by :func:`load_plan_problem`, and the choices of its
fields (:data:`PLAN_FAMILIES`, :data:`STRATEGIES`, :data:`KEEP_OUT`). Its phases and the
result of planning are :mod:`snakeplan.planning.result`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .. import lie
from ..bounds import (
    MAX_OBSTACLES,
    MAX_PLAN_CYCLES,
    MAX_PLAN_TOLERANCE,
    MAX_POSE,
    MAX_TRANSCRIBED_INTERVALS,
    check_count,
)
from ..errors import InputError, shown
from ..obstacles import from_data as obstacle_from_data
from ..problems import load_problem_data, problem_from_dict
from ..schema.keys import check_choice
from ..schema.problem import Problem

#: Families a plan may use.
PLAN_FAMILIES = ("kinematic", "dynamic", "kinodynamic")
STRATEGIES = ("auto", "direct", "turn-move-turn", "corridor")
#: What keeps out of the obstacles: the body origin; the body origin and every wheel's
#: contact point; or the whole body: origin, wheels and the links of the robot's drawing.
KEEP_OUT = ("origin", "wheels", "body")
#: Below this (m, rad) a turn or translation of turn-move-turn is skipped.
NEGLIGIBLE = 1e-9


@dataclass(frozen=True)
class PlanProblem:
    """A motion planning problem: take the robot from ``start`` to ``goal``.

    Frozen: :meth:`replace` gives a changed copy, checked again. The constructor turns
    ``goal`` and ``start`` into tuples of three floats, ``families`` into a tuple with each
    family once (in the order given) and ``obstacles`` into obstacle objects.

    Attributes
    ----------
    base : Problem
        System, period, transcription, limits, effort and solver settings shared by all
        phases (its family, objective and cycles are set per phase).
    goal, start : (3,) tuple of float
        World SE(2) poses (x, y, theta) (m, m, rad), |x| and |y| at most MAX_POSE m from the
        origin and |theta| at most MAX_POSE rad. The goal's heading is reached modulo 2 pi.
    families : tuple of str
        Gait families the phases may use (of :data:`PLAN_FAMILIES`: ``kinematic``,
        ``dynamic``, ``kinodynamic``).
    max_cycles : int
        Most cycles of one phase, 1 to MAX_PLAN_CYCLES (and ``max_cycles`` times
        ``base.intervals`` at most MAX_TRANSCRIBED_INTERVALS).
    tolerance : float
        Allowed final pose error (m and rad), in (0, MAX_PLAN_TOLERANCE], checked on the full
        unreduced model.
    obstacles : tuple of snakeplan.obstacles.Disc or Polygon
        Discs, boxes and convex polygons (or their data forms, :mod:`snakeplan.obstacles`), at
        most MAX_OBSTACLES.
    clearance : float
        Extra distance (m, >= 0) from every obstacle at the collocation points.
    junction : (m,) tuple of float or None
        The rest configuration shared by all phases (rad); default the centre of the joint box.
    strategy : str
        ``auto``, ``direct``, ``turn-move-turn`` or ``corridor`` (:data:`STRATEGIES`; see
        :mod:`snakeplan.planning`).
    keep_out : str
        ``origin``: the body origin keeps out of the obstacles; ``wheels``: the body origin
        and every wheel's contact point; ``body``: and every link of the robot's drawing
        (``wheels`` and ``body``: systems built from bodies and wheels).
    refine : bool
        Refine a plan of several phases jointly in one NLP (least total effort, then fewer
        cycles; see :mod:`snakeplan.planning`).
    name : str
        The plan's name (its phases' problems and gaits are named after it).

    Raises
    ------
    InputError
        If a pose is not three finite numbers within MAX_POSE, a family, the strategy or
        ``keep_out`` is unknown, no family is given, the tolerance, clearance, obstacle
        count or ``max_cycles`` is out of range, an obstacle is not valid, or the start or
        the goal lies inside an obstacle grown by the clearance.
    """

    base: Problem = field(default_factory=Problem)
    goal: tuple = (0.0, 0.0, 0.0)
    start: tuple = (0.0, 0.0, 0.0)
    families: tuple = PLAN_FAMILIES
    max_cycles: int = 40
    tolerance: float = 1e-3
    obstacles: tuple = ()
    clearance: float = 0.05
    junction: tuple | None = None
    strategy: str = "auto"
    keep_out: str = "origin"
    refine: bool = True
    name: str = "plan"

    def __post_init__(self):
        """Check the fields and normalise the poses, families and obstacles.

        Raises
        ------
        InputError
            If a field is not valid (see the class docstring).
        """
        lim, obj = self.base.limits, self.base.objective
        energy = [f"limits.{k}" for k in ("torque", "power", "work") if getattr(lim, k) is not None]
        energy += ["objective.effort_kind"] if obj.effort_kind != "accel" else []
        if energy:
            # the planner's steady phases and joint refinement hold only the base-curve limits
            raise InputError(f"plan problems do not take {', '.join(energy)}: torque, power and work limits "
                             "and the torque and work efforts are for gait problems (snakeplan solve)")
        for key in ("goal", "start"):
            v = getattr(self, key)
            try:
                v = tuple(float(a) for a in v)
            except (TypeError, ValueError):
                raise InputError(f"plan {key} must be three numbers (x, y, theta), got {v!r}") from None
            if len(v) != 3 or not all(math.isfinite(a) for a in v):
                raise InputError(f"plan {key} must be three finite numbers (x, y, theta), got {v!r}")
            if max(abs(v[0]), abs(v[1])) > MAX_POSE:
                raise InputError(f"plan {key} ({v[0]:g}, {v[1]:g}) is farther than {MAX_POSE:g} m from the origin")
            if abs(v[2]) > MAX_POSE:  # beyond it rounding hides any turn (verify refuses such files)
                raise InputError(f"plan {key} heading {v[2]:g} rad is beyond +-{MAX_POSE:g} rad")
            object.__setattr__(self, key, v)
        fams = tuple(self.families)
        bad = [f for f in fams if f not in PLAN_FAMILIES]
        if bad or not fams:
            raise InputError(f"unknown plan families {shown(bad) if bad else 'none'}; valid: {', '.join(PLAN_FAMILIES)}")
        object.__setattr__(self, "families", tuple(dict.fromkeys(fams)))  # each once, in the order given
        if self.strategy not in STRATEGIES:
            raise InputError(f"unknown plan strategy {self.strategy!r}; valid: {', '.join(STRATEGIES)}")
        if self.keep_out not in KEEP_OUT:
            raise InputError(f"unknown plan keep_out {self.keep_out!r}; valid: {', '.join(KEEP_OUT)}")
        if not (math.isfinite(float(self.tolerance)) and 0 < self.tolerance <= MAX_PLAN_TOLERANCE):
            # verify holds a plan file's goal to the tolerance it states: it must mean something
            raise InputError(f"plan tolerance must be in (0, {MAX_PLAN_TOLERANCE:g}] m and rad, got {self.tolerance}")
        check_count(len(self.obstacles), MAX_OBSTACLES, "goal.obstacles (their count)")
        object.__setattr__(self, "obstacles", tuple(obstacle_from_data(o, f"obstacle {k + 1}")
                                                    for k, o in enumerate(self.obstacles)))
        if not (math.isfinite(float(self.clearance)) and self.clearance >= 0):
            raise InputError(f"plan clearance must be a finite number >= 0, got {self.clearance}")
        check_count(self.max_cycles, MAX_PLAN_CYCLES, "goal.max_cycles", low=1)
        # a phase's curve (its knots, samples and keep-out rows) grows with its cycles
        if self.max_cycles * self.base.intervals > MAX_TRANSCRIBED_INTERVALS:
            raise InputError(f"key goal.max_cycles: {self.max_cycles} cycles of {self.base.intervals} intervals "
                             f"would transcribe {self.max_cycles * self.base.intervals} intervals in one phase; "
                             f"at most {MAX_TRANSCRIBED_INTERVALS} (lower max_cycles or the intervals)")
        # the robot rests at the start and at the goal, with its origin kept out of every
        # obstacle by the clearance: a pose inside one cannot be planned from or to
        for key in ("start", "goal"):
            pose = getattr(self, key)
            for k, ob in enumerate(self.obstacles):
                gap = float(ob.distance(pose[:2])[0]) - self.clearance
                if gap < 0:
                    raise InputError(f"the plan's {key} ({pose[0]:g}, {pose[1]:g}) lies inside obstacle {k + 1} "
                                     f"({ob.describe()}, grown by the clearance {self.clearance:g}); "
                                     "move it or the obstacle")

    def replace(self, **changes) -> PlanProblem:
        """Return a copy with some fields changed (:func:`dataclasses.replace`).

        Parameters
        ----------
        **changes : object
            New values of fields, by name.

        Returns
        -------
        PlanProblem
            The changed copy, checked as a new plan problem is.

        Raises
        ------
        InputError
            If a changed field is not valid (see the class docstring).
        """
        return replace(self, **changes)

    @property
    def displacement(self) -> np.ndarray:
        """The goal relative to the start: start^-1 goal on SE(2).

        Returns
        -------
        (3,) ndarray
            The displacement (x, y, theta) (m, m, rad), in the start's frame.
        """
        return lie.relative(np.array(self.start), np.array(self.goal))


def load_plan_problem(name_or_path, overrides=None):
    """Load a motion planning problem: a problem file with a [goal] table.

    See problems/README.md; the other tables give the system, period, limits and
    transcription shared by its phases. The ``[goal]`` table's keys are
    :class:`PlanProblem`'s fields, except ``pose`` (the goal pose), which is required.

    Parameters
    ----------
    name_or_path : str or path-like
        A named problem or the path of a problem file (:func:`snakeplan.problems.problem_path`).
    overrides : dict, optional
        {dotted key: value} applied to the file's data before validation (as ``--set``).

    Returns
    -------
    PlanProblem
        The plan problem, named after the base problem.

    Raises
    ------
    InputError
        If the file cannot be read or is not valid, has no ``[goal]`` table or no
        ``goal.pose``, or a ``[goal]`` value is not valid (the message names the file and key).
    """
    data, source, stem = load_problem_data(name_or_path, overrides)
    if not isinstance(data, dict) or "goal" not in data:
        raise InputError(f"{source}: not a planning problem (no [goal] table)")
    base = problem_from_dict(data, source, default_name=stem)  # checks every [goal] value by its key
    goal = data["goal"]
    if "pose" not in goal:
        raise InputError(f"{source}: key goal.pose: is required")
    if "max_cycles" in goal:  # before the planner sizes any phase by it
        check_count(goal["max_cycles"], MAX_PLAN_CYCLES, "goal.max_cycles", source, low=1)
    for key, choices in (("strategy", STRATEGIES), ("keep_out", KEEP_OUT)):
        if key in goal:
            check_choice(f"goal.{key}", goal[key], f"plan {key}", choices, source)
    families = goal.get("families", PLAN_FAMILIES)  # a list of distinct strings (schema)
    bad = [f for f in families if f not in PLAN_FAMILIES]
    if bad or not families:
        reason = f"unknown plan families {shown(bad)}" if bad else "must list at least one family"
        raise InputError(f"{source}: key goal.families: {reason}; valid: {', '.join(PLAN_FAMILIES)}")
    # the table's keys are PlanProblem's fields, except pose (the goal pose)
    kwargs = {("goal" if k == "pose" else k): (tuple(v) if isinstance(v, list) else v) for k, v in goal.items()}
    try:
        return PlanProblem(base=base, name=base.name, **kwargs)
    except InputError as exc:
        raise InputError(f"{source}: [goal]: {exc}") from None
