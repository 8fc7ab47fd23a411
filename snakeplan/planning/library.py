"""The planner's gait library and the steady reference phases, cached in memory and on disk.

Per family, the most one cycle moves along each body direction and a guess for phases along
it (:func:`gait_library`), and the steady reference phases (:func:`steady_reference`);
cached in memory (``_LIBRARY``) and on disk (:mod:`snakeplan.planning.store`).
"""

from __future__ import annotations

import numpy as np

from .. import lie
from .._version import __version__
from ..ocp.solve import solve
from ..ocp.steady import steady_phase_problem, three_cycle_guess
from ..schema.problem import Objective
from ..simulate import evaluate
from . import store
from .guesses import _rest_start, _reversed, junction_kinematic_seeds
from .phases import FAMILY_EFFORT, PHASE_MAX_ITER, _usable
from .problem import NEGLIGIBLE

_LIBRARY: dict = {}


def gait_library(pp, system, junction, family) -> dict:
    """Return the planner's gait library for a family under the plan's limits.

    For each body direction x, y, theta, (the most a one-cycle gait moves along it, a guess
    for phases along it that starts at rest at the junction). Cached per base problem,
    family and junction, in memory and on disk (:mod:`snakeplan.planning.store`: a new
    process loads it instead of solving it again; a cache that cannot be written is skipped).

    The capability comes from the unconstrained one-cycle optimum ("maximize d", as the
    named problems), so it bounds what a gait tied to the junction can do; it sets where the
    search for a leg's cycle count starts. The guesses: for purely kinematic gaits the
    traced polygon through the junction that moves farthest along d
    (:func:`~snakeplan.planning.guesses.junction_kinematic_seeds`); otherwise the optimum
    itself, moved to start at the junction at rest (:func:`_rest_start`). (Maximizing d with
    the junction imposed stalls at the motionless curve: it satisfies the junction, and its
    gradient vanishes.) Key ``"seeds"``: the traced polygons, both ways round, with their
    one-cycle displacements (purely kinematic families; empty otherwise); ``"source"``:
    whether it was solved or loaded from the cache.

    Parameters
    ----------
    pp : PlanProblem
        The plan problem; its base problem gives the system, limits, transcription and
        solver settings.
    system : MixedSystem
        The system built from ``pp.base``.
    junction : (m,) ndarray
        The junction configuration (rad) every phase starts and ends at, at rest.
    family : str
        The gait family: ``kinematic``, ``dynamic`` or ``kinodynamic``.

    Returns
    -------
    dict
        ``"x"``, ``"y"``, ``"theta"`` -> (capability: the most one cycle moves along the
        direction (m, m or rad; 0 for a failed solve), guess HermiteGait at rest at the
        junction); ``"seeds"`` -> list of (HermiteGait, (3,) ndarray one-cycle displacement
        (m, m, rad)); ``"source"`` -> ``"solved"`` or ``"loaded from the cache"``. The cached
        dict itself, shared by later calls.
    """
    key = _library_key(pp, family, junction)
    if key in _LIBRARY:
        return _LIBRARY[key]
    text = _store_text(key, family)
    stored = store.load(text, __version__, system.m) if text is not None else None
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
            store.save(text, lib, __version__)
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
    """Solve the one-cycle problem ``free`` at COARSE_INTERVALS, then at its own N from that optimum.

    The fine solve starts from the coarse optimum's curve; None when the coarse solve fails.
    """
    coarse = solve(free.replace(intervals=COARSE_INTERVALS, name=f"{free.name}-coarse"))
    return solve(free.replace(guess=coarse.to_gait())) if coarse.success else None


def _along(sol, i: int) -> float:
    """Return how far a one-cycle solution's re-simulated motion moves along body direction i.

    0 for a failed solve.
    """
    return abs(float(sol.motion.displacement.as_array()[i])) if sol.success else 0.0


def _farther(sol, other, i: int):
    """Return the one of two solutions of one "maximize along i" problem that moves farther along i.

    The one whose re-simulated motion moves farther along i (a failed one never).
    """
    if other is None or not other.success:
        return sol
    if not sol.success:
        return other
    return other if _along(other, i) > _along(sol, i) else sol


def _store_text(key: tuple, family: str) -> str | None:
    """Return a library's key on disk, as stable text (None: it holds callables).

    The in-memory key and the planner's rules for the family (its effort weight, the coarse
    start).
    """
    return store.key_text(key + (FAMILY_EFFORT[family], COARSE_INTERVALS, SEEDED_GUESS_FRACTION))


def _library_key(pp, family, junction) -> tuple:
    """Return what a family's library depends on, as an in-memory key.

    The base problem's structure and (since the structure key leaves out the numbers a
    built NLP takes as arguments) its limits, kino-dynamic fraction, rest_at and solver
    options; the family; the junction.
    """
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
    """Return the steady reference phase of ``family`` along +``direction``.

    The three-cycle curve a, s, b (:mod:`snakeplan.ocp.steady`) of a converged steady phase
    of REFERENCE_CYCLES cycles from rest at the junction to lie.exp(REFERENCE_CYCLES *
    fraction * capability * e_direction), the first of REFERENCE_TRIES that converges, or
    None when the family cannot move along it or none does. Solved when a plan first needs
    it and cached like the library (in memory and on disk, keyed by the library's key and
    rules and its own, :func:`snakeplan.planning.store.save_reference`). The reference along
    -direction is this curve traversed backwards (:func:`_reversed`): reversing time
    inverts the displacement and keeps every constraint.

    Parameters
    ----------
    pp : PlanProblem
        The plan problem; its base problem gives the system, limits, transcription and
        solver settings.
    system : MixedSystem
        The system built from ``pp.base``.
    junction : (m,) ndarray
        The junction configuration (rad) the phase starts and ends at, at rest.
    family : str
        A family with momentum: ``dynamic`` or ``kinodynamic``.
    direction : str
        The body direction: ``x``, ``y`` or ``theta``.
    log : callable, optional
        Called with one line of text per NLP solve tried.

    Returns
    -------
    HermiteGait or None
        The three-cycle curve a, s, b, of period 3 T (s); None when the family cannot move
        along the direction or no try converged.
    """
    key = _library_key(pp, family, junction) + ("steady reference", direction)
    if key in _LIBRARY:
        return _LIBRARY[key]
    # (keyed by the library's rules too: its capability and guess are where the tries start)
    text = _store_text(key + (REFERENCE_CYCLES, REFERENCE_TRIES, REFERENCE_MAX_SECONDS, PHASE_MAX_ITER), family)
    found, gait = store.load_reference(text, __version__, system.m) if text is not None else (False, None)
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
                store.save_reference(text, gait, __version__)
            except OSError:  # (as for the library: the next process solves it again)
                pass
    _LIBRARY[key] = gait
    return gait
