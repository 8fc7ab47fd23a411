"""Motion planning: from a start pose to a goal pose with a sequence of gaits.

A plan is a sequence of phases; each phase is a whole number of cycles of one closed gait of
an allowed family. All phases start and end at rest at one *junction* configuration
(r = junction, rdot = 0) with rho = 0, so consecutive phases join continuously in r, rdot
and rho, and the whole plan is itself one closed base curve. A purely kinematic gait repeats
its per-cycle displacement d exactly, so n cycles move the robot by d^n on SE(2), and a phase
needs only a one-cycle NLP with the target d = exp(log(g) / n). A phase with momentum is a
start-up cycle, n - 2 steady cycles and a stopping cycle (:mod:`snakeplan.ocp.steady`): one
NLP of three cycles whatever n is, started from the family's steady reference phase along the
leg's most demanding direction (:func:`steady_reference`, cached with the gait library).

Strategies:

``direct``
    one phase: the goal's n-th root per cycle, for the fewest n (and the allowed family)
    that the limits admit;
``turn-move-turn``
    in the spirit of Bullo & Lewis's concatenation of kinematic motions: turn towards the
    goal, translate along the body x axis, turn to the goal heading -- three phases, each
    a pure displacement per cycle;
``corridor``
    one phase per segment of a polyline around the obstacles (:mod:`snakeplan.corridor`,
    OMPL), a segment with no phase of its own split into turn-move-turn;
``auto``
    ``corridor`` when the straight line from start to goal passes an obstacle closer than the
    clearance; else ``direct``, then ``turn-move-turn`` if no direct plan exists within
    ``max_cycles``.

Obstacles (discs, boxes, convex polygons: :mod:`snakeplan.obstacles`) keep the body origin
out (``keep_out = "wheels"``: and every wheel's contact point; ``"body"``: and every link of
the robot's drawing), with a clearance; the verifier checks the re-simulated trace on a dense
grid. A phase with momentum among obstacles repeats one rest-to-rest cycle; it is solved
first without keep-out rows and kept if its re-simulated footprint keeps the clearance,
else solved again with the rows at every collocation point of every cycle
(:func:`_clear_or_kept_out`).

A sequential plan that stands is re-simulated in one piece and its last phase re-aimed by
the whole plan's miss (:func:`_closed`).

Joint refinement (``refine = True``, the default): the strategies solve the phases one after
another, each with its leg fixed; a plan of two or more phases is then refined in one NLP
(:mod:`snakeplan.ocp.multiphase`) in which only the composition of the legs must equal the
goal, so displacement is traded between the phases for the least total effort, and a phase's
cycles are removed while the others can take up its motion (fewer cycles first, then less
effort). A refinement is kept only if it re-simulates to the goal and to the phases' families
as the sequential plan was required to; otherwise the sequential plan stands. Fewer cycles
are tried for at most REFINE_MAX_SECONDS, and a plan of more than REFINE_MAX_PHASES phases is
not refined.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import lie
from ._version import __version__
from .bounds import (
    MAX_OBSTACLES,
    MAX_PLAN_CYCLES,
    MAX_PLAN_TOLERANCE,
    MAX_POSE,
    MAX_TRANSCRIBED_INTERVALS,
    check_count,
)
from .errors import InputError, SnakeplanError, shown
from .gaits import HermiteGait
from .interrupts import reraise
from .obstacles import from_data as obstacle_from_data
from .ocp.solve import solve
from .problems import load_problem_data, problem_from_dict
from .schema.keys import check_choice
from .schema.problem import Objective, Problem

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
    """Take the robot from ``start`` to ``goal``.

    Attributes
    ----------
    base : Problem
        System, period, transcription, limits, effort and solver settings shared by all
        phases (its family, objective and cycles are set per phase).
    goal, start : (x, y, theta)
        World poses (m, m, rad). The goal's heading is reached modulo 2 pi.
    families : tuple of str
        Gait families the phases may use.
    max_cycles : int
        Most cycles of one phase.
    tolerance : float
        Allowed final pose error (m and rad), checked on the full unreduced model.
    obstacles : tuple of snakeplan.obstacles.Disc or Polygon
        Discs, boxes and convex polygons (or their data forms, :mod:`snakeplan.obstacles`).
    clearance : float
        Extra distance (m) from every obstacle at the collocation points.
    keep_out : str
        ``origin``: the body origin keeps out of the obstacles; ``wheels``: the body origin
        and every wheel's contact point; ``body``: and every link of the robot's drawing
        (``wheels`` and ``body``: systems built from bodies and wheels).
    junction : (m,) or None
        The rest configuration shared by all phases (rad); default the centre of the joint box.
    strategy : str
        ``auto``, ``direct`` or ``turn-move-turn``.
    refine : bool
        Refine a plan of several phases jointly in one NLP (least total effort, then fewer
        cycles; see the module docstring).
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
        return replace(self, **changes)

    @property
    def displacement(self) -> np.ndarray:
        """The goal relative to the start, start^-1 goal (3,)."""
        return lie.relative(np.array(self.start), np.array(self.goal))


@dataclass
class PlanPhase:
    """One phase: ``cycles`` cycles moving the robot by ``leg`` (its target, relative to the
    phase's start), starting at time ``t_start`` (s) from world pose ``pose_start``.

    ``solution`` is the phase's NLP solution: one cycle repeated ``cycles`` times
    (``repeats`` None), or, for a phase with momentum of two or more cycles, the start-up,
    steady and stopping cycles with the steady one repeated ``repeats`` = cycles - 2 times
    (:mod:`snakeplan.ocp.steady`)."""

    family: str
    cycles: int
    leg: np.ndarray
    solution: object
    t_start: float
    pose_start: np.ndarray

    @property
    def repeats(self) -> int | None:
        """The steady cycle's repetitions (None: one cycle repeated), from the solution's problem."""
        return _repeats(self.solution)

    @property
    def period(self) -> float:
        """The period of each of the phase's cycles (s)."""
        return self.solution.problem.cycle_period if self.repeats is not None else self.solution.period

    @property
    def duration(self) -> float:
        return self.cycles * self.period

    @property
    def effort(self) -> float:
        """The phase's effort term: its NLP objective (the steady cycle already weighed
        ``repeats`` times), or one cycle's times the cycles."""
        obj = float(self.solution.objective)
        return obj if self.repeats is not None else self.cycles * obj

    def knots(self, t0: float = 0.0):
        """(breaks (K,), r (K, m), rdot (K, m)) of the phase's whole curve from time t0: its
        Hermite knots, cycle after cycle (the curve closes at t0 + duration)."""
        from .ocp.steady import phase_gait

        s = self.solution
        if self.repeats is not None:
            g = phase_gait(s, self.repeats)
            return t0 + g.breaks[:-1], g.knot_r, g.knot_rdot
        t = np.concatenate([t0 + c * s.period + s.t_knots for c in range(self.cycles)])
        return t, np.vstack([s.r] * self.cycles), np.vstack([s.rdot] * self.cycles)

    def gait(self) -> HermiteGait:
        """The phase's whole curve as one closed gait of period ``duration``."""
        t, r, rd = self.knots()
        return HermiteGait(np.append(t, self.duration), r, rd, name=f"{self.solution.problem.name}-phase")


@dataclass
class Plan:
    """The result of :func:`plan`: phases, or ``success = False`` with the reason."""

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
        return sum(p.cycles for p in self.phases)

    @property
    def duration(self) -> float:
        return sum(p.duration for p in self.phases)

    @property
    def predicted_final(self) -> np.ndarray:
        """start * leg_1 * leg_2 ...: the pose the phases' targets compose to."""
        g = np.array(self.problem.start)
        for p in self.phases:
            g = lie.compose(g, p.leg)
        return g

    def to_gait(self) -> HermiteGait:
        """The whole plan as one closed base curve (each phase's knots repeated per cycle)."""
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
        """The re-simulated motion of the whole plan (400 samples per gait cycle), from the
        start pose (or ``start``), classified with the solution files' family tolerances."""
        from .simulate import evaluate
        from .solution import SOLUTION_FAMILY_TOL

        return evaluate(self.system, self.to_gait(), cycles=1, rho0=0.0, full_model=full_model,
                        start=self.problem.start if start is None else start,
                        samples_per_cycle=400 * max(self.cycles, 1), family_tol=SOLUTION_FAMILY_TOL)

    def goal_error(self, motion) -> float:
        """max(|position error| (m), |heading error mod 2 pi| (rad)) of a motion's final pose."""
        return lie.pose_error(motion.pose[-1], self.problem.goal)


def plan(pp: PlanProblem, progress=None) -> Plan:
    """Plan a motion from ``pp.start`` to ``pp.goal`` (see the module docstring).

    Parameters
    ----------
    pp : PlanProblem
    progress : callable, optional
        Called with one line of text per phase solve.

    Returns
    -------
    Plan
        ``success`` is False, with a message naming what was tried, when no plan within
        ``max_cycles`` per phase satisfies the limits.
    """
    system = pp.base.build_system()
    if pp.keep_out != "origin" and pp.obstacles and system.robot is None:
        raise InputError(f"keep_out = {pp.keep_out!r} needs a system built from bodies and wheels; "
                         f"{system.name} has none")
    junction = _junction(pp, system)
    t0 = time.perf_counter()
    tried: list = []
    tally = _Tally()
    if lie.pose_error(np.array(pp.start), np.array(pp.goal)) <= pp.tolerance:
        # nothing to do: the empty plan (no phases, no curve) reaches the goal, and verifies
        return Plan(pp, system, [], True, "the start is the goal (within the tolerance): an empty plan",
                    "none", time.perf_counter() - t0, 0, ["the start is the goal within the tolerance"])

    def log(msg):
        tried.append(msg)
        if progress is not None:
            progress(msg)

    # and IPOPT's own progress during a long solve, to the same reader (not into plan.tried)
    from .ocp.solve import reporting

    with reporting(progress):
        return _plan(pp, system, junction, t0, tried, tally, log)


def _plan(pp, system, junction, t0, tried, tally, log) -> Plan:
    """:func:`plan` after its checks: the strategies, the refinement, the result."""
    g = pp.displacement
    result = None
    # with the straight line blocked, a direct plan or turn-move-turn cannot exist (their
    # paths stay near the line): the corridor search comes first
    in_way = _in_the_way(pp)
    if pp.strategy == "corridor" or (pp.strategy == "auto" and in_way):
        result = _corridor_plan(pp, system, junction, in_way, log, tally)
        strategy = "corridor"
    if result is None and pp.strategy in ("auto", "direct") and not in_way:
        result = _chain(pp, system, junction, [g], log, tally)
        strategy = "direct"
    if result is None and pp.strategy in ("auto", "turn-move-turn") and not (in_way and pp.strategy == "auto"):
        legs = _turn_move_turn(g)
        if pp.strategy == "auto" and len(legs) == 1 and lie.pose_error(legs[0], g) <= NEGLIGIBLE:
            log("turn-move-turn is the direct leg here (a pure turn or a move along the heading): not repeated")
        else:
            result = _chain(pp, system, junction, legs, log, tally)
        strategy = "turn-move-turn"
    refinement = None
    if result is not None and pp.refine and len(result) > 1:
        result, refinement = _refine(pp, system, junction, result, log, tally)
    if result is not None and len(result) > 1 and (refinement is None or not refinement["accepted"]):
        result = _closed(pp, system, junction, result, log, tally)
    elapsed = time.perf_counter() - t0
    if result is None:
        fams = ", ".join(pp.families)
        msg = (f"goal ({', '.join(f'{v:g}' for v in pp.goal)}) from ({', '.join(f'{v:g}' for v in pp.start)}) "
               f"is not reachable with {fams} gaits in at most {pp.max_cycles} cycles per phase under these "
               f"limits ({tally.solves} phase solves tried; plan.tried says why)")
        return Plan(pp, system, [], False, msg, pp.strategy, elapsed, tally.iterations, tried,
                    stages=_stages(tally, None, elapsed), solves=tally.solves)
    return Plan(pp, system, result, True, f"{len(result)} phase(s), {sum(p.cycles for p in result)} cycles",
                strategy, elapsed, tally.iterations, tried, refinement, _stages(tally, refinement, elapsed),
                tally.solves + (refinement["solves"] if refinement is not None else 0))


def _in_the_way(pp) -> list:
    """The obstacles (1-based) that the straight line start -> goal passes closer than the
    clearance: a direct or turn-move-turn plan's body origin stays near that line."""
    from .corridor import blocked

    return blocked(pp.start, pp.goal, pp.obstacles, pp.clearance) if pp.obstacles else []


def _corridor_plan(pp, system, junction, in_way, log, tally):
    """Phases along a corridor around the obstacles (:func:`snakeplan.corridor.corridor`):
    one leg per segment, its heading turned in proportion to the length travelled; a leg with
    no phase of its own is tried as turn-move-turn. None if there is no corridor or a leg fails.

    The corridor is as wide as the space allows, the widest first: the robot's whole reach
    (``keep_out`` wheels or body) plus the clearance and CORRIDOR_MARGIN, then the clearance
    and the margin, then the clearance alone; the phases' NLP rows keep the wheels and links
    out wherever the corridor is narrower than the robot."""
    from .corridor import CORRIDOR_MARGIN, corridor, reach, waypoint_poses

    t0 = time.perf_counter()
    widths = sorted({pp.clearance + reach(system, pp.base.limits, pp.keep_out) + CORRIDOR_MARGIN,
                     pp.clearance + CORRIDOR_MARGIN, pp.clearance}, reverse=True)
    W = None
    for width in widths:
        W = corridor(pp.start, pp.goal, pp.obstacles, width) if pp.obstacles else \
            np.array([pp.start[:2], pp.goal[:2]])
        if W is not None:
            break
    tally.corridor += time.perf_counter() - t0
    blocking = f" (the straight line passes obstacle {', '.join(map(str, in_way))})" if in_way else ""
    if W is None:
        log(f"corridor    none found, {pp.clearance:.3g} m wide or wider{blocking}")
        return None
    log(f"corridor    {len(W) - 2} waypoint(s), {width:.3g} m clear{blocking}: "
        + " -> ".join(f"({x:.2f}, {y:.2f})" for x, y in W) + f", {time.perf_counter() - t0:.2f} s")
    poses = waypoint_poses(W, pp.start[2], pp.goal[2])
    legs = [lie.relative(poses[k], poses[k + 1]) for k in range(len(poses) - 1)]
    return _chain(pp, system, junction, legs, log, tally, split=True)


def _turn_move_turn(g) -> list:
    """The legs turn towards g, translate along the body x axis, turn to g's heading (the
    negligible ones left out)."""
    phi1 = math.atan2(g[1], g[0]) if math.hypot(g[0], g[1]) > NEGLIGIBLE else 0.0
    d = math.hypot(g[0], g[1])
    phi2 = float(lie.wrap_angle(g[2] - phi1))
    return [np.array(v) for v in ([0, 0, phi1], [d, 0, 0], [0, 0, phi2]) if np.max(np.abs(v)) > NEGLIGIBLE]


@dataclass
class _Tally:
    """What a plan's stages add up as they run: IPOPT iterations, phase NLP solves, seconds in
    the gait library, the phase solves and the corridor search, and the last phase attempt's
    IPOPT status."""

    iterations: int = 0
    solves: int = 0
    library: float = 0.0
    phases: float = 0.0
    corridor: float = 0.0
    last_status: str = ""


def _stages(tally, refinement, elapsed) -> dict:
    """Seconds per stage of a plan: the gait library (solved or loaded), the phase solves,
    the joint refinement and the search around them (the rest)."""
    ref = float(refinement["time_s"]) if refinement is not None else 0.0
    out = {"library": tally.library, "corridor": tally.corridor, "phase solves": tally.phases, "refinement": ref}
    out["search"] = max(0.0, elapsed - sum(out.values()))
    return out


def _junction(pp, system) -> np.ndarray:
    if pp.junction is not None:
        j = np.asarray(pp.junction, dtype=float)
        if j.shape != (system.m,):
            raise InputError(f"plan junction needs {system.m} values, got {pp.junction!r}")
        return j
    lo, hi = pp.base.limits.bounds("alpha", system.m)
    return 0.5 * (lo + hi)


def _chain(pp, system, junction, legs, log, tally, split=False):
    """Solve the legs one after another (each the fewest cycles it admits); None if one fails.
    Each leg may use an equal share of the plan's tolerance (checked over its n cycles). With
    ``split``, a leg with no phase of its own is tried as turn-move-turn, the three sharing
    its tolerance."""
    phases, pose, t = [], np.array(pp.start), 0.0
    tol = 0.5 * pp.tolerance / len(legs)
    for leg in legs:
        found = _fewest_cycles(pp, system, junction, leg, pose, tol, log, tally)
        parts = [(leg, found)]
        if found is None and split:
            pieces = _turn_move_turn(leg)
            parts = [(piece, None) for piece in pieces]
        for piece, found in parts:
            if found is None:
                found = _fewest_cycles(pp, system, junction, piece, pose, tol / len(parts), log, tally)
            if found is None:
                return None
            fam, n, sol = found
            phases.append(PlanPhase(fam, n, np.asarray(piece, dtype=float), sol, t, pose.copy()))
            pose = lie.compose(pose, piece)
            t += phases[-1].duration
    return phases


#: Effort weight per family (that of the named problems). Purely kinematic motions are small
#: (0.03-0.16 m per cycle here), and with the dynamic families' 0.05 the effort term
#: outweighs them: the seeds ranked by objective then favour, and IPOPT converges to, the
#: motionless curve (measured: maximize y and theta both gave 1e-11).
FAMILY_EFFORT = {"kinematic": 0.01, "dynamic": 0.05, "kinodynamic": 0.05}

#: Cycle counts tried for a leg grow by this factor from the library's lower bound, at most
#: MAX_TRIES per family: when a family fails at n, 1.6 n and 2.6 n, the obstacle is the mix of
#: directions, not the distance (measured: the snakeboard's direct plan to (1.5, 0.5, pi/2)
#: tried 13 counts per family, 39 solves and 440 s, before turn-move-turn found 3 cycles).
GROWTH = 1.6
MAX_TRIES = 3
#: Without obstacles a leg of 2 or more cycles with momentum is one of two forms (see
#: _solve_phase), and its counts start at the smaller of their bounds. A steady phase's
#: start-up and stopping cycles together move about START_STOP_DEFICIT cycles less than the
#: library's capability (measured at N = 40, VIS kino-dynamic from the steady references, at
#: the bare bound and one above: the 10 m bench goal 240 and 31 iterations, the 5 m goal 220
#: and 21, (10, 0, 0) 91 and 25; dynamic, the 10 m goal 300 (the limit) and 43); one
#: rest-to-rest cycle repeated moves at most about REPEATED_FRACTION of it (measured: 0.53 of
#: it per cycle converges in 51-107 iterations, 0.83 and 0.96 run into the limits or are
#: infeasible).
#: Both are less favourable for dynamic phases: their capability is that of a cycle from rest
#: that need not end at rest nor keep its momentum, which moves farther than a steady or a
#: rest-to-rest dynamic cycle (measured: the 10 m bench goal's dynamic steady attempt at 1.0
#: cycles above the bare ratio reached the iteration limit at N = 40 and 60, at 1.37 above it
#: converged in 43; the 5 m goal's rest-to-rest dynamic cycle at 0.66 of the capability
#: reached the iteration limit, vis-plan-mixed's at 0.53 converged in 72).
START_STOP_DEFICIT = {"kinodynamic": 1.0, "dynamic": 1.5}
REPEATED_FRACTION = {"kinodynamic": 0.75, "dynamic": 0.55}
#: Families are searched in this order (the most capable first).
SEARCH_ORDER = ("kinodynamic", "dynamic", "kinematic")

_LIBRARY: dict = {}


def gait_library(pp, system, junction, family) -> dict:
    """The planner's gait library for a family under the plan's limits: for each body
    direction x, y, theta, (the most a one-cycle gait moves along it, a guess for phases
    along it that starts at rest at the junction). Cached per base problem, family and
    junction, in memory and on disk (:mod:`snakeplan.library_store`: a new process loads it
    instead of solving it again).

    The capability comes from the unconstrained one-cycle optimum ("maximize d", as the
    named problems), so it bounds what a gait tied to the junction can do; it sets where the
    search for a leg's cycle count starts. The guesses: for purely kinematic gaits the
    traced polygon through the junction that moves farthest along d (:func:
    `junction_kinematic_seeds`); otherwise the optimum itself, moved to start at the
    junction at rest (:func:`_rest_start`). (Maximizing d with the junction imposed stalls at
    the motionless curve: it satisfies the junction, and its gradient vanishes.) Key
    ``"seeds"``: the traced polygons, both ways round, with their one-cycle displacements
    (purely kinematic families; empty otherwise); ``"source"``: whether it was solved or
    loaded from the cache.
    """
    from .simulate import evaluate

    key = _library_key(pp, family, junction)
    if key in _LIBRARY:
        return _LIBRARY[key]
    from . import library_store

    text = _store_text(key, family)
    stored = library_store.load(text, __version__, system.m) if text is not None else None
    if stored is not None:
        stored["source"] = "loaded from the cache"
        _LIBRARY[key] = stored
        return stored
    seeds = junction_kinematic_seeds(system, junction, pp.base.limits, pp.base.period) if family == "kinematic" else []
    moves = [evaluate(system, g).displacement.as_array() for g in seeds]
    lib = {}
    for i, d in enumerate(("x", "y", "theta")):
        # (purely dynamic optima are found retraced, as the named problems do; steady ones stall)
        free = pp.base.replace(family=family, cycles=1, rho0=0.0, steady=family == "kinodynamic",
                               retrace=family == "dynamic",
                               objective=Objective(maximize=d, effort=FAMILY_EFFORT[family]),
                               name=f"{pp.name}-library-{family}-{d}")
        sol = solve(free)
        best = sol
        if family != "kinematic" and pp.base.intervals > COARSE_INTERVALS:
            best = _farther(sol, _coarse_to_fine(free), i)
        cap = _along(best, i)
        if seeds:
            k = int(np.argmax([abs(v[i]) for v in moves]))
            guess = seeds[k] if moves[k][i] >= 0 else _reversed(seeds[k])
        else:
            # the guess stays the seeded optimum's unless it is a poorer kind of gait: the
            # coarse start's optimum moves a little farther with a wider swing (measured, VIS
            # dynamic x at N = 40: 2.21 and 2.57 m; from the latter the 0.5 m box corridor's
            # momentum attempts were all infeasible, even shrunk, and no plan came in 6 min),
            # or much farther (kino-dynamic theta at N = 60: 0.27 and 0.76 rad; from the
            # former the 0.5 m goal took 3 attempts, 14 s, from the latter 1 attempt, 0.7 s)
            use = sol if sol.success and _along(sol, i) >= SEEDED_GUESS_FRACTION * cap else best
            guess = _rest_start(use.to_gait(), junction, pp.base.intervals)
        lib[d] = (cap, guess)
    # every traced polygon both ways round with its measured one-cycle displacement: purely
    # kinematic phases start from those nearest their per-cycle target (see _fewest_cycles)
    both = seeds + [_reversed(g) for g in seeds]
    lib["seeds"] = [(g, mv) for g, mv in zip(both, moves + [evaluate(system, g).displacement.as_array()
                                                           for g in both[len(seeds):]])]
    lib["source"] = "solved"
    _LIBRARY[key] = lib
    if text is not None:
        try:
            library_store.save(text, lib, __version__)
        except OSError:  # a cache that cannot be written costs the next process the solves, nothing else
            pass
    return lib


#: The library's optima with momentum are solved twice: from the problem's own seed at N, and
#: at COARSE_INTERVALS first with that optimum refined at N; the farther along the direction
#: is the capability. Which local optimum IPOPT finds from the seed depends on N (measured, VIS
#: kino-dynamic "maximize theta": 0.646 rad at N = 20, 0.463 at 30, 0.736 at 40, 0.266 at 60;
#: at 60 from the N = 20 optimum 0.755 in 67 iterations). A capability found too small
#: starts the cycle search too high and picks the wrong direction's guess.
COARSE_INTERVALS = 20
#: ... and the guess is the seeded optimum's curve if it moves at least this fraction of the
#: capability (see gait_library).
SEEDED_GUESS_FRACTION = 0.75


def _coarse_to_fine(free):
    """The one-cycle problem ``free`` solved at COARSE_INTERVALS, then at its own N from that
    optimum's curve (None when the coarse solve fails)."""
    coarse = solve(free.replace(intervals=COARSE_INTERVALS, name=f"{free.name}-coarse"))
    return solve(free.replace(guess=coarse.to_gait())) if coarse.success else None


def _along(sol, i: int) -> float:
    """How far a one-cycle solution's re-simulated motion moves along body direction i
    (0 for a failed solve)."""
    return abs(float(sol.motion.displacement.as_array()[i])) if sol.success else 0.0


def _farther(sol, other, i: int):
    """Of two solutions of one "maximize along i" problem, the one whose re-simulated
    motion moves farther along i (a failed one never)."""
    if other is None or not other.success:
        return sol
    if not sol.success:
        return other
    return other if _along(other, i) > _along(sol, i) else sol


def _store_text(key: tuple, family: str) -> str | None:
    """A library's key on disk: the in-memory key and the planner's rules for the family
    (its effort weight, the coarse start), as stable text (None: it holds callables)."""
    from . import library_store

    return library_store.key_text(key + (FAMILY_EFFORT[family], COARSE_INTERVALS, SEEDED_GUESS_FRACTION))


def _library_key(pp, family, junction) -> tuple:
    """What a family's library depends on: the base problem's structure and (since the
    structure key leaves out the numbers a built NLP takes as arguments) its limits,
    kino-dynamic fraction, rest_at and solver options; the family; the junction."""
    b = pp.base
    return (b.structure_key(), b.limits, float(b.kinodynamic_fraction), b.rest_at,
            tuple(sorted((k, repr(v)) for k, v in b.solver.items())), family, tuple(np.round(junction, 12)))


#: A steady reference phase moves REFERENCE_CYCLES cycles (start-up, REFERENCE_CYCLES - 2
#: steady, stop) a fraction of the library's one-cycle capability per cycle along one body
#: direction. As the start of a steady phase it is 2-5 times cheaper than the library's
#: rest-to-rest cycle taken three times (measured at N = 40, VIS kino-dynamic: 10 m along x
#: in 6 cycles 79 -> 25 iterations, 6 m sideways in 11 cycles 161 -> 39, (7, -7, -pi/2) in
#: 6 cycles 157 -> 34).
REFERENCE_CYCLES = 5
#: Its NLP is tried from these (fraction, guess scale) pairs in turn, each within
#: REFERENCE_MAX_SECONDS, until one converges: whether IPOPT converges from the library's
#: cycle taken three times is erratic in both (measured at N = 60, the VIS along x, y:
#: kino-dynamic at 0.6 and 0.7 300 iterations unconverged, at 0.45 and 0.5 46; dynamic at
#: 0.6 and 0.7 the wall-time limit, at 0.6 and 0.5 122 iterations). Any converged steady phase
#: along the direction serves: the phases started from it move 1.5 to 3 times as far per
#: cycle as it does.
REFERENCE_TRIES = ((0.6, 0.7), (0.45, 0.5), (0.3, 0.7), (0.3, 0.5))
REFERENCE_MAX_SECONDS = 8.0


def steady_reference(pp, system, junction, family, direction: str, log=None):
    """The steady reference phase of ``family`` along +``direction`` (one of x, y, theta):
    the three-cycle curve a, s, b (:mod:`snakeplan.ocp.steady`) of a converged steady phase
    of REFERENCE_CYCLES cycles from rest at the junction to lie.exp(REFERENCE_CYCLES *
    fraction * capability * e_direction), the first of REFERENCE_TRIES that converges, or
    None when the family cannot move along it or none does. Solved when a plan first needs
    it and cached like the library (in memory and on disk, keyed by the library's key and
    rules and its own, :func:`snakeplan.library_store.save_reference`). The reference along
    -direction is this curve traversed backwards (:func:`_reversed`): reversing time
    inverts the displacement and keeps every constraint."""
    from . import library_store
    from .ocp.steady import steady_phase_problem, three_cycle_guess

    key = _library_key(pp, family, junction) + ("steady reference", direction)
    if key in _LIBRARY:
        return _LIBRARY[key]
    # (keyed by the library's rules too: its capability and guess are where the tries start)
    text = _store_text(key + (REFERENCE_CYCLES, REFERENCE_TRIES, REFERENCE_MAX_SECONDS, PHASE_MAX_ITER), family)
    found, gait = library_store.load_reference(text, __version__, system.m) if text is not None else (False, None)
    if not found:
        cap, guess = gait_library(pp, system, junction, family)[direction]
        for fraction, scale in REFERENCE_TRIES if cap > NEGLIGIBLE else ():
            e = np.zeros(3)
            e[("x", "y", "theta").index(direction)] = REFERENCE_CYCLES * fraction * cap
            prob = steady_phase_problem(pp.base, family, junction, lie.exp(e), REFERENCE_CYCLES - 2,
                                        FAMILY_EFFORT[family], f"{pp.name}-reference-{family}-{direction}")
            prob = prob.replace(guess=three_cycle_guess(guess, scale, junction),
                                solver={"max_iter": PHASE_MAX_ITER, "max_wall_time": REFERENCE_MAX_SECONDS,
                                        **pp.base.solver})
            sol = solve(prob)
            if log is not None:
                log(f"{family:<11} steady reference along {direction} at {fraction:g} of the capability: "
                    f"{sol.iterations} it, {'converged' if sol.success else sol.return_status}")
            if _usable(sol):
                gait = sol.to_gait()
                break
        if text is not None:
            try:
                library_store.save_reference(text, gait, __version__)
            except OSError:  # (as for the library: the next process solves it again)
                pass
    _LIBRARY[key] = gait
    return gait


def _is_steady(system, family, n) -> bool:
    """A phase of n cycles is start-up, steady and stopping cycles: momentum, n >= 2."""
    return family != "kinematic" and n >= 2 and system.reduced.n_p == 1


def _repeats(sol):
    """The steady cycle's repetitions of a phase solution (None: one cycle repeated)."""
    return getattr(sol.problem, "repeats", None)


def _rest_start(gait, junction, knots: int) -> HermiteGait:
    """A guess at rest at the junction: the closed curve shifted so that its point nearest
    the junction lands on it, restarted there, and time-warped with
    phi(t) = t - T/(2 pi) sin(2 pi t / T) so that it starts and ends with zero rate."""
    T = gait.period
    ts = np.linspace(0.0, T, 400, endpoint=False)
    r, _, _ = gait.sample(ts)
    k = int(np.argmin(np.linalg.norm(r - junction, axis=1)))
    shift, t_star = junction - r[k], ts[k]
    t = np.linspace(0.0, T, knots + 1)
    phi = t - T / (2 * np.pi) * np.sin(2 * np.pi * t / T)
    dphi = 1.0 - np.cos(2 * np.pi * t / T)
    rr, rd, _ = gait.sample(np.mod(t_star + phi[:-1], T))
    return HermiteGait(t, rr + shift, rd * dphi[:-1, None], name=f"{gait.name}-at-rest")


def _phase_problem(pp, system, junction, family, cycles, objective, name) -> Problem:
    """``cycles`` cycles of a closed gait of ``family``, from rest at the junction with
    rho = 0 to rest with rho = 0 (so that phases join continuously in r, rdot and rho)."""
    prob = pp.base.replace(family=family, cycles=cycles, rho0=0.0, steady=False, retrace=False,
                           objective=objective, name=name, rest_at=tuple(float(v) for v in junction))
    if family != "kinematic" and system.reduced.n_p == 1:
        prob = prob.subject_to(_rho_zero, name="rho = 0 at the end of the phase", where="end")
    return prob


def _rho_zero(s):
    """rho = 0 (one function for every phase: custom constraints are compared by identity, so
    phases of one structure share a transcription and an IPOPT instance)."""
    return s.rho == 0.0


def junction_kinematic_seeds(system, junction, limits, period) -> list:
    """Purely kinematic closed curves through the junction, at rest there and at every
    corner: the paper's polygons of rho_dot = 0 integral curves (loops A B -A -B and
    figure-eights, A and B the two null directions at the junction), each leg traced along
    its field and traversed from rest to rest, so the corners cost no momentum."""
    from .analysis import kinematic_directions
    from .ocp.seeds import trace_kinematic

    if system.m != 2 or system.reduced.n_p != 1:
        return []
    dirs = kinematic_directions(system, junction[None, :])[0]
    if np.any(np.isnan(dirs)):
        return []
    lo, hi = limits.bounds("alpha", system.m)
    half = float(np.min(0.5 * (hi - lo)))  # leg lengths: the narrower joint's half box
    A, B = dirs
    table = {"A": A, "-A": -A, "B": B, "-B": -B}
    words = {"loop": "A B -A -B", "loop-rev": "B A -B -A", "eight-A": "A B -A -B -A B A -B",
             "eight-B": "B A -B -A -B A B -A"}
    out = []
    for label, word in words.items():
        for size in (0.25, 0.45):
            legs, P = [], junction.copy()
            for t in word.split():
                seg = trace_kinematic(system, P[None, :], table[t][None, :], np.array([size * half]))[0]
                legs.append(seg)
                P = seg[-1]
            if any(np.any(np.isnan(seg)) or np.any(seg < lo) or np.any(seg > hi) for seg in legs):
                continue
            legs[-1][-1] = junction  # close the last corner exactly (the traced legs miss by ~1e-3)
            out.append(_rest_to_rest(legs, period, f"junction-{label}-{size:g}"))
    return out


def _rest_to_rest(legs, period, name) -> HermiteGait:
    """A Hermite curve through the traced legs (each (s + 1, 2)), equal time per leg, at rest
    at every corner, with central-difference rates inside the legs."""
    dt = period / len(legs) / (legs[0].shape[0] - 1)
    R, V = [], []
    for seg in legs:
        rates = np.zeros_like(seg)
        rates[1:-1] = (seg[2:] - seg[:-2]) / (2 * dt)
        R.append(seg[:-1])
        V.append(rates[:-1])
    R, V = np.vstack(R), np.vstack(V)
    return HermiteGait(np.arange(R.shape[0] + 1) * dt, R, V, name=name)


def _fewest_cycles(pp, system, junction, leg, pose, tol, log, tally):
    """(family, n, Solution) with the fewest cycles n found for this leg over the allowed
    families. Each family's cycle counts start at the lower bound its gait library gives,
    n >= r = max_i |log(leg)_i| / capability_i (for momentum without obstacles, r >= 1: the
    smaller of r / REPEATED_FRACTION and r + START_STOP_DEFICIT, both per family), and grow by GROWTH,
    MAX_TRIES of them up to max_cycles. All families' counts are tried in one sequence by n (ties: the most capable
    family first), so the first phase found has the fewest cycles of all the counts tried,
    and a family whose count is beaten costs no attempt (measured, VIS to (4.47, 2.24, pi/4)
    at N = 60: kino-dynamic fails at 3, dynamic succeeds at 3, kino-dynamic 5 not tried)."""
    v = lie.log(leg)
    need = np.abs(v)
    candidates = []
    for fam in sorted(pp.families, key=SEARCH_ORDER.index):
        t_lib = time.perf_counter()
        lib = gait_library(pp, system, junction, fam)
        tally.library += time.perf_counter() - t_lib
        caps = np.array([lib[d][0] for d in ("x", "y", "theta")])
        if np.any((need > NEGLIGIBLE) & (caps <= NEGLIGIBLE)):
            log(f"{fam:<11} cannot move along {', '.join(d for d, a, c in zip(('x', 'y', 'theta'), need, caps) if a > NEGLIGIBLE and c <= NEGLIGIBLE)}")
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = float(np.max(np.where(need > NEGLIGIBLE, need / caps, 0.0)))
        n = max(1, math.ceil(ratio - 1e-9))
        if _is_steady(system, fam, n) and not pp.obstacles:
            n = max(n, min(math.ceil(ratio / REPEATED_FRACTION[fam] - 1e-9),
                           math.ceil(ratio + START_STOP_DEFICIT[fam] - 1e-9)))
        elif fam in REPEATED_FRACTION and pp.obstacles:
            # with obstacles a phase is one cycle repeated, which moves at most that fraction of
            # the library's capability (measured, VIS box corridor at N = 40: the 2 m leg in one
            # or two cycles, 0.97 and 0.49 of it for kino-dynamic, four attempts failed in 13 s)
            n = max(n, math.ceil(ratio / REPEATED_FRACTION[fam] - 1e-9))
        if n > pp.max_cycles:
            log(f"{fam:<11} needs >= {n} cycles (library: {', '.join(f'{c:.3g}' for c in caps)} per cycle; "
                f"limit {pp.max_cycles})")
            continue
        # the guess: the library gait of the most demanding direction, reversed for negative legs
        i = int(np.argmax(np.where(caps > 0, need / np.maximum(caps, 1e-300), 0.0)))
        direction = ("x", "y", "theta")[i]
        guess = lib[direction][1]
        if v[i] < 0:
            guess = _reversed(guess)
        # and a steady phase's, the family's steady reference along that direction
        steady_guess = functools.partial(_steady_guess, pp, system, junction, fam, direction, v[i] < 0, log, tally)
        for _ in range(MAX_TRIES):
            candidates.append((n, SEARCH_ORDER.index(fam), fam, lib, guess, need[i] / caps[i], steady_guess))
            n = max(n + 1, math.ceil(GROWTH * n))
            if n > pp.max_cycles:
                break
    for n, _, fam, lib, guess, fraction, steady_guess in sorted(candidates, key=lambda c: c[:2]):
        guesses = [guess]
        if fam == "kinematic" and lib["seeds"]:
            guesses = _nearest_seeds(lib["seeds"], lie.root(leg, n), KINEMATIC_GUESSES)
        for g in guesses:
            t_ph, t_lib = time.perf_counter(), tally.library
            sol = _solve_phase(pp, system, junction, fam, leg, n, pose, tol, g, log, tally, steady_guess, fraction)
            tally.phases += time.perf_counter() - t_ph - (tally.library - t_lib)  # (a steady reference is library)
            if sol is not None:
                return fam, n, sol
            if len(guesses) == 1 and pp.obstacles and tally.last_status == "Infeasible_Problem_Detected" \
                    and fam != "kinematic":
                # IPOPT found the keep-out rows infeasible from this guess: a cycle that moves
                # a fraction of the most one cycle can start from the optimum's curve shrunk
                # about the junction, and its swing shrinks with it
                guesses.append(_shrunk(guess, _guess_scale(fraction / n), junction))
    return None


#: Purely kinematic phases try this many traced polygons at each cycle count, nearest their
#: per-cycle target first. Which polygon converges is not predictable (measured: (0.3, 0, 0)
#: in 4 cycles at N = 40 from the 16 polygons: 7 converge to a verified kinematic phase, 9
#: fail or measure kino-dynamic; the one moving farthest along x, the only guess before,
#: reaches the iteration limit, the nearest converges in 124 iterations).
KINEMATIC_GUESSES = 3


def _nearest_seeds(seeds, target, k: int) -> list:
    """The k gaits of ``seeds`` = [(gait, one-cycle displacement (3,))] whose displacement
    is nearest ``target`` (Euclidean in (x, y, theta): m and rad, both of order 0.1 here)."""
    dist = [float(np.linalg.norm(np.asarray(mv) - np.asarray(target))) for _, mv in seeds]
    return [seeds[i][0] for i in np.argsort(dist, kind="stable")[:k]]


#: The shrunk guess of a repeated cycle (with obstacles, after IPOPT found the keep-out rows
#: infeasible from the library's curve; measured on a 0.5 m box corridor at N = 40: from the
#: library curve, whose swing is 1.2 m, every momentum attempt infeasible and no plan in 6
#: min; shrunk, 4 dynamic cycles in 22 s): its excursion from the junction
#: scaled by sqrt(f), f the fraction of the library's capability that one cycle must move
#: (a geometric phase grows with the area a curve encloses), within these bounds.
GUESS_SCALE_BOUNDS = (0.4, 1.0)


def _guess_scale(fraction: float) -> float:
    lo, hi = GUESS_SCALE_BOUNDS
    return float(np.clip(math.sqrt(max(fraction, 0.0)), lo, hi))


def _shrunk(gait, scale: float, about) -> HermiteGait:
    """The closed Hermite curve with its excursion from ``about`` (m,) scaled by ``scale``."""
    b = gait.breaks
    r, rd, _ = gait.sample(b[:-1])
    about = np.asarray(about, dtype=float)
    return HermiteGait(b, about + scale * (r - about), scale * rd, name=f"{gait.name}-x{scale:.2f}")


def _reversed(gait) -> HermiteGait:
    """The same closed Hermite curve traversed backwards, exactly (same knots, mirrored in
    time; rates change sign): its geometric phase changes sign."""
    T, b = gait.period, gait.breaks
    r, rd, _ = gait.sample(np.mod(b[::-1][:-1], T))
    return HermiteGait(T - b[::-1], r, -rd, name=f"{gait.name}-reversed")


#: IPOPT iterations of one phase attempt unless the plan's solver table sets max_iter (measured
#: at N = 40: converged attempts took 20-250 iterations, the snakeboard's 1.25 rad turn in one
#: cycle 250; failed ones ran on to IPOPT's 500).
PHASE_MAX_ITER = 300
#: Steady attempts stop sooner: from a steady reference, those that converged took 13-60
#: iterations (two of 40 measured took 107 and 146); those that did not ran on to 300, 6-13 s
#: each at N = 60, where one more cycle converges in 20-50.
STEADY_MAX_ITER = 120
#: ... and this many seconds: a diverging attempt can spend minutes in MUMPS refactorizing an
#: ill-conditioned KKT matrix with ever more memory (measured: vis-plan-mixed at N = 60, its
#: first steady attempt from the unscaled library gait, > 5 min in 100 iterations; a
#: converged attempt takes 0.5-7 s there, a converged joint refinement with obstacles 1.5-12 s
#: at N = 40; one that ran into the former 30 s limit had not converged).
PHASE_MAX_SECONDS = 20.0
#: ... and this many for one repeated cycle: a one-cycle NLP (converged attempts at N = 60
#: take 0.5-3 s, with keep-out rows 1-3 s; the VIS's 5 m goal in 3 cycles ran into 20 s
#: unconverged, and so did a 2-cycle leg around a disc with the rows).
REPEATED_MAX_SECONDS = 8.0
#: Steady phases start from the library's rest-to-rest gait three times, its excursion from
#: the junction scaled by this: the steady cycles coast, so they need less than the one-cycle
#: optimum (measured, vis-plan-mixed at N = 60, 3 cycles: unscaled 1.0 stalls (wall-time
#: limit), 0.7 and 0.5 converge in 166 and 181 iterations).
STEADY_GUESS_SCALE = 0.7


def _steady_guess(pp, system, junction, family, direction, negative, log, tally):
    """The start of a steady phase along -``direction`` (``negative``) or +``direction``:
    the family's steady reference, or None; its solve counts as library time."""
    t = time.perf_counter()
    ref = steady_reference(pp, system, junction, family, direction, log)
    tally.library += time.perf_counter() - t
    return None if ref is None else _reversed(ref) if negative else ref


def _solve_phase(pp, system, junction, family, leg, n, pose, tol, guess, log, tally, steady_guess=None,
                 fraction=0.0):
    """A phase of n cycles of ``family`` that moves the robot by ``leg``, or None.

    A phase with momentum of n >= 3 cycles is first tried as start-up, n - 2 steady and
    stopping cycles (:mod:`snakeplan.ocp.steady`): one NLP of three cycles whatever n is,
    with the steady cycle coasting at the momentum it keeps (n = 2: second). Otherwise
    (purely kinematic phases, one cycle, obstacles, n = 2 first, or the steady NLP failed)
    one rest-to-rest cycle with the per-cycle target leg^(1/n) is solved and repeated: it
    repeats exactly (rho returns to 0 each cycle). Obstacles are kept out along all n
    cycles. Accepted when the phase, re-simulated in one piece, reaches the leg within
    ``tol`` and measures as its family. ``guess``: a one-cycle gait; ``steady_guess``: a
    callable giving a steady phase's start (a three-cycle curve, or None: ``guess`` three
    times, :func:`snakeplan.ocp.steady.three_cycle_guess`). ``fraction``: the leg's need over
    the library's capability (its most demanding direction); a phase that can be steady is
    not also tried as one cycle repeated when fraction / n is beyond REPEATED_FRACTION
    (measured, such attempts fail in 4-8 s)."""
    if pp.obstacles and family != "kinematic":
        return _clear_or_kept_out(pp, system, junction, family, leg, n, pose, tol, guess, log, tally)
    if not _is_steady(system, family, n):
        return _attempt(pp, system, junction, family, leg, n, pose, tol, guess, log, tally, steady=False)[0]
    # two cycles: start-up and stop with no steady cycle between, which one cycle of half the
    # leg, repeated, often does as well from an NLP a third the size (measured, VIS to (1,
    # 0.5, pi/4) at N = 40: steady 300 iterations in 14 s without converging, repeated 41
    # iterations in 0.6 s): the repeated cycle first
    order = (False, True) if n == 2 else (True, False)
    for steady in order if fraction / n <= REPEATED_FRACTION[family] else (True,):
        start = guess
        if steady and steady_guess is not None:
            start = steady_guess() or guess
        sol, _ = _attempt(pp, system, junction, family, leg, n, pose, tol, start, log, tally, steady=steady)
        if sol is not None:
            return sol
    return None


def _clear_or_kept_out(pp, system, junction, family, leg, n, pose, tol, guess, log, tally):
    """A phase with momentum among obstacles: one cycle repeated n times, solved first without
    the keep-out rows (a smaller NLP that converges where it can); kept if its footprint along
    the re-simulation that accepted it (400 samples per cycle) stays the clearance clear of
    every obstacle, else solved again with the rows, from it and then from ``guess``. None,
    without the rows, if the phase cannot be had even without them."""
    from .obstacles import footprint_clearance

    free, m = _attempt(pp.replace(obstacles=()), system, junction, family, leg, n, pose, tol, guess, log, tally,
                       steady=False)
    if free is None:
        return None
    gap = footprint_clearance(pp.obstacles, m.pose, m.r, system.robot, pp.keep_out)
    if gap >= pp.clearance:
        log(f"{family:<11} n = {n:3d}  clear of the obstacles by {gap:.3f} m without keep-out rows")
        return free
    log(f"{family:<11} n = {n:3d}  comes within {gap:+.3f} m of an obstacle: again with keep-out rows")
    kept, _ = _attempt(pp, system, junction, family, leg, n, pose, tol, free, log, tally, steady=False,
                       max_iter=ROWS_FROM_FREE_MAX_ITER)
    if kept is None:
        # a free cycle that runs deep into an obstacle can be a poor start for the rows, which
        # must push it out, and the guess it came from a better one (measured, VIS around a
        # disc at N = 40: 2 cycles from the free one, 0.096 m deep, reached the iteration limit,
        # from the guess converged; over that detour and the three bench scenes the free
        # solution first took 0-4 s less in all than the guess first)
        kept, _ = _attempt(pp, system, junction, family, leg, n, pose, tol, guess, log, tally, steady=False)
    return kept


#: IPOPT iterations of the attempt with keep-out rows from the free phase: those that
#: converged took 16-190 (most under 110), those that did not ran on to 300 at about 25 ms
#: an iteration at N = 40, where the guess's attempt costs a third of that (measured: with
#: 150, the detour test's phase solves 21 -> 14-15 s, the VIS bench scenes' 0-8 s less).
ROWS_FROM_FREE_MAX_ITER = 150


#: A converged phase whose re-simulation misses its leg by more than the tolerance but less
#: than CORRECTABLE (m, rad) misses by the collocation error (1e-3 to 3e-3 over a few cycles
#: at N = 40): it is solved again, warm, for the leg pre-compensated by the miss, at most
#: MAX_CORRECTIONS times (see :func:`_attempt`).
CORRECTABLE = 0.05
MAX_CORRECTIONS = 2


def _attempt(pp, system, junction, family, leg, n, pose, tol, guess, log, tally, steady, max_iter=None):
    """One NLP of :func:`_solve_phase`: steady (a s^(n-2) b) or one cycle repeated n times
    (``max_iter``: see :func:`_attempt_problem`). Returns (Solution, its re-simulated motion
    from the world pose ``pose``), or (None, None) if the phase was not reached.

    The NLP's displacement A (its aim, at first the leg L) and the re-simulated one M differ
    by the collocation error. When only that keeps M from L, the NLP is solved again from its
    solution for the aim A M^-1 L (the miss, in the body frame, added to the aim), a fixed
    point iteration that converges as fast as M depends smoothly on A. The phase records
    the leg L it reaches; its solution's problem carries the aim."""
    from .ocp.steady import phase_gait
    from .simulate import evaluate
    from .solution import SOLUTION_FAMILY_TOL

    aim, ok, why, iters = np.asarray(leg, dtype=float), False, "", 0
    for correction in range(MAX_CORRECTIONS + 1):
        prob = _attempt_problem(pp, system, junction, family, aim, n, pose, guess, steady, max_iter)
        sol = solve(prob)
        tally.solves += 1
        tally.iterations += sol.iterations
        tally.last_status = sol.return_status
        iters += sol.iterations
        if not _usable(sol):
            why = sol.return_status if correction == 0 else f"correction {correction}: {sol.return_status}"
            break
        gait = phase_gait(sol, n - 2) if steady else sol.to_gait()
        m = evaluate(system, gait, cycles=1 if steady else n, rho0=0.0, start=pose, family_tol=SOLUTION_FAMILY_TOL)
        M = m.displacement.as_array()
        err = lie.pose_error(M, leg)
        ok = err <= tol and m.family == family
        fixes = f" + {correction} correction{'s' if correction > 1 else ''}" if correction else ""
        why = f"{iters} it{fixes}, {n}-cycle error {err:.1e}, measured {m.family}"
        if ok or m.family != family or err > CORRECTABLE:
            break
        aim = lie.compose(aim, lie.relative(M, leg))
        guess = sol
    shape = f"start-up, steady x {n - 2}, stop" if steady else "per cycle"
    target = np.asarray(leg, dtype=float) if steady else lie.root(leg, n)
    log(f"{family:<11} n = {n:3d}  target ({', '.join(f'{v:+.4f}' for v in target)}) {shape}: "
        f"{'ok' if ok else 'no'} ({why})")
    return (sol, m) if ok else (None, None)


def _usable(sol) -> bool:
    """Whether a phase NLP's result is worth re-simulating: IPOPT converged, or stopped at its
    'acceptable' level (its acceptable_tol, 1e-6 unless the solver table says otherwise). A
    phase is accepted by its re-simulation, not by IPOPT's status (measured at N = 60: steady
    attempts and references that ended acceptable after 140 iterations, rejected before)."""
    return sol.success or sol.return_status == "Solved_To_Acceptable_Level"


def _attempt_problem(pp, system, junction, family, aim, n, pose, guess, steady, max_iter=None):
    """The NLP of one attempt: a steady phase for the leg ``aim``, or one cycle for its n-th
    root with the obstacles kept out along all n cycles; ``guess`` a gait or a Solution (a
    steady phase's: of three cycles, or one cycle taken three times); ``max_iter`` instead
    of the attempt's own iteration limit."""
    from .ocp.steady import steady_phase_problem, three_cycle_guess
    from .solution import Solution

    if steady:
        prob = steady_phase_problem(pp.base, family, junction, aim, n - 2, FAMILY_EFFORT[family],
                                    f"{pp.name}-{family}-{n}")
        if not isinstance(guess, Solution) and guess.period < 2 * float(pp.base.period):
            guess = three_cycle_guess(guess, STEADY_GUESS_SCALE, junction)
        prob = prob.replace(guess=guess)
    else:
        target = lie.root(aim, n)
        obj = Objective(target=tuple(float(v) for v in target), target_mode="equality", effort=FAMILY_EFFORT[family])
        prob = _phase_problem(pp, system, junction, family, 1, obj, f"{pp.name}-{family}-{n}").replace(guess=guess)
        for k, ob in enumerate(pp.obstacles):
            W = pose.copy()
            for _ in range(n):
                prob = prob.subject_to(_keep_out(W, ob, pp.clearance, system.robot, pp.keep_out),
                                       name=f"obstacle {k + 1}", where="path")
                W = lie.compose(W, target)
    # an attempt that has not converged by then rarely does: the search tries another count
    seconds = PHASE_MAX_SECONDS if steady else REPEATED_MAX_SECONDS
    iters = max_iter or (STEADY_MAX_ITER if steady else PHASE_MAX_ITER)
    return prob.replace(solver={"max_iter": iters, "max_wall_time": seconds, **pp.base.solver})


def _closed(pp, system, junction, phases, log, tally):
    """The sequential phases, re-simulated in one piece as verify does, within half the plan's
    tolerance of the goal: a phase ends with rho = 0 only to the collocation error, and the
    rest carries into the next phase (measured: two phases 1e-4 from their legs, 4.5e-3 from
    the goal in one piece). Otherwise the last phase is solved again, warm, for its aim
    pre-compensated by the whole plan's miss E = final^-1 goal (A <- A E), at most
    MAX_CORRECTIONS times; the best plan found is returned (verify judges it)."""
    from .simulate import evaluate
    from .solution import SOLUTION_FAMILY_TOL

    t0 = time.perf_counter()
    err, E = _whole_miss(pp, system, phases)
    best = (err, phases)
    last = phases[-1]
    steady = last.repeats is not None
    target = np.asarray(last.solution.problem.objective.target, dtype=float)
    aim = target if steady else lie.power(target, last.cycles)
    for k in range(MAX_CORRECTIONS):
        if best[0] <= 0.5 * pp.tolerance:
            break
        aim = lie.compose(aim, E)
        prob = _attempt_problem(pp, system, junction, last.family, aim, last.cycles, last.pose_start,
                                last.solution, steady)
        sol = solve(prob)
        tally.solves += 1
        tally.iterations += sol.iterations
        if not _usable(sol):
            log(f"closing     phase {len(phases)}: no ({sol.return_status})")
            break
        ph = PlanPhase(last.family, last.cycles, last.leg, sol, last.t_start, last.pose_start)
        if evaluate(system, ph.gait(), cycles=1, rho0=0.0, family_tol=SOLUTION_FAMILY_TOL).family != last.family:
            log(f"closing     phase {len(phases)}: no (measured another family)")
            break
        err, E = _whole_miss(pp, system, phases[:-1] + [ph])
        log(f"closing     phase {len(phases)}: the whole plan misses by {best[0]:.1e}; corrected: {err:.1e} "
            f"({sol.iterations} it)")
        if err < best[0]:
            best = (err, phases[:-1] + [ph])
    tally.phases += time.perf_counter() - t0  # (a phase solve, and the re-simulations that judge it)
    return best[1]


def _whole_miss(pp, system, phases):
    """(error, E): the phases re-simulated in one piece from the start, as verify does; their
    final pose's error from the goal (:meth:`Plan.goal_error`) and the miss E = final^-1 goal."""
    whole = Plan(pp, system, phases, True, "", "", 0.0, 0)
    motion = whole.motion()
    return whole.goal_error(motion), lie.relative(motion.pose[-1], np.array(pp.goal))


#: At most this many joint solves try a plan with one cycle fewer (each takes one cycle from
#: one phase, the longest first; a phase of one cycle is dropped).
MAX_REDUCTIONS = 4
#: ... and none starts once the refinement has taken this long (s): each joint solve with
#: obstacles takes 5-20 s, and the reductions are polish on a plan that already reaches the
#: goal (measured at N = 40: the snakeboard around a disc, 9 -> 7 cycles in 75 s of
#: refinement, 12 s of it the first joint solve). ``plan.refinement`` says when it stopped them.
REFINE_MAX_SECONDS = 30.0
#: ... and a reduction's IPOPT stops when that budget is spent, but not before this many
#: seconds (s): the reductions that converged on the VIS bench scenes took 1.1-3.9 s of IPOPT
#: but one (12.8 s) at N = 40 and 2.1-3.9 s at N = 60; one that began just before 30 s ran
#: on to 44 s of refinement, for nothing.
REFINE_MIN_SECONDS = 5.0
#: A plan of more phases is not refined: its joint NLP costs many times the phases' own solves
#: and rarely converges (measured, snakeboard at N = 40, from phases solved in 3.8 and 4.5 s:
#: around a disc, 9 phases, the joint solve converged after 24 s to a phase of another family;
#: past three discs, 12 phases, 114 iterations in 20 s, unconverged).
REFINE_MAX_PHASES = 6


def _refine(pp, system, junction, phases, log, tally):
    """Refine a sequential plan in one NLP: the least total effort with only the composed
    displacement fixed, then one cycle fewer at a time while a joint solve still reaches the
    goal. Returns (phases, record); the sequential phases stand if no joint solve succeeds."""
    t0 = time.perf_counter()
    record = {"effort_before": _effort(phases), "cycles_before": sum(p.cycles for p in phases),
              "solves": 0, "iterations": 0, "accepted": False}
    if len(phases) > REFINE_MAX_PHASES:
        record.update(effort_same_cycles=None, effort_after=record["effort_before"],
                      cycles_after=record["cycles_before"], time_s=time.perf_counter() - t0,
                      stopped=f"not tried: {len(phases)} phases, more than the {REFINE_MAX_PHASES} refined jointly")
        log(f"joint       {record['stopped']}")
        return phases, record
    best, worth_fewer = _joint(pp, system, junction, [(p.family, p.cycles, p.solution) for p in phases], log, record)
    # the trade alone, at the sequential plan's cycles
    record["effort_same_cycles"] = None if best is None else _effort(best)
    # fewer cycles, from the joint plan (or the sequential one if the joint solve converged but
    # missed the goal: with fewer cycles less collocation error accumulates). If IPOPT did not
    # converge at the sequential cycles, where the sequential plan is a feasible start, fewer
    # cycles are harder still (measured: the snakeboard around a disc, 9 phases, 5 joint
    # solves in 122 s, none converged), and a phase measured of another family stays so with
    # fewer: no reductions are tried
    current = best if best is not None else phases
    tries = 0
    improved = worth_fewer
    if not improved:
        log("joint       no fewer cycles tried: at the sequential cycles the joint NLP did not converge "
            "or a phase measured another family")
    while improved and tries < MAX_REDUCTIONS:
        improved = False
        if time.perf_counter() - t0 > REFINE_MAX_SECONDS:
            record["stopped"] = f"no more tries after {REFINE_MAX_SECONDS:g} s"
            log(f"joint       no further reductions: the refinement has taken over {REFINE_MAX_SECONDS:g} s")
            break
        for i in sorted(range(len(current)), key=lambda i: -current[i].cycles):
            items = [(p.family, p.cycles, p.solution) for p in current]
            fam, n, sol = items[i]
            if n == 1 and len(items) == 1:
                continue
            if n == 1:
                del items[i]
            else:
                items[i] = (fam, n - 1, sol)
            if not _within_reach(pp, system, junction, items):
                log(f"joint       {' + '.join(f'{n} {fam}' for fam, n, _ in items)}: not tried (beyond the "
                    "gait library's capabilities)")
                continue
            tries += 1
            # (and it ends by the budget: IPOPT gets the time left, at least REFINE_MIN_SECONDS)
            left = max(REFINE_MIN_SECONDS, REFINE_MAX_SECONDS - (time.perf_counter() - t0))
            fewer, _ = _joint(pp, system, junction, items, log, record, seconds=min(PHASE_MAX_SECONDS, left))
            if fewer is not None:
                best = current = fewer
                improved = True
                break
            if tries >= MAX_REDUCTIONS or time.perf_counter() - t0 > REFINE_MAX_SECONDS:
                break
    tally.iterations += record["iterations"]
    record["time_s"] = time.perf_counter() - t0
    if best is None:
        record.update(effort_after=record["effort_before"], cycles_after=record["cycles_before"])
        return phases, record
    record.update(accepted=True, effort_after=_effort(best), cycles_after=sum(p.cycles for p in best))
    return best, record


def _within_reach(pp, system, junction, items) -> bool:
    """Whether phases of these (family, cycles, _) can turn the robot from the start heading
    to the goal's by the gait library's capabilities: headings add on SE(2), and a cycle of
    family f turns the robot by at most cap_theta(f), the most the library's optimum turns (the
    bound a leg's cycle count starts from; a local optimum, so a bound as good as it is).
    Translations have no such bound: the library's optima move along x or y alone, and a
    cycle that turns as it moves goes farther (measured, snakeboard at N = 40: one
    kino-dynamic cycle moved 1.58 m to (1.5, 0.5, pi/2), its library's x optimum 1.19 m).
    (Measured, VIS around a disc at N = 40: a 1-cycle plan for a pi/4 turn, where the library
    turns 0.736 rad per cycle, two joint solves failed in 19 s.)"""
    turn = abs(float(lie.wrap_angle(pp.goal[2] - pp.start[2])))
    can_turn = sum(n * gait_library(pp, system, junction, fam)["theta"][0] for fam, n, _ in items)
    return turn <= can_turn + 1e-9


def _effort(phases) -> float:
    """The plan's total effort: each phase's cycles times its per-cycle effort term (the phase
    NLPs' objective: their targets are constraints, and every transcribed cycle follows the
    same base curve, whose effort is integrated over one period)."""
    return float(sum(p.effort for p in phases))


def _joint(pp, system, junction, items, log, record, seconds=PHASE_MAX_SECONDS):
    """One joint solve of the phases ``items`` = [(family, cycles, Solution to start from)],
    IPOPT stopped after ``seconds``: (the refined PlanPhases, or None unless IPOPT converged
    and every phase, re-simulated, is of its family and the phases compose to the goal within
    half the plan's tolerance; whether fewer cycles are worth trying from here: IPOPT
    converged and every phase is of its family)."""
    label = " + ".join(f"{n} {fam}" for fam, n, _ in items)
    try:
        return _joint_solve(pp, system, junction, items, label, log, record, seconds)
    except (RuntimeError, SnakeplanError) as exc:
        # a failed refinement is not a failed plan: the sequential phases stand
        reraise(exc)
        log(f"joint       {label}: no ({type(exc).__name__}: {str(exc).splitlines()[-1] if str(exc) else ''})")
        return None, False


def _joint_solve(pp, system, junction, items, label, log, record, seconds):
    """Build and solve one joint NLP (see :func:`_joint`), and check its phases: (phases or
    None, whether fewer cycles are worth trying)."""
    from .ocp.multiphase import JointNLP, JointPhase
    from .ocp.solve import _transcription, ipopt_options
    from .ocp.steady import steady_phase_problem, three_cycle_guess

    specs, guess = [], []
    for i, (fam, n, sol) in enumerate(items):
        name = f"{pp.name}-joint-{i + 1}-{fam}-{n}"
        # no target term (weights 0): the joint NLP constrains the composition; the target keeps
        # the kino-dynamic constraint's direction that of the sequential leg
        target = sol.problem.objective.target
        # a phase keeps the form it was solved in (with obstacles, phases repeat one cycle)
        if _is_steady(system, fam, n) and _repeats(sol) is not None:
            prob = steady_phase_problem(pp.base, fam, junction, target, n - 2, FAMILY_EFFORT[fam], name,
                                        weights=(0.0, 0.0, 0.0))
            specs.append(JointPhase(prob, 1))
            start = sol.to_gait() if _repeats(sol) is not None else three_cycle_guess(sol.to_gait())
        else:
            obj = Objective(target=target, target_mode="least_squares", target_weights=(0.0, 0.0, 0.0),
                            effort=FAMILY_EFFORT[fam])
            prob = _phase_problem(pp, system, junction, fam, 1, obj, name)
            specs.append(JointPhase(prob, n))
            start = sol.to_gait() if _repeats(sol) is None else _rest_start(sol.to_gait(), junction, pp.base.intervals)
        tr = _transcription(prob, system)
        same = sol.x is not None and type(sol.problem) is type(prob) and len(sol.x) == tr.x.numel()
        guess.append(sol.x if same else tr.guess_from_gait(start, prob))
    nlp = JointNLP(specs, system, pp.start, pp.displacement, guess,
                   obstacles=pp.obstacles, clearance=pp.clearance, keep_out=pp.keep_out)
    options = {"max_iter": PHASE_MAX_ITER, "max_wall_time": float(seconds), **ipopt_options(pp.base)}
    res, its, secs, aim = None, [], 0.0, nlp.target.copy()
    for correction in range(MAX_CORRECTIONS + 1):
        res = nlp.solve(options, start=res)
        record["solves"] += 1
        record["iterations"] += res.iterations
        its.append(res.iterations)
        secs += res.solve_time
        how = f"{its[0]} it" + (f" + {len(its) - 1} correction{'s' if len(its) > 2 else ''} "
                                f"({' + '.join(map(str, its[1:]))} it)" if len(its) > 1 else "")
        if not res.success:
            log(f"joint       {label}: no ({res.return_status}, {how})")
            return None, correction > 0  # (a converged joint solve came before the correction)
        phases, why = _joint_phases(pp, system, items, specs, nlp, res)
        if phases is None:
            log(f"joint       {label}: no ({why})")
            return None, False
        # the whole plan in one re-simulation, as verify does: a phase ends with rho = 0 only to
        # the collocation error, and what is left carries into the next phase (measured: a
        # 5-cycle plan whose phases composed to 3e-4 missed by 1.5e-3 in one piece)
        err, E = _whole_miss(pp, system, phases)
        ok = err <= 0.5 * pp.tolerance
        if ok or err > CORRECTABLE:
            break
        # only the collocation error keeps the plan from the goal: the composition re-aimed by
        # the miss, warm, as a phase attempt is corrected (measured, VIS around a disc at N = 40:
        # 6.1e-4 from the goal, then 7.0e-7 after one correction of 7 iterations)
        nlp.retarget(lie.compose(nlp.target, E))
    if ok and len(its) > 1:
        # the legs record what the phases reach, as a corrected phase's leg does: composed, the
        # goal (the last leg takes back the re-aiming; the NLP's own legs compose to the aim)
        last = phases[-1]
        phases[-1] = replace(last, leg=lie.compose(last.leg, lie.relative(nlp.target, aim)))
    log(f"joint       {label}: {'ok' if ok else 'no'} ({how}, {secs:.1f} s, effort {res.objective:.4g}, "
        f"error {err:.1e})")
    return (phases if ok else None), True


def _joint_phases(pp, system, items, specs, nlp, res):
    """(the PlanPhases of a converged joint solve, '') or (None, why): every phase, re-simulated
    from rest, must measure as its family."""
    from .ocp.solve import solution_from_nlp
    from .simulate import evaluate
    from .solution import SOLUTION_FAMILY_TOL

    phases, pose, t = [], np.array(pp.start), 0.0
    for i, ((fam, n, _), spec, tr) in enumerate(zip(items, specs, nlp.trs)):
        sol = solution_from_nlp(problem=spec.problem, system=system, transcription=tr, x=res.x[i],
                                objective=res.phase_objective[i], g=res.g[i], lam_x=res.lam_x[i],
                                lam_g=res.lam_g[i], success=True, return_status=res.return_status,
                                iterations=res.iterations, solve_time=res.solve_time, build_time=res.build_time,
                                function_time=0.0, start="joint refinement")
        phase = PlanPhase(fam, n, res.legs[i], sol, t, pose.copy())
        m = evaluate(system, phase.gait(), cycles=1, rho0=0.0, family_tol=SOLUTION_FAMILY_TOL)
        if m.family != fam:
            # (fewer cycles do not mend this: measured, the snakeboard to 10 m at N = 60, the
            # turn phase measured none at the sequential cycles and in all 3 reductions, 13 s)
            return None, f"phase {i + 1} measured {m.family}"
        phases.append(phase)
        pose = lie.compose(pose, res.legs[i])
        t += phase.duration
    return phases, ""


def _keep_out(W, ob, clearance, robot, keep_out):
    """Path constraint: at world pose W * (x, y, theta), the body origin (and, by
    ``keep_out``, the wheels' contact points and the links of ``robot``) keeps at least the
    clearance from the obstacle ``ob`` (:func:`snakeplan.ocp.multiphase.keep_out_rows`)."""
    import casadi as ca

    from .ocp.multiphase import keep_out_rows

    W = ca.DM(np.asarray(W, dtype=float))

    def fn(sig):
        rows, lbs = keep_out_rows(lie.compose(W, ca.vertcat(sig.x, sig.y, sig.theta), ca), sig.r, robot, keep_out,
                                  [ob], clearance)
        return ca.vertcat(*rows) - ca.DM(lbs) >= 0

    return fn


# -- the plan file ------------------------------------------------------------------------
def load_plan_problem(name_or_path, overrides=None):
    """A motion planning problem: a problem file with a [goal] table (see problems/README.md);
    the other tables give the system, period, limits and transcription shared by its phases."""
    data, source, stem = load_problem_data(name_or_path, overrides)
    if not isinstance(data, dict) or "goal" not in data:
        raise InputError(f"{source}: not a planning problem (no [goal] table)")
    base = problem_from_dict(data, source, default_name=stem)  # checks every [goal] value by its key
    goal = data["goal"]
    if "pose" not in goal:
        raise InputError(f"{source}: key goal.pose: is required")
    if "max_cycles" in goal:  # before planning.py sizes any phase by it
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


def plan_problem_to_dict(pp: PlanProblem) -> dict:
    """The plan problem as plain data: the base problem and its ``goal`` table."""
    d = pp.base.to_dict()
    d["name"] = pp.name
    d["goal"] = {"pose": list(pp.goal), "start": list(pp.start), "families": list(pp.families),
                 "max_cycles": int(pp.max_cycles), "tolerance": float(pp.tolerance), "strategy": pp.strategy,
                 "obstacles": [o.to_data() for o in pp.obstacles], "clearance": float(pp.clearance),
                 "keep_out": pp.keep_out, "refine": bool(pp.refine),
                 "junction": None if pp.junction is None else [float(v) for v in pp.junction]}
    return d


def plan_to_dict(pl: Plan) -> dict:
    """A plan in the solution format (DESIGN §5): the whole plan is one closed base curve
    (collocation = its Hermite knots), sampled and re-simulated from g(0) = identity; the
    ``plan`` table adds the start and goal poses and the phases. An unsuccessful plan has no
    curve: status, message and what was tried."""
    from .solution import SCHEMA, problem_sha256

    pp = pl.problem
    prob = plan_problem_to_dict(pp)
    plan_tab = {"goal": list(pp.goal), "start": list(pp.start), "tolerance": float(pp.tolerance),
                "strategy": pl.strategy, "message": pl.message, "tried": list(pl.tried),
                "obstacles": [o.to_data() for o in pp.obstacles], "clearance": float(pp.clearance),
                "keep_out": pp.keep_out, "refinement": pl.refinement, "phases": []}
    out = {"schema": SCHEMA, "snakeplan_version": __version__, "problem": prob, "problem_sha256": problem_sha256(prob),
           "system": {"name": pl.system.name, "params": dict(pl.system.params),
                      **({"robot": pp.base.robot} if pp.base.robot is not None else {})},
           "status": {"success": pl.success, "return_status": "Solve_Succeeded" if pl.success else "Not_Reachable",
                      "iterations": pl.iterations, "solve_time_s": pl.solve_time, "start": pl.strategy},
           "requested_family": "plan", "plan": plan_tab}
    if not pl.success or not pl.phases:  # failed, or the empty plan: no curve to store
        return out
    gait = pl.to_gait()
    m = pl.motion(start=(0.0, 0.0, 0.0))  # the file's samples start from g(0) = identity
    R, RD, _ = gait.sample(np.mod(m.t, gait.period))
    samples = {"t": m.t.tolist()}
    for j, nm in enumerate(pl.system.base_names):
        samples[nm] = R[:, j].tolist()
        samples[f"{nm}_dot"] = RD[:, j].tolist()
    samples["rho"] = (m.rho[:, 0] if m.rho.shape[1] else np.zeros_like(m.t)).tolist()
    for i, k in enumerate(("x", "y", "theta")):
        samples[k] = m.pose[:, i].tolist()
    for p in pl.phases:
        s = p.solution
        plan_tab["phases"].append({"family": p.family, "cycles": p.cycles, "period": p.period,
                                   "t_start": p.t_start, "t_end": p.t_start + p.duration,
                                   "leg": p.leg.tolist(), "pose_start": p.pose_start.tolist(),
                                   "iterations": s.iterations, "return_status": s.return_status})
    rel = lie.relative(np.array(pp.start), pl.predicted_final)
    out.update({
        "objective": float(sum(p.solution.objective for p in pl.phases)),
        "period": gait.period, "cycles": 1, "family": m.family,
        "phases": {"I_geo": m.I_geo.tolist(), "I_dyn": m.I_dyn.tolist()},
        "displacement": m.displacement.as_dict(), "rho_max_abs": m.rho_max_abs,
        "predicted": {"displacement": dict(zip(("x", "y", "theta"), rel.tolist()))},
        "violations": {},
        "collocation": {"form": "closed cubic Hermite base (the phases' knots, each repeated per cycle)",
                        "grid": gait.breaks[:-1].tolist(), "base_names": list(pl.system.base_names),
                        "r": gait.knot_r.tolist(), "rdot": gait.knot_rdot.tolist()},
        "samples": samples,
    })
    return out


def save_plan(pl: Plan, path) -> None:
    """Write the plan file atomically (NaN/Inf refused)."""
    from .solution import save_json

    save_json(path, plan_to_dict(pl))
