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


def _trace(system, p0, v0, length, steps=24):
    """RK4 along the rho_dot = 0 direction field closest to v0 (keeping the direction
    continuous) for arc length ``length``; None where the fields do not exist."""
    from ..analysis import kinematic_directions

    pts = [np.asarray(p0, dtype=float)]
    prev = np.asarray(v0, dtype=float) / np.linalg.norm(v0)
    hstep = length / steps

    def field(p):
        V = kinematic_directions(system, p)[0]
        if np.any(np.isnan(V)):
            return None
        dots = V @ prev
        j = int(np.argmax(np.abs(dots)))
        return V[j] * np.sign(dots[j])

    for _ in range(steps):
        p = pts[-1]
        k1 = field(p)
        k2 = None if k1 is None else field(p + 0.5 * hstep * k1)
        k3 = None if k2 is None else field(p + 0.5 * hstep * k2)
        k4 = None if k3 is None else field(p + hstep * k3)
        if k4 is None:
            return None
        step = (k1 + 2 * k2 + 2 * k3 + k4) / 6
        prev = step / np.linalg.norm(step)
        pts.append(p + hstep * step)
    return np.array(pts)


def _field_loop(system, origin, legs, length):
    """A loop of integral curves from ``origin``: each leg is a signed direction (2,) to
    start along; returns the vertices or None."""
    pts = [np.asarray(origin, dtype=float)]
    for v in legs:
        seg = _trace(system, pts[-1], v, length)
        if seg is None:
            return None
        pts.extend(seg[1:])
    return np.array(pts)


def kinematic_candidates(problem, system) -> list[Gait]:
    """Closed curves made of the rho_dot = 0 integral curves, as the paper builds its purely
    kinematic polygons: loops A, B, -A, -B and figure-eights of a loop and its mirror image
    (A, B the two null directions at the loop's origin)."""
    from ..analysis import kinematic_directions

    if system.m != 2 or system.reduced.n_p != 1:
        return []
    lo, hi = problem.limits.alpha
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    out = []
    for origin in ([mid, mid], [mid + 0.3 * half, mid], [mid, mid + 0.3 * half]):
        V = kinematic_directions(system, origin)[0]
        if np.any(np.isnan(V)):
            continue
        A, B = V[0], V[1]
        for size in (0.35, 0.6):
            L = size * half
            shapes = {
                "loop": [A, B, -A, -B],
                "eight-A": [A, B, -A, -B, A, -B, -A, B],
                "eight-B": [B, A, -B, -A, B, -A, -B, A],
            }
            for label, legs in shapes.items():
                start = np.asarray(origin) - (0.5 * L * (A + B) if label == "loop" else 0.0)
                verts = _field_loop(system, start, legs, L)
                if verts is None or np.any(verts < lo) or np.any(verts > hi):
                    continue
                for rev in (False, True):
                    v = verts[::-1] if rev else verts
                    out.append(_polygon_gait(v, problem.period, f"kinematic-{label}-{size:g}{'-rev' if rev else ''}"))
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
    shapes = kinematic_candidates(problem, system) if problem.family == "kinematic" else []
    # ranking purely kinematic problems by I_GEO alone would favour big loops that are far
    # from the rho_dot = 0 fields; the generic shapes are only the fall-back
    shapes = shapes or candidate_shapes(problem, system.m)
    for gait in shapes:
        gait = _fits_rates(problem, gait)
        try:
            check_regular(system, gait, gait.period)
            score = _score(problem, system, gait)
        except SnakeplanError:
            continue
        if score > best_score:
            best, best_score = gait, score
    return best
