"""The curves a phase's NLP starts from.

A closed gait moved to start and end at rest at the junction (:func:`_rest_start`),
traversed backwards (:func:`_reversed`) or shrunk about the junction (:func:`_shrunk`), and
the purely kinematic polygons traced through the junction (:func:`junction_kinematic_seeds`),
the nearest of them to a per-cycle target first (:func:`_nearest_seeds`).
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis import kinematic_curves, kinematic_directions
from ..gaits import HermiteGait


def _rest_start(gait, junction, knots: int) -> HermiteGait:
    """Return a guess at rest at the junction.

    The closed curve shifted so that its point nearest the junction lands on it, restarted
    there, and time-warped with phi(t) = t - T/(2 pi) sin(2 pi t / T) so that it starts and
    ends with zero rate.
    """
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


def junction_kinematic_seeds(system, junction, limits, period) -> list:
    """Return purely kinematic closed curves through the junction, at rest there and at every corner.

    The paper's polygons of rho_dot = 0 integral curves (loops A B -A -B and figure-eights,
    A and B the two null directions at the junction), each leg traced along its field
    (:func:`snakeplan.analysis.kinematic_curves`) and traversed from rest to rest, so the
    corners cost no momentum. Each word (``loop``, ``loop-rev``, ``eight-A``, ``eight-B``) is
    traced with legs 0.25 and 0.45 times the narrower joint's half box long; a polygon that
    leaves the joint box or meets a point where the fields do not exist is left out. The
    last corner is closed exactly (the traced legs miss by ~1e-3).

    Parameters
    ----------
    system : MixedSystem
        The system; only one with a two-dimensional base and one momentum has such polygons.
    junction : (m,) ndarray
        The junction configuration (rad).
    limits : Limits
        The limits whose joint box (``alpha``) the polygons stay in.
    period : float
        The period (s) of each curve, shared equally by its legs.

    Returns
    -------
    list of HermiteGait
        The polygons, named ``junction-<word>-<size>``; empty unless the base is
        two-dimensional with one momentum and the null directions exist at the junction.
    """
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
                seg = kinematic_curves(system, P[None, :], table[t][None, :], np.array([size * half]))[0]
                legs.append(seg)
                P = seg[-1]
            if any(np.any(np.isnan(seg)) or np.any(seg < lo) or np.any(seg > hi) for seg in legs):
                continue
            legs[-1][-1] = junction  # close the last corner exactly (the traced legs miss by ~1e-3)
            out.append(_rest_to_rest(legs, period, f"junction-{label}-{size:g}"))
    return out


def _rest_to_rest(legs, period, name) -> HermiteGait:
    """Return a Hermite curve through the traced legs (each (s + 1, 2)), equal time per leg.

    At rest at every corner, with central-difference rates inside the legs.
    """
    dt = period / len(legs) / (legs[0].shape[0] - 1)
    R, V = [], []
    for seg in legs:
        rates = np.zeros_like(seg)
        rates[1:-1] = (seg[2:] - seg[:-2]) / (2 * dt)
        R.append(seg[:-1])
        V.append(rates[:-1])
    R, V = np.vstack(R), np.vstack(V)
    return HermiteGait(np.arange(R.shape[0] + 1) * dt, R, V, name=name)


def _nearest_seeds(seeds, target, k: int) -> list:
    """Return the k gaits of ``seeds`` = [(gait, one-cycle displacement (3,))] nearest ``target``.

    The gaits whose displacement is nearest ``target`` (Euclidean in (x, y, theta): m and
    rad, both of order 0.1 here).
    """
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
    """Return the closed Hermite curve with its excursion from ``about`` (m,) scaled by ``scale``."""
    b = gait.breaks
    r, rd, _ = gait.sample(b[:-1])
    about = np.asarray(about, dtype=float)
    return HermiteGait(b, about + scale * (r - about), scale * rd, name=f"{gait.name}-x{scale:.2f}")


def _reversed(gait) -> HermiteGait:
    """Return the same closed Hermite curve traversed backwards, exactly.

    Same knots, mirrored in time; rates change sign: its geometric phase changes sign.
    """
    T, b = gait.period, gait.breaks
    r, rd, _ = gait.sample(np.mod(b[::-1][:-1], T))
    return HermiteGait(T - b[::-1], r, -rd, name=f"{gait.name}-reversed")
