"""Singular configurations along a gait: the regularity of K sampled and refined over a period.

:func:`check_regular` raises where the base curve reaches a singular configuration (the
regularity |det K| / prod |K_i| of :func:`regularity_along` at or below
SINGULAR_REGULARITY), refining sampled minima by :func:`golden_minimum`.
"""

from __future__ import annotations

import math
import weakref

import casadi as ca
import numpy as np

from ..errors import InputError, SingularConfigurationError

#: Regularity of K (|det K| / product of its row norms) at or below which a configuration
#: counts as singular.
SINGULAR_REGULARITY = 1e-6

#: Sampled local minima of the regularity below this are refined (a crossing of a singular
#: point between samples shows up as ~ the sample spacing, far above SINGULAR_REGULARITY).
REFINE_REGULARITY = 0.05

# -- singular configurations along a gait -------------------------------------------------
_REGULARITY_FNS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def regularity_along(system, gait, dense: int):
    """Return CasADi Functions t -> Hadamard ratio of K(r(t)), for one time and mapped over ``dense`` times.

    The ratio is :attr:`ReducedDynamics.regularity
    <snakeplan.mechanics.reduction.ReducedDynamics.regularity>`, |det K| / prod |K_i|, in
    [0, 1]. Cached per gait and system (both weakly).

    Parameters
    ----------
    system : MixedSystem
        The system whose K is evaluated.
    gait : Gait
        The base curve r(t).
    dense : int
        Number of times of the mapped Function.

    Returns
    -------
    one : casadi.Function
        Scalar time t (s) -> the ratio at r(t).
    mapped : casadi.Function
        Times (1, dense) (s) -> the ratios (1, dense).
    """
    per_system = _REGULARITY_FNS.setdefault(gait, weakref.WeakKeyDictionary())
    if system not in per_system:
        t = ca.SX.sym("t")
        per_system[system] = {"one": ca.Function("regularity_t", [t], [system.reduced.regularity(gait.function(t)[0])])}
    fns = per_system[system]
    if dense not in fns:
        fns[dense] = fns["one"].map(dense)
    return fns["one"], fns[dense]


def _check_finite(system, gait, t) -> None:
    """Raise an InputError naming the first time and base variable where the curve is NaN or infinite.

    The curve's values, rates or accelerations: a gait undefined there, not a singularity.
    """
    for what, values in zip(("value", "rate", "acceleration"), gait.sample(t)):
        bad = ~np.isfinite(np.asarray(values, dtype=float))
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise InputError(f"gait {gait.name!r} is not defined at t = {t[i]:.6g} s: the {what} of "
                             f"{system.base_names[j]} is {values[i, j]} (e.g. the log or sqrt of a negative number)")


_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0  # 1/golden ratio


def golden_minimum(f, a: float, b: float, xatol: float = 1e-12) -> tuple[float, float]:
    """Return (t, f(t)) of a minimum of ``f`` on [a, b] by golden-section search, to ``xatol``.

    This 1-D refinement is all the regularity check needs; scipy.optimize's bounded
    minimize_scalar does the same, but importing scipy.optimize costs 0.4-0.7 s, more than a
    whole gait solve's IPOPT time. About 50 evaluations bring an interval of 1e-2 s to 1e-12 s.
    The result is the best of the last two inner points and the ends ``a`` and ``b``.

    Parameters
    ----------
    f : callable
        float -> float, the function to minimize.
    a, b : float
        The interval, a < b.
    xatol : float
        Width of the interval at which the search stops.

    Returns
    -------
    t : float
        Where the minimum found is.
    value : float
        f(t).
    """
    x1, x2 = b - _INVPHI * (b - a), a + _INVPHI * (b - a)
    f1, f2 = f(x1), f(x2)
    while b - a > xatol:
        if f1 <= f2:  # the minimum is in [a, x2]
            b, x2, f2 = x2, x1, f1
            x1 = b - _INVPHI * (b - a)
            f1 = f(x1)
        else:  # in [x1, b]
            a, x1, f1 = x1, x2, f2
            x2 = a + _INVPHI * (b - a)
            f2 = f(x2)
    best = min(((x1, f1), (x2, f2), (a, f(a)), (b, f(b))), key=lambda p: p[1])
    return float(best[0]), float(best[1])


def check_regular(system, gait, t_end: float, threshold: float = SINGULAR_REGULARITY, dense: int = 1000) -> None:
    """Raise :class:`SingularConfigurationError` if the base curve reaches a singular configuration in [0, t_end].

    Singular is a regularity of K at or below ``threshold``. The regularity
    |det K| / prod |K_i| is sampled densely over one period (the curve repeats); every
    sampled local minimum below ``REFINE_REGULARITY`` (the 16 lowest) is refined by a
    bounded scalar search (:func:`golden_minimum`), so that a curve passing exactly through
    a singular point between samples is caught. The curve is first checked to be finite at
    the samples.

    Parameters
    ----------
    system : MixedSystem
        The system whose K is checked.
    gait : Gait
        The base curve.
    t_end : float
        End of the motion (s); the samples cover [0, min(t_end, T)].
    threshold : float
        Regularity at or below which a configuration counts as singular
        (:data:`SINGULAR_REGULARITY`).
    dense : int
        Number of sample intervals (``dense + 1`` samples).

    Raises
    ------
    SingularConfigurationError
        With the time (s) and the base configuration (rad) of the first singular
        configuration the motion reaches.
    InputError
        When the curve (its values, rates or accelerations) is NaN or infinite at a sample.
    """
    t = np.linspace(0.0, min(t_end, gait.period), dense + 1)
    _check_finite(system, gait, t)
    fn, fn_dense = regularity_along(system, gait, t.size)
    reg = np.nan_to_num(np.array(fn_dense(t.reshape(1, -1)).full()).ravel(), nan=0.0)
    # candidates: samples at or below the threshold, and refined sampled local minima
    hits = [(float(t[i]), float(reg[i])) for i in np.flatnonzero(reg <= threshold)[:1]]
    idx = [i for i in range(1, len(t) - 1)
           if reg[i] <= reg[i - 1] and reg[i] <= reg[i + 1] and reg[i] < REFINE_REGULARITY]
    for i in sorted(idx, key=lambda i: reg[i])[:16]:
        t_min, value = golden_minimum(lambda s: float(fn(s)), t[i - 1], t[i + 1], xatol=1e-12)
        if value <= threshold:
            hits.append((t_min, value))
    if hits:
        t_hit, value = min(hits)  # the first singular configuration the motion reaches
        r = gait.r([t_hit])[0]
        names = ", ".join(f"{n} = {v:.6g}" for n, v in zip(system.base_names, r))
        raise SingularConfigurationError(
            f"gait {gait.name!r} reaches a singular configuration of {system.name} at t = {t_hit:.6g} s "
            f"({names} rad; |det K| / prod |K_i| = {value:.2e})", t_hit, r,
        )
