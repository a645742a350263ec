"""mypy runs as part of the test suite, as ruff does (tests/test_lint.py): the package's
annotations are checked by the README's one test command. The settings are pyproject.toml's
``[tool.mypy]``."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_mypy():
    result = subprocess.run(
        [sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stdout + result.stderr
