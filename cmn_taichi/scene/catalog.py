"""Where houses are found: a path, or a house name looked up in the bundled ``meshes/`` folder
(and in any folders the caller adds, e.g. the output of ``houses generate``)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from cmn_taichi.errors import CmnError

BUNDLED_DIR = Path(__file__).resolve().parents[2] / "meshes"
DEFAULT_HOUSE = "test_00"


def resolve_house(ref: str | Path | None, search_dirs: Sequence[Path] = ()) -> Path:
    """The mesh file that ``ref`` names.

    Args:
        ref: an existing file path, a house name (``test_00``), or None for the default house.
        search_dirs: folders searched for ``<name>.glb`` before the bundled ``meshes/``.

    Raises:
        CmnError: nothing of that name exists.
    """
    ref = DEFAULT_HOUSE if ref is None else ref
    path = Path(ref)
    if path.suffix and path.is_file():
        return path
    if path.suffix:
        raise CmnError(f"mesh file not found: {path}")
    for folder in (*map(Path, search_dirs), BUNDLED_DIR):
        candidate = folder / f"{ref}.glb"
        if candidate.is_file():
            return candidate
    known = ", ".join(bundled_houses()) or "none"
    raise CmnError(f"no house named {ref!r} (bundled houses: {known})")


def bundled_houses() -> list[str]:
    """Names of the houses shipped in ``meshes/``."""
    return sorted(p.stem for p in BUNDLED_DIR.glob("*.glb"))


def house_info(mesh_path: Path) -> dict | None:
    """The JSON sidecar written beside a generated house, or None for other meshes."""
    sidecar = Path(mesh_path).with_suffix(".json")
    if not sidecar.is_file():
        return None
    try:
        return json.loads(sidecar.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise CmnError(f"cannot read house sidecar {sidecar}: {exc}") from None
