"""What every picture shares: figures without pyplot, axis labels, singular marks, atomic saving."""

from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from ..analysis import singular_configurations
from ..errors import InputError
from ..files import atomic_path

#: Body directions of the fiber, in the order of the paper's i = 1, 2, 3.
DIRECTIONS = ("x", "y", "theta")
#: Units of the body directions.
DIRECTION_UNITS = ("m", "m", "rad")
#: Colour scales of signed functions are clipped at this percentile of |value| over the grid:
#: the height and gamma functions blow up at the singular configurations, and an unclipped
#: scale would paint everything else white.
CLIP_PERCENTILE = 95.0


def new_figure(width: float, height: float) -> Figure:
    """Return a figure on the Agg canvas (no pyplot, no global state, no display needed)."""
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def base_label(system, i: int) -> str:
    """Return the axis label of base variable i, e.g. 'alpha1 (rad)'."""
    return f"{system.base_names[i]} (rad)"


def require_planar_base(system, what: str) -> None:
    """Raise an InputError naming ``what`` unless the system's base is two-dimensional (m = 2).

    The message is one line with the reason: these pictures shade a function over the plane
    of the two base variables, which a base of m != 2 variables does not have.
    """
    if system.m != 2:
        names = ", ".join(system.base_names)
        raise InputError(f"cannot draw {what}: these pictures are for two base variables, and {system.name} "
                         f"has {system.m} ({names})")


def signed_mesh(ax, R1, R2, Z):
    """Shade a signed function on a grid, with its zero level as a black contour.

    Red > 0, blue < 0, white at 0, the scale clipped at CLIP_PERCENTILE; returns the mesh.
    """
    finite = np.abs(Z[np.isfinite(Z)])
    vmax = float(np.percentile(finite, CLIP_PERCENTILE)) if finite.size else 1.0
    vmax = vmax if vmax > 0 else 1.0
    mesh = ax.pcolormesh(R1, R2, np.clip(Z, -vmax, vmax), shading="nearest", cmap="RdBu_r",
                         norm=TwoSlopeNorm(0.0, -vmax, vmax), rasterized=True)
    if np.nanmin(Z) < 0 < np.nanmax(Z):
        ax.contour(R1, R2, Z, levels=[0.0], colors="k", linewidths=0.9)
    return mesh


def mark_singular(ax, system) -> None:
    """Mark the singular configurations inside the axes' box (gid 'singular')."""
    pts = np.array([s.r for s in singular_configurations(system)]).reshape(-1, system.m)
    if pts.size:
        ax.plot(pts[:, 0], pts[:, 1], "x", color="crimson", ms=9, mew=2.2, gid="singular",
                label="singular configuration")


def curve_over_base(ax, system, c, bounds, lw: float = 1.5) -> None:
    """Draw a closed base curve c (n, 2) on a base-space axes.

    The curve with arrows along its direction of travel (counter-clockwise loops collect
    +area), the singular configurations, the axes limited to ``bounds`` ((lo, hi) per base
    variable), equal scales, labels.
    """
    ax.plot(c[:, 0], c[:, 1], color="k", lw=lw + 0.5, gid="gait")
    for k in np.linspace(0, len(c) - 1, 7)[:-1].astype(int):
        ax.annotate("", xy=c[k + 1], xytext=c[k], arrowprops={"arrowstyle": "->", "color": "k", "lw": lw})
    mark_singular(ax, system)
    ax.set_xlim(*bounds[0])
    ax.set_ylim(*bounds[1])
    ax.set_aspect("equal")
    ax.set_xlabel(base_label(system, 0))
    ax.set_ylabel(base_label(system, 1))


def check_picture_path(path, animation: bool = False) -> str:
    """Return the picture format of ``path`` from its suffix.

    An InputError naming the file when the format is unknown or its folder does not exist.

    Parameters
    ----------
    path : str or os.PathLike
        The picture file to be written.
    animation : bool
        Accept only the animation format (``gif``) instead of the Agg canvas's picture formats.

    Returns
    -------
    str
        The format: the suffix in lower case, without its dot (e.g. ``"png"``).

    Raises
    ------
    InputError
        The format is unknown or the folder does not exist.
    """
    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower().lstrip(".")
    formats = ("gif",) if animation else tuple(sorted(FigureCanvasAgg.get_supported_filetypes()))
    if suffix not in formats:
        raise InputError(f"{path}: unknown {'animation' if animation else 'picture'} format {suffix!r}; "
                         f"use one of {', '.join(formats)}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError(f"{path}: folder {folder} does not exist")
    return suffix


def save_figure(fig: Figure, path, dpi: int = 110, *, force: bool = False, inputs=()) -> str:
    """Write ``fig`` to ``path`` (format from the suffix) atomically; returns the path.

    ``force`` and ``inputs`` are those of :func:`snakeplan.files.check_output`: an existing
    file that is not a picture of this format, a link or a device is replaced only with force.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to write.
    path : str or os.PathLike
        The picture file; its suffix gives the format.
    dpi : int
        Resolution (dots per inch).
    force : bool
        Replace a link or a file of another kind, write into a device (see
        :func:`snakeplan.files.check_output`).
    inputs : iterable of paths
        The command's input files, which are never written.

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    InputError
        An unknown format, a missing folder, or a target :func:`snakeplan.files.check_output` refuses.
    """
    path = os.fspath(path)
    suffix = check_picture_path(path)
    with atomic_path(path, "." + suffix, force=force, inputs=inputs) as tmp:
        fig.savefig(tmp, dpi=dpi, format=suffix)
    return path
