"""Verification: a solved file verifies; each planted defect is caught by the right check.

Every stored number a hostile or careless edit can change is planted here once: the curve,
the closure, the displacement, the family label, a limit between knots, rho_max_abs, the
objective, the NLP's prediction (forged consistently with its end state and objective), a
rho_max limit, the problem hash; an empty plan is verified from its start and goal alone.
(Malformed files, which are input errors before any check runs: tests/test_hostile_files.py.)
"""

import copy
import json
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import snakeplan as sp
from snakeplan import lie
from snakeplan.cli import PREDICTION_TOL, main
from snakeplan.solution import FEASIBILITY_TOL, SCHEMA, problem_sha256
from snakeplan.verification import VerifyTolerances, verify

#: The fixture's solve: N = 30 and effort 0.2 keep the NLP's prediction within solve's
#: 1e-4 (measured 3.3e-5; at N = 24, effort 0.1 it misses by 1.2e-3 and solve would say so).
FIXTURE = {"transcription.intervals": 30, "objective.effort": 0.2}


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    problem = sp.load_problem("vis-kinodynamic-x", FIXTURE)
    path = tmp_path_factory.mktemp("sol") / "kd.json"
    sp.solve(problem).save(path)
    return path, problem


def edited(solved, tmp_path, edit, rehash=False):
    """The solved file with ``edit(data)`` applied; ``rehash``: as a forger would, with the
    problem's hash recomputed so that only the planted defect remains."""
    data = json.loads(solved[0].read_text())
    edit(data)
    if rehash:
        data["problem_sha256"] = problem_sha256(data["problem"])
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    return path


def failed(report):
    return {c.name for c in report.checks if not c.passed}


def check(report, name):
    return next(c for c in report.checks if c.name == name)


def test_a_solved_file_verifies_including_the_full_model(solved):
    report = verify(solved[0], against=solved[1])
    assert report.verified and report.converged, "\n".join(report.lines())
    names = {c.name for c in report.checks}
    assert {"finite", "consistency", "closure", "limits", "singularity margin", "family", "displacement", "phases",
            "rho_max_abs", "samples", "predicted", "objective", "models", "problem"} <= names
    assert check(report, "models").worst <= 1e-7
    # the stored numbers agree with verify's own re-simulation to its integration error
    for name in ("displacement", "phases", "rho_max_abs", "samples"):
        assert check(report, name).worst <= 1e-7, name
    assert check(report, "objective").worst <= 1e-12  # the same formula, its own quadrature
    assert check(report, "consistency").worst == 0.0


def test_data_and_a_solution_verify_as_their_file_does(solved, tmp_path):
    """verify() takes the file, its data or the Solution: the same checks, the same numbers;
    data meets the file's checks on the way (NaN, schema), and an edit is caught the same."""
    path, problem = solved
    data = json.loads(path.read_text())
    by_file, by_data = verify(path), verify(data)
    by_solution = verify(sp.Solution.load(path))
    assert by_file.verified and by_data.verified and by_solution.verified
    assert [(c.name, c.worst) for c in by_data.checks] == [(c.name, c.worst) for c in by_file.checks]
    assert [c.name for c in by_solution.checks] == [c.name for c in by_file.checks]
    bad = copy.deepcopy(data)
    bad["collocation"]["r"][3][0] += 0.05

    def nudge(d):
        d["collocation"]["r"][3][0] += 0.05

    caught = failed(verify(bad))
    assert caught and caught == failed(verify(edited(solved, tmp_path, nudge)))
    with pytest.raises(sp.InputError, match=r"<solution data>: not valid JSON \(NaN is not allowed"):
        verify({**data, "objective": float("nan")})
    with pytest.raises(sp.InputError, match=r"<solution data>: schema 'snakeplan.solution/9' is not"):
        verify({**data, "schema": "snakeplan.solution/9"})
    with pytest.raises(sp.InputError, match="<solution data>: not JSON data"):
        verify({**data, "objective": object()})


def test_stored_torques_power_and_work_are_checked_against_the_full_model(solved, tmp_path):
    """A file stores tau_<base> and power samples and the positive work; verify recomputes them
    from the re-simulated full model: they agree to round-off, an edited torque or work fails
    its own check, and a file without them (an older writer's) still verifies."""
    data = json.loads(solved[0].read_text())
    assert {"tau_alpha1", "tau_alpha2", "power"} <= set(data["samples"]) and data["work"] > 0
    report = verify(solved[0])
    for name in ("torques", "power", "work"):
        assert check(report, name).passed and check(report, name).worst <= 1e-9, name

    def edit_tau(d):
        d["samples"]["tau_alpha2"][7] += 0.01

    def edit_work(d):
        d["work"] *= 1.01

    assert failed(verify(edited(solved, tmp_path, edit_tau))) == {"torques"}
    assert failed(verify(edited(solved, tmp_path, edit_work))) == {"work"}

    def older(d):
        for key in ("tau_alpha1", "tau_alpha2", "power"):
            d["samples"].pop(key)
        d.pop("work")

    report = verify(edited(solved, tmp_path, older))
    assert report.verified and not {"torques", "power", "work"} & {c.name for c in report.checks}


def test_prediction_tolerance_is_the_one_solve_uses():
    assert VerifyTolerances().prediction == PREDICTION_TOL


def test_perturbed_node_is_caught(solved, tmp_path):
    def edit(d):
        d["collocation"]["r"][5][0] += 0.05
    assert {"displacement", "samples"} & failed(verify(edited(solved, tmp_path, edit)))


def test_broken_closure_is_caught(solved, tmp_path):
    def edit(d):
        d["samples"]["alpha1"][-1] += 0.01
    assert "closure" in failed(verify(edited(solved, tmp_path, edit)))


def test_edited_displacement_is_caught(solved, tmp_path):
    def edit(d):
        d["displacement"]["x"] += 0.01
    assert failed(verify(edited(solved, tmp_path, edit))) == {"displacement"}


def test_wrong_family_label_is_caught_and_the_line_says_why(solved, tmp_path):
    def edit(d):
        d["family"] = "dynamic"
    report = verify(edited(solved, tmp_path, edit))
    assert failed(report) == {"family"}
    fam = check(report, "family")
    assert "label 'dynamic' but measured 'kinodynamic'" in fam.detail
    # the line shows the measurement that contradicts the label: I_GEO is far from zero
    assert "max |I_GEO|" in fam.detail and fam.tolerance == 1e-3 and fam.worst > 0.5
    line = next(x for x in report.lines() if "family" in x)
    assert line.lstrip().startswith("FAIL")


def test_limit_violated_only_between_nodes_is_caught(solved, tmp_path):
    """Knot values stay inside the box, the cubic between them does not."""
    def edit(d):
        hi = d["problem"]["limits"]["alpha"][1]
        d["collocation"]["r"][3][0] = hi - 1e-3
        d["collocation"]["r"][4][0] = hi - 1e-3
        d["collocation"]["rdot"][3][0] = 1.9
        d["collocation"]["rdot"][4][0] = -1.9
    path = edited(solved, tmp_path, edit)
    data = json.loads(path.read_text())
    assert max(r[0] for r in data["collocation"]["r"]) < data["problem"]["limits"]["alpha"][1]
    assert "limits" in failed(verify(path))


def test_edited_rho_max_abs_is_caught(solved, tmp_path):
    def edit(d):
        d["rho_max_abs"] *= 1.01
    report = verify(edited(solved, tmp_path, edit))
    assert failed(report) == {"rho_max_abs"}
    assert check(report, "rho_max_abs").worst > 0.01


def test_edited_objective_is_caught(solved, tmp_path):
    def edit(d):
        d["objective"] -= 1e-3
    report = verify(edited(solved, tmp_path, edit))
    assert failed(report) == {"objective"}
    assert "recomputed" in check(report, "objective").detail


def test_forged_prediction_is_caught_by_the_resimulation(solved, tmp_path):
    """predicted x edited alone disagrees with the NLP's end state (consistency) and the
    objective; forged everywhere it shows, only the re-simulation can tell."""
    def alone(d):
        d["predicted"]["displacement"]["x"] += 1e-3
    assert failed(verify(edited(solved, tmp_path, alone))) == {"predicted", "consistency", "objective"}

    def forged(d):
        d["predicted"]["displacement"]["x"] += 1e-3
        d["collocation"]["z_end"][d["collocation"]["state_names"].index("x")] += 1e-3
        d["objective"] -= 1e-3  # maximize x per cycle: f = -x + effort
    report = verify(edited(solved, tmp_path, forged))
    assert failed(report) == {"predicted"}
    assert check(report, "predicted").worst > 1e-3 - 1e-4


def test_a_rho_max_limit_the_motion_breaks_is_caught(solved, tmp_path):
    rho = json.loads(solved[0].read_text())["rho_max_abs"]  # 1.88

    def edit(d):
        d["problem"]["limits"]["rho_max"] = 0.9 * rho
    report = verify(edited(solved, tmp_path, edit, rehash=True))
    assert failed(report) == {"rho limit"}
    assert check(report, "rho limit").worst > 0.05 * rho
    # and without the hash recomputed, the file disagrees with itself as well
    assert failed(verify(edited(solved, tmp_path, edit))) == {"rho limit", "consistency"}


def test_an_edited_problem_hash_is_caught(solved, tmp_path):
    def edit(d):
        d["problem_sha256"] = "0" * 64
    report = verify(edited(solved, tmp_path, edit))
    assert failed(report) == {"consistency"}
    assert "problem_sha256" in check(report, "consistency").detail


def test_custom_costs_skip_the_objective_value_but_keep_the_check(solved, tmp_path):
    def edit(d):
        d["problem"]["costs"] = [{"name": "smoothness", "where": "integral", "weight": 1.0}]
        d["objective"] += 5.0  # not recomputable: a custom cost is stored by name only
    report = verify(edited(solved, tmp_path, edit, rehash=True))
    assert report.verified, report.lines()
    assert "custom cost" in check(report, "objective").detail


def test_stale_file_is_caught_against_a_changed_problem(solved):
    changed = solved[1].replace(limits=sp.Limits(alpha=(-1.1, 1.1), alpha_dot=(-2, 2)))
    assert failed(verify(solved[0], against=changed)) == {"problem"}


def test_truncated_and_newer_schema_files_are_input_errors(solved, tmp_path):
    text = solved[0].read_text()
    cut = tmp_path / "cut.json"
    cut.write_text(text[: len(text) // 3])
    with pytest.raises(sp.InputError, match="cut.json: not valid JSON"):
        verify(cut)
    newer = edited(solved, tmp_path, lambda d: d.update(schema="snakeplan.solution/2"))
    with pytest.raises(sp.InputError, match="schema"):
        verify(newer)


def empty_plan(solved, start=(0.3, -0.2, 0.5), goal=None, tolerance=1e-3, obstacles=()):
    """A plan file of no phases (the start is the goal), written here by hand: status
    success, ``plan.phases`` empty, no period, collocation or samples."""
    base = json.loads(solved[0].read_text())
    goal = list(start) if goal is None else list(goal)
    obstacles = [o if isinstance(o, dict) else list(o) for o in obstacles]
    prob = copy.deepcopy(base["problem"])
    prob["name"] = "stay"
    prob["goal"] = {"pose": goal, "start": list(start), "families": ["kinematic", "dynamic", "kinodynamic"],
                    "max_cycles": 40, "tolerance": tolerance, "strategy": "auto", "obstacles": obstacles,
                    "clearance": 0.05, "keep_out": "origin", "refine": True, "junction": None}
    return {"schema": SCHEMA, "snakeplan_version": sp.__version__, "problem": prob,
            "problem_sha256": problem_sha256(prob), "system": base["system"],
            "status": {"success": True, "return_status": "Solve_Succeeded", "iterations": 0, "solve_time_s": 0.0,
                       "start": "auto"},
            "requested_family": "plan",
            "plan": {"goal": goal, "start": list(start), "tolerance": tolerance, "strategy": "auto",
                     "message": "the start is the goal", "tried": [], "obstacles": obstacles, "clearance": 0.05,
                     "keep_out": "origin", "refinement": None, "phases": []}}


def write(tmp_path, data, name="plan.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_an_empty_plan_verifies_from_its_start_and_goal(solved, tmp_path):
    near = (0.3 + 4e-4, -0.2, 0.5 - 6e-4)  # within the 1e-3 tolerance
    report = verify(write(tmp_path, empty_plan(solved, goal=near, obstacles=[(1.0, 1.0, 0.2)])))
    assert report.verified and report.converged, report.lines()
    assert {c.name for c in report.checks} == {"finite", "consistency", "goal", "obstacles"}
    assert check(report, "goal").worst == pytest.approx(6e-4)
    assert main(["verify", str(tmp_path / "plan.json")]) == 0


def test_an_empty_plan_away_from_its_goal_or_in_an_obstacle_fails(solved, tmp_path):
    far = verify(write(tmp_path, empty_plan(solved, goal=(0.3, -0.2 + 0.01, 0.5))))
    assert failed(far) == {"goal"}
    inside = verify(write(tmp_path, empty_plan(solved, obstacles=[(0.35, -0.2, 0.1)])))
    assert failed(inside) == {"obstacles"}
    assert check(inside, "obstacles").worst == pytest.approx(0.05)


def test_an_empty_plan_with_a_curve_is_an_input_error(solved, tmp_path):
    data = empty_plan(solved)
    data["period"] = 6.28
    with pytest.raises(sp.InputError, match="key period: an empty plan .* stores no motion"):
        verify(write(tmp_path, data))


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """A one-phase plan file made here from a gait at rest at the junction (0, 0), as the
    planner joins phases, independently of planning.py: start (0.2, -0.1, 0.3), the goal
    where the gait's NLP says one cycle takes it."""
    problem = sp.load_problem("vis-kinodynamic-x", FIXTURE).replace(rest_at=(0.0, 0.0), steady=True)
    d = sp.solve(problem).to_dict()
    start = [0.2, -0.1, 0.3]
    leg = [float(d["predicted"]["displacement"][k]) for k in ("x", "y", "theta")]
    goal = lie.compose(start, leg).tolist()
    prob = copy.deepcopy(d["problem"])
    prob["goal"] = {"pose": goal, "start": start, "families": ["kinodynamic"], "max_cycles": 40, "tolerance": 1e-3,
                    "strategy": "direct", "obstacles": [], "clearance": 0.05, "keep_out": "origin", "refine": True,
                    "junction": [0.0, 0.0]}
    T = d["period"]
    col = d["collocation"]
    data = {**d, "problem": prob, "problem_sha256": problem_sha256(prob), "requested_family": "plan", "cycles": 1,
            "predicted": {"displacement": dict(zip(("x", "y", "theta"),
                                                   lie.relative(start, lie.compose(start, leg)).tolist()))},
            "violations": {},
            "collocation": {"form": "closed cubic Hermite base", "grid": col["grid"], "base_names": col["base_names"],
                            "r": col["r"], "rdot": col["rdot"]},
            "plan": {"goal": goal, "start": start, "tolerance": 1e-3, "strategy": "direct", "message": "planned",
                     "tried": [], "obstacles": [], "clearance": 0.05, "keep_out": "origin", "refinement": None,
                     "phases": [{"family": d["family"], "cycles": 1, "period": T, "t_start": 0.0, "t_end": T,
                                 "leg": leg, "pose_start": start, "iterations": 10,
                                 "return_status": "Solve_Succeeded"}]}}
    del data["verification"]
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    path.write_text(json.dumps(data))
    return path, data


def test_a_plan_file_verifies(planned):
    report = verify(planned[0])
    assert report.verified, report.lines()
    assert {"consistency", "family", "predicted", "objective", "goal (reduced model)", "goal (full model)",
            "junctions", "gait constraints", "models"} <= {c.name for c in report.checks}
    assert "not recomputed" in check(report, "objective").detail


def test_plan_defects_are_caught(planned, tmp_path):
    def plant(edit, rehash=False):
        data = copy.deepcopy(planned[1])
        edit(data)
        if rehash:
            data["problem_sha256"] = problem_sha256(data["problem"])
        return verify(write(tmp_path, data))

    # a leg that does not compose to the stored prediction
    assert failed(plant(lambda d: d["plan"]["phases"][0]["leg"].__setitem__(0, 0.5))) == {"consistency"}
    # a phase that is not of its family, and a whole plan mislabelled
    report = plant(lambda d: d["plan"]["phases"][0].update(family="dynamic"))
    assert "family" in failed(report)
    assert "phase 1 label 'dynamic' but measured 'kinodynamic'" in check(report, "family").detail
    report = plant(lambda d: d.update(family="kinematic"))
    assert failed(report) == {"family"}
    assert "label 'kinematic' but the whole plan measured 'kinodynamic'" in check(report, "family").detail
    # a disc on the start: the body origin is inside it at t = 0

    def disc(d):
        for tab in (d["plan"], d["problem"]["goal"]):
            tab["obstacles"] = [[0.2, -0.1, 0.05]]
    report = plant(disc, rehash=True)
    assert failed(report) == {"obstacles"} and check(report, "obstacles").worst >= 0.05 - 1e-6


def test_verify_exit_codes(solved, tmp_path, capsys):
    assert main(["verify", str(solved[0])]) == 0
    bad = edited(solved, tmp_path, lambda d: d["displacement"].update(x=d["displacement"]["x"] + 1))
    assert main(["verify", str(bad)]) == 1
    assert "FAIL  displacement" in capsys.readouterr().out
    unconverged = tmp_path / "unconverged.json"
    data = json.loads(solved[0].read_text())
    data["status"]["success"] = False
    unconverged.write_text(json.dumps(data))
    assert main(["verify", str(unconverged)]) == 3
    assert main(["verify", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such file" in err


# -- numbers a file must not be able to claim or overflow with ---------------------------------


@pytest.mark.parametrize("where,value,match", [
    ("both", 1e300, r"key problem.goal.tolerance: must be <= 0.1 \(snakeplan's bound on this value\), got 1e\+300"),
    ("both", 0.0, "key problem.goal.tolerance: must be > 0, got 0.0"),
    ("plan", 0.5, r"key plan.tolerance: must be <= 0.1 .*, got 0.5"),
])
def test_a_plan_tolerance_beyond_the_bound_is_an_input_error(solved, tmp_path, where, value, match):
    """`snakeplan plan --tolerance 1e300` wrote an empty plan that verified: the tolerance a
    plan file states is what its goal is held to, so it must be in (0, MAX_PLAN_TOLERANCE]."""
    data = empty_plan(solved, goal=(50.0, 0.0, 0.0), tolerance=value if where == "both" else 1e-3)
    if where == "plan":
        data["plan"]["tolerance"] = value
    with pytest.raises(sp.InputError, match=match):
        verify(write(tmp_path, data))


def test_poses_and_obstacles_beyond_the_bound_are_input_errors(solved, tmp_path):
    with pytest.raises(sp.InputError, match=r"key problem.goal.pose\[0\]: must be within \+-10000 .*, got 20000.0"):
        verify(write(tmp_path, empty_plan(solved, start=(2e4, 0.0, 0.0))))
    with pytest.raises(sp.InputError, match=r"key problem.goal.obstacles\[0\]\[1\]: must be within \+-10000"):
        verify(write(tmp_path, empty_plan(solved, obstacles=[(0.0, -1e5, 1.0)])))
    data = empty_plan(solved)
    data["plan"]["start"] = [0.3, -0.2, 1e16]  # a heading whose rounding would hide any turn
    with pytest.raises(sp.InputError, match=r"key plan.start\[2\]: must be within \+-10000"):
        verify(write(tmp_path, data))


@pytest.mark.parametrize("obstacle, match", [
    ({"polygon": [[0, 0], [1, 1], [1, 0], [0, 1]]}, r"obstacles\[0\]\.polygon: must be a simple polygon"),
    ({"box": [1.0, 0.0, 0.0, 1.0]}, r"obstacles\[0\]\.box: a box needs x_min < x_max"),
    ({"polygon": [[0, 0], [1, 0]]}, r"obstacles\[0\]\.polygon: must be a list of 3 to 64"),
    ({"ring": [0, 0, 1]}, r"obstacles\[0\]: must be one of \{disc"),
    ({"box": [0, 0, 1, 2e4]}, r"obstacles\[0\]\.box\[3\]: must be within \+-10000"),
])
def test_bad_box_and_polygon_obstacles_are_input_errors(solved, tmp_path, obstacle, match):
    with pytest.raises(sp.InputError, match=match):
        verify(write(tmp_path, empty_plan(solved, obstacles=[obstacle])))


def test_an_empty_plan_is_checked_against_boxes_and_polygons_exactly(solved, tmp_path):
    """The start's body origin against a box and a polygon, by exact geometry: 0.2 m clear of
    a box passes; inside a triangle fails with the depth (the distance to its boundary)."""
    box = {"box": [0.5, -1.0, 1.0, 1.0]}  # 0.2 m from the start (0.3, -0.2)
    rep = verify(write(tmp_path, empty_plan(solved, obstacles=[box])))
    check = next(c for c in rep.checks if c.name == "obstacles")
    assert rep.verified and check.passed and "+0.2000 m clear" in check.detail
    tri = {"polygon": [[0.0, -1.0], [1.0, -1.0], [0.3, 1.0]]}  # contains the start
    rep = verify(write(tmp_path, empty_plan(solved, obstacles=[box, tri])))
    check = next(c for c in rep.checks if c.name == "obstacles")
    assert not rep.verified and not check.passed
    import shapely

    depth = shapely.Polygon(tri["polygon"]).boundary.distance(shapely.Point(0.3, -0.2))
    assert check.worst == pytest.approx(depth, abs=1e-12)


def test_a_non_finite_curve_or_motion_is_a_failed_check_without_warnings(planned, tmp_path):
    """Bounded numbers can still overflow together: knots 1e-300 s apart give an infinite
    cubic, a momentum of 1e300 an infinite motion. Each is a failed check (no exception, no
    RuntimeWarning: warnings are errors here)."""
    def plant(edit):
        data = copy.deepcopy(planned[1])
        edit(data)
        data["problem_sha256"] = problem_sha256(data["problem"])
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            return verify(write(tmp_path, data))

    report = plant(lambda d: d["collocation"]["grid"].__setitem__(1, 1e-300))
    assert failed(report) == {"curve"} and "not finite" in check(report, "curve").detail
    report = plant(lambda d: d["problem"]["gait"].update(rho0=1e300))
    assert "re-simulation" in failed(report)


def test_violations_of_a_converged_solve_are_held_to_the_feasibility_tolerance(solved, tmp_path):
    def edit(d):
        d["violations"]["collocation"] = 1e-3
    path = edited(solved, tmp_path, edit)
    report = verify(path)
    assert failed(report) == {"violations"}
    assert check(report, "violations").tolerance == FEASIBILITY_TOL and "collocation" in check(report, "violations").detail
    assert verify(path, tol=VerifyTolerances.with_overrides({"feasibility": "1e-2"})).verified

    def unconverged(d):
        edit(d)
        d["status"].update(success=False, return_status="Maximum_Iterations_Exceeded")
    report = verify(edited(solved, tmp_path, unconverged))
    assert not report.converged and "violations" not in {c.name for c in report.checks}


@pytest.mark.parametrize("value", ["1e400", "inf", "-inf", "nan", "0", "-1e-3", "x"])
def test_a_tolerance_override_must_be_a_finite_positive_number(solved, value, capsys):
    with pytest.raises(sp.InputError, match="tolerance closure must be"):
        VerifyTolerances.with_overrides({"closure": value})
    assert main(["verify", "--tol", f"closure={value}", str(solved[0])]) == 2
    assert "tolerance closure must be" in capsys.readouterr().err


def test_the_stored_verification_block_is_not_trusted(solved, tmp_path):
    def edit(d):
        d["displacement"]["x"] += 0.01
        d["verification"] = {"verified": True, "checks": [], "resimulation": {"displacement_error": 0.0}}
    assert failed(verify(edited(solved, tmp_path, edit))) == {"displacement"}


def test_warnings_of_rebuilding_the_system_become_notes(solved, tmp_path):
    """A mass of 1e-300 leaves no integrating factor: the system says so in a warning, which
    verify reports as a note (and a failed check where the motion differs), not on stderr."""
    def edit(d):
        for tab in (d["system"], d["problem"]["system"]):
            tab["params"]["m"] = 1e-300
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        report = verify(edited(solved, tmp_path, edit, rehash=True))
    assert len(report.notes) == 1 and "no integrating factor" in report.notes[0]
    assert report.lines()[-1].startswith("  note  ") and report.as_dict()["notes"] == report.notes
    assert not report.verified


@pytest.mark.slow
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_extreme_numbers_in_a_plan_file_give_an_input_error_or_a_report_and_no_warning(planned, tmp_path, data):
    """As tests/test_hostile_files.py does for a solution file: numeric leaves of the plan file
    (its plan table, phases and goal too) set to extreme values, warnings as errors."""
    numeric = list(_numeric_paths(planned[1]))
    edits = data.draw(st.lists(st.tuples(st.sampled_from(numeric), st.sampled_from(
        [1e308, -1e308, -1, 0, 1e-300, 2**63, 10**400])), min_size=1, max_size=3))
    d = copy.deepcopy(planned[1])
    for path, value in edits:
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    file = write(tmp_path, d, "extreme-plan.json")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            report = verify(file)
        except sp.InputError as exc:
            assert str(exc).startswith(f"{file}: ")
            return
    assert report.checks and all(isinstance(c.passed, bool) for c in report.checks)


def _numeric_paths(data, prefix=()):
    """The path of every number (first and last item of each list)."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _numeric_paths(v, (*prefix, k))
    elif isinstance(data, list) and data:
        for i in sorted({0, len(data) - 1}):
            yield from _numeric_paths(data[i], (*prefix, i))
    elif isinstance(data, (int, float)) and not isinstance(data, bool):
        yield prefix


# -- the re-simulation: both models stacked in one piecewise integration ----------------------

#: Stacked vs each model integrated alone (both piecewise, DOP853 at rtol 1e-11, atol 1e-12),
#: max over the state on a dense grid: only the step sequence differs (measured 5.2e-11 on
#: this fixture and on vis-kinodynamic-x at N = 60).
STACKED_TOL = 1e-9
#: Piecewise vs the previous approach (one solve_ivp over the whole motion): the previous one
#: is the less accurate (its steps straddle the knots, where the rates' derivatives jump:
#: 5.7e-8 from an rtol 1e-13 reference at N = 60, the piecewise one 6e-11); measured 3.9e-9.
PREVIOUS_TOL = 1e-7


def _resimulation_args(path):
    import numpy as np

    from snakeplan.files import load_json
    from snakeplan.systems import from_data as system_from_data
    from snakeplan.verification.curve import Curve

    data = load_json(path, SCHEMA)
    system = system_from_data(data, path)
    col, T, C = data["collocation"], float(data["period"]), int(data["cycles"])
    curve = Curve(col["grid"], col["r"], col["rdot"], T)
    return (system, curve, C * T, float(data["problem"]["gait"]["rho0"]), C * len(col["grid"])), \
        np.linspace(0.0, C * T, 2001)


def test_the_stacked_integration_agrees_with_each_model_alone_and_with_fewer_calls(solved):
    import numpy as np

    from snakeplan.verification import resimulation as verify_sim

    args, tt = _resimulation_args(solved[0])
    red, full = verify_sim.resimulate(*args)
    alone = verify_sim.reduced_ivp(*args), verify_sim.full_ivp(*args)
    before = verify_sim.reduced_ivp(*args, piecewise=False), verify_sim.full_ivp(*args, piecewise=False)
    for mine, other, prev in zip((red, full), alone, before):
        assert mine.success and other.success and prev.success
        assert np.max(np.abs(mine.sol(tt) - other.sol(tt))) <= STACKED_TOL
        assert np.max(np.abs(mine.sol(tt) - prev.sol(tt))) <= PREVIOUS_TOL
        assert np.allclose(mine.y[:, -1], mine.sol(tt[-1:])[:, 0], rtol=0, atol=1e-12)
    # one call evaluates both models: fewer calls than the two alone, far fewer than before
    assert red.nfev == full.nfev < alone[0].nfev + alone[1].nfev
    assert 5 * red.nfev < before[0].nfev + before[1].nfev


def test_a_full_model_that_fails_alone_fails_models_only(solved, monkeypatch):
    """When the stacked integration fails, each model is integrated alone: a full model that
    cannot be integrated fails ``models``, and the reduced model's checks still run."""
    import math

    import numpy as np

    from snakeplan.verification import resimulation as verify_sim

    monkeypatch.setattr(verify_sim, "_full_initial_state", lambda *a: np.full(6, math.nan))
    report = verify(solved[0])
    assert failed(report) == {"models"}, "\n".join(report.lines())
    assert "not finite" in check(report, "models").detail
