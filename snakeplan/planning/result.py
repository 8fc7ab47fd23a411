"""What a plan is: its phases and the result of planning.

The phases of a plan (:class:`PlanPhase`: cycles of one gait family moving the robot by one
leg) and the result (:class:`Plan`: the phases, or why no plan was found, with the whole
plan's curve and its re-simulated motion), re-simulated in one piece as verify does
(:func:`_whole_miss`). The plan problem is :mod:`snakeplan.planning.problem`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import lie
from ..errors import InputError
from ..gaits import HermiteGait
from ..ocp.steady import phase_gait
from ..simulate import evaluate
from ..solution import SOLUTION_FAMILY_TOL
from .problem import PlanProblem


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
