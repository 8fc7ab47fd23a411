"""Smooth lower bounds of max and min, for the polygons' keep-out rows.

The NLP's rows take the max and the min of several terms, which IPOPT needs smooth. They are
replaced by the log-sum-exp bounds max_k(z) = (1/k) log sum exp(k z) - log(m) / k <= max z and
min_k(z) = -(1/k) log sum exp(-k z) <= min z, with k = SHARPNESS and m the number of terms, so
that a row built of them stays a lower bound of what it bounds; max_k(z) is below max z by at
most log(m) / k. Both are computed stably (shifted by the largest term) and work on CasADi
expressions and numpy values alike (``lib``). The rows that use them are the polygons'
(:mod:`snakeplan.obstacles.shapes`).
"""

from __future__ import annotations

import math

#: Sharpness (1/m) of the smooth max and min in the polygon rows (see the module docstring).
SHARPNESS = 200.0


def _softmax(z, lib):
    """Return (1/k) log sum exp(k z) - log(m) / k <= max z, computed stably."""
    k = SHARPNESS
    top = z[0]
    for v in z[1:]:
        top = lib.fmax(top, v)
    s = 0.0
    for v in z:
        s = s + lib.exp(k * (v - top))
    return top + lib.log(s) / k - math.log(len(z)) / k


def _softmin(z, lib):
    """Return -(1/k) log sum exp(-k z) <= min z: minus the smooth max of -z, without its shift."""
    return -(_softmax([-v for v in z], lib) + math.log(len(z)) / SHARPNESS)
