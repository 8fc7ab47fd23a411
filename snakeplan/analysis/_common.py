"""Base points, and the reduction's CasADi Functions evaluated at them.

The helpers every analysis module shares: checking a batch of base points ``r`` (n, m),
evaluating (the first output of) a CasADi Function of r at them, with the maps cached per
function and size, and requiring one momentum variable on a two-dimensional base.
"""

from __future__ import annotations

import weakref

import numpy as np

from ..errors import InputError


def _points(system, r) -> np.ndarray:
    r = np.atleast_2d(np.asarray(r, dtype=float))
    if r.shape[1] != system.m:
        raise InputError(f"base points must have {system.m} columns, got shape {r.shape}")
    return r


_MAPS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _map(fn, r: np.ndarray) -> np.ndarray:
    """Evaluate (the first output of) a CasADi Function of r at n points: (n, rows, cols).

    Maps are cached per function and size: building one costs more than evaluating it at a
    few points, and tracing curves evaluates one point at a time.
    """
    n = r.shape[0]
    maps = _MAPS.setdefault(fn, {})
    if n not in maps:
        maps[n] = fn.map(n)
    out = maps[n](r.T)
    out = np.array((out[0] if isinstance(out, tuple) else out).full())
    rows, cols = fn.size1_out(0), fn.size2_out(0)
    return out.reshape(rows, n, cols).transpose(1, 0, 2)


def _require_planar_momentum(system, what: str):
    red = system.reduced
    if red.n_p != 1:
        raise InputError(f"{what} needs one momentum variable (l - k = 1); {system.name} is {system.kind}")
    if system.m != 2:
        raise InputError(f"{what} needs a two-dimensional base; {system.name} has m = {system.m}")
    return red
