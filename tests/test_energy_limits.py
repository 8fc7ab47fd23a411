"""Torque, power and work in problems: the schema keys, the NLP's rows and effort terms, their
derivatives, and verify's checks of them on the dense full-model re-simulation."""

import copy
import json

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeplan as sp
from snakeplan.cli import main
from snakeplan.errors import InputError
from snakeplan.ocp import Limits, Objective, Problem
from snakeplan.ocp.derivatives import derivative_functions
from snakeplan.ocp.energy import smoothed_positive
from snakeplan.ocp.solve import default_guess
from snakeplan.ocp.transcription import Transcription
from snakeplan.planning import load_plan_problem
from snakeplan.schema.problem import Problem as SchemaProblem
from snakeplan.solution import problem_sha256

#: The assembled Hessian is the same sum of the same terms as CasADi's: round-off only,
#: relative to its largest entry.
EXACT = 1e-12


# -- the schema -------------------------------------------------------------------------------


def test_energy_keys_load_from_set_and_round_trip_through_files():
    p = sp.load_problem("vis-kinematic-x", {"limits.torque": [[-1, 1], [-0.5, 2]], "limits.power": 3,
                                            "limits.work": 1.5, "objective.effort_kind": "work",
                                            "objective.work_smoothing": 0.02})
    assert p.limits.torque == ((-1.0, 1.0), (-0.5, 2.0))
    assert (p.limits.power, p.limits.work) == (3.0, 1.5)
    assert (p.objective.effort_kind, p.objective.work_smoothing) == ("work", 0.02)
    lo, hi = p.limits.bounds("torque", 2)
    assert lo.tolist() == [-1.0, -0.5] and hi.tolist() == [1.0, 2.0]
    back = SchemaProblem.from_dict(json.loads(json.dumps(p.to_dict())))
    assert (back.limits, back.objective) == (p.limits, p.objective)
    # a file written before the keys existed has none of them: the defaults
    d = p.to_dict()
    for k in ("torque", "power", "work"):
        del d["limits"][k]
    del d["objective"]["effort_kind"], d["objective"]["work_smoothing"]
    old = SchemaProblem.from_dict(d)
    assert (old.limits.torque, old.limits.power, old.limits.work, old.objective.effort_kind) == (None, None, None,
                                                                                              "accel")


@pytest.mark.parametrize("key,value,words", [
    ("limits.torque", [1, -1], "limits.torque"),
    ("limits.torque", [-1e7, 1], "limits.torque"),
    ("limits.power", 0, "limits.power"),
    ("limits.power", -2.0, "limits.power"),
    ("limits.work", 1e10, "limits.work"),
    ("objective.effort_kind", "joules", "effort_kind"),
    ("objective.work_smoothing", 0.0, "work_smoothing"),
])
def test_bad_energy_values_are_refused_naming_the_key(key, value, words):
    with pytest.raises(InputError, match=words):
        sp.load_problem("vis-kinematic-x", {key: value})


def test_a_per_joint_torque_box_must_fit_the_base():
    p = sp.load_problem("vis-kinematic-x", {"limits.torque": [[-1, 1], [-1, 1], [-1, 1]]})
    with pytest.raises(InputError, match="limits.torque gives 3"):
        p.build_system()


def test_plans_refuse_energy_limits_in_one_line():
    with pytest.raises(InputError, match="plan problems do not take limits.work, objective.effort_kind"):
        load_plan_problem("vis-plan-mixed", {"limits.work": 2.0, "objective.effort_kind": "work"})


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e3, 1e3), st.floats(1e-6, 1e3))
def test_the_smoothed_positive_part_exceeds_the_kink_by_at_most_half_eps(x, eps):
    gap = smoothed_positive(x, eps) - max(x, 0.0)
    assert -1e-12 * max(1.0, abs(x)) <= gap <= eps / 2 * (1 + 1e-12) + 1e-12 * abs(x)


# -- the NLP ----------------------------------------------------------------------------------


@pytest.mark.parametrize("family,limits,objective", [
    # (CasADi's reference Hessian of the inlined torque rows takes ~10 s: the slow tier)
    pytest.param("kinodynamic", Limits(torque=((-1.0, 1.0), (-2.0, 0.5)), power=1.0), Objective(maximize="x"),
                 marks=pytest.mark.slow, id="torque+power"),
    pytest.param("kinodynamic", Limits(work=2.0), Objective(maximize="x", effort_kind="work", effort=0.3),
                 id="work budget+work effort"),
    pytest.param("kinematic", Limits(torque=(-1.0, 1.0)), Objective(maximize="y", effort_kind="torque"),
                 marks=pytest.mark.slow, id="kinematic torque effort"),
])
def test_pointwise_energy_hessian_equals_casadis_hessian(family, limits, objective, rng):
    """The energy rows' Jacobian and the Hessian of the rows and efforts are assembled point by
    point (ocp.energy.energy_jacobian, energy_hessian); they equal CasADi's derivatives of the
    whole inlined NLP."""
    p = Problem(family=family, intervals=4, limits=limits, objective=objective)
    tr = Transcription(p, sp.systems.get(p.system))
    d = derivative_functions(tr)
    assert set(d) == {"jac_g", "hess_lag"}
    x0 = np.clip(tr.guess_from_gait(default_guess(p, tr.system)), tr.lbx, tr.ubx) + 0.01 * rng.normal(size=tr.x.numel())
    lam = rng.normal(size=tr.nlp["g"].numel())
    pv = tr.bounds(p)["p"]
    L = 0.7 * tr.nlp["f"] + ca.dot(ca.DM(lam), tr.nlp["g"])
    H_ref = ca.Function("H", [tr.x, tr.P], [ca.triu(ca.hessian(L, tr.x)[0])])(x0, pv)
    H = d["hess_lag"](x0, pv, 0.7, lam)
    assert float(ca.mmax(ca.fabs(ca.densify(H) - ca.densify(H_ref)))) <= EXACT * max(1.0, float(ca.mmax(ca.fabs(H_ref))))
    g, J = d["jac_g"](x0, pv)
    J_ref = ca.Function("J", [tr.x, tr.P], [ca.jacobian(tr.nlp["g"], tr.x)])(x0, pv)
    assert float(ca.mmax(ca.fabs(ca.densify(J) - ca.densify(J_ref)))) <= EXACT * max(1.0, float(ca.mmax(ca.fabs(J_ref))))
    assert float(ca.mmax(ca.fabs(g - ca.Function("g", [tr.x, tr.P], [tr.nlp["g"]])(x0, pv)))) <= EXACT


def test_the_nlps_torques_are_the_models_torques(rng):
    """The torque rows at a point are mechanics.joint_torques at that point's r, rdot, rddot and
    p = rho exp(-eta)."""
    p = Problem(family="kinodynamic", intervals=6, limits=Limits(torque=(-1.0, 1.0)))
    system = sp.systems.get(p.system)
    tr = Transcription(p, system)
    r, rd, rdd = (rng.normal(size=2) for _ in range(3))
    rho, eta = 0.7, -0.3
    z = ca.DM.zeros(tr.nz + tr.nq)
    z[tr._idx["rho"]], z[tr._idx["eta"]] = rho, eta
    got = np.array(ca.evalf(ca.substitute(tr.torque_at(ca.DM(r), ca.DM(rd), ca.DM(rdd), ca.SX(z)), ca.SX(), ca.SX()))).ravel()
    want = np.array(sp.mechanics.joint_torques(system)(r, rd, rdd, rho * np.exp(-eta))[0].full()).ravel()
    assert np.max(np.abs(got - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))


# -- solved and verified ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def torque_limited(tmp_path_factory):
    out = tmp_path_factory.mktemp("torque") / "vis-torque-limited-x.json"
    assert main(["solve", "vis-torque-limited-x", "--quiet", "-o", str(out),
                 "--set", "transcription.intervals=24"]) == 0
    return json.loads(out.read_text())


@pytest.mark.slow
def test_torque_limits_hold_on_the_dense_full_model_and_are_active(torque_limited):
    data = torque_limited
    checks = {c["name"]: c for c in data["verification"]["checks"]}
    assert checks["torque limit"]["passed"] and checks["torque limit"]["worst"] <= 5e-3
    tau = np.array([data["samples"][f"tau_{n}"] for n in ("alpha1", "alpha2")])
    # the limit is active: the optimum presses the 1 N m motor (the free optimum needs 30 N m)
    assert 0.99 <= float(np.max(np.abs(tau))) <= 1.0 + 5e-3
    assert data["displacement"]["x"] > 0.5


@pytest.mark.slow
def test_a_file_whose_torque_limit_or_work_budget_is_tightened_fails(torque_limited, tmp_path):
    tight = copy.deepcopy(torque_limited)
    tight["problem"]["limits"]["torque"] = [-0.8, 0.8]
    tight["problem_sha256"] = problem_sha256(tight["problem"])  # a consistent file, with a tighter box
    rep = sp.verify(tight)
    assert not rep.verified and [c.name for c in rep.checks if not c.passed] == ["torque limit"]
    assert min(c.worst for c in rep.checks if c.name == "torque limit") >= 0.19  # 1 N m against 0.8
    budget = copy.deepcopy(torque_limited)
    budget["problem"]["limits"]["work"] = 0.5 * float(torque_limited["work"])
    budget["problem_sha256"] = problem_sha256(budget["problem"])
    rep = sp.verify(budget)
    assert [c.name for c in rep.checks if not c.passed] == ["work budget"]


def test_a_work_budget_below_the_smoothings_floor_is_refused_in_one_line(tmp_path, capsys):
    """The smoothed work is at least m T eps / 2 (0.063 J here): a smaller budget cannot be met,
    and is refused before IPOPT runs, naming both keys."""
    code = main(["solve", "vis-kinematic-x", "--quiet", "-o", str(tmp_path / "s.json"),
                 "--set", "limits.work=0.05", "--set", "transcription.intervals=8"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "limits.work = 0.05 J" in err[0] and "0.0628 J" in err[0] and "objective.work_smoothing" in err[0]
    assert not (tmp_path / "s.json").exists()
    # a smaller smoothing lowers the floor: the same budget is accepted by the transcription
    p = sp.load_problem("vis-kinematic-x", {"limits.work": 0.05, "objective.work_smoothing": 0.001,
                                            "transcription.intervals": 8})
    assert Transcription(p, p.build_system()).bounds(p)["ubg"].size > 0
