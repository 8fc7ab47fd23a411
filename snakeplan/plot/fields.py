"""Functions over the base space: height functions, gamma functions and Delta_rho.

The height functions F (paper Fig. 2 a-c), the gamma functions G (Fig. 2 d-f), and where
purely kinematic motion is possible (Delta_rho, Fig. 3).
"""

from __future__ import annotations

import numpy as np

from .. import analysis
from ._common import CLIP_PERCENTILE, DIRECTIONS, base_label, mark_singular, new_figure, require_planar_base, signed_mesh

def height(system, *, grid: int = 101, bounds=None, curves=()):
    """Draw the three height functions F^i over the base, signed regions shaded.

    F^i = dA^i_1/dr2 - dA^i_2/dr1 (:func:`snakeplan.analysis.height_functions`), so that
    I_GEO^i over a gait is the integral of F^i over the region it encloses counter-clockwise.
    Red is positive, blue negative; the colour scale is clipped at the CLIP_PERCENTILE-th
    percentile of |F^i| over the grid, since the functions blow up at the singular
    configurations.

    Parameters
    ----------
    system : MixedSystem
        Two-dimensional base.
    grid : int
        Points per base axis.
    bounds : ((float, float), (float, float)), optional
        Base box (rad); default the system's ``base_bounds``.
    curves : sequence of (str, (n, 2) ndarray)
        Base curves (e.g. gaits) drawn on every panel, as (label, points (rad)).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes (``F1 (x)``, ``F2 (y)``, ``F3 (theta)``), each with a colorbar; the
        zero level is a black contour, singular configurations are red crosses.

    Raises
    ------
    InputError
        The base is not two-dimensional, or ``grid`` is out of its bounds.
    """
    require_planar_base(system, "the height functions")
    return _signed_panels(system, analysis.height_functions, "F", grid, bounds, curves,
                          "height function F^{i} = dA^{i}_1/dr2 - dA^{i}_2/dr1 "
                          "(I_GEO = area integral, counter-clockwise)")


def gamma(system, *, grid: int = 101, bounds=None, curves=()):
    """Draw the three gamma functions G^i = Gamma_bar^i over the base.

    The same layout as :func:`height`. G gives the dynamic part of the body velocity from
    the momentum, xi_dyn = G rho (:func:`snakeplan.analysis.gamma_functions`).

    Parameters
    ----------
    system : MixedSystem
        Two-dimensional base, one momentum variable.
    grid : int
        Points per base axis.
    bounds : ((float, float), (float, float)), optional
        Base box (rad); default the system's ``base_bounds``.
    curves : sequence of (str, (n, 2) ndarray)
        Base curves (e.g. gaits) drawn on every panel, as (label, points (rad)).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes (``G1 (x)``, ``G2 (y)``, ``G3 (theta)``), each with a colorbar; the
        zero level is a black contour, singular configurations are red crosses.

    Raises
    ------
    InputError
        The base is not two-dimensional, the system has not one momentum variable, or
        ``grid`` is out of its bounds.
    """
    require_planar_base(system, "the gamma functions")
    return _signed_panels(system, analysis.gamma_functions, "G", grid, bounds, curves,
                          "gamma function G^{i} = Gamma_bar^{i} (xi_dyn = G rho)")


def _signed_panels(system, fn, letter, grid, bounds, curves, what):
    R1, R2, pts = analysis.base_grid(system, grid, bounds)
    values = fn(system, pts)  # (grid^2, 3)
    fig = new_figure(15, 4.6)
    axes = fig.subplots(1, 3)
    for i, ax in enumerate(axes):
        Z = values[:, i].reshape(R1.shape)
        mesh = signed_mesh(ax, R1, R2, Z)
        mark_singular(ax, system)
        _draw_curves(ax, curves)
        cb = fig.colorbar(mesh, ax=ax, shrink=0.85)
        cb.set_label(f"{letter}{i + 1} (clipped at {CLIP_PERCENTILE:g}th pct of |{letter}{i + 1}|)")
        ax.set_title(f"{letter}{i + 1} ({DIRECTIONS[i]})")
        ax.set_xlabel(base_label(system, 0))
        ax.set_ylabel(base_label(system, 1))
        ax.set_aspect("equal")
        ax.set_xlim(R1.min(), R1.max())
        ax.set_ylim(R2.min(), R2.max())
    fig.suptitle(f"{system.name}: {what.format(i='i')}", fontsize=10)
    return fig


def delta_rho(system, *, grid: int = 81, bounds=None, seeds: int = 5, curve_length: float = 1.2, curves=()):
    """Draw where purely kinematic motion is impossible, and the two rho_dot = 0 direction fields.

    Where Delta_rho < 0, rdot^T Sigma_bar rdot is sign-definite, so no base velocity keeps
    rho constant (:func:`snakeplan.analysis.delta_rho`). Elsewhere the two direction fields
    v^T Sigma_bar v = 0 (:func:`snakeplan.analysis.kinematic_directions`) are drawn on a
    17 x 17 grid, with integral curves (:func:`snakeplan.analysis.kinematic_curve`).

    Parameters
    ----------
    system : MixedSystem
        Two-dimensional base, one momentum variable.
    grid : int
        Points per base axis for the shaded region.
    bounds : ((float, float), (float, float)), optional
        Base box (rad); default the system's ``base_bounds``.
    seeds : int
        The integral curves start on a ``seeds`` x ``seeds`` grid (each traced both ways).
    curve_length : float
        Arc length of each half integral curve (rad).
    curves : sequence of (str, (n, 2) ndarray)
        Base curves drawn on every panel, as (label, points (rad)).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes: ``Delta_rho < 0`` (shaded, gid ``delta-rho-negative``: a masked
        pcolormesh whose unmasked cells are the grid points with Delta_rho < 0), and the
        fields ``rho_dot = 0, field 1`` / ``field 2`` with arrows and integral curves.

    Raises
    ------
    InputError
        The base is not two-dimensional, the system has not one momentum variable, or
        ``grid`` or ``seeds`` is out of its bounds.
    """
    require_planar_base(system, "Delta_rho")
    R1, R2, pts = analysis.base_grid(system, grid, bounds)
    D = analysis.delta_rho(system, pts).reshape(R1.shape)
    negative = np.ma.masked_where(~(D < 0), np.ones_like(D))
    fig = new_figure(15, 4.8)
    axes = fig.subplots(1, 3)
    fraction = float(np.mean(D < 0))
    for ax in axes:
        ax.pcolormesh(R1, R2, negative, shading="nearest", cmap="Greys", vmin=0, vmax=2.5, rasterized=True,
                      gid="delta-rho-negative")
        if np.nanmin(D) < 0 < np.nanmax(D):
            ax.contour(R1, R2, D, levels=[0.0], colors="0.3", linewidths=0.8)
        mark_singular(ax, system)
        ax.set_xlabel(base_label(system, 0))
        ax.set_ylabel(base_label(system, 1))
        ax.set_aspect("equal")
        ax.set_xlim(R1.min(), R1.max())
        ax.set_ylim(R2.min(), R2.max())
    axes[0].set_title(f"Delta_rho < 0 (shaded, {fraction:.1%} of the box):\nno purely kinematic motion there")
    # the direction fields on a coarse grid, and integral curves from a few seeds
    _, _, qpts = analysis.base_grid(system, 17, bounds)
    dirs = analysis.kinematic_directions(system, qpts)  # (n, 2 fields, 2)
    S1, S2, spts = analysis.base_grid(system, seeds + 2, bounds)
    inner = (S1 > S1.min()) & (S1 < S1.max()) & (S2 > S2.min()) & (S2 < S2.max())
    spts = spts[inner.ravel()]
    sdirs = analysis.kinematic_directions(system, spts)
    colours = ("tab:blue", "tab:orange")
    for j, ax in enumerate(axes[1:]):
        ok = np.all(np.isfinite(dirs[:, j]), axis=1)  # no direction where Delta_rho < 0
        ax.quiver(qpts[ok, 0], qpts[ok, 1], dirs[ok, j, 0], dirs[ok, j, 1], color=colours[j], angles="xy",
                  pivot="middle", scale=28, width=0.004, headwidth=0, headlength=0, headaxislength=0,
                  gid=f"field-{j + 1}")
        for r0, v in zip(spts, sdirs[:, j]):
            if np.any(np.isnan(v)):
                continue
            for sign in (1.0, -1.0):
                c = analysis.kinematic_curve(system, r0, sign * v, curve_length, step=0.01)
                ax.plot(c[:, 0], c[:, 1], color=colours[j], lw=1.1, gid=f"integral-curve-{j + 1}")
        ax.set_title(f"rho_dot = 0, field {j + 1} (integral curves)")
    for ax in axes:
        _draw_curves(ax, curves)
    fig.suptitle(f"{system.name}: purely kinematic directions, rdot^T Sigma_bar rdot = 0", fontsize=10)
    return fig


#: Colours of overlaid curves (distinct from the fields' blue and orange).
CURVE_COLOURS = ("k", "tab:purple", "tab:green", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")


def _draw_curves(ax, curves) -> None:
    for k, (label, c) in enumerate(curves):
        c = np.asarray(c, dtype=float)
        colour = CURVE_COLOURS[k % len(CURVE_COLOURS)]
        ax.plot(c[:, 0], c[:, 1], color=colour, lw=1.8, label=label, gid="curve")
        ax.plot(c[0, 0], c[0, 1], "o", color=colour, ms=4)
    if curves:
        ax.legend(loc="lower left", fontsize=7)
