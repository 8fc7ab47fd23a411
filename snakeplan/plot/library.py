"""The planner's gait library, drawn in the base over the height functions.

Per family and body direction, the gait a phase along that direction starts from, drawn in
the base over the height function of the direction.
"""

from __future__ import annotations

import numpy as np

from .. import analysis
from ._common import (
    DIRECTION_UNITS,
    DIRECTIONS,
    curve_over_base,
    new_figure,
    require_planar_base,
    signed_mesh,
)


def library(system, libraries: dict, junction, limits_box=None):
    """Draw a system's gait libraries (``planning.gait_library`` per family).

    Each panel shows one period of the guess gait (241 samples) over F_i of its direction,
    in a box around the guess and the junction.

    Parameters
    ----------
    system : MixedSystem
        A system with a two-dimensional base.
    libraries : dict
        {family: library}; a library maps ``x``, ``y``, ``theta`` to (capability, guess gait),
        the capability in m, m, rad per cycle.
    junction : (2,) ndarray
        The rest configuration every library gait starts and ends at (rad).
    limits_box : ((2,) ndarray, (2,) ndarray), optional
        The joint box (low, high) (rad), drawn as a dashed frame.

    Returns
    -------
    matplotlib.figure.Figure
        One row per family, one column per direction (gid ``family:direction``): the guess's
        closed curve over F_i, arrows along its direction of travel, the junction, the
        singular configurations; the title gives the capability (the most one cycle moves).

    Raises
    ------
    InputError
        The base is not two-dimensional.
    """
    require_planar_base(system, "the gait library")
    fams = list(libraries)
    fig = new_figure(13.5, 4.2 * len(fams))
    axes = np.atleast_2d(fig.subplots(len(fams), 3, squeeze=False))
    junction = np.asarray(junction, dtype=float)
    for row, fam in enumerate(fams):
        for i, d in enumerate(DIRECTIONS):
            ax = axes[row, i]
            cap, gait = libraries[fam][d]
            t = np.linspace(0.0, gait.period, 241)
            c = gait.sample(t)[0]
            span = np.ptp(np.vstack([c, junction[None]]), axis=0)
            pad = np.maximum(0.25 * span, 0.15)
            bounds = [(min(c[:, k].min(), junction[k]) - pad[k], max(c[:, k].max(), junction[k]) + pad[k])
                      for k in range(2)]
            R1, R2, pts = analysis.base_grid(system, 61, bounds)
            signed_mesh(ax, R1, R2, analysis.height_functions(system, pts)[:, i].reshape(R1.shape))
            curve_over_base(ax, system, c, bounds, lw=1.2)
            ax.plot(*junction, "o", color="tab:orange", ms=7, label="junction (rest)")
            if limits_box is not None:
                lo, hi = (np.asarray(v, dtype=float) for v in limits_box)
                ax.plot([lo[0], hi[0], hi[0], lo[0], lo[0]], [lo[1], lo[1], hi[1], hi[1], lo[1]], color="0.4",
                        lw=0.8, ls="--")
            ax.set_gid(f"{fam}:{d}")
            ax.set_title(f"{fam} along {d}: at most {cap:.4g} {DIRECTION_UNITS[i]} per cycle", fontsize=9)
    fig.suptitle(f"gait library of {system.name}: the guess of a phase along each direction, over F_i", fontsize=10)
    return fig
