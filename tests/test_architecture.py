"""The package's import contracts (pyproject.toml, ``[tool.importlinter]``; docs/architecture.md)
hold, and each of them breaks when a module breaches it."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONTRACTS = ("layers", "verify never imports ocp", "only plot imports matplotlib",
             "plot is a leaf: only the command line imports it", "only sweep imports dask")


def _lint(root: Path) -> subprocess.CompletedProcess:
    """lint-imports on the package under ``root`` with ``root``'s pyproject.toml (a fresh process,
    so that the package analysed is the one under ``root``, not the installed one)."""
    code = "import sys; from importlinter.cli import lint_imports; sys.exit(lint_imports(no_cache=True, no_logo=True))"
    env = {**os.environ, "PYTHONPATH": str(root), "COLUMNS": "200"}
    return subprocess.run([sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True,
                          timeout=300, check=False)


def test_every_import_contract_is_kept():
    run = _lint(ROOT)
    assert run.returncode == 0, run.stdout + run.stderr
    for name in CONTRACTS:
        assert f"{name} KEPT" in run.stdout
    assert f"Contracts: {len(CONTRACTS)} kept, 0 broken." in run.stdout


@pytest.mark.parametrize(("module", "line", "broken"), [
    ("verification/resimulation.py", "from ..ocp import steady", "verify never imports ocp"),
    ("verification/checks.py", "from .. import planning", "verify never imports ocp"),  # (through the planner)
    ("solution.py", "from .ocp import solve", "layers"),
    ("errors.py", "from . import lie", "layers"),
    ("lie.py", "import matplotlib", "only plot imports matplotlib"),
    ("planning/strategy.py", "from .. import plot", "plot is a leaf: only the command line imports it"),
    ("simulate/integration.py", "import dask", "only sweep imports dask"),
])
def test_a_breach_breaks_its_contract(tmp_path, module, line, broken):
    shutil.copytree(ROOT / "snakeplan", tmp_path / "snakeplan", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    with open(tmp_path / "snakeplan" / module, "a", encoding="utf-8") as f:
        f.write(f"\n{line}  # noqa: E402, F401\n")
    run = _lint(tmp_path)
    assert run.returncode == 1, run.stdout + run.stderr
    assert f"{broken} BROKEN" in run.stdout  # (a breach may break others too: solution -> ocp is also verify -> ocp)


def _ruff(root: Path, *paths) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise", *paths],
                          cwd=root, capture_output=True, text=True, timeout=300, check=False)


def test_ruff_passes_with_the_project_rules():
    """ruff's default rules everywhere, and pydocstyle (numpy convention) on the package
    (pyproject.toml, [tool.ruff])."""
    run = _ruff(ROOT, "snakeplan", "tests", "scripts")
    assert run.returncode == 0, run.stdout + run.stderr


@pytest.mark.parametrize(("source", "rule"), [
    ("def public(x):\n    return x\n", "D103"),  # a public function without a docstring
    ('def public(x):\n    """The value x, returned as it is\n    and on two lines."""\n    return x\n', "D205"),
    ("import os\n", "F401"),
])
def test_ruff_refuses_what_the_rules_name(tmp_path, source, rule):
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "snakeplan").mkdir()
    (tmp_path / "snakeplan" / "mod.py").write_text('"""A module."""\n\n' + source)
    run = _ruff(tmp_path, "snakeplan")
    assert run.returncode == 1 and rule in run.stdout, run.stdout + run.stderr
