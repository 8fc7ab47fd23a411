"""Shared fixtures: the built-in systems (built once per session) and seeded randomness."""

import numpy as np
import pytest

import snakeplan as sp


@pytest.fixture(scope="session")
def vis():
    return sp.systems.variable_inertia_snakeboard()


@pytest.fixture(scope="session")
def board():
    return sp.systems.snakeboard()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
