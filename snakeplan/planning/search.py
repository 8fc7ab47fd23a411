"""The cycle search: for one leg, the family and the fewest cycles whose phase reaches it.

The search is :func:`_fewest_cycles`, the counts starting at the bound the gait library
gives.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np

from .. import lie
from .guesses import _guess_scale, _nearest_seeds, _reversed, _shrunk
from .library import gait_library, steady_reference
from .phases import REPEATED_FRACTION, START_STOP_DEFICIT, _is_steady, _solve_phase
from .problem import NEGLIGIBLE

#: Cycle counts tried for a leg grow by this factor from the library's lower bound, at most
#: MAX_TRIES per family: when a family fails at n, 1.6 n and 2.6 n, the obstacle is the mix of
#: directions, not the distance (measured: the snakeboard's direct plan to (1.5, 0.5, pi/2)
#: tried 13 counts per family, 39 solves and 440 s, before turn-move-turn found 3 cycles).
GROWTH = 1.6
MAX_TRIES = 3
#: Families are searched in this order (the most capable first).
SEARCH_ORDER = ("kinodynamic", "dynamic", "kinematic")


def _fewest_cycles(pp, system, junction, leg, pose, tol, log, tally):
    """Return (family, n, Solution) with the fewest cycles n found for this leg, or None.

    The search runs over the allowed families. Each family's cycle counts start at the lower
    bound its gait library gives, n >= r = max_i |log(leg)_i| / capability_i (for momentum
    without obstacles, r >= 1: the smaller of r / REPEATED_FRACTION and r +
    START_STOP_DEFICIT, both per family; with obstacles r / REPEATED_FRACTION), and grow by
    GROWTH, MAX_TRIES of them up to max_cycles. All families' counts are tried in one
    sequence by n (ties: the most capable family first), so the first phase found has the
    fewest cycles of all the counts tried, and a family whose count is beaten costs no
    attempt (measured, VIS to (4.47, 2.24, pi/4) at N = 60: kino-dynamic fails at 3, dynamic
    succeeds at 3, kino-dynamic 5 not tried). Purely kinematic phases start from the
    KINEMATIC_GUESSES traced polygons nearest their per-cycle target; among obstacles, a
    guess from which IPOPT found the keep-out rows infeasible is tried again shrunk about
    the junction.
    """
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


def _steady_guess(pp, system, junction, family, direction, negative, log, tally):
    """Return the start of a steady phase along -``direction`` (``negative``) or +``direction``.

    The family's steady reference, or None; its solve counts as library time.
    """
    t = time.perf_counter()
    ref = steady_reference(pp, system, junction, family, direction, log)
    tally.library += time.perf_counter() - t
    return None if ref is None else _reversed(ref) if negative else ref
