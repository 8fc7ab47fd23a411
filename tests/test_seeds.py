"""Seeds: the rho_dot = 0 tracer and the purely kinematic candidate polygons."""

import numpy as np
import pytest

import snakeplan as sp
from snakeplan.analysis import kinematic_curves, kinematic_directions
from snakeplan.ocp.seeds import kinematic_candidates


@pytest.fixture(scope="module")
def board():
    return sp.systems.variable_inertia_snakeboard()


def test_tracing_a_batch_is_tracing_each_row_alone(board, rng):
    """The candidates of every shape are traced in one batch per leg: that is exact only if
    the rows do not interact."""
    P = rng.uniform(-0.5, 0.5, (6, 2))
    V = rng.normal(size=(6, 2))
    L = rng.uniform(0.2, 0.6, 6)
    batch = kinematic_curves(board, P, V, L)
    alone = np.stack([kinematic_curves(board, P[i:i + 1], V[i:i + 1], L[i:i + 1])[0] for i in range(6)])
    assert np.array_equal(batch, alone)


def test_traced_legs_follow_the_fields_and_start_where_asked(board, rng):
    """A traced leg starts at its start, has the arc length asked for and its chords are
    along a rho_dot = 0 direction (to RK4's accuracy)."""
    P = np.array([[0.1, -0.2], [-0.3, 0.2]])
    V = kinematic_directions(board, P)[:, 0]
    L = np.array([0.4, 0.3])
    seg = kinematic_curves(board, P, V, L, steps=48)
    assert np.array_equal(seg[:, 0], P)
    chords = np.diff(seg, axis=1)
    np.testing.assert_allclose(np.linalg.norm(chords, axis=2).sum(axis=1), L, rtol=1e-3)
    mid = 0.5 * (seg[:, 1:] + seg[:, :-1]).reshape(-1, 2)
    S = np.array([np.array(board.reduced.sigma_rdot_rdot(r).full()) for r in mid])
    u = chords.reshape(-1, 2) / np.linalg.norm(chords.reshape(-1, 2), axis=1, keepdims=True)
    form = np.einsum("ki,kij,kj->k", u, S, u) / np.linalg.norm(S.reshape(-1, 4), axis=1)
    assert np.max(np.abs(form)) <= 1e-4  # against ~0.3 for a generic direction


def test_kinematic_candidates_are_closed_loops_inside_the_box(board):
    p = sp.load_problem("vis-kinematic-x")
    cands = kinematic_candidates(p, board)
    assert len(cands) >= 8
    lo, hi = p.limits.alpha
    t = np.linspace(0, p.period, 200)
    for g in cands:
        r = g.r(t)
        assert np.all(r >= lo - 0.05) and np.all(r <= hi + 0.05)
        np.testing.assert_allclose(g.r([0.0])[0], g.r([p.period])[0], atol=1e-12)
    names = {g.name for g in cands}
    assert {"kinematic-loop-0.6", "kinematic-loop-0.6-rev", "kinematic-eight-A-0.35"} <= names
