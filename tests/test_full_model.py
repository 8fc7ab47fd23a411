"""The reduced equations (9)-(10) against the full unreduced Lagrange-d'Alembert model."""

import casadi as ca
import numpy as np
import pytest

import snakeplan as sp

#: Pose agreement required between the two models (issue: <= 1e-8).
POSE_AGREEMENT = 1e-8
#: The full model integrates an index-1 DAE; its constraint residual stays at round-off level.
CONSTRAINT_DRIFT = 1e-9

SNAKEBOARD_GAITS = {
    "drive": ("sin(t)", "0.6*sin(t)"),
    "rotate": ("sin(t)", "0.6*sin(2*t)"),
    "offset": ("0.8*cos(t) + 0.2", "0.4*sin(t) - 0.3*cos(2*t)"),
}


@pytest.mark.parametrize("name", sp.gaits.names())
def test_reduced_matches_full_model_on_table1_gaits(vis, name):
    gait = sp.gaits.get(name)
    reduced = sp.evaluate(vis, gait, cycles=3)
    full = sp.evaluate(vis, gait, cycles=3, full_model=True)
    assert np.max(np.abs(reduced.pose - full.pose)) <= POSE_AGREEMENT
    assert np.max(np.abs(reduced.rho - full.rho)) <= POSE_AGREEMENT * max(1.0, reduced.rho_max_abs)
    assert np.max(np.abs(reduced.xi - full.xi)) <= POSE_AGREEMENT * 10
    assert full.constraint_residual <= CONSTRAINT_DRIFT
    assert reduced.family == full.family


@pytest.mark.parametrize("gait", sorted(SNAKEBOARD_GAITS))
@pytest.mark.parametrize("rho0", [0.0, 0.7])
def test_reduced_matches_full_model_on_snakeboard(board, gait, rho0):
    g = sp.ExpressionGait(SNAKEBOARD_GAITS[gait], name=gait)
    reduced = sp.evaluate(board, g, cycles=3, rho0=rho0)
    full = sp.evaluate(board, g, cycles=3, rho0=rho0, full_model=True)
    assert np.max(np.abs(reduced.pose - full.pose)) <= POSE_AGREEMENT
    assert np.max(np.abs(reduced.rho - full.rho)) <= POSE_AGREEMENT
    assert full.constraint_residual <= CONSTRAINT_DRIFT
    assert abs(reduced.rho[0, 0] - rho0) == 0.0


def test_nonzero_initial_momentum_on_the_variable_inertia_snakeboard(vis):
    g = sp.gaits.get("table1-kinodynamic-1")
    reduced = sp.evaluate(vis, g, cycles=2, rho0=-0.5)
    full = sp.evaluate(vis, g, cycles=2, rho0=-0.5, full_model=True)
    assert np.max(np.abs(reduced.pose - full.pose)) <= POSE_AGREEMENT
    # a coasting start moves the board further than the same gait from rest
    rest = sp.evaluate(vis, g, cycles=2)
    assert np.linalg.norm(reduced.displacement.as_array() - rest.displacement.as_array()) > 0.1


def test_principally_kinematic_snake_reduced_matches_full_model():
    snake = sp.systems.wheeled_three_link_snake()
    # kept on one side of its singular line alpha1 = -alpha2 (all wheel axles concurrent)
    g = sp.ExpressionGait(("0.8 + 0.4*sin(t)", "0.4 + 0.4*cos(t)"), name="circle")
    reduced = sp.evaluate(snake, g, cycles=2)
    full = sp.evaluate(snake, g, cycles=2, full_model=True)
    assert reduced.rho.shape[1] == 0
    assert np.max(np.abs(reduced.pose - full.pose)) <= POSE_AGREEMENT
    assert reduced.family == "kinematic"
    assert np.max(np.abs(reduced.I_dyn)) == 0.0
    assert abs(reduced.displacement.x) > 0.5


def test_purely_mechanical_chain_at_zero_momentum_matches_full_model():
    chain = sp.systems.free_three_link()
    g = sp.ExpressionGait(("0.5 + 0.5*sin(t)", "0.5*cos(t)"), name="circle")
    reduced = sp.evaluate(chain, g, cycles=2)
    full = sp.evaluate(chain, g, cycles=2, full_model=True)
    assert np.max(np.abs(reduced.pose - full.pose)) <= POSE_AGREEMENT
    # momentum stays zero (it is conserved), so every gait is purely kinematic
    assert reduced.rho_max_abs <= 1e-12
    assert np.max(np.abs(full.p)) <= 1e-9
    assert reduced.family == "kinematic"
    # a loop in shape space reorients a free chain (falling-cat effect), net theta != 0,
    # while its centre of mass stays put (the body origin moves only with the shape)
    assert abs(reduced.displacement.theta) > 1e-2


def one_joint_trikke():
    """A two-link wheeled robot with one joint (m = 1): wheels at the back of the centre link
    and at the tip of the steered link. Two constraints, one momentum."""
    tip = lambda r: ca.vertcat(0.5 + ca.cos(r[0]), ca.sin(r[0]))  # noqa: E731
    robot = sp.PlanarRobot(
        ("alpha1",),
        (sp.Body("centre", 1.0, 0.2, (0.0, 0.0), 0.0), sp.Body("link", 1.0, 0.1, tip, lambda r: r[0])),
        (sp.Wheel("back", (-0.5, 0.0), 0.0), sp.Wheel("front", tip, lambda r: r[0])),
    )
    return sp.MixedSystem("trikke", ("alpha1",), robot.reduced_blocks, robot=robot)


def test_one_dimensional_base_gaits_are_purely_dynamic():
    """With m = 1 a closed gait retraces itself: I_GEO = 0, so all motion is dynamic (paper §5.2)."""
    trikke = one_joint_trikke()
    assert trikke.kind == "mixed (l - k = 1)" and trikke.m == 1
    assert trikke.reduced.height is None
    g = sp.ExpressionGait(("0.6*sin(t)",), name="wiggle")
    reduced = sp.evaluate(trikke, g, cycles=3)
    full = sp.evaluate(trikke, g, cycles=3, full_model=True)
    assert np.max(np.abs(reduced.pose - full.pose)) <= POSE_AGREEMENT
    assert np.max(np.abs(reduced.I_geo)) <= 1e-10
    assert reduced.family == "dynamic"
    assert np.linalg.norm(reduced.displacement.as_array()) > 0.05
    with pytest.raises(sp.InputError, match="two-dimensional base"):
        sp.analysis.height_functions(trikke, [[0.1]])
