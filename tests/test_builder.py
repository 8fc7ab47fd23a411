"""The planar builder reproduces the paper's blocks (6), (7), (8); kinds; parameter checks."""

import math

import casadi as ca
import numpy as np
import pytest

import snakeplan as sp
from snakeplan.mechanics import Body, MixedSystem, PlanarRobot, Wheel

#: The builder's blocks are trigonometric polynomials identical to the printed ones; any
#: difference is round-off of a few ulps.
EXACT = 1e-12


def paper_blocks(a1, a2, m, R, L):
    """Eqs. (6), (7), (8) of the paper, transcribed as printed."""
    s1, c1, s2, c2 = math.sin(a1), math.cos(a1), math.sin(a2), math.cos(a2)
    I = m * R * np.array([
        [2 / R, 0, -s1 + s2],
        [0, 2 / R, c1 - c2],
        [-s1 + s2, c1 - c2, (L**2 + 2 * R**2) / (R / 2) + (c1 + c2) / (1 / (2 * L))],
    ])
    IA = m * R * np.array([[-s1, s2], [c1, -c2], [2 * R + L * c1, 2 * R + L * c2]])
    mt = m * R * np.array([[2 * R, 0], [0, 2 * R]])
    w_xi = np.array([[-s1, c1, R + L * c1], [s2, -c2, R + L * c2]])
    w_r = np.array([[R, 0], [0, R]])
    return {"I": I, "IA": IA, "m_tilde": mt, "omega_xi": w_xi, "omega_r": w_r}


@pytest.mark.parametrize("params", [{}, {"m": 2.5, "R": 0.7, "L": 1.3}, {"m": 0.3, "R": 2.0, "L": 0.1}])
def test_builder_reproduces_paper_equations_6_7_8(params, rng):
    system = sp.systems.variable_inertia_snakeboard(**params)
    p = {"m": 1.0, "R": 1.0, "L": 0.5, **params}
    for a1, a2 in rng.uniform(-math.pi, math.pi, size=(50, 2)):
        got = system.blocks_at([a1, a2])
        want = paper_blocks(a1, a2, **p)
        for key in want:
            assert np.max(np.abs(got[key] - want[key])) <= EXACT, key


def test_snakeboard_blocks_are_constant_inertia_ostrowski_form(board, rng):
    p = board.params
    for psi, phi in rng.uniform(-1.2, 1.2, size=(10, 2)):
        b = board.blocks_at([psi, phi])
        Jt = p["J"] + p["J_r"] + 2 * p["J_w"]
        assert np.allclose(b["I"], np.diag([p["m"], p["m"], Jt]), atol=EXACT)
        assert np.allclose(b["IA"], [[0, 0], [0, 0], [p["J_r"], 0]], atol=EXACT)
        assert np.allclose(b["m_tilde"], np.diag([p["J_r"], 2 * p["J_w"]]), atol=EXACT)
        s, c, l = math.sin(phi), math.cos(phi), p["l"]
        assert np.allclose(b["omega_xi"], [[-s, c, l * c], [s, c, -l * c]], atol=EXACT)
        assert np.allclose(b["omega_r"], 0.0, atol=EXACT)


def test_kinds_of_the_builtins():
    expect = {
        "variable_inertia_snakeboard": ("mixed (l - k = 1)", 2, 1),
        "snakeboard": ("mixed (l - k = 1)", 2, 1),
        "wheeled_three_link_snake": ("principally kinematic", 3, 0),
        "free_three_link": ("purely mechanical", 0, 3),
    }
    assert set(sp.systems.names()) == set(expect)
    for name, (kind, k, n_p) in expect.items():
        s = sp.systems.get(name)
        assert (s.kind, s.k, s.n_momenta) == (kind, k, n_p)
        assert s.has_full_model


def test_unknown_system_lists_valid_names():
    with pytest.raises(sp.InputError, match="valid: .*snakeboard.*variable_inertia_snakeboard"):
        sp.systems.get("snakebord")


@pytest.mark.parametrize("bad", [{"m": -1.0}, {"R": 0.0}, {"L": float("nan")}, {"m": "heavy"}, {"Q": 1.0}])
def test_bad_parameters_are_rejected_with_the_reason(bad):
    with pytest.raises(sp.InputError) as exc:
        sp.systems.variable_inertia_snakeboard(**bad)
    key = next(iter(bad))
    assert key in str(exc.value)


def test_builder_accepts_string_geometry_and_matches_callables():
    """The data form of the builder (strings, as in problem files) gives the same blocks."""
    strings = PlanarRobot(
        ("alpha1", "alpha2"),
        (Body("l1", 1.0, 1.0, ("L + R*cos(alpha1)", "R*sin(alpha1)"), "alpha1"),
         Body("l2", 1.0, 1.0, ("-L - R*cos(alpha2)", "-R*sin(alpha2)"), "alpha2 + pi")),
        (Wheel("w1", ("L + R*cos(alpha1)", "R*sin(alpha1)"), "alpha1"),
         Wheel("w2", ("-L - R*cos(alpha2)", "-R*sin(alpha2)"), "alpha2 + pi")),
        params={"R": 1.0, "L": 0.5},
    )
    s = MixedSystem("strings", ("alpha1", "alpha2"), strings.reduced_blocks, robot=strings)
    ref = sp.systems.variable_inertia_snakeboard()
    for r in ([0.1, -0.4], [1.0, 0.3]):
        a, b = s.blocks_at(r), ref.blocks_at(r)
        for key in a:
            assert np.max(np.abs(a[key] - b[key])) <= EXACT


def test_builder_rejects_unknown_names_in_geometry():
    robot = PlanarRobot(("alpha1",), (Body("b", 1.0, 1.0, ("cos(beta)", "0"), 0.0),))
    with pytest.raises(sp.InputError, match="unknown name 'beta'"):
        robot.reduced_blocks(ca.SX.sym("r", 1))


def test_builder_rejects_massless_robot():
    with pytest.raises(sp.InputError, match="total mass"):
        PlanarRobot(("a",), (Body("b", 0.0, 1.0, (0.0, 0.0)),))


def test_the_drawing_of_a_robot_without_wheels_has_no_wheels_and_its_links_in_place():
    """free_three_link has no wheels: its drawing has empty wheel arrays (the reshape of an
    empty block needs the count of configurations), its bodies and links are finite, and one
    configuration draws as that row of a batch."""
    robot = sp.systems.get("free_three_link").robot
    r = np.array([[0.1, 0.2], [0.3, -0.2], [0.0, 0.0]])
    d = robot.drawing(r)
    assert d["wheel_contacts"].shape == (3, 0, 2) and d["wheel_headings"].shape == (3, 0)
    assert d["body_positions"].shape == (3, len(robot.bodies), 2)
    assert d["links"].shape == (3, len(robot.links), 2, 2)
    assert np.all(np.isfinite(d["links"])) and np.all(np.isfinite(d["body_positions"]))
    one = robot.drawing(r[1])
    assert np.array_equal(one["links"][0], d["links"][1])
