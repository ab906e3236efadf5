"""The linter: ``ruff check`` with the rules of ``[tool.ruff]`` in pyproject.toml (pyflakes and bugbear: unused and
undefined names, zip() without strict=, loop variables bound late, ...) finds nothing in ``debrisflow/``, ``hazard/``,
``tests/``, ``tools/`` and the notebooks."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: What is linted.
PATHS = ["debrisflow", "hazard", "tests", "notebooks", "tools"]


def _ruff() -> list[str] | None:
    exe = shutil.which("ruff") or (str(Path(sys.executable).with_name("ruff"))
                                   if Path(sys.executable).with_name("ruff").exists() else None)
    if exe:
        return [exe]
    try:
        import ruff  # noqa: F401  (the wheel ships the binary; python -m ruff runs it)
    except ImportError:
        return None
    return [sys.executable, "-m", "ruff"]


def test_ruff_finds_nothing():
    cmd = _ruff()
    if cmd is None:
        if os.environ.get("CI"):
            pytest.fail("ruff is not installed (pip install -e '.[test]'); CI must lint")
        pytest.skip("ruff is not installed (pip install -e '.[test]')")
    proc = subprocess.run([*cmd, "check", "--no-cache", "--output-format", "concise", *PATHS], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
