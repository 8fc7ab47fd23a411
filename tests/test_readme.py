"""Every command block of README.md runs exactly as printed and succeeds.

The blocks run in order in one folder (later ones read files that earlier ones wrote, as a
reader following the README would). The first block is the newcomer's two lines: the test
suite runs in an environment where ``pip install .`` has been done, so of its first line the
command after the install runs, and its second line (this very test suite, which CI runs) is
not run again.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def _blocks() -> list[tuple[str, str]]:
    return [(lang, body) for lang, body in FENCE.findall(README.read_text()) if lang in ("bash", "python")]


def test_the_readme_opens_with_install_and_test_commands():
    lang, first = _blocks()[0]
    lines = first.strip().splitlines()
    assert lang == "bash" and len(lines) == 2
    assert lines[0].startswith("pip install . && snakeplan ")
    assert lines[1] == 'pip install ".[test]" && python -m pytest -q'


def test_the_module_table_names_every_module():
    """Every public module of the package is named in README's module table (a package's
    row covers the modules inside it unless they have a row of their own)."""
    table = "\n".join(line for line in README.read_text().splitlines() if line.startswith("| `snakeplan."))
    named = set(re.findall(r"`(snakeplan(?:\.\w+)+)`", table))
    package = README.parent / "snakeplan"
    missing = []
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(package.parent).with_suffix("").parts
        if any(p.startswith("_") for p in parts) or "__pycache__" in parts:
            continue
        name = ".".join(parts)
        if not any(name == n or (name.startswith(n + ".") and n != "snakeplan") for n in named):
            missing.append(name)
    assert missing == [], f"README's module table does not name {missing}"


@pytest.mark.slow
def test_every_readme_command_block_runs_as_printed(tmp_path):
    blocks = _blocks()
    _, first = blocks[0]
    newcomer = first.strip().splitlines()[0].split("&&", 1)[1].strip()
    scripts = [("bash", newcomer)] + blocks[1:]
    # the commands of the environment running the tests (its `snakeplan` and `python`), first
    env = {**os.environ, "PATH": os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")}
    for i, (lang, body) in enumerate(scripts):
        if lang == "bash":
            cmd = ["bash", "-e", "-o", "pipefail", "-c", body]
        else:
            cmd = [sys.executable, "-c", body]
        proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"README block {i + 1} ({lang}) failed:\n{body}\n--- stderr:\n{proc.stderr[-3000:]}"
        assert "Traceback" not in proc.stderr
    # what the blocks say they write is there
    for name in ("vis-kinodynamic-x.json", "dyn.json", "motions.png", "dyn.gif", "gait.svg", "kd.png", "turn.json",
                 "around.json", "here.json"):
        assert (tmp_path / name).is_file(), name
