"""Where houses are found: a path, or a house name looked up among the bundled houses (and in any
folders the caller adds, e.g. the output of ``houses generate``).

The bundled houses are the package data of ``cmn_taichi.meshes``, which setup.cfg maps onto the
repository's top-level ``meshes/`` folder: an editable install finds them there, a wheel installs
them beside the package."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from cmn_taichi.errors import CmnError


def _bundled_dir() -> Path:
    """The folder of the bundled houses: that of the package ``cmn_taichi.meshes``, or, where
    cmn_taichi is imported from a source tree that was never installed (``PYTHONPATH=.``), the
    top-level ``meshes/`` beside it."""
    try:
        import cmn_taichi.meshes as meshes
    except ImportError:
        return Path(__file__).resolve().parents[2] / "meshes"
    return Path(meshes.__file__).resolve().parent


BUNDLED_DIR = _bundled_dir()
DEFAULT_HOUSE = "test_00"


def resolve_house(ref: str | Path | None, search_dirs: Sequence[Path] = ()) -> Path:
    """The mesh file that ``ref`` names.

    Args:
        ref: an existing file path, a house name (``test_00``), or None for the default house.
        search_dirs: folders searched for ``<name>.glb`` before the bundled houses.

    Raises:
        CmnError: nothing of that name exists.
    """
    ref = DEFAULT_HOUSE if ref is None else ref
    path = Path(ref)
    if path.is_dir():
        raise CmnError(f"{path} is a folder, not a mesh file")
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
    """Names of the bundled houses (shipped in ``cmn_taichi.meshes``)."""
    return sorted(p.stem for p in BUNDLED_DIR.glob("*.glb"))


def house_info(mesh_path: Path) -> dict | None:
    """The JSON sidecar written beside a generated house, or None for other meshes."""
    from cmn_taichi.files import read_json

    return read_json(Path(mesh_path).with_suffix(".json"), "house sidecar")
