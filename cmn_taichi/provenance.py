"""Where a result comes from: the package's version, the git commit of its checkout where it is
one, and the UTC time, as run.json and every command's ``--json`` output record them."""

from __future__ import annotations

import subprocess
from datetime import datetime, timezone
from functools import cache
from pathlib import Path

from cmn_taichi import __version__


@cache
def commit() -> str | None:
    """The commit of the git checkout the package runs from (with ``-dirty`` where tracked
    files differ from it); None for an installed wheel, or where git is missing or slow."""
    root = Path(__file__).resolve().parent.parent
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        status = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if head.returncode != 0:
        return None
    dirty = "-dirty" if status.returncode == 0 and status.stdout.strip() else ""
    return head.stdout.strip() + dirty


def made_by() -> dict:
    """``{"version", "commit", "date"}``: this package's version, its commit (None outside a
    git checkout) and the UTC time now, to the second (ISO 8601)."""
    now = datetime.now(timezone.utc).replace(microsecond=0)
    return {"version": __version__, "commit": commit(), "date": now.isoformat()}
