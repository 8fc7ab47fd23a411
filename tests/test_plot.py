"""Pictures (Agg): the panels, labels and colorbars are there, and what is drawn is the
physics: signs of the height functions against finite differences of A, the shaded
Delta_rho < 0 area against a direct eigenvalue count, the drawn wheels against the full
model's geometry, the GIF's frame count. Files only under tmp_path."""

import json

import casadi as ca
import numpy as np
import pytest
from PIL import Image

import snakeplan as sp
from snakeplan import analysis, plot
from snakeplan.cli import main

#: Central differences of A with step FD_STEP are accurate to ~FD_STEP^2 * |A'''|.
FD_STEP = 1e-5
FD_TOL = 1e-6
#: v^T Sigma_bar v for the drawn unit kinematic directions (exact up to round-off).
DIRECTION_TOL = 1e-10
#: Drawn wheel midpoints vs the full model's world geometry (same formulas, float64).
GEOMETRY_TOL = 1e-12


def _main_axes(fig):
    """The axes that are not colorbars."""
    return [ax for ax in fig.axes if not hasattr(ax, "_colorbar") and ax.get_label() != "<colorbar>"]


def _colorbars(fig):
    return [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]


def _height_fd(vis, r):
    """F^i = dA^i_1/dr2 - dA^i_2/dr1 by central differences of A (the paper's definition, our sign)."""
    A = vis.reduced.A

    def a(q):
        return np.array(A(q).full())

    e1, e2 = np.array([FD_STEP, 0.0]), np.array([0.0, FD_STEP])
    dA_dr1 = (a(r + e1) - a(r - e1)) / (2 * FD_STEP)
    dA_dr2 = (a(r + e2) - a(r - e2)) / (2 * FD_STEP)
    return dA_dr2[:, 0] - dA_dr1[:, 1]


def test_height_panels_show_the_height_functions_with_their_signs(vis):
    fig = plot.height(vis, grid=21)
    axes = _main_axes(fig)
    assert [ax.get_title() for ax in axes] == ["F1 (x)", "F2 (y)", "F3 (theta)"]
    assert len(_colorbars(fig)) == 3
    assert all(ax.get_xlabel() == "alpha1 (rad)" and ax.get_ylabel() == "alpha2 (rad)" for ax in axes)
    R1, R2, pts = analysis.base_grid(vis, 21)
    rng = np.random.default_rng(3)
    for i, ax in enumerate(axes):
        mesh = ax.collections[0]
        shown = np.asarray(mesh.get_array()).reshape(R1.shape)
        norm = mesh.norm
        assert norm.vcenter == 0.0 and norm.vmin == -norm.vmax  # white is zero, symmetric scale
        for k in rng.choice(pts.shape[0], 12, replace=False):
            F = _height_fd(vis, pts[k])[i]
            if abs(F) > 1e-3:  # the shading's sign is the function's sign
                assert np.sign(shown.ravel()[k]) == np.sign(F)
            if abs(F) < norm.vmax:  # unclipped values are the values
                assert abs(shown.ravel()[k] - F) < FD_TOL * max(1.0, abs(F)) + 1e-6
        # the singular configurations (+-pi/2, -+pi/2) are marked
        marks = [ln for ln in ax.lines if ln.get_gid() == "singular"]
        assert len(marks) == 1
        got = np.sort(np.column_stack(marks[0].get_data()), axis=0)
        np.testing.assert_allclose(got, [[-np.pi / 2, -np.pi / 2], [np.pi / 2, np.pi / 2]], atol=1e-8)


def test_gamma_panels_and_overlaid_gait(vis):
    m = sp.evaluate(vis, sp.gaits.table1("kinodynamic-1"))
    fig = plot.gamma(vis, grid=15, curves=[("kd-1", m.r)])
    axes = _main_axes(fig)
    assert [ax.get_title() for ax in axes] == ["G1 (x)", "G2 (y)", "G3 (theta)"]
    assert [cb.get_ylabel().split()[0] for cb in _colorbars(fig)] == ["G1", "G2", "G3"]
    R1, _, pts = analysis.base_grid(vis, 15)
    G = analysis.gamma_functions(vis, pts)
    shown = np.asarray(axes[1].collections[0].get_array()).ravel()
    vmax = axes[1].collections[0].norm.vmax
    np.testing.assert_allclose(shown, np.clip(G[:, 1], -vmax, vmax), rtol=1e-12, atol=1e-12)
    curve = [ln for ln in axes[0].lines if ln.get_gid() == "curve"][0]
    np.testing.assert_array_equal(np.column_stack(curve.get_data()), m.r)


def test_delta_rho_shading_matches_a_direct_count(vis):
    grid = 31
    fig = plot.delta_rho(vis, grid=grid, seeds=2, curve_length=0.4)
    axes = _main_axes(fig)
    assert len(axes) == 3
    assert axes[1].get_title().startswith("rho_dot = 0, field 1") and axes[2].get_title().startswith(
        "rho_dot = 0, field 2")
    shaded = [c for c in axes[0].collections if c.get_gid() == "delta-rho-negative"][0]
    drawn_fraction = float(np.mean(~np.ma.getmaskarray(shaded.get_array())))
    # direct count: Delta_rho < 0 <=> Sigma_bar is definite <=> its eigenvalues share a sign
    _, _, pts = analysis.base_grid(vis, grid)
    eig = np.linalg.eigvalsh(analysis.sigma_bar(vis, pts))
    definite = np.mean(eig[:, 0] * eig[:, 1] > 0)
    assert drawn_fraction == pytest.approx(definite, abs=0.5 / grid**2)
    assert 0.05 < drawn_fraction < 0.5  # the VIS has such regions, not everywhere (paper Fig. 3)
    assert f"{drawn_fraction:.1%}" in axes[0].get_title()
    # the drawn arrows are rho_dot = 0 directions: v^T Sigma_bar v = 0
    for j, ax in enumerate(axes[1:]):
        q = [c for c in ax.collections if c.get_gid() == f"field-{j + 1}"][0]
        S = analysis.sigma_bar(vis, q.get_offsets())
        ok = np.all(np.isfinite(S), axis=(1, 2))  # not at the singular points
        assert ok.sum() > 100
        V, S = np.column_stack([q.U, q.V])[ok], S[ok]
        np.testing.assert_allclose(np.linalg.norm(V, axis=1), 1.0, rtol=1e-12)
        assert np.all(analysis.delta_rho(vis, q.get_offsets()[ok]) >= 0)  # none where no direction exists
        quad = np.einsum("ni,nij,nj->n", V, S, V) / np.linalg.norm(S, axis=(1, 2))
        assert np.max(np.abs(quad)) < DIRECTION_TOL
        assert any(ln.get_gid() == f"integral-curve-{j + 1}" for ln in ax.lines)


@pytest.mark.parametrize("name", ["variable_inertia_snakeboard", "snakeboard"])
def test_drawn_wheels_are_where_the_full_model_puts_them(name):
    system = sp.systems.get(name)
    gait = sp.gaits.table1("kinodynamic-1") if name != "snakeboard" else sp.gaits.ExpressionGait(
        ["0.6*sin(t)", "0.5*cos(t)"], 2 * np.pi)
    m = sp.evaluate(system, gait, cycles=2)
    fig = plot.motion(system, [m], labels=["test"])
    ax = _main_axes(fig)[0]
    q = ca.SX.sym("q", 3 + system.m)
    geo = system.robot.world_geometry(q)
    wheels = ca.Function("w", [q], [ca.vertcat(*[c for c, _ in geo["wheels"]])])
    for tag, k in (("start", 0), ("end", -1)):
        expect = np.array(wheels(np.concatenate([m.pose[k], m.r[k]])).full()).reshape(-1, 2)
        lines = sorted((ln for ln in ax.lines if ln.get_gid().startswith(f"{tag}:wheel:")), key=lambda ln: ln.get_gid())
        assert len(lines) == len(expect) == len(system.robot.wheels)
        mid = np.array([np.mean(np.column_stack(ln.get_data()), axis=0) for ln in lines])
        np.testing.assert_allclose(mid, expect, atol=GEOMETRY_TOL)
    trace = [ln for ln in ax.lines if ln.get_gid() == "trace"][0]
    np.testing.assert_array_equal(np.column_stack(trace.get_data())[-1], m.pose[-1, :2])
    assert ax.get_xlabel() == "x (m)" and "cycles" in ax.get_title()


def test_motion_grid_has_one_panel_per_motion(vis):
    ms = [sp.evaluate(vis, sp.gaits.table1(n)) for n in ("dynamic-1", "dynamic-2", "kinodynamic-1", "kinodynamic-2")]
    fig = plot.motion(vis, ms)
    visible = [ax for ax in fig.axes if ax.axison]
    assert len(visible) == 4 and len(fig.axes) == 6  # 2 x 3 grid, two empty panels hidden
    assert [ax.get_title().splitlines()[0].split()[0] for ax in visible] == [m.gait for m in ms]


def test_gait_figure_panels_and_numbers(vis):
    m = sp.evaluate(vis, sp.gaits.table1("kinodynamic-1"), cycles=2)
    fig = plot.gait(vis, m, grid=21)
    byid = {ax.get_gid(): ax for ax in fig.axes if ax.get_gid()}
    assert set(byid) == {"curve", "r", "rho", "xi", "phases", "tau", "power"}
    assert plot.main_direction(m) == 0  # kinodynamic-1 moves along x
    assert byid["curve"].get_title().startswith("gait over F1 (x)")
    gait_line = [ln for ln in byid["curve"].lines if ln.get_gid() == "gait"][0]
    per = (m.t.size - 1) // 2
    np.testing.assert_array_equal(np.column_stack(gait_line.get_data()), m.r[:per + 1])
    ends = {ln.get_label(): ln.get_ydata()[-1] for ln in byid["phases"].lines}
    for i, d in enumerate(("x", "y", "theta")):
        assert ends[f"I_GEO {d}"] == m.I_geo[i] and ends[f"I_DYN {d}"] == m.I_dyn[i]
    assert byid["phases"].get_xlabel() == "t (s)"
    with pytest.raises(sp.errors.InputError, match="choose one of x, y, theta"):
        plot.gait(vis, m, direction="z")


def test_animation_writes_the_requested_frames(vis, tmp_path):
    m = sp.evaluate(vis, sp.gaits.table1("dynamic-2"))
    path = plot.animate(vis, m, tmp_path / "d2.gif", frames=7, dpi=40)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 7
    assert [p.name for p in tmp_path.iterdir()] == ["d2.gif"]  # no temporary left
    with pytest.raises(sp.errors.InputError, match="unknown animation format 'mp4'"):
        plot.animate(vis, m, tmp_path / "d2.mp4", frames=3)


def test_cli_plot_writes_pictures_and_rejects_bad_input(capsys, tmp_path):
    out = tmp_path / "h.png"
    assert main(["plot", "height", "--grid", "15", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    gif = tmp_path / "m.gif"
    assert main(["plot", "motion", "table1-dynamic-1", "-o", str(tmp_path / "m.svg"), "--animate", str(gif),
                 "--frames", "4"]) == 0
    assert (tmp_path / "m.svg").read_text().lstrip().startswith("<?xml")
    with Image.open(gif) as im:
        assert im.n_frames == 4
    capsys.readouterr()
    for argv, needle in ((["plot", "heights"], "valid kinds: height, gamma, delta-rho, motion, gait"),
                         (["plot", "gait"], "needs a TARGET"),
                         (["plot", "gait", "table1-dynamic-9"], "valid: table1-dynamic-1"),
                         (["plot", "motion", "table1-dynamic-1", "-o", str(tmp_path / "x.doc")], "unknown picture format"),
                         (["plot", "gamma", "--system", "free_three_link"], "one momentum variable"),
                         (["plot", "motion", "a.json"], "a.json: no such file")):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1, (argv, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h.png", "m.gif", "m.svg"]


def test_a_failed_solve_still_plots_and_the_file_plots_again(capsys, tmp_path):
    sol, pic = tmp_path / "fail.json", tmp_path / "fail.png"
    code = main(["solve", "vis-kinodynamic-x", "--intervals", "12", "--quiet", "-o", str(sol), "--set",
                 "solver.ipopt={ max_iter = 2 }", "--no-verify", "--plot", str(pic)])
    assert code == 3 and pic.exists()
    assert json.loads(sol.read_text())["status"]["success"] is False
    assert main(["plot", "gait", str(sol), "--grid", "11", "-o", str(tmp_path / "again.png")]) == 0
    assert "wrote" in capsys.readouterr().out


def test_the_core_never_imports_matplotlib():
    import subprocess
    import sys

    code = ("import sys, snakeplan, snakeplan.cli, snakeplan.verification, snakeplan.ocp, snakeplan.analysis; "
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr
