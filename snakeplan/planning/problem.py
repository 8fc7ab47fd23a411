"""What a plan is: the plan problem, its phases and the result.

The plan problem (:class:`PlanProblem`, from a problem file with a ``[goal]`` table:
:func:`load_plan_problem`), its phases (:class:`PlanPhase`) and the result (:class:`Plan`),
re-simulated in one piece as verify does (:func:`_whole_miss`).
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
from ..gaits import HermiteGait
from ..obstacles import from_data as obstacle_from_data
from ..ocp.steady import phase_gait
from ..problems import load_problem_data, problem_from_dict
from ..schema.keys import check_choice
from ..schema.problem import Problem
from ..simulate import evaluate
from ..solution import SOLUTION_FAMILY_TOL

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


@dataclass
class PlanPhase:
    """One phase of a plan: ``cycles`` cycles of one gait family moving the robot by ``leg``.

    The phase moves the robot by ``leg`` (its target, relative to the phase's start),
    starting at time ``t_start`` (s) from world pose ``pose_start``.

    ``solution`` is the phase's NLP solution: one cycle repeated ``cycles`` times
    (``repeats`` None), or, for a phase with momentum of two or more cycles, the start-up,
    steady and stopping cycles with the steady one repeated ``repeats`` = cycles - 2 times
    (:mod:`snakeplan.ocp.steady`).

    Attributes
    ----------
    family : str
        The phase's gait family (``kinematic``, ``dynamic`` or ``kinodynamic``).
    cycles : int
        The number of gait cycles n >= 1.
    leg : (3,) ndarray
        The SE(2) displacement (x, y, theta) (m, m, rad) the phase moves the robot by,
        relative to its start pose.
    solution : Solution
        The phase's NLP solution: one rest-to-rest cycle, or the three cycles a, s, b of a
        steady phase (its problem a :class:`~snakeplan.ocp.steady.SteadyPhaseProblem`).
    t_start : float
        The time (s) at which the phase starts within the plan.
    pose_start : (3,) ndarray
        The world pose (x, y, theta) (m, m, rad) the phase starts from.
    """

    family: str
    cycles: int
    leg: np.ndarray
    solution: object
    t_start: float
    pose_start: np.ndarray

    @property
    def repeats(self) -> int | None:
        """The steady cycle's repetitions, from the solution's problem.

        Returns
        -------
        int or None
            cycles - 2 for a steady phase; None when one cycle is repeated.
        """
        return _repeats(self.solution)

    @property
    def period(self) -> float:
        """The period of each of the phase's cycles.

        Returns
        -------
        float
            The cycle period T (s): a steady phase's ``cycle_period`` (a third of its
            three-cycle NLP's period), else the one-cycle solution's period.
        """
        return self.solution.problem.cycle_period if self.repeats is not None else self.solution.period

    @property
    def duration(self) -> float:
        """The phase's duration.

        Returns
        -------
        float
            ``cycles`` times ``period`` (s).
        """
        return self.cycles * self.period

    @property
    def effort(self) -> float:
        """The phase's effort term.

        Its NLP objective (the steady cycle already weighed ``repeats`` times), or one
        cycle's times the cycles.

        Returns
        -------
        float
            The effort term of the whole phase.
        """
        obj = float(self.solution.objective)
        return obj if self.repeats is not None else self.cycles * obj

    def knots(self, t0: float = 0.0):
        """Return the Hermite knots of the phase's whole curve from time ``t0``.

        Its Hermite knots, cycle after cycle (the curve closes at t0 + duration): a steady
        phase's a, s repeated ``repeats`` times, b (:func:`snakeplan.ocp.steady.phase_gait`),
        else the one cycle's knots repeated ``cycles`` times.

        Parameters
        ----------
        t0 : float
            The time (s) of the first knot.

        Returns
        -------
        breaks : (K,) ndarray
            The knot times (s), from ``t0``; the curve closes at t0 + duration.
        r : (K, m) ndarray
            The base configuration at the knots (rad).
        rdot : (K, m) ndarray
            The base rates at the knots (rad/s).
        """
        s = self.solution
        if self.repeats is not None:
            g = phase_gait(s, self.repeats)
            return t0 + g.breaks[:-1], g.knot_r, g.knot_rdot
        t = np.concatenate([t0 + c * s.period + s.t_knots for c in range(self.cycles)])
        return t, np.vstack([s.r] * self.cycles), np.vstack([s.rdot] * self.cycles)

    def gait(self) -> HermiteGait:
        """Return the phase's whole curve as one closed gait of period ``duration``.

        Returns
        -------
        HermiteGait
            The phase's knots from time 0 (:meth:`knots`), closed at ``duration`` (s).
        """
        t, r, rd = self.knots()
        return HermiteGait(np.append(t, self.duration), r, rd, name=f"{self.solution.problem.name}-phase")


@dataclass
class Plan:
    """The result of :func:`plan`: phases, or ``success = False`` with the reason.

    Attributes
    ----------
    problem : PlanProblem
        The plan problem solved.
    system : MixedSystem
        The system built from ``problem.base``.
    phases : list of PlanPhase
        The phases in order (empty for a failed plan, and for the empty plan when the start
        is the goal within the tolerance).
    success : bool
        Whether a plan was found.
    message : str
        The outcome in words: the phases and cycles, or why no plan was found.
    strategy : str
        The strategy that gave the phases (``direct``, ``turn-move-turn``, ``corridor``;
        ``none`` for the empty plan; the problem's strategy for a failed plan).
    solve_time : float
        Wall time (s) of the planning.
    iterations : int
        IPOPT iterations of the phase attempts, the closing re-aims and the joint refinement
        (the gait library's not counted).
    tried : list of str
        One line per attempt and decision, in order (what :func:`plan` passes to its
        ``progress`` callback).
    refinement : dict or None
        What the joint refinement did (None when it did not run): the sequential plan's
        effort and cycles (``effort_before``, ``cycles_before``), the effort after the joint
        solve at those cycles (``effort_same_cycles``), the final effort and cycles
        (``effort_after``, ``cycles_after``), joint solves (``solves``), IPOPT iterations
        (``iterations``), time (``time_s``, s), whether a refinement was kept
        (``accepted``), and, when the reductions were cut short or not tried, why
        (``stopped``).
    stages : dict of str -> float
        Seconds per stage: ``library``, ``corridor``, ``phase solves``, ``refinement`` and
        ``search`` (the rest; see :func:`snakeplan.planning.strategy._stages`).
    solves : int
        NLP solves the plan took: phase attempts and their corrections, the closing re-aims and
        the joint refinement's solves (the gait library's, cached, not counted).
    """

    problem: PlanProblem
    system: object
    phases: list
    success: bool
    message: str
    strategy: str
    solve_time: float
    iterations: int
    tried: list = field(default_factory=list)
    #: What the joint refinement did (None when it did not run): the sequential plan's effort
    #: and cycles (effort_before, cycles_before), the effort after the joint solve at those
    #: cycles (effort_same_cycles), the final effort and cycles, joint solves, IPOPT
    #: iterations, time (s), and whether a refinement was kept (accepted).
    refinement: dict | None = None
    #: Seconds per stage: library, phase solves, refinement, search (see :func:`_stages`).
    stages: dict = field(default_factory=dict)
    #: NLP solves the plan took: phase attempts and their corrections, the closing re-aims and
    #: the joint refinement's solves (the gait library's, cached, not counted).
    solves: int = 0

    @property
    def cycles(self) -> int:
        """The plan's gait cycles.

        Returns
        -------
        int
            The sum of the phases' cycles (0 without phases).
        """
        return sum(p.cycles for p in self.phases)

    @property
    def duration(self) -> float:
        """The plan's duration.

        Returns
        -------
        float
            The sum of the phases' durations (s).
        """
        return sum(p.duration for p in self.phases)

    @property
    def predicted_final(self) -> np.ndarray:
        """The pose the phases' targets compose to: start * leg_1 * leg_2 ...

        Returns
        -------
        (3,) ndarray
            The world pose (x, y, theta) (m, m, rad).
        """
        g = np.array(self.problem.start)
        for p in self.phases:
            g = lie.compose(g, p.leg)
        return g

    def to_gait(self) -> HermiteGait:
        """Return the whole plan as one closed base curve.

        Each phase's knots repeated per cycle (:meth:`PlanPhase.knots`), one phase after
        another.

        Returns
        -------
        HermiteGait
            The plan's curve, of period ``duration`` (s).

        Raises
        ------
        InputError
            If the plan has no phases (an unsuccessful plan has no curve).
        """
        if not self.phases:
            raise InputError("an unsuccessful plan has no curve")
        breaks, R, V = [], [], []
        t0 = 0.0
        for p in self.phases:
            t, r, rd = p.knots(t0)
            breaks.append(t)
            R.append(r)
            V.append(rd)
            t0 += p.duration
        return HermiteGait(np.append(np.concatenate(breaks), t0), np.vstack(R), np.vstack(V),
                           name=f"{self.problem.name}-plan")

    def motion(self, full_model: bool = False, start=None):
        """Return the re-simulated motion of the whole plan.

        The whole plan's curve (:meth:`to_gait`) re-simulated as one cycle with rho0 = 0,
        400 samples per gait cycle, from the start pose (or ``start``), classified with the
        solution files' family tolerances.

        Parameters
        ----------
        full_model : bool
            Re-simulate the full unreduced model instead of the reduced one.
        start : (3,) array_like, optional
            The world pose (m, m, rad) to start from; default the problem's start.

        Returns
        -------
        Motion
            The re-simulated motion (:func:`snakeplan.simulate.evaluate`).

        Raises
        ------
        InputError
            If the plan has no phases.
        """
        return evaluate(self.system, self.to_gait(), cycles=1, rho0=0.0, full_model=full_model,
                        start=self.problem.start if start is None else start,
                        samples_per_cycle=400 * max(self.cycles, 1), family_tol=SOLUTION_FAMILY_TOL)

    def goal_error(self, motion) -> float:
        """Return how far a motion's final pose is from the goal.

        Parameters
        ----------
        motion : Motion
            A re-simulated motion (:meth:`motion`).

        Returns
        -------
        float
            max(|position error| (m), |heading error mod 2 pi| (rad)) of its final pose
            (:func:`snakeplan.lie.pose_error`).
        """
        return lie.pose_error(motion.pose[-1], self.problem.goal)


def _repeats(sol):
    """Return the steady cycle's repetitions of a phase solution (None: one cycle repeated)."""
    return getattr(sol.problem, "repeats", None)


def _whole_miss(pp, system, phases):
    """Return (error, E): the phases re-simulated in one piece from the start, as verify does.

    Their final pose's error from the goal (:meth:`Plan.goal_error`) and the miss
    E = final^-1 goal.
    """
    whole = Plan(pp, system, phases, True, "", "", 0.0, 0)
    motion = whole.motion()
    return whole.goal_error(motion), lie.relative(motion.pose[-1], np.array(pp.goal))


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
