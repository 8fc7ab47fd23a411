"""evaluate(): families, directions, invariances and failure modes, with numbers."""

import math

import numpy as np
import pytest

import snakeplan as sp
from snakeplan import lie

#: Integration error level of evaluate() (tolerances 1e-12) over a few cycles.
INTEGRATION = 1e-9


@pytest.fixture(scope="module")
def table1_motions(vis):
    return {n: sp.evaluate(vis, sp.gaits.get(n), cycles=1) for n in sp.gaits.names()}


@pytest.mark.parametrize("name", ["table1-dynamic-1", "table1-dynamic-2", "table1-dynamic-3"])
def test_table1_dynamic_gaits_are_measured_purely_dynamic(table1_motions, name):
    m = table1_motions[name]
    assert m.family == "dynamic"
    assert np.max(np.abs(m.I_geo)) <= INTEGRATION  # they retrace themselves: zero area
    assert np.max(np.abs(m.I_dyn)) > 0.2
    # the paper: purely dynamic gaits of the family {sum a_i f^i, f} have sign-definite rho
    assert min(m.rho.min(), -m.rho.max()) >= -INTEGRATION or min(-m.rho.min(), m.rho.max()) >= -INTEGRATION


@pytest.mark.parametrize("name", ["table1-kinodynamic-1", "table1-kinodynamic-2", "table1-kinodynamic-3"])
def test_table1_kinodynamic_gaits_are_measured_kinodynamic(table1_motions, name):
    m = table1_motions[name]
    assert m.family == "kinodynamic"
    assert np.max(np.abs(m.I_geo)) > 0.5
    assert np.max(np.abs(m.I_dyn)) > 0.01


def test_directions_of_the_table1_gaits(table1_motions):
    """Dominant direction of each gait's motion over one cycle, as measured (docs/paper-notes.md)."""
    d = {n: m.displacement for n, m in table1_motions.items()}
    # dynamic-1: along x (with a minor y), no rotation
    assert d["table1-dynamic-1"].x > 0.2 and abs(d["table1-dynamic-1"].theta) <= INTEGRATION
    # dynamic-2: along y
    assert d["table1-dynamic-2"].y > 2.0 and abs(d["table1-dynamic-2"].x) < 0.2
    # dynamic-3: rotation
    assert d["table1-dynamic-3"].theta < -0.4
    # kinodynamic-1: pure -x; geometric and dynamic parts add (same sign along xi1)
    m = table1_motions["table1-kinodynamic-1"]
    assert m.displacement.x < -0.4 and max(abs(m.displacement.y), abs(m.displacement.theta)) <= INTEGRATION
    assert m.I_geo[0] < 0 and m.I_dyn[0] < 0
    # kinodynamic-2: pure -y, parts add
    m = table1_motions["table1-kinodynamic-2"]
    assert m.displacement.y < -0.5 and max(abs(m.displacement.x), abs(m.displacement.theta)) <= INTEGRATION
    assert m.I_geo[1] < 0 and m.I_dyn[1] < 0
    # kinodynamic-3 as printed: pure -y (the paper says it rotates; by its own parities it cannot),
    # and here the dynamic part opposes the geometric one
    m = table1_motions["table1-kinodynamic-3"]
    assert m.displacement.y < -0.3 and abs(m.displacement.theta) <= INTEGRATION
    assert m.I_geo[1] < 0 < m.I_dyn[1]


@pytest.mark.parametrize("alpha2,moving", [("0.8*sin(t)", 2), ("-0.8*sin(t)", 1)])
def test_retracing_along_l1_or_l2_is_purely_kinematic_and_goes_nowhere(vis, alpha2, moving):
    """Along alpha2 = alpha1 (l1) and alpha2 = -alpha1 (l2) rho_dot = 0, so rho stays 0; a
    retraced segment encloses no area, so the board returns to where it started."""
    gait = sp.ExpressionGait(("0.8*sin(t)", alpha2), name="retrace")
    m = sp.evaluate(vis, gait, cycles=2)
    assert m.rho_max_abs <= 1e-10
    assert m.family == "none"
    assert np.max(np.abs(m.displacement.as_array())) <= INTEGRATION
    # but it does move in between: l1 swings the heading, l2 shifts the board sideways
    swing = np.ptp(m.pose, axis=0)
    assert swing[moving] > 1.0
    assert np.max(np.delete(swing, moving)) <= INTEGRATION


def test_motion_is_left_invariant(vis):
    gait = sp.gaits.get("table1-dynamic-3")
    a = sp.evaluate(vis, gait, cycles=2)
    start = np.array([1.5, -2.0, 0.7])
    b = sp.evaluate(vis, gait, cycles=2, start=start)
    assert np.max(np.abs(a.displacement.as_array() - b.displacement.as_array())) <= INTEGRATION
    moved = np.array([lie.compose(start, g) for g in a.pose])
    assert np.max(np.abs(moved - b.pose)) <= INTEGRATION
    assert np.max(np.abs(a.rho - b.rho)) <= INTEGRATION


def test_cycles_compose_on_SE2_for_a_kinematic_system():
    """With no momentum, each cycle repeats the first: g(2T) = g(T) g(T)."""
    snake = sp.systems.wheeled_three_link_snake()
    gait = sp.ExpressionGait(("0.8 + 0.4*sin(t)", "0.4 + 0.4*cos(t)"))
    one = sp.evaluate(snake, gait, cycles=1).displacement.as_array()
    two = sp.evaluate(snake, gait, cycles=2).displacement.as_array()
    assert np.max(np.abs(lie.compose(one, one) - two)) <= INTEGRATION


def test_gait_through_a_singular_configuration_stops_with_time_and_configuration(vis):
    # crosses (pi/2, -pi/2) at t = pi/2 - 0.1234, between output samples
    gait = sp.ExpressionGait(("pi/2*sin(t + 0.1234)", "-pi/2*sin(t + 0.1234)"), name="through")
    with pytest.raises(sp.SingularConfigurationError, match="singular configuration") as exc:
        sp.evaluate(vis, gait)
    err = exc.value
    assert abs(err.t - (math.pi / 2 - 0.1234)) <= 1e-6
    assert np.max(np.abs(np.array(err.r) - [math.pi / 2, -math.pi / 2])) <= 1e-6
    assert "alpha1 = 1.5708" in str(err)


def test_evaluate_rejects_bad_arguments(vis):
    g = sp.gaits.get("table1-dynamic-1")
    with pytest.raises(sp.InputError, match="cycles"):
        sp.evaluate(vis, g, cycles=0)
    with pytest.raises(sp.InputError, match="base variables"):
        sp.evaluate(vis, sp.ExpressionGait(("sin(t)",)))


def test_classify_uses_the_named_tolerances():
    tol = sp.FamilyTolerances(rho=1e-6, geo=1e-6, dyn=1e-6)
    assert sp.classify(0.0, [0.1, 0, 0], [0, 0, 0], tol) == "kinematic"
    assert sp.classify(1e-7, [0.1, 0, 0], [1e-7, 0, 0], tol) == "kinematic"
    assert sp.classify(0.5, [1e-7, 0, 0], [0.3, 0, 0], tol) == "dynamic"
    assert sp.classify(0.5, [0.2, 0, 0], [0.3, 0, 0], tol) == "kinodynamic"
    assert sp.classify(0.0, [0, 0, 0], [0, 0, 0], tol) == "none"
    assert sp.classify(0.5, [1e-3, 0, 0], [0, 0, 0], sp.FamilyTolerances(geo=1e-2)) == "none"


def test_summary_has_the_contract_keys(table1_motions):
    s = table1_motions["table1-kinodynamic-1"].summary()
    assert set(s["displacement"]) == {"x", "y", "theta"}
    assert len(s["phases"]["I_geo"]) == 3 and len(s["phases"]["I_dyn"]) == 3
    assert s["family"] == "kinodynamic"
    assert s["rho_max_abs"] == pytest.approx(0.2848119442, abs=1e-8)


def _knot_jump_gait():
    """A stored plan curve whose acceleration jumps at every knot (tests/data)."""
    import json
    from pathlib import Path

    d = json.loads((Path(__file__).parent / "data" / "knot_jump_gait.json").read_text())
    gait = sp.HermiteGait(np.append(d["grid"], d["period"]), np.array(d["r"]), np.array(d["rdot"]))
    return sp.systems.get(d["system"]["name"], **d["system"]["params"]), gait


def test_full_model_evaluates_a_curve_with_acceleration_jumps():
    """At the default tolerances the full model re-simulates the stored plan curve (CVODES at
    1e-14 failed its error test at a knot there; the default then retries at 1e-13, 1e-12)
    and agrees with the reduced model."""
    system, gait = _knot_jump_gait()
    red = sp.evaluate(system, gait)
    full = sp.evaluate(system, gait, full_model=True)
    assert full.tolerance in (1e-14, 1e-13, 1e-12)
    assert np.max(np.abs(full.pose - red.pose)) <= 1e-6  # measured 2.1e-8 at 1e-13
    assert full.displacement.y == pytest.approx(0.5, abs=1e-3)  # the plan's goal (0, 0.5, 0)


def test_full_model_falls_back_only_from_its_default_tolerance(monkeypatch):
    """A failure at FULL_RTOL is retried at the fallback tolerances, in order; tolerances the
    caller gives are used as given, and their failure is reported."""
    from snakeplan.errors import IntegrationError
    from snakeplan.simulate import integration  # (where evaluate looks _evaluate_full up)

    system, gait = _knot_jump_gait()
    real, tried = integration._evaluate_full, []

    def flaky(system, gait, cycles, rho0, start, t_grid, rtol, atol, family_tol):
        tried.append(rtol)
        if rtol < 5e-14:
            raise IntegrationError("full: the integrator failed (forced)")
        return real(system, gait, cycles, rho0, start, t_grid, rtol, atol, family_tol)

    monkeypatch.setattr(integration, "_evaluate_full", flaky)
    m = sp.evaluate(system, gait, full_model=True)
    assert tried == [integration.FULL_RTOL, 1e-13] and m.tolerance == 1e-13
    with pytest.raises(IntegrationError, match="forced"):
        sp.evaluate(system, gait, full_model=True, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("seed", range(5))
def test_golden_minimum_finds_what_scipy_finds(seed):
    """The regularity check's 1-D refinement (golden section, no scipy.optimize import) agrees
    with scipy's bounded minimize_scalar on random smooth unimodal and kinked functions."""
    from scipy.optimize import minimize_scalar

    from snakeplan.simulate import golden_minimum

    rng = np.random.default_rng(seed)
    c, w, k = rng.uniform(-1, 1), rng.uniform(0.5, 3), rng.uniform(0, 2)
    for f in (lambda s: (s - c) ** 2 * w + k, lambda s: abs(s - c) * w + 0.1 * s ** 2, lambda s: np.cos(w * s + c)):
        t, v = golden_minimum(f, -1.5, 1.5, xatol=1e-12)
        ref = minimize_scalar(f, bounds=(-1.5, 1.5), method="bounded", options={"xatol": 1e-12})
        assert v <= ref.fun + 1e-12
        assert abs(v - f(t)) == 0.0 and -1.5 <= t <= 1.5
