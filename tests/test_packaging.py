"""The wheel must carry every sub-package: ``pip install .`` (not editable) is what users and CI run."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_for_the_wheel():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    on_disk = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for init in (ROOT / "snakeplan").rglob("__init__.py")
        if "__pycache__" not in init.parts
    }
    # a package missing here installs without error and fails only at import (snakeplan.plot once did)
    assert on_disk - listed == set(), f"add {sorted(on_disk - listed)} to [tool.setuptools] packages"
    assert config["package-dir"]["snakeplan._problems"] == "problems"
    assert "snakeplan._problems" in listed


def test_the_version_has_one_home():
    """pyproject reads the version from snakeplan/_version.py, so the installed distribution,
    the package and the files it writes (``snakeplan_version``) say the same."""
    from importlib.metadata import version

    import snakeplan
    from snakeplan._version import __version__

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" in config["project"]["dynamic"] and "version" not in config["project"]
    assert config["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "snakeplan._version.__version__"}
    assert snakeplan.__version__ == __version__ == version("snakeplan")


def test_the_public_api_exports_verify_plan_and_plan_problem_even_after_their_modules_load():
    """``sp.verify`` is the function, not a module: the verifier's package is
    ``snakeplan.verification``, so importing it cannot replace the name."""
    import snakeplan as sp
    import snakeplan.planning
    import snakeplan.verification  # noqa: F401

    from snakeplan.planning import PlanProblem, plan
    from snakeplan.verification import verify

    assert sp.verify is verify and sp.plan is plan and sp.PlanProblem is PlanProblem
    assert {"verify", "plan", "PlanProblem", "Solution", "solve", "Problem"} <= set(sp.__all__)
