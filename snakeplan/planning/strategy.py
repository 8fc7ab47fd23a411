"""The strategy that ties the planner together: :func:`plan`.

Direct, turn-move-turn or a corridor around the obstacles, the legs solved one after another
(:func:`_chain`), then the joint refinement or the closing re-aim of the last phase
(:func:`_closed`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .. import lie
from ..errors import InputError
from ..ocp.solve import reporting, solve
from ..simulate import evaluate
from ..solution import SOLUTION_FAMILY_TOL
from .corridor import CORRIDOR_MARGIN, blocked, corridor, reach, waypoint_poses
from .phases import MAX_CORRECTIONS, _attempt_problem, _usable
from .problem import NEGLIGIBLE, PlanProblem
from .refinement import _refine
from .result import Plan, PlanPhase, _whole_miss
from .search import _fewest_cycles


def plan(pp: PlanProblem, progress=None) -> Plan:
    """Plan a motion from ``pp.start`` to ``pp.goal`` (see :mod:`snakeplan.planning`).

    The strategy ``pp.strategy`` gives the legs (``auto``: the corridor when the straight
    line passes an obstacle closer than the clearance, else direct, then turn-move-turn);
    each leg is solved as the phase of the fewest cycles it admits, and a plan of two or
    more phases is refined jointly (``pp.refine``), and, when no refinement is kept, its
    last phase re-aimed by the whole plan's miss. A start within the tolerance of the goal
    gives the empty plan (no phases).

    Parameters
    ----------
    pp : PlanProblem
        The plan problem.
    progress : callable, optional
        Called with one line of text per phase solve (the lines of ``Plan.tried``), and
        with IPOPT's progress during a long solve (:func:`snakeplan.ocp.solve.reporting`).

    Returns
    -------
    Plan
        ``success`` is False, with a message naming what was tried, when no plan within
        ``max_cycles`` per phase satisfies the limits.

    Raises
    ------
    InputError
        If ``keep_out`` is ``wheels`` or ``body`` among obstacles for a system not built from
        bodies and wheels, or ``pp.junction`` does not have one value per base variable.
    SnakeplanError
        If the corridor strategy runs and OMPL is not installed
        (:func:`snakeplan.planning.corridor.corridor`).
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
    with reporting(progress):
        return _plan(pp, system, junction, t0, tried, tally, log)


def _plan(pp, system, junction, t0, tried, tally, log) -> Plan:
    """Run :func:`plan` after its checks: the strategies, the refinement, the result."""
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
    """Return the obstacles (1-based) that the straight line start -> goal passes closer than the clearance.

    A direct or turn-move-turn plan's body origin stays near that line.
    """
    return blocked(pp.start, pp.goal, pp.obstacles, pp.clearance) if pp.obstacles else []


def _corridor_plan(pp, system, junction, in_way, log, tally):
    """Solve phases along a corridor around the obstacles; None if there is none or a leg fails.

    The corridor is :func:`snakeplan.planning.corridor.corridor`'s: one leg per segment, its
    heading turned in proportion to the length travelled; a leg with no phase of its own is
    tried as turn-move-turn.

    The corridor is as wide as the space allows, the widest first: the robot's whole reach
    (``keep_out`` wheels or body) plus the clearance and CORRIDOR_MARGIN, then the clearance
    and the margin, then the clearance alone; the phases' NLP rows keep the wheels and links
    out wherever the corridor is narrower than the robot.
    """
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
    """Return the legs: turn towards g, translate along the body x axis, turn to g's heading.

    The negligible ones are left out.
    """
    phi1 = math.atan2(g[1], g[0]) if math.hypot(g[0], g[1]) > NEGLIGIBLE else 0.0
    d = math.hypot(g[0], g[1])
    phi2 = float(lie.wrap_angle(g[2] - phi1))
    return [np.array(v) for v in ([0, 0, phi1], [d, 0, 0], [0, 0, phi2]) if np.max(np.abs(v)) > NEGLIGIBLE]


@dataclass
class _Tally:
    """What a plan's stages add up as they run.

    IPOPT iterations, phase NLP solves, seconds in the gait library, the phase solves and
    the corridor search, and the last phase attempt's IPOPT status.
    """

    iterations: int = 0
    solves: int = 0
    library: float = 0.0
    phases: float = 0.0
    corridor: float = 0.0
    last_status: str = ""


def _stages(tally, refinement, elapsed) -> dict:
    """Return the seconds per stage of a plan.

    The gait library (solved or loaded), the corridor search, the phase solves, the joint
    refinement and the search around them (the rest).
    """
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

    Each leg may use an equal share of half the plan's tolerance (checked over its n
    cycles). With ``split``, a leg with no phase of its own is tried as turn-move-turn, the
    three sharing its tolerance.
    """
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


def _closed(pp, system, junction, phases, log, tally):
    """Return the sequential phases, their last re-aimed until the whole plan reaches the goal.

    The phases are re-simulated in one piece as verify does, and kept if within half the
    plan's tolerance of the goal: a phase ends with rho = 0 only to the collocation error,
    and the rest carries into the next phase (measured: two phases 1e-4 from their legs,
    4.5e-3 from the goal in one piece). Otherwise the last phase is solved again, warm, for
    its aim pre-compensated by the whole plan's miss E = final^-1 goal (A <- A E), at most
    MAX_CORRECTIONS times; the best plan found is returned (verify judges it).
    """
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
