"""Shared fixtures: the built-in systems (built once per session), seeded randomness, a
per-run cache, and every solution or plan file the suite writes checked against the
published JSON Schema."""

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


@pytest.fixture(scope="session", autouse=True)
def _written_files_match_the_json_schema():
    """Every ``snakeplan.solution/1`` document snakeplan writes in this process (through
    :func:`snakeplan.files.json_text`, which every writer uses) must match the published
    JSON Schema (snakeplan/schema/solution-1.json); files a test edits by hand are not
    written through it (tests/test_hostile_files.py checks that the hook sees a write)."""
    import json

    import jsonschema

    from snakeplan import files
    from snakeplan.solution import SCHEMA, json_schema

    validator = jsonschema.Draft202012Validator(json_schema())
    real = files.json_text

    def checked(data, path=""):
        text = real(data, path)
        if isinstance(data, dict) and data.get("schema") == SCHEMA and "problem" in data:
            written = json.loads(text)  # (what the file holds: tuples are arrays there)
            errors = sorted(validator.iter_errors(written), key=lambda e: list(e.absolute_path))
            assert not errors, f"{path}: {errors[0].json_path}: {errors[0].message}"
        return text

    files.json_text = checked
    yield
    files.json_text = real
