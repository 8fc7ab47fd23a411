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


@pytest.fixture(scope="session", autouse=True)
def _compiled_cache(tmp_path_factory):
    """Compiled derivative functions go to a per-run folder, not the user's ~/.cache."""
    import os

    old = os.environ.get("SNAKEPLAN_CACHE")
    os.environ["SNAKEPLAN_CACHE"] = str(tmp_path_factory.mktemp("snakeplan-cache"))
    yield
    if old is None:
        os.environ.pop("SNAKEPLAN_CACHE", None)
    else:
        os.environ["SNAKEPLAN_CACHE"] = old
