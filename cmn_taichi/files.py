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
    except OSError as exc:  # a full disk, a quota, a file too large: say which file
        if exc.errno is not None and exc.filename in (None, str(partial)):
            exc.filename = str(path)
        raise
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


def sweep_partials(paths) -> list[Path]:
    """Remove what a run killed mid-write (SIGKILL runs no clean-up) left of ``paths``: their
    temporary names (:func:`partial_path`), no other file; the ones removed."""
    swept = []
    for path in paths:
        partial = partial_path(Path(path))
        if partial.is_file() and not partial.is_symlink():
            partial.unlink()
            swept.append(partial)
    return swept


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


def dumps(value: Any, **options) -> str:
    """``value`` as strict JSON (``json.dumps`` with ``options``): a NaN or an infinity, which
    strict readers refuse, is never written.

    Raises:
        CmnError: a value that is not finite, or not JSON.
    """
    from cmn_taichi.errors import CmnError

    try:
        return json.dumps(value, allow_nan=False, **options)
    except ValueError as exc:  # NaN or infinity: a bug upstream, told rather than written
        raise CmnError(f"refusing to write JSON that strict readers reject: {exc}") from None


def canonical(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples as lists, keys as strings), the one form in
    which what a run was is compared with what a file says it was."""
    return json.loads(json.dumps(value))


def write_atomically(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` whole or not at all; a symbolic link at
    ``path`` is replaced, never written through."""
    with atomic_path(path) as partial:
        partial.write_bytes(data.encode() if isinstance(data, str) else data)


MAX_TEXT_BYTES = 1_000_000
"""Most bytes of a small text file read whole (a ROS map's yaml, a sidecar): a larger one is
refused before it is read."""


def check_regular_file(path: str | Path, what: str) -> None:
    """Refuse ``path`` unless it is a regular file (or a link to one), before it is opened:
    opening a FIFO blocks until something writes to it, and a device never ends.

    Raises:
        CmnError: no such file, or not a regular one (``what`` names it).
    """
    import stat

    from cmn_taichi.errors import CmnError

    try:
        mode = os.stat(path).st_mode
    except OSError:
        raise CmnError(f"{what} not found: {path}") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a pipe or a device?)"
        raise CmnError(f"{what} {path} is {kind}")


def read_bounded(path: str | Path, what: str, limit: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Raises:
        CmnError: not a regular file, unreadable, or larger than ``limit``.
    """
    from cmn_taichi.errors import CmnError

    check_regular_file(path, what)
    try:
        with open(path, "rb") as file:
            data = file.read(limit + 1)
    except OSError as exc:
        raise CmnError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise CmnError(f"{what} {path} is larger than the {limit:,} bytes such a file holds")
    return data


def read_yaml(path: str | Path, what: str) -> Any:
    """The YAML document in ``path``: bounded (:func:`read_bounded`), safe (no Python tags),
    and without aliases, which no map file needs and which can expand a small file into
    gigabytes ("billion laughs").

    Raises:
        CmnError: not a regular file, too large, not YAML, or holding an alias.
    """
    import yaml

    from cmn_taichi.errors import CmnError

    class _NoAliases(yaml.SafeLoader):
        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                raise yaml.YAMLError("it holds an alias (*name), which map files never need")
            return super().compose_node(parent, index)

    data = read_bounded(path, what)
    try:
        return yaml.load(data, Loader=_NoAliases)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as exc:
        first = (str(exc).strip().splitlines() or [""])[0]
        raise CmnError(f"cannot read {what} {path}: {first}") from None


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
    from PIL import ImageOps

    from cmn_taichi.errors import CmnError

    path = Path(path)
    if not path.is_file():
        raise CmnError(f"image not found: {path}")
    # Pillow, not OpenCV: its decoders report a broken file by raising, not on stderr
    with open_image(path, "image", MAX_IMAGE_PIXELS, "pixels this reads") as image:
        try:
            # upright as the camera held it: a phone turned sideways says so in its EXIF tag
            upright = ImageOps.exif_transpose(image)
            if upright.mode.startswith("I"):  # 16 or 32 bits a pixel: "RGB" would clip at 255
                values = np.asarray(upright, dtype=np.float64)
                top = max(65535.0, float(values.max()))  # 16 bits, unless the values say more
                grey = np.round(values / top * 255.0).clip(0, 255).astype(np.uint8)
                return np.repeat(grey[..., None], 3, axis=2)
            return np.asarray(upright.convert("RGB"))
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
    check_regular_file(path, what)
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
