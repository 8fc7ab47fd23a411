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

from ..analysis import kinematic_curves, kinematic_directions
from ..errors import SnakeplanError
from ..gaits import FourierGait, Gait
from ..simulate import evaluate

#: Harmonics kept when a polygonal shape is smoothed into a Fourier gait.
HARMONICS = 6

#: Seeds whose sampled regularity of K falls below this are skipped.
SEED_REGULARITY = 1e-3


def _polygon_gait(vertices, period, name) -> FourierGait:
    """Smooth a closed polygon (vertices (n, 2), traversed in order) into a Fourier gait."""
    V = np.vstack([vertices, vertices[:1]])
    seg = np.linalg.norm(np.diff(V, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)]) / np.sum(seg)
    u = np.arange(256) / 256
    pts = np.column_stack([np.interp(u, s, V[:, i]) for i in range(2)])
    c = np.fft.rfft(pts, axis=0) / 256
    return FourierGait(c[0].real, 2 * c[1:HARMONICS + 1].real.T, -2 * c[1:HARMONICS + 1].imag.T, period, name)


def candidate_shapes(problem, m: int) -> list[Gait]:
    """Return closed curves inside the joint box, for a two-dimensional base.

    Diamonds with edges along the diagonals (as the paper's polygons) and figure-eights across
    either diagonal (as its kino-dynamic gaits), at two sizes (diamonds at 45 % and 80 % of the
    box's half widths), each traversed both ways; for the dynamic, free and kino-dynamic
    families also retraced arcs (both joints functions of one periodic signal: zero area).
    Polygons are smoothed into Fourier gaits of :data:`HARMONICS` harmonics.

    Parameters
    ----------
    problem : Problem
        Its joint box ``limits.alpha``, its period and its family.
    m : int
        The base dimension; other than 2, no shapes.

    Returns
    -------
    list of Gait
        Fourier gaits of period ``problem.period`` (s); empty unless m = 2.
    """
    if m != 2:
        return []
    lo, hi = problem.limits.bounds("alpha", m)
    c, half = 0.5 * (lo + hi), 0.5 * (hi - lo)  # (2,): the box's centre and half widths
    T = problem.period
    out = []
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
                out.append(FourierGait([c[0] + sgn * 0.3 * a[0], c[1] - sgn * 0.3 * a[1]],
                                       [[0.0, -0.3 * a[0]], [0.0, -0.3 * a[1]]],
                                       [[a[0], 0.0], [sgn * a[1], 0.0]], T, name=f"arc-{size:g}-{sgn:+d}"))
    return out


def kinematic_candidates(problem, system) -> list[Gait]:
    """Build closed curves made of the rho_dot = 0 integral curves.

    As the paper builds its purely kinematic polygons: loops A, B, -A, -B and figure-eights
    of a loop and its mirror image (A, B the two null directions at the loop's origin),
    traced in one batch (:func:`snakeplan.analysis.kinematic_curves`), from three origins in the joint box, at
    two sizes. Curves that leave the joint box or the fields are dropped; the others are
    smoothed into Fourier gaits, each traversed both ways.

    Parameters
    ----------
    problem : Problem
        Its joint box ``limits.alpha`` and its period.
    system : MixedSystem
        The system; other than one momentum and a two-dimensional base, no curves.

    Returns
    -------
    list of Gait
        Fourier gaits of period ``problem.period`` (s); empty when there are none.
    """
    if system.m != 2 or system.reduced.n_p != 1:
        return []
    lo, hi = problem.limits.bounds("alpha", 2)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    origins = np.array([mid, mid + [0.3 * half[0], 0.0], mid + [0.0, 0.3 * half[1]]])
    dirs = kinematic_directions(system, origins)
    shapes = {"loop": "A B -A -B", "eight-A": "A B -A -B A -B -A B", "eight-B": "B A -B -A B -A -B A"}
    starts, legs, lengths, names = [], [], [], []
    for label, word in shapes.items():
        for o, V in zip(origins, dirs):
            if np.any(np.isnan(V)):
                continue
            A, B = V[0], V[1]
            table = {"A": A, "-A": -A, "B": B, "-B": -B}
            for size in (0.35, 0.6):
                L = size * float(np.min(half))  # an arc length: the narrower joint's half box
                starts.append(o - (0.5 * L * (A + B) if label == "loop" else 0.0))
                legs.append([table[t] for t in word.split()])
                lengths.append(L)
                names.append(f"kinematic-{label}-{size:g}")
    if not starts:
        return []
    # every shape's legs traced together, leg after leg (the rows are independent: one batch
    # per leg instead of one per leg and shape)
    P = np.array(starts)
    lengths = np.array(lengths)
    verts = [[p[None, :].copy()] for p in P]  # (copies: P moves on leg by leg)
    for leg in range(max(len(lg) for lg in legs)):
        rows = np.array([i for i, lg in enumerate(legs) if len(lg) > leg])
        seg = kinematic_curves(system, P[rows], np.array([legs[i][leg] for i in rows]), lengths[rows])
        for i, part in zip(rows, seg):
            verts[i].append(part[1:])
        P[rows] = seg[:, -1]
    out = []
    for v, name in zip(verts, names):
        v = np.concatenate(v, axis=0)
        if np.any(np.isnan(v)) or np.any(v < lo) or np.any(v > hi):
            continue
        out.append(_polygon_gait(v, problem.period, name))
        out.append(_polygon_gait(v[::-1], problem.period, f"{name}-rev"))
    return out


def _score(problem, system, gait) -> float:
    """Return how far the gait moves the robot along the objective's direction (larger is better)."""
    i, s = problem.objective.direction
    if problem.family == "kinematic":
        # I_GEO of a periodic curve: the rectangle rule on a uniform grid is spectrally
        # accurate, and far cheaper than an integrator per candidate
        t = np.arange(400) * gait.period / 400
        R, RD, _ = gait.sample(t)
        A = np.array(system.reduced.mapped("A", t.size)(R.T).full()).reshape(3, t.size, system.m)
        phase = -np.einsum("itj,tj->i", A, RD) * gait.period / t.size
        return s * float(phase[i])
    motion = evaluate(system, gait, cycles=problem.cycles, rho0=problem.rho0, samples_per_cycle=100)
    if problem.objective.target is not None:
        return -float(np.linalg.norm(motion.displacement.as_array() - np.array(problem.objective.target)))
    return s * float(motion.displacement.as_array()[i])


def _fits_rates(problem, gait) -> Gait:
    """Slow the curve's rates into 90 % of the rate box by scaling it about its mean."""
    t = np.linspace(0.0, gait.period, 400)
    vmax = float(np.max(np.abs(gait.rdot(t))))
    vlim = float(np.min(np.abs(problem.limits.alpha_dot)))
    if vmax <= 0.9 * vlim or not isinstance(gait, FourierGait):
        return gait
    f = 0.9 * vlim / vmax
    return FourierGait(gait.mean, gait.cos * f, gait.sin * f, gait.period, gait.name)


def best_seed(problem, system) -> Gait | None:
    """Return the candidate shape that moves farthest along the objective, or None.

    For purely kinematic problems the candidates are :func:`kinematic_candidates`, with
    :func:`candidate_shapes` as the fall-back when there are none; for the other families
    :func:`candidate_shapes`. Each is slowed into 90 % of the rate box, skipped where its
    sampled regularity falls to :data:`SEED_REGULARITY` or below or its evaluation fails,
    and ranked by its geometric phase (purely kinematic problems) or by
    :func:`snakeplan.evaluate` (the displacement along the objective's direction, or minus
    the distance to a target).

    Parameters
    ----------
    problem : Problem
        Its family, objective, limits, period, cycles and rho0.
    system : MixedSystem
        The built system.

    Returns
    -------
    Gait or None
        The best candidate, or None when no candidate qualifies.
    """
    best, best_score = None, -math.inf
    shapes = kinematic_candidates(problem, system) if problem.family == "kinematic" else []
    # ranking purely kinematic problems by I_GEO alone would favour big loops that are far
    # from the rho_dot = 0 fields; the generic shapes are only the fall-back
    shapes = shapes or candidate_shapes(problem, system.m)
    for gait in shapes:
        gait = _fits_rates(problem, gait)
        t = np.arange(400) * gait.period / 400
        reg = np.array(system.reduced.mapped("regularity", t.size)(gait.r(t).T).full()).ravel()
        if not np.all(reg > SEED_REGULARITY):  # keep well away from singular configurations
            continue
        try:
            score = _score(problem, system, gait)
        except SnakeplanError:
            continue
        if score > best_score:
            best, best_score = gait, score
    return best
