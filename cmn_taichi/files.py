"""Output files that appear whole or not at all: each is written to a temporary name in its own
folder (made where missing) and renamed when complete, so an interrupted or failed write (a full
disk, a quota) never leaves a truncated file where a finished one is expected; and the JSON
records (sidecars, manifests, run settings) and the images users give (photos, panoramas) read
back in one way, each checked for its shape before it is used."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

NAME_MAX = 255  # bytes in one file name (Linux, macOS)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to (:func:`partial_path`); renamed to ``path``
    when the block ends without an error, removed otherwise. The folder is made where
    missing."""
    path = Path(path)
    partial = partial_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        yield partial
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def partial_path(path: Path) -> Path:
    """The temporary name beside ``path`` that :func:`atomic_path` writes to: hidden, keeping
    ``path``'s suffix in lower case, so that writers that choose their format by it (PIL,
    OpenCV, matplotlib, NumPy, which adds ``.npy`` to any other name) still do, and a short hash
    of the name where the name itself is near the file system's limit."""
    suffix = path.suffix.lower()
    name = f".{path.stem}.partial{suffix}"
    if len(name.encode()) > NAME_MAX:
        name = f".{hashlib.sha256(path.name.encode()).hexdigest()[:16]}.partial{suffix}"
    return path.with_name(name)


def read_json(path: str | Path, what: str, shape: dict[str, type | tuple] | None = None):
    """The JSON object in ``path``, or None where there is no such file.

    Args:
        shape: keys the object must hold, each with the type(s) of its value (``float`` takes
            whole numbers too); the object must be a JSON object even without it.

    Raises:
        CmnError: the file is there but is not JSON, not an object, or not of ``shape``
            (``what`` names it).
    """
    from cmn_taichi.errors import CmnError

    path = Path(path)
    if not path.is_file():
        return None
    try:
        value = json.loads(path.read_bytes())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CmnError(f"cannot read {what} {path}: {exc}") from None
    wrong = shape_error(value, shape or {})
    if wrong:
        raise CmnError(f"{what} {path} is damaged: {wrong}")
    return value


def shape_error(value: Any, shape: dict[str, type | tuple]) -> str | None:
    """What keeps ``value`` from being a JSON object with ``shape``'s keys and value types, or
    None where nothing does (a bool is not taken for a number, nor a number for a bool)."""
    if not isinstance(value, dict):
        return f"a JSON object was expected, not {type(value).__name__}"
    for key, kinds in shape.items():
        kinds = kinds if isinstance(kinds, tuple) else (kinds,)
        if float in kinds:
            kinds = (*kinds, int)
        if key not in value:
            return f"it has no {key!r}"
        item = value[key]
        if not isinstance(item, kinds) or (isinstance(item, bool) and bool not in kinds):
            names = " or ".join(k.__name__ for k in kinds if k is not int or float not in kinds)
            return f"its {key!r} is {type(item).__name__}, not {names}"
    return None


def spec_fields(data: Any, spec: type, name: str) -> dict:
    """``data``, the JSON of a ``name`` (the dataclass ``spec``, as its ``to_json`` writes it),
    as a dict to build one from.

    Raises:
        CmnError: ``data`` is not a JSON object, or names a field ``spec`` lacks.
    """
    from dataclasses import fields

    from cmn_taichi.errors import CmnError

    if not isinstance(data, dict):
        article = "an" if name[0] in "aeiou" else "a"
        raise CmnError(f"{article} {name} is a JSON object")
    unknown = sorted(set(data) - {f.name for f in fields(spec)})
    if unknown:
        raise CmnError(f"unknown {name} field {unknown[0]!r}")
    return dict(data)


def canonical(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples as lists, keys as strings), the one form in
    which what a run was is compared with what a file says it was."""
    return json.loads(json.dumps(value))


def write_atomically(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` whole or not at all; a symbolic link at
    ``path`` is replaced, never written through."""
    with atomic_path(path) as partial:
        partial.write_bytes(data.encode() if isinstance(data, str) else data)


MAX_IMAGE_PIXELS = 64_000_000
"""Most pixels of an image read (a 64-megapixel photo, 192 MB as RGB): a larger one is refused
from its header, before it is decoded."""


def read_rgb(path: str | Path):
    """The image file ``path`` as (H, W, 3) uint8 RGB.

    Raises:
        CmnError: no such file, not an image Pillow can decode, or one of more than
            :data:`MAX_IMAGE_PIXELS`.
    """
    import numpy as np

    from cmn_taichi.errors import CmnError

    path = Path(path)
    if not path.is_file():
        raise CmnError(f"image not found: {path}")
    # Pillow, not OpenCV: its decoders report a broken file by raising, not on stderr
    with open_image(path, "image", MAX_IMAGE_PIXELS, "pixels this reads") as image:
        try:
            return np.asarray(image.convert("RGB"))
        except (OSError, ValueError) as exc:  # a file cut short is found as it is decoded
            raise CmnError(f"cannot read image {path}: {exc}") from None


def open_image(path: Path, what: str, max_pixels: int, unit: str):
    """``path`` opened with Pillow, its header read and its pixels not yet decoded, so that an
    image too large to hold is refused before it is: ours the bound, not Pillow's bomb warning.

    Args:
        what: what the messages call it; ``unit``: what ``max_pixels`` counts, as they say it
            ("more than the 64,000,000 pixels this reads").

    Raises:
        CmnError: not an image Pillow reads, or one of more than ``max_pixels`` pixels.
    """
    import re
    import warnings

    from PIL import Image, UnidentifiedImageError

    from cmn_taichi.errors import CmnError

    too_large = f"more than the {max_pixels:,} {unit}"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # bounded below
            image = Image.open(path)
    except Image.DecompressionBombError as exc:  # twice Pillow's own bound, and above ours
        pixels = re.search(r"\((\d+) pixels\)", str(exc))
        size = f" ({int(pixels[1]):,} pixels)" if pixels else ""
        raise CmnError(f"{what} {path} has {too_large}{size}") from None
    except (OSError, UnidentifiedImageError, ValueError) as exc:
        raise CmnError(f"cannot read {what} {path}: {exc}") from None
    width, height = image.size
    if width * height > max_pixels:
        image.close()
        raise CmnError(f"{what} {path} is {width:,} x {height:,} pixels, {too_large}")
    return image
