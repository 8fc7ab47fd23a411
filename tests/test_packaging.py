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
