"""Initial guesses: a small library of closed base curves, ranked by what they do.

IPOPT needs a starting curve that already points the right way: from a symmetric loop
the gradient of "move along y" can vanish, and from a loop far off the rho_dot = 0 fields
a purely kinematic problem collapses to a standstill. So the default guess is chosen by
measurement: candidate shapes (a diamond with edges along the diagonals, as the paper's
polygons; figure-eights across either diagonal, as its kino-dynamic gaits; retraced arcs
for purely dynamic gaits) are scaled into the joint box, and the one that moves the
robot farthest along the objective's direction is taken -- by its geometric phase for
purely kinematic problems, by :func:`snakeplan.evaluate` otherwise.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SnakeplanError
from ..gaits import FourierGait, Gait
from ..simulate import check_regular, evaluate, line_integral_A

#: Harmonics kept when a polygonal shape is smoothed into a Fourier gait.
HARMONICS = 6


def _polygon_gait(vertices, period, name) -> FourierGait:
    """A closed polygon (vertices (n, 2), traversed in order) smoothed into a Fourier gait."""
    V = np.vstack([vertices, vertices[:1]])
    seg = np.linalg.norm(np.diff(V, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)]) / np.sum(seg)
    u = np.arange(256) / 256
    pts = np.column_stack([np.interp(u, s, V[:, i]) for i in range(2)])
    c = np.fft.rfft(pts, axis=0) / 256
    return FourierGait(c[0].real, 2 * c[1:HARMONICS + 1].real.T, -2 * c[1:HARMONICS + 1].imag.T, period, name)


def candidate_shapes(problem, m: int) -> list[Gait]:
    """Closed curves inside the joint box, for a two-dimensional base."""
    lo, hi = problem.limits.alpha
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    T = problem.period
    out = []
    if m != 2:
        return out
    c = np.array([mid, mid])
    for size in (0.45, 0.8):
        a = size * half
        diamond = c + a * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
        out.append(_polygon_gait(diamond, T, f"diamond-{size:g}"))
        out.append(_polygon_gait(diamond[::-1], T, f"diamond-{size:g}-cw"))
        b = 0.5 * a
        for axis, label in (((1, 1), "eight-across-anti-diagonal"), ((1, -1), "eight-across-diagonal")):
            e = np.array(axis, dtype=float) * b
            loop = b * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
            eight = np.vstack([c + e + loop, c - e + loop[[0, 3, 2, 1]]])
            out.append(_polygon_gait(eight, T, f"{label}-{size:g}"))
            out.append(_polygon_gait(eight[::-1], T, f"{label}-{size:g}-rev"))
    if problem.family in ("dynamic", "free", "kinodynamic"):
        for size in (0.5, 0.9):
            a = size * half
            for sgn in (1, -1):
                # retraced arcs: both joints functions of one periodic signal (zero area)
                out.append(FourierGait([mid + sgn * 0.3 * a, mid - sgn * 0.3 * a],
                                       [[0.0, -0.3 * a], [0.0, -0.3 * a]],
                                       [[a, 0.0], [sgn * a, 0.0]], T, name=f"arc-{size:g}-{sgn:+d}"))
    return out


def _score(problem, system, gait) -> float:
    """How far the gait moves the robot along the objective's direction (larger is better)."""
    i, s = problem.objective.direction
    if problem.family == "kinematic":
        phase = line_integral_A(system, gait, np.linspace(0.0, gait.period, 201))[-1]
        return s * float(phase[i])
    motion = evaluate(system, gait, cycles=problem.cycles, rho0=problem.rho0, samples_per_cycle=100)
    if problem.objective.target is not None:
        return -float(np.linalg.norm(motion.displacement.as_array() - np.array(problem.objective.target)))
    return s * float(motion.displacement.as_array()[i])


def _fits_rates(problem, gait) -> Gait:
    """Slow the curve's rates into 90 % of the rate box by scaling it about its mean."""
    t = np.linspace(0.0, gait.period, 400)
    vmax = float(np.max(np.abs(gait.rdot(t))))
    vlim = min(abs(v) for v in problem.limits.alpha_dot)
    if vmax <= 0.9 * vlim or not isinstance(gait, FourierGait):
        return gait
    f = 0.9 * vlim / vmax
    return FourierGait(gait.mean, gait.cos * f, gait.sin * f, gait.period, gait.name)


def best_seed(problem, system) -> Gait | None:
    """The candidate shape that moves farthest along the objective, or None."""
    best, best_score = None, -math.inf
    for gait in candidate_shapes(problem, system.m):
        gait = _fits_rates(problem, gait)
        try:
            check_regular(system, gait, gait.period)
            score = _score(problem, system, gait)
        except SnakeplanError:
            continue
        if score > best_score:
            best, best_score = gait, score
    return best
