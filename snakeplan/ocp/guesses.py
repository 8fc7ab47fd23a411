"""Initial guesses for a transcription: a gait (or knots) turned into a decision vector.

The base curve's knots are sampled from the gait; the fiber states are integrated along the
resulting Hermite curve with the NLP's own ODE, so a guess from a feasible gait satisfies the
collocation equations up to the discretisation error.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..analysis import initial_integrating_factor
from ..gaits import HermiteGait
from ..interrupts import reraise, watch


def guess_from_gait(tr, gait, problem=None) -> np.ndarray:
    """Build a decision vector from a gait.

    The knots are sampled from the gait (time-scaled to the transcription's period), the fiber
    states integrated along the resulting Hermite curve with the NLP's own ODE from
    ``problem``'s rho0 (default: the problem the transcription was built for), as
    :func:`guess_from_knots`.

    Parameters
    ----------
    tr : Transcription
        The transcription the vector is for.
    gait : Gait
        The base curve; its period is scaled to the transcription's period T (s).
    problem : Problem, optional
        The problem whose rho0 starts the fiber states (default ``tr.problem``).

    Returns
    -------
    (n_x,) ndarray
        The decision vector, in the transcription's order (see :func:`guess_from_knots`).

    Raises
    ------
    InputError
        If the sampled knots are not finite (:class:`~snakeplan.gaits.HermiteGait`).
    """
    scale = gait.period / tr.T
    tk = tr.knot_times
    Rk = gait.r(tk * scale)
    Vk = gait.rdot(tk * scale) * scale
    return guess_from_knots(tr, Rk, Vk, problem)


def guess_from_knots(tr, Rk, Vk, problem=None) -> np.ndarray:
    """Build a decision vector from knot values and rates.

    The Hermite curve through the knots is the base curve; the fiber states are integrated
    along it (CVODES, 1e-10) from ``problem``'s rho0 at every collocation point and at the
    end. The vector holds, knot by knot, r_k, rdot_k and each cycle's fiber states (nz, d + 1)
    column-major, then the end state z_end (nz,).

    Parameters
    ----------
    tr : Transcription
        The transcription the vector is for.
    Rk : (N, m) ndarray
        Knot values r_k (rad) at the transcription's knot times.
    Vk : (N, m) ndarray
        Knot rates rdot_k (rad/s).
    problem : Problem, optional
        The problem whose rho0 starts the fiber states (default ``tr.problem``).

    Returns
    -------
    (n_x,) ndarray
        The decision vector.

    Raises
    ------
    InputError
        If ``Rk`` or ``Vk`` is not of shape (N, m) or not finite (:class:`~snakeplan.gaits.HermiteGait`).
    """
    herm = HermiteGait(np.append(tr.knot_times, tr.T), Rk, Vk, name="guess")
    times = tr.point_times()
    flat = np.unique(np.append(times.ravel(), tr.C * tr.T))
    rho0 = float((problem or tr.problem).rho0)
    Zs = _integrate_fiber(tr, herm, flat, rho0)
    lookup = {round(float(t), 12): Zs[i] for i, t in enumerate(flat)}
    parts = []
    for k in range(tr.N):
        parts += [Rk[k], Vk[k]]
        for c in range(tr.C):
            block = np.array([lookup[round(float(t), 12)] for t in times[c, k]])  # (d+1, nz)
            parts.append(block.ravel())  # column-major (nz, d+1) == row-major (d+1, nz)
    parts.append(lookup[round(tr.C * tr.T, 12)])
    return np.concatenate(parts)


def _integrate_fiber(tr, gait, times, rho0):
    """Return the fiber states z at ``times`` (sorted, from 0) along ``gait``, (len(times), nz).

    The start state has eta0 = ln h(r(0)); an integration that fails gives the start state
    throughout (a guess need not be good, an interrupt still stops).
    """
    t = ca.SX.sym("t")
    r, rd, _ = gait.function(t)
    z = ca.SX.sym("z", tr.nz)
    z0 = np.zeros(tr.nz)
    if not tr.kinematic:
        z0[0] = rho0
        z0[1] = math.log(initial_integrating_factor(tr.system, gait.r([0.0])[0]))
    F = ca.integrator("guess", "cvodes", {"t": t, "x": z, "ode": tr.f(r, rd, z)[0]}, 0.0, list(times[1:]),
                      {"abstol": 1e-10, "reltol": 1e-10, "linear_multistep_method": "adams",
                       "max_num_steps": 100000})
    try:
        with watch():
            out = np.array(F(x0=z0)["xf"].full()).T
    except RuntimeError as exc:
        reraise(exc)  # an interrupt inside CVODES stops the solve; a failed guess does not
        out = np.tile(z0, (len(times) - 1, 1))
    out = np.vstack([z0, out])
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)
