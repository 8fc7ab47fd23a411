"""A base of three joints: the four-link wheeled snake of problems/four-link-x.toml (two wheel
pairs, one momentum) through the reduction, the singular configurations, the optimizer, the
verification on the full model and the pictures."""

import json
import math

import numpy as np
import pytest

import snakeplan as sp
from snakeplan import analysis, plot
from snakeplan.cli import main
from snakeplan.mechanics import joint_torques

NAME = "four-link-x"
#: Reduced torques vs the full model's KKT torques, relative to the largest (both exact:
#: the difference is round-off).
TORQUE_TOL = 1e-8
#: What the refusal of a two-variable picture says.
REFUSAL = "these pictures are for two base variables, and four_link_snake has 3 (alpha1, alpha2, alpha3)"


@pytest.fixture(scope="module")
def snake():
    return sp.load_problem(NAME).build_system()


def _wrap(v):
    return (v + math.pi) % (2 * math.pi) - math.pi


def _off_the_axle_lines(r):
    """Distance (rad, summed over two coordinates) of points r (n, 3) from the two curves where
    the two axles are one line: (a1, 2 a1 - pi, -a1) and (a1, pi, a1)."""
    r = np.atleast_2d(r)
    one = np.abs(_wrap(r[:, 1] - 2 * r[:, 0] + math.pi)) + np.abs(_wrap(r[:, 2] + r[:, 0]))
    two = np.abs(_wrap(r[:, 1] - math.pi)) + np.abs(_wrap(r[:, 2] - r[:, 0]))
    return np.minimum(one, two)


def test_three_joints_two_wheel_pairs_one_scaled_momentum(snake):
    red = snake.reduced
    assert (snake.m, red.k, red.n_p) == (3, 2, 1)
    assert snake.kind == "mixed (l - k = 1)" and snake.has_full_model
    assert snake.base_names == ("alpha1", "alpha2", "alpha3")
    # the mass sits at the wheels: the integrating factor exists, rho = h p
    assert red.scaled
    res = red.identity_residuals()
    assert res["sigma_pp"] <= 1e-12 and res["curl_sigma_p_rdot"] <= 1e-12
    # the two constraint rows are independent away from the axle lines
    for r in snake.generic_points(9):
        sv = np.linalg.svd(snake.blocks_at(r)["omega_xi"], compute_uv=False)
        assert sv.shape == (2,) and sv[-1] / sv[0] > 1e-3


def test_singular_configurations_are_the_two_axle_lines(snake):
    """Found numerically in the 3-D base box: every point lies on one of the two curves where
    the axles are one line, each on a set of dimension >= 1 (a curve; 2 where the curves
    cross); K is singular along them."""
    found = analysis.singular_configurations(snake)
    pts = np.array([s.r for s in found])
    assert len(found) > 50 and pts.shape[1] == 3
    assert np.max(_off_the_axle_lines(pts)) <= 1e-9
    assert all(s.dimension >= 1 for s in found)
    a = np.linspace(-3.0, 3.0, 13)
    curve = np.column_stack([a, _wrap(2 * a - math.pi), -a])
    assert np.max(analysis.rcond_K(snake, curve)) <= 1e-12


@pytest.mark.slow
def test_keep_out_points_sample_the_axle_line_near_the_box(snake):
    """The keep-out points of a box of +-1 rad with margin 0.3 are samples of the axle line
    within the margin of the box, and every point of the box within 0.97 margin of the line
    is inside a keep-out ball (checked at seeded random points); the problem's box of
    +-0.8 rad has none."""
    keep = analysis.keep_out_points(snake, 0.3, -1.0, 1.0)
    assert keep.shape[0] >= 4 and np.max(_off_the_axle_lines(keep)) <= 1e-9
    gap = np.linalg.norm(np.maximum(0.0, np.abs(keep) - 1.0), axis=1)
    assert np.all(gap < 0.3)
    a = np.linspace(-math.pi, math.pi, 20001)
    line = np.column_stack([a, 2 * a - math.pi, -a])
    line = np.concatenate([line, -line])  # the branch through the corners (1, -1, -1) and (-1, 1, 1)
    rng = np.random.default_rng(7)
    direction = rng.normal(size=(100000, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    near = line[rng.integers(0, len(line), 100000)] + 0.97 * 0.3 * rng.uniform(0, 1, (100000, 1)) * direction
    near = near[np.all(np.abs(near) <= 1.0, axis=1)]
    assert len(near) > 50
    assert np.max(np.min(np.linalg.norm(near[:, None, :] - keep[None], axis=2), axis=1)) <= 0.3
    assert analysis.keep_out_points(snake, 0.3, -0.8, 0.8).shape == (0, 3)


def test_reduced_torques_are_the_full_models_kkt_torques(snake, rng):
    """At seeded random states, the three joint torques of the reduced base equation are the
    ones the full model's constrained (KKT) solve needs for the same base acceleration."""
    fm, red = snake.full_model, snake.reduced
    tau_reduced = joint_torques(snake)
    worst = 0.0
    for _ in range(25):
        r = rng.uniform(-1.0, 1.0, 3)
        rd, rdd, p = rng.normal(size=3), rng.normal(size=3), rng.normal(size=red.n_p)
        q = np.concatenate([rng.normal(size=2), [rng.uniform(-math.pi, math.pi)], r])
        qd = np.concatenate([np.array(fm.initial_fiber_velocity(q, rd, p).full()).ravel(), rd])
        want = np.array(fm.joint_torques(q, qd, rdd)[0].full()).ravel()
        got = np.array(tau_reduced(r, rd, rdd, p)[0].full()).ravel()
        assert got.shape == (3,) and np.max(np.abs(want)) > 1e-3
        worst = max(worst, float(np.max(np.abs(got - want)) / np.max(np.abs(want))))
    assert worst <= TORQUE_TOL


@pytest.mark.parametrize("draw", [plot.height, plot.gamma, plot.delta_rho], ids=["height", "gamma", "delta-rho"])
def test_the_two_variable_pictures_refuse_a_three_joint_base(snake, draw):
    with pytest.raises(sp.InputError) as exc:
        draw(snake)
    assert str(exc.value).startswith("cannot draw ") and REFUSAL in str(exc.value)
    assert "\n" not in str(exc.value)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """The named problem solved by the CLI, as a user would: (path, file data)."""
    out = tmp_path_factory.mktemp("four-link") / f"{NAME}.json"
    assert main(["solve", NAME, "--quiet", "-o", str(out)]) == 0
    return out, json.loads(out.read_text())


@pytest.mark.slow
def test_the_four_link_gait_solves_and_verifies_on_the_full_model(solved):
    """IPOPT's optimum moves the robot along +x (measured 3.34 m per cycle) as a kino-dynamic
    gait inside the joint box, and the independent re-simulation on the full unreduced model
    agrees with the reduced one (measured 2e-11)."""
    path, data = solved
    assert data["status"]["success"] and data["status"]["return_status"] == "Solve_Succeeded"
    assert data["family"] == data["requested_family"] == "kinodynamic"
    assert data["displacement"]["x"] > 2.0
    report = data["verification"]
    assert report["verified"] and all(c["passed"] for c in report["checks"])
    checks = {c["name"]: c for c in report["checks"]}
    assert checks["models"]["worst"] <= 1e-6 and checks["predicted"]["worst"] <= 1e-4
    solution = sp.Solution.load(path)
    r = solution.to_gait().r(np.linspace(0.0, solution.period, 2001))
    assert r.shape[1] == 3 and np.max(np.abs(r)) <= 0.8 + 1e-7
    assert main(["verify", str(path), "--against", NAME]) == 0


@pytest.mark.slow
def test_cli_pictures_of_the_four_link_gait(solved, tmp_path, capsys):
    """`plot motion` draws the robot; the pictures over a plane of two base variables exit 2
    with one line saying why, and write nothing."""
    path, _ = solved
    motion = tmp_path / "motion.png"
    assert main(["plot", "motion", str(path), "-o", str(motion)]) == 0
    assert motion.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()
    for kind in ("height", "gamma", "delta-rho"):
        assert main(["plot", kind, str(path), "-o", str(tmp_path / f"{kind}.png")]) == 2
        err = capsys.readouterr().err
        assert REFUSAL in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["motion.png"]
