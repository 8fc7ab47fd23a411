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
