"""Gaits: the Table 1 formulas exactly as printed, the safe parser, Fourier and spline forms."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeplan as sp
from snakeplan.gaits import Gait
from snakeplan.expressions import parse_expression

EXACT = 1e-14
#: Central differences, step 1e-6: truncation and round-off ~1e-9.
FD = 1e-7

S2 = math.sqrt(2.0)
PI = math.pi
#: The printed Table 1 formulas, transcribed independently of the parser.
PRINTED = {
    "table1-dynamic-1": lambda t: (PI / 4 * (1 - np.sin(t) - 2 * np.sin(t) ** 2), PI / 4 * (1 + np.sin(t) - 2 * np.sin(t) ** 2)),
    "table1-dynamic-2": lambda t: (PI / 10 * (2 * np.sin(3 * t) - 5), PI / 6 * (np.sin(t) - 3)),
    "table1-dynamic-3": lambda t: (PI / 4 * (2 * np.sin(t) + 1), PI / 4 * (2 * np.sin(t) - 1)),
    "table1-kinodynamic-1": lambda t: (-1 / S2 * (PI / 2 * np.sin(t) + PI / 4 * np.cos(t)), 1 / S2 * (-PI / 2 * np.sin(t) + PI / 4 * np.cos(t))),
    "table1-kinodynamic-2": lambda t: (1 / S2 * (PI / 2 * np.sin(2 * t) + PI / 4 * np.sin(t)), -1 / S2 * (PI / 2 * np.sin(2 * t) - PI / 4 * np.sin(t))),
    "table1-kinodynamic-3": lambda t: (1 / S2 * (PI / 3 * np.sin(2 * t) + PI / 3 * np.sin(t)), 1 / S2 * (-PI / 3 * np.sin(2 * t) + PI / 3 * np.sin(t))),
}


def test_table1_names_are_the_contract():
    assert sp.gaits.names() == sorted(PRINTED)


@pytest.mark.parametrize("name", sorted(PRINTED))
def test_table1_gaits_are_exactly_as_printed(name, rng):
    gait = sp.gaits.get(name)
    assert gait.period == 2 * math.pi
    t = rng.uniform(0, 2 * math.pi, 50)
    want = np.column_stack(PRINTED[name](t))
    assert np.max(np.abs(gait.r(t) - want)) <= EXACT


@pytest.mark.parametrize("name", sorted(PRINTED))
def test_gait_derivatives_match_finite_differences(name, rng):
    gait = sp.gaits.get(name)
    t = rng.uniform(0, 2 * math.pi, 10)
    h = 1e-6
    assert np.max(np.abs(gait.rdot(t) - (gait.r(t + h) - gait.r(t - h)) / (2 * h))) <= FD
    assert np.max(np.abs(gait.rddot(t) - (gait.rdot(t + h) - gait.rdot(t - h)) / (2 * h))) <= FD


def test_caret_is_a_power_binding_tighter_than_product():
    assert float(parse_expression("2*3^2", {})) == 18.0
    assert float(parse_expression("-2^2", {})) == -4.0
    assert float(parse_expression("1 - 2*3^2", {})) == -17.0


@pytest.mark.parametrize("text,reason", [
    ("__import__('os').system('true')", "unknown function"),
    ("t.real", "Attribute"),
    ("open", "unknown name 'open'"),
    ("foo(t)", "unknown function 'foo'"),
    ("lambda: 1", "Lambda"),
    ("[1, 2]", "List"),
    ("sin(t, t)", "takes 1 argument"),
    ("'abc'", "not a number"),
    ("sin(t", "not a valid expression"),
    ("", "empty"),
])
def test_parser_rejects_unsafe_or_malformed_input(text, reason):
    with pytest.raises(sp.InputError, match=reason) as exc:
        parse_expression(text, {"t": 0.0})
    if "unknown" in reason:
        assert "allowed names: e, pi, t" in str(exc.value)


def test_unknown_table1_name_lists_valid_ones():
    with pytest.raises(sp.InputError, match="valid: table1-dynamic-1"):
        sp.gaits.get("table1-kinematic-1")


def test_gait_that_does_not_close_is_rejected_with_the_mismatch():
    with pytest.raises(sp.GaitNotClosedError, match=r"\|r\(T\) - r\(0\)\| = 6\.283e\+00"):
        sp.ExpressionGait(("t", "sin(t)"))
    # r closes (sin(0) = sin(pi) = 0) but rdot = cos(t/2)/2 goes from +1/2 to -1/2: a kink
    with pytest.raises(sp.GaitNotClosedError, match=r"\|rdot\(T\) - rdot\(0\)\| = 1\.000e\+00"):
        sp.ExpressionGait(("sin(t/2)", "0"), period=2 * math.pi)


def test_period_must_be_positive():
    with pytest.raises(sp.InputError, match="period"):
        sp.ExpressionGait(("sin(t)", "cos(t)"), period=0.0)


def test_fourier_fit_reproduces_a_trigonometric_gait(rng):
    gait = sp.gaits.get("table1-kinodynamic-2")
    fit = sp.FourierGait.fit(gait, harmonics=3)
    t = rng.uniform(0, 2 * math.pi, 40)
    assert np.max(np.abs(fit.r(t) - gait.r(t))) <= 1e-12
    assert np.max(np.abs(fit.rdot(t) - gait.rdot(t))) <= 1e-12
    assert np.allclose(fit.sin[:, 1], [PI / 2 / S2, -PI / 2 / S2], atol=1e-12)


def test_fourier_coefficients_shape_is_checked():
    with pytest.raises(sp.InputError, match="shape"):
        sp.FourierGait([0.0, 0.0], [[1.0]], [[1.0, 2.0]])


def test_spline_passes_through_samples_and_is_periodic_to_second_order():
    T = 3.0
    t = np.linspace(0, T, 41)
    r = np.column_stack([np.sin(2 * PI * t / T), 0.5 * np.cos(4 * PI * t / T)])
    g = sp.SplineGait(t, r, name="samples")
    assert g.period == T
    assert np.max(np.abs(g.r(t[:-1]) - r[:-1])) <= 1e-13
    eps = 1e-9
    # continuity of r, rdot and rddot across the wrap t = T
    for f in (g.r, g.rdot, g.rddot):
        assert np.max(np.abs(f([T - eps]) - f([eps]))) <= 1e-6
    # times past one period wrap around
    assert np.max(np.abs(g.r([0.7 + 2 * T]) - g.r([0.7]))) <= 1e-12
    # and it converges to the curve it samples (cubic: error ~ h^4)
    tt = np.linspace(0, T, 333)
    exact = np.column_stack([np.sin(2 * PI * tt / T), 0.5 * np.cos(4 * PI * tt / T)])
    assert np.max(np.abs(g.r(tt) - exact)) <= 2e-4


def test_spline_that_does_not_close_is_rejected():
    t = np.linspace(0, 1, 6)
    with pytest.raises(sp.GaitNotClosedError, match="does not close"):
        sp.SplineGait(t, np.column_stack([t, t]))


def test_spline_gait_evaluates_like_the_curve_it_samples(vis):
    expr = sp.gaits.get("table1-kinodynamic-1")
    t = np.linspace(0, 2 * PI, 201)
    spline = sp.SplineGait(t, expr.r(t), name="kd1-spline")
    a = sp.evaluate(vis, expr)
    b = sp.evaluate(vis, spline)
    assert np.max(np.abs(a.displacement.as_array() - b.displacement.as_array())) <= 1e-5
    assert b.family == "kinodynamic"


def test_hermite_gait_interpolates_knots_and_is_C1(rng):
    n, T = 8, 2.0
    breaks = np.linspace(0, T, n + 1)
    r, v = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    g = sp.HermiteGait(breaks, r, v)
    assert np.max(np.abs(g.r(breaks[:-1]) - r)) <= 1e-13
    assert np.max(np.abs(g.rdot(breaks[:-1]) - v)) <= 1e-13
    eps = 1e-10
    # C^1 at every knot, including the wrap t = T -> 0: the one-sided values differ only by
    # the slope times 2 eps (|rddot| <~ 300 here, so <= 1e-7)
    for tk in breaks[1:]:
        assert np.max(np.abs(g.r([tk - eps]) - g.r([tk + eps]))) <= 1e-8
        assert np.max(np.abs(g.rdot([tk - eps]) - g.rdot([tk + eps]))) <= 1e-7
    g.check_closed()


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 3), st.integers(1, 5), st.floats(0.5, 20.0), st.integers(0, 2**16))
def test_fourier_closed_form_equals_the_symbolic_curve(m, K, period, seed):
    """FourierGait.sample (numpy, closed form) is Gait.sample (CasADi, differentiated from
    the expression) for r, rdot and rddot, at times past the period too."""
    rng = np.random.default_rng(seed)
    g = sp.FourierGait(rng.normal(size=m), rng.normal(size=(m, K)), rng.normal(size=(m, K)), period)
    t = rng.uniform(-0.5 * period, 2.5 * period, 37)
    for ours, ref in zip(g.sample(t), Gait.sample(g, t)):
        assert ours.shape == ref.shape == (37, m)
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-11 * max(1.0, (2 * np.pi * K / period) ** 2))
    assert g.m == m
