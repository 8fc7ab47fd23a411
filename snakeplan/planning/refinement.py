"""The joint refinement: a sequential plan's phases solved again in one NLP.

The NLP (:mod:`snakeplan.ocp.multiphase`) requires only the phases' composition to reach the
goal, for the least total effort, then with fewer cycles (:func:`_refine`).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from .. import lie
from ..errors import SnakeplanError
from ..interrupts import reraise
from ..ocp.multiphase import JointNLP, JointPhase
from ..ocp.solve import _transcription, ipopt_options, solution_from_nlp
from ..ocp.steady import steady_phase_problem, three_cycle_guess
from ..schema.problem import Objective
from ..simulate import evaluate
from ..solution import SOLUTION_FAMILY_TOL
from .guesses import _rest_start
from .library import gait_library
from .phases import (
    CORRECTABLE,
    FAMILY_EFFORT,
    MAX_CORRECTIONS,
    PHASE_MAX_ITER,
    PHASE_MAX_SECONDS,
    _is_steady,
    _phase_problem,
)
from .result import PlanPhase, _repeats, _whole_miss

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
    """Refine a sequential plan in one NLP.

    The least total effort with only the composed displacement fixed, then one cycle fewer
    at a time while a joint solve still reaches the goal. Returns (phases, record); the
    sequential phases stand if no joint solve succeeds.
    """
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
    """Tell whether phases of these (family, cycles, _) can turn the robot to the goal's heading.

    From the start heading to the goal's, by the gait library's capabilities: headings add
    on SE(2), and a cycle of family f turns the robot by at most cap_theta(f), the most the
    library's optimum turns (the bound a leg's cycle count starts from; a local optimum, so
    a bound as good as it is).
    Translations have no such bound: the library's optima move along x or y alone, and a
    cycle that turns as it moves goes farther (measured, snakeboard at N = 40: one
    kino-dynamic cycle moved 1.58 m to (1.5, 0.5, pi/2), its library's x optimum 1.19 m).
    (Measured, VIS around a disc at N = 40: a 1-cycle plan for a pi/4 turn, where the library
    turns 0.736 rad per cycle, two joint solves failed in 19 s.)
    """
    turn = abs(float(lie.wrap_angle(pp.goal[2] - pp.start[2])))
    can_turn = sum(n * gait_library(pp, system, junction, fam)["theta"][0] for fam, n, _ in items)
    return turn <= can_turn + 1e-9


def _effort(phases) -> float:
    """Return the plan's total effort: each phase's cycles times its per-cycle effort term.

    The per-cycle term is the phase NLPs' objective: their targets are constraints, and
    every transcribed cycle follows the same base curve, whose effort is integrated over one
    period (a steady phase's objective already weighs its steady cycle, :attr:`PlanPhase.effort`).
    """
    return float(sum(p.effort for p in phases))


def _joint(pp, system, junction, items, log, record, seconds=PHASE_MAX_SECONDS):
    """Solve the phases ``items`` = [(family, cycles, Solution to start from)] jointly, once.

    IPOPT stopped after ``seconds``. Returns (the refined PlanPhases, or None unless IPOPT
    converged and every phase, re-simulated, is of its family and the phases compose to the
    goal within half the plan's tolerance; whether fewer cycles are worth trying from here:
    IPOPT converged and every phase is of its family).
    """
    label = " + ".join(f"{n} {fam}" for fam, n, _ in items)
    try:
        return _joint_solve(pp, system, junction, items, label, log, record, seconds)
    except (RuntimeError, SnakeplanError) as exc:
        # a failed refinement is not a failed plan: the sequential phases stand
        reraise(exc)
        log(f"joint       {label}: no ({type(exc).__name__}: {str(exc).splitlines()[-1] if str(exc) else ''})")
        return None, False


def _joint_solve(pp, system, junction, items, label, log, record, seconds):
    """Build and solve one joint NLP (see :func:`_joint`), and check its phases.

    Returns (phases or None, whether fewer cycles are worth trying).
    """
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
    """Return (the PlanPhases of a converged joint solve, '') or (None, why).

    Every phase, re-simulated from rest, must measure as its family.
    """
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
