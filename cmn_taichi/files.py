"""Output files that appear whole or not at all: each is written to a temporary name in its own
folder and renamed when complete, so an interrupted or failed write (a full disk, a quota)
never leaves a truncated file where a finished one is expected; and the optional JSON records
(sidecars, manifests) and the images users give (photos, panoramas) read back in one way."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed to ``path`` when the block ends
    without an error, removed otherwise. The temporary name keeps ``path``'s suffix, so that
    writers that choose their format by it (PIL, OpenCV, matplotlib) still do."""
    path = Path(path)
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        yield partial
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def read_json(path: str | Path, what: str) -> dict | None:
    """The JSON object in ``path``, or None where there is no such file.

    Raises:
        CmnError: the file is there but cannot be read as JSON (``what`` names it).
    """
    from cmn_taichi.errors import CmnError

    path = Path(path)
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CmnError(f"cannot read {what} {path}: {exc}") from None


def write_atomically(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` whole or not at all."""
    with atomic_path(path) as partial:
        partial.write_bytes(data.encode() if isinstance(data, str) else data)


def read_rgb(path: str | Path):
    """The image file ``path`` as (H, W, 3) uint8 RGB.

    Raises:
        CmnError: no such file, or not an image Pillow can decode.
    """
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    from cmn_taichi.errors import CmnError

    path = Path(path)
    if not path.is_file():
        raise CmnError(f"image not found: {path}")
    try:  # Pillow, not OpenCV: its decoders report a broken file by raising, not on stderr
        with Image.open(path) as image:
            return np.asarray(image.convert("RGB"))
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise CmnError(f"cannot read image {path}: {exc}") from None
