"""One phase of a plan: n cycles of one family moving the robot by a leg.

A phase is solved as a steady phase (start-up, steady and stopping cycles,
:mod:`snakeplan.ocp.steady`) or as one rest-to-rest cycle repeated (:func:`_solve_phase`),
among obstacles first without the keep-out rows (:func:`_clear_or_kept_out`), each attempt
corrected by its re-simulation's miss (:func:`_attempt`); the module holds the phase NLPs
(:func:`_phase_problem`, :func:`_attempt_problem`) and their iteration and time limits.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import lie
from ..obstacles import footprint_clearance
from ..ocp.multiphase import keep_out_rows
from ..ocp.solve import solve
from ..ocp.steady import phase_gait, steady_phase_problem, three_cycle_guess
from ..schema.problem import Objective, Problem
from ..simulate import evaluate
from ..solution import SOLUTION_FAMILY_TOL, Solution

#: Effort weight per family (that of the named problems). Purely kinematic motions are small
#: (0.03-0.16 m per cycle here), and with the dynamic families' 0.05 the effort term
#: outweighs them: the seeds ranked by objective then favour, and IPOPT converges to, the
#: motionless curve (measured: maximize y and theta both gave 1e-11).
FAMILY_EFFORT = {"kinematic": 0.01, "dynamic": 0.05, "kinodynamic": 0.05}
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


def _is_steady(system, family, n) -> bool:
    """Tell whether a phase of n cycles is start-up, steady and stopping cycles: momentum, n >= 2."""
    return family != "kinematic" and n >= 2 and system.reduced.n_p == 1


def _phase_problem(pp, system, junction, family, cycles, objective, name) -> Problem:
    """Return the problem of ``cycles`` cycles of a closed gait of ``family``, at rest at the junction.

    From rest at the junction with rho = 0 to rest with rho = 0 (so that phases join
    continuously in r, rdot and rho).
    """
    prob = pp.base.replace(family=family, cycles=cycles, rho0=0.0, steady=False, retrace=False,
                           objective=objective, name=name, rest_at=tuple(float(v) for v in junction))
    if family != "kinematic" and system.reduced.n_p == 1:
        prob = prob.subject_to(_rho_zero, name="rho = 0 at the end of the phase", where="end")
    return prob


def _rho_zero(s):
    """Return the constraint rho = 0.

    One function for every phase: custom constraints are compared by identity, so phases of
    one structure share a transcription and an IPOPT instance.
    """
    return s.rho == 0.0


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


def _solve_phase(pp, system, junction, family, leg, n, pose, tol, guess, log, tally, steady_guess=None,
                 fraction=0.0):
    """Solve a phase of n cycles of ``family`` that moves the robot by ``leg``; return it or None.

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
    (measured, such attempts fail in 4-8 s).
    """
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
    """Solve a phase with momentum among obstacles: one cycle repeated n times.

    Solved first without the keep-out rows (a smaller NLP that converges where it can); kept
    if its footprint along the re-simulation that accepted it (400 samples per cycle) stays
    the clearance clear of every obstacle, else solved again with the rows, from it and then
    from ``guess``. None, without the rows, if the phase cannot be had even without them.
    """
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
    """Solve one NLP of :func:`_solve_phase`, corrected by its re-simulation's miss.

    Steady (a s^(n-2) b) or one cycle repeated n times (``max_iter``: see
    :func:`_attempt_problem`). Returns (Solution, its re-simulated motion from the world pose
    ``pose``), or (None, None) if the phase was not reached.

    The NLP's displacement A (its aim, at first the leg L) and the re-simulated one M differ
    by the collocation error. When only that keeps M from L, the NLP is solved again from its
    solution for the aim A M^-1 L (the miss, in the body frame, added to the aim), a fixed
    point iteration that converges as fast as M depends smoothly on A. The phase records
    the leg L it reaches; its solution's problem carries the aim.
    """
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
    """Tell whether a phase NLP's result is worth re-simulating.

    IPOPT converged, or stopped at its 'acceptable' level (its acceptable_tol, 1e-6 unless
    the solver table says otherwise). A phase is accepted by its re-simulation, not by
    IPOPT's status (measured at N = 60: steady attempts and references that ended acceptable
    after 140 iterations, rejected before).
    """
    return sol.success or sol.return_status == "Solved_To_Acceptable_Level"


def _attempt_problem(pp, system, junction, family, aim, n, pose, guess, steady, max_iter=None):
    """Return the NLP of one attempt: a steady phase for the leg ``aim``, or one cycle for its n-th root.

    The one cycle has the obstacles kept out along all n cycles; ``guess`` a gait or a
    Solution (a steady phase's: of three cycles, or one cycle taken three times);
    ``max_iter`` instead of the attempt's own iteration limit.
    """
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


def _keep_out(W, ob, clearance, robot, keep_out):
    """Return the path constraint that keeps the robot the clearance from the obstacle ``ob``.

    At world pose W * (x, y, theta), the body origin (and, by ``keep_out``, the wheels'
    contact points and the links of ``robot``) keeps at least the clearance from the
    obstacle ``ob`` (:func:`snakeplan.ocp.multiphase.keep_out_rows`).
    """
    W = ca.DM(np.asarray(W, dtype=float))

    def fn(sig):
        rows, lbs = keep_out_rows(lie.compose(W, ca.vertcat(sig.x, sig.y, sig.theta), ca), sig.r, robot, keep_out,
                                  [ob], clearance)
        return ca.vertcat(*rows) - ca.DM(lbs) >= 0

    return fn
