"""The gait optimizer: families confirmed by re-simulation, accuracy, limits, custom
constraints, failures as data, warm starts, files."""

import dataclasses
import json
import math

import casadi as ca
import numpy as np
import pytest

import snakeplan as sp
from snakeplan.ocp import Limits, Objective, Problem, solve
from snakeplan.errors import InputError
from snakeplan.solution import SOLUTION_FAMILY_TOL, Solution
from snakeplan.verification import verify

#: Intervals of the test problems (accuracy ~1e-5 on the displacement, solves in seconds).
N = 40
#: An effort weight large enough that the optima are smooth (and found in ~30 iterations).
SMOOTH = Objective(maximize="x", effort=0.1)


@pytest.fixture(scope="module")
def kinodynamic_x():
    return solve(Problem(family="kinodynamic", objective=SMOOTH, intervals=N))


@pytest.fixture(scope="module")
def dynamic_x():
    return solve(Problem(family="dynamic", objective=SMOOTH, intervals=N, retrace=True))


@pytest.fixture(scope="module")
def kinematic_x():
    return solve(Problem(family="kinematic", objective=Objective(maximize="x"), intervals=N))


def test_problem_is_frozen_and_validated():
    p = Problem()
    with pytest.raises(Exception):
        p.intervals = 10
    assert p.replace(intervals=20).intervals == 20 and p.intervals == 60
    with pytest.raises(sp.InputError, match="valid: kinematic, dynamic, kinodynamic, free"):
        p.replace(family="geometric")
    with pytest.raises(sp.InputError, match="intervals"):
        p.replace(intervals=2)
    with pytest.raises(sp.InputError, match="low < high"):
        Limits(alpha=(1.0, -1.0))
    with pytest.raises(sp.InputError, match="period"):
        p.replace(period=0.0)
    with pytest.raises(sp.InputError, match="exactly one"):
        Objective(maximize="x", target=(1, 0, 0))


def test_kinematic_solution_keeps_rho_zero_on_the_dense_resimulation(kinematic_x, dynamic_x):
    s = kinematic_x
    assert s.success, s.return_status
    m = s.motion
    # relative to the momentum a dynamic gait under the same limits builds up
    assert m.rho_max_abs <= 1e-5 * dynamic_x.motion.rho_max_abs
    assert m.rho_max_abs <= SOLUTION_FAMILY_TOL.rho
    assert s.family == "kinematic"
    assert m.displacement.x > 0.1


def test_dynamic_solution_encloses_no_area(dynamic_x):
    m = dynamic_x.motion
    assert dynamic_x.success
    # retraced: zero area by construction, so what the re-simulation measures is its own
    # error; at the default tolerance (1e-12) that is ~1e-9 on this curve, so it is
    # integrated tighter
    exact = sp.evaluate(dynamic_x.system, dynamic_x.to_gait(), rtol=1e-13, atol=1e-13)
    assert np.max(np.abs(exact.I_geo)) <= 1e-9
    assert abs(m.I_dyn[0]) > 0.5
    assert dynamic_x.family == "dynamic"
    assert m.displacement.x > 0.5


def test_dynamic_zero_area_constraint_without_retrace():
    s = solve(Problem(family="dynamic", objective=SMOOTH, intervals=N))
    m = s.motion
    assert s.success
    assert np.max(np.abs(m.I_geo)) <= 1e-3 * np.max(np.abs(m.I_dyn))
    assert s.family == "dynamic"


def test_kinodynamic_solution_has_both_parts_adding_up(kinodynamic_x):
    s = kinodynamic_x
    m = s.motion
    assert s.success and s.family == "kinodynamic"
    geo, dyn = m.I_geo[0], m.I_dyn[0]
    f = s.problem.kinodynamic_fraction
    assert geo > 0 and dyn > 0
    assert min(geo, dyn) >= (f - 1e-4) * (geo + dyn)


def test_prediction_agrees_with_resimulation(kinodynamic_x):
    s = kinodynamic_x
    pred = np.array([s.predicted["displacement"][k] for k in ("x", "y", "theta")])
    assert np.max(np.abs(pred - s.displacement.as_array())) <= 1e-4


def test_collocation_error_shrinks_at_radau_order():
    """With the base curve held (by a heavy tracking cost) to a smooth Table 1 gait, the NLP's
    predicted displacement converges to the re-simulated one at ~ order 5 (Radau IIA, d = 3)."""

    def tracking(s):
        t = s.t
        a1 = -1 / math.sqrt(2) * (math.pi / 2 * ca.sin(t) + math.pi / 4 * ca.cos(t))
        a2 = 1 / math.sqrt(2) * (-math.pi / 2 * ca.sin(t) + math.pi / 4 * ca.cos(t))
        return (s.alpha1 - a1) ** 2 + (s.alpha2 - a2) ** 2

    errors = []
    for n in (10, 20, 40):
        # the target is what the tracked gait does, so the two terms do not pull apart
        p = Problem(family="free", intervals=n, limits=Limits(alpha=(-1.5, 1.5), alpha_dot=(-2, 2)),
                    objective=Objective(maximize=None, target=(-0.4616152226, 0.0, 0.0), target_mode="least_squares",
                                        effort=0.0),
                    guess=sp.gaits.get("table1-kinodynamic-1")).add_cost(tracking, weight=100.0, name="tracking")
        s = solve(p)
        assert s.success, s.return_status
        pred = np.array([s.predicted["displacement"][k] for k in ("x", "y", "theta")])
        errors.append(float(np.max(np.abs(pred - s.displacement.as_array()))))
    assert errors[-1] <= 1e-7  # measured 1.0e-8 at N = 40
    assert errors[0] / errors[1] > 16 and errors[1] / errors[2] > 16  # 2^5 = 32 nominal; measured 45, 35


def test_optimization_beats_the_table1_gait_under_its_own_limits():
    """Table 1 kinodynamic-1 spans |alpha| <= 1.242 rad and |alpha_dot| <= 1.242 rad/s and moves
    -0.4616 m along x per cycle; the optimizer, under the same box and period, goes farther."""
    table = sp.evaluate(sp.systems.variable_inertia_snakeboard(), sp.gaits.get("table1-kinodynamic-1"))
    a = 1 / math.sqrt(2) * math.hypot(math.pi / 2, math.pi / 4)
    p = Problem(family="kinodynamic", objective=Objective(maximize="-x", effort=0.01), intervals=N,
                limits=Limits(alpha=(-a, a), alpha_dot=(-a, a)),
                guess=sp.gaits.get("table1-kinodynamic-1"))
    s = solve(p)
    assert s.success and s.family == "kinodynamic"
    ratio = s.displacement.x / table.displacement.x
    assert ratio > 1.5


def test_custom_constraint_holds_on_the_dense_grid(kinodynamic_x):
    fold = 0.6
    p = kinodynamic_x.problem.subject_to(lambda s: s.alpha1 - s.alpha2 <= fold, name="fold limit")
    s = solve(p)
    assert s.success
    t = np.linspace(0, s.period, 4001)
    r = s.to_gait().r(t)
    assert np.max(r[:, 0] - r[:, 1]) <= fold + 1e-4
    # the constraint is active: without it the board folds further
    r0 = kinodynamic_x.to_gait().r(t)
    assert np.max(r0[:, 0] - r0[:, 1]) > fold + 0.1


def test_limits_hold_between_the_nodes(kinodynamic_x):
    s = kinodynamic_x
    lim = s.problem.limits
    t = np.linspace(0, s.period, 8001)
    g = s.to_gait()
    assert np.all(g.r(t) >= lim.alpha[0] - 1e-9) and np.all(g.r(t) <= lim.alpha[1] + 1e-9)
    assert np.all(np.abs(g.rdot(t)) <= lim.alpha_dot[1] + 1e-9)


def test_infeasible_problem_is_reported_with_status_and_group():
    p = Problem(family="kinodynamic", objective=SMOOTH, intervals=20).subject_to(
        lambda s: s.alpha1 - s.alpha2 >= 5.0, name="impossible fold")
    s = solve(p)
    assert not s.success
    assert "Infeasible" in s.return_status or "Restoration" in s.return_status
    assert s.most_violated()[0][0] == "impossible fold"


def test_a_solution_is_frozen_and_says_its_outcome_in_words(kinodynamic_x):
    s = kinodynamic_x
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.success = False
    with pytest.raises(ValueError, match="read-only"):
        s.r[0, 0] = 1.0
    with pytest.raises(TypeError):
        s.states["rho"] = s.states["rho"]
    assert (s.status, s.message) == ("Solve_Succeeded", "IPOPT converged to a local optimum (Solve_Succeeded)")
    failed = dataclasses.replace(s, success=False, detail="edited in a test")
    assert failed.message == ("IPOPT converged to a local optimum (Solve_Succeeded), but the result is marked "
                              "failed: edited in a test")
    assert s.success and np.array_equal(failed.r, s.r)  # (the original is unchanged)
    short = solve(s.problem.replace(unchecked_ipopt={"max_iter": 3}))
    assert (short.success, short.iterations) == (False, 3)
    assert short.message == "IPOPT reached its iteration limit (Maximum_Iterations_Exceeded)"


def test_warm_start_converges_in_fewer_iterations(kinodynamic_x):
    warm = solve(kinodynamic_x.problem.replace(guess=kinodynamic_x))
    assert warm.success
    assert warm.iterations < kinodynamic_x.iterations / 3
    assert abs(warm.objective - kinodynamic_x.objective) <= 1e-6


def test_solution_arrays_sample_and_gait_are_consistent(kinodynamic_x):
    s = kinodynamic_x
    g = s.to_gait()
    assert np.allclose(g.r(s.t_knots), s.r, atol=1e-12)
    smp = s.sample(s.t_knots)
    assert np.allclose(smp["alpha1"], s.r[:, 0], atol=1e-12)
    assert np.allclose(smp["x"], s.states["x"][0, :, 0], atol=1e-12)
    end = s.sample([s.period])
    assert abs(end["x"][0] - s.predicted["displacement"]["x"]) <= 1e-9


def test_save_and_load_round_trip(kinodynamic_x, tmp_path):
    path = tmp_path / "kd.json"
    kinodynamic_x.save(path)
    data = json.loads(path.read_text())
    for key in ("schema", "snakeplan_version", "problem", "problem_sha256", "system", "status", "period",
                "cycles", "requested_family", "family", "phases", "displacement", "collocation", "samples",
                "verification"):
        assert key in data
    assert data["schema"] == "snakeplan.solution/1"
    assert len(data["samples"]["t"]) >= 400
    assert list(tmp_path.iterdir()) == [path]  # no temp file left behind
    back = Solution.load(path)
    assert np.array_equal(back.r, kinodynamic_x.r)
    assert back.family == kinodynamic_x.family
    assert np.allclose(back.displacement.as_array(), kinodynamic_x.displacement.as_array(), atol=1e-12)


def test_truncated_or_foreign_files_are_rejected(kinodynamic_x, tmp_path):
    path = tmp_path / "kd.json"
    kinodynamic_x.save(path)
    text = path.read_text()
    (tmp_path / "cut.json").write_text(text[: len(text) // 2])
    with pytest.raises(sp.InputError, match="cut.json: not valid JSON"):
        Solution.load(tmp_path / "cut.json")
    data = json.loads(text)
    data["schema"] = "snakeplan.solution/2"
    (tmp_path / "new.json").write_text(json.dumps(data))
    with pytest.raises(sp.InputError, match="schema"):
        Solution.load(tmp_path / "new.json")


def test_legendre_scheme_gives_the_same_gait_as_radau(kinodynamic_x):
    s = solve(kinodynamic_x.problem.replace(scheme="legendre", guess=kinodynamic_x.to_gait()))
    assert s.success and s.family == "kinodynamic"
    assert abs(s.displacement.x - kinodynamic_x.displacement.x) <= 1e-3
    pred = np.array([s.predicted["displacement"][k] for k in ("x", "y", "theta")])
    assert np.max(np.abs(pred - s.displacement.as_array())) <= 1e-4


def test_target_displacement_is_reached_on_the_resimulation():
    """A sideways shift with no net rotation (parallel parking), as an equality target."""
    target = (0.0, 0.3, 0.0)
    s = solve(Problem(family="free", intervals=N,
                      objective=Objective(maximize=None, target=target, effort=0.05)))
    assert s.success, s.return_status
    assert np.max(np.abs(s.displacement.as_array() - target)) <= 1e-4


def test_steady_gait_repeats_every_cycle():
    s = solve(Problem(family="kinodynamic", objective=SMOOTH, intervals=N, cycles=2, steady=True))
    assert s.success, s.return_status
    m = s.motion
    n = (len(m.t) - 1) // 2
    # rho(T) = rho(0) holds to the collocation error (measured 3.3e-4 at N = 30 with max |rho| 1.3)
    tol = 2e-4 * m.rho_max_abs
    assert abs(m.rho[n, 0] - m.rho[0, 0]) <= tol and abs(m.rho[-1, 0] - m.rho[0, 0]) <= 2 * tol
    one = m.pose[n]
    assert np.max(np.abs(sp.lie.compose(one, one) - m.pose[-1])) <= 2e-3 * np.max(np.abs(one))


def test_singularity_margin_is_kept_on_the_dense_curve():
    """With a joint box that contains the singular configurations (+-pi/2, -+pi/2), the
    keep-out radius (from analysis.singular_configurations, not typed in) holds."""
    margin = 0.3
    p = Problem(family="kinodynamic", objective=Objective(maximize="y", effort=0.05), intervals=N,
                limits=Limits(alpha=(-1.9, 1.9), alpha_dot=(-2.0, 2.0), singularity_margin=margin))
    s = solve(p)
    assert s.success, s.return_status
    t = np.linspace(0, s.period, 8001)
    r = s.to_gait().r(t)
    sing = np.array([[math.pi / 2, -math.pi / 2], [-math.pi / 2, math.pi / 2]])
    dist = np.min(np.linalg.norm(r[:, None, :] - sing[None, :, :], axis=2))
    # held at 8 points per interval with the radius inflated for the chords: measured 2.9e-4 short
    assert dist >= margin - 5e-4
    assert s.most_violated() == []


@pytest.mark.slow
def test_keep_out_from_a_curve_of_singular_configurations():
    """The wheeled snake is singular on the whole line alpha1 = -alpha2 (all axles concurrent);
    a gait optimized in a box that reaches within 0.14 rad of it keeps the 0.2 rad margin."""
    margin = 0.2
    p = Problem(system="wheeled_three_link_snake", family="kinematic", intervals=30,
                objective=Objective(maximize="x", effort=0.05),
                limits=Limits(alpha=(-0.2, 1.2), alpha_dot=(-2, 2), singularity_margin=margin),
                guess=sp.ExpressionGait(("0.6 + 0.3*sin(t)", "0.6 + 0.3*cos(t)")))
    s = solve(p)
    assert s.success, s.return_status
    r = s.to_gait().r(np.linspace(0, s.period, 4001))
    assert np.min(np.abs(r[:, 0] + r[:, 1]) / math.sqrt(2)) >= margin - 5e-4
    assert s.displacement.x > 1.0


def test_an_invalid_ipopt_option_is_a_failed_solution_not_a_crash():
    # files and the CLI cannot name it (the allowlist refuses it); the Python API's unchecked
    # options reach IPOPT as given, and IPOPT's refusal is data
    with pytest.raises(sp.InputError, match="solver.ipopt.linear_solver"):
        Problem(solver={"linear_solver": "nonexistent"})
    s = solve(Problem(family="kinodynamic", objective=SMOOTH, intervals=12,
                      unchecked_ipopt={"linear_solver": "nonexistent"}))
    assert not s.success
    assert s.return_status == "Invalid_Option"
    assert s.iterations == 0
    assert s.message.startswith("IPOPT refused an option (Invalid_Option): ") and len(s.message) > 45


def test_a_loaded_solution_warm_starts_from_its_curve(kinodynamic_x, tmp_path):
    """A file has no multipliers: the guess is its curve, and the solve converges quickly."""
    path = tmp_path / "kd.json"
    kinodynamic_x.save(path)
    s = solve(kinodynamic_x.problem.replace(guess=Solution.load(path)))
    assert s.success and s.start == "previous solution"
    assert abs(s.objective - kinodynamic_x.objective) <= 1e-6


def test_per_joint_boxes_hold_on_the_dense_grid(tmp_path):
    # alpha2 gets its own, narrower and off-centre, joint box and a slower rate box
    lim = Limits(alpha=((-1.2, 1.2), (-0.5, 0.7)), alpha_dot=((-2.0, 2.0), (-1.0, 1.0)))
    sol = solve(Problem(family="kinodynamic", intervals=30, limits=lim, objective=Objective(effort=0.02)))
    assert sol.success and sol.family == "kinodynamic"
    smp = sol.sample(np.linspace(0.0, sol.period, 4001))
    # held on the whole curve (Bernstein bounds), and active: the optimum uses the box
    assert -0.5 - 1e-9 <= smp["alpha2"].min() and smp["alpha2"].max() <= 0.7 + 1e-9
    assert smp["alpha2"].max() >= 0.7 - 1e-6
    assert np.max(np.abs(smp["alpha2_dot"])) <= 1.0 + 1e-9
    assert np.max(np.abs(smp["alpha1_dot"])) > 1.5  # joint 1 keeps its own, wider rate box
    path = tmp_path / "boxes.json"
    sol.save(path)
    assert verify(path).verified
    loaded = Solution.load(path)
    assert loaded.problem.limits.alpha == ((-1.2, 1.2), (-0.5, 0.7))
    with pytest.raises(InputError, match="3 boxes; the system has 2 base variables"):
        Problem(limits=Limits(alpha=((-1, 1),) * 3)).build_system()
    with pytest.raises(InputError, match=r"limits.alpha\[1\] must have low < high"):
        Limits(alpha=((-1, 1), (1, -1)))
