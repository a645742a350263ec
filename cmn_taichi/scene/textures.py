"""Procedural textures and per-house palettes for the generated houses and offices.

Every texture is a small square RGB image (``uint8``, ``TEXTURE_SIZE`` a side) that tiles
seamlessly: noise is smoothed with wrap-around and every pattern's period divides the image
size, so a mesh can repeat it over the world (glTF's default REPEAT sampling). A
:class:`Surface` pairs a texture with the world size one repeat covers.

All randomness comes from the ``numpy.random.Generator`` the caller passes in, so the same seed
gives the same images, bit for bit.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter

TEXTURE_SIZE = 128
"""Side of every texture image [px]."""

RGB = tuple[int, int, int]
WHITE: RGB = (255, 255, 255)


@dataclass(frozen=True)
class Surface:
    """The look of one material.

    Attributes:
        name: material name in the scene (also its geometry's name).
        color: base colour factor, RGB in 0..255 (white for textured surfaces, so the texture
            shows its own colours).
        texture: (S, S, 3) uint8 RGB image repeated over the surface, or None.
        tile_size: world length one repeat of the texture covers [m].
    """

    name: str
    color: RGB
    texture: np.ndarray | None = None
    tile_size: float = 1.0


@dataclass(frozen=True)
class Palette:
    """The colours one house draws its materials from.

    Attributes:
        wall_tones: light colours for painted walls.
        accent_tones: stronger colours for wallpaper patterns and stripes.
        wood_tones: floor and furniture wood.
        tile_tones: floor and wall tiles.
        carpet_tones: carpets and rugs.
        fabric_tones: sofas, bedding, chairs.
        paint_tones: painted furniture (cabinets, wardrobes).
    """

    wall_tones: tuple[RGB, ...]
    accent_tones: tuple[RGB, ...]
    wood_tones: tuple[RGB, ...]
    tile_tones: tuple[RGB, ...]
    carpet_tones: tuple[RGB, ...]
    fabric_tones: tuple[RGB, ...]
    paint_tones: tuple[RGB, ...]


FURNITURE_SURFACE_COUNTS = {"wood": 2, "fabric": 3, "paint": 2, "book": 4, "rug": 2}
"""How many variants of each furniture material a house has (``wood_0``, ``wood_1``, ...)."""


def hsv(hue: float, saturation: float, value: float) -> RGB:
    """RGB in 0..255 from hue, saturation and value in [0, 1] (hue wraps)."""
    r, g, b = colorsys.hsv_to_rgb(hue % 1.0, float(np.clip(saturation, 0, 1)), np.clip(value, 0, 1))
    return (round(r * 255), round(g * 255), round(b * 255))


def tileable_noise(rng: np.random.Generator, size: int, sigma: tuple[float, float]) -> np.ndarray:
    """Smooth noise that wraps around, zero mean and unit standard deviation.

    Args:
        rng: random source.
        size: image side [px].
        sigma: smoothing (rows, columns) [px]; unequal values stretch the noise into streaks.

    Returns:
        (size, size) float64 array.
    """
    noise = gaussian_filter(rng.standard_normal((size, size)), sigma, mode="wrap")
    return (noise - noise.mean()) / max(noise.std(), 1e-12)


def _image(rgb: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


def _shade(color: RGB, brightness: np.ndarray) -> np.ndarray:
    """(S, S, 3) image of ``color`` multiplied by a per-pixel brightness map."""
    return np.asarray(color, dtype=np.float64)[None, None, :] * brightness[:, :, None]


def wood_planks(rng: np.random.Generator, color: RGB, size: int = TEXTURE_SIZE) -> np.ndarray:
    """Floor boards running along the image's columns (u), with staggered end joints.

    Each plank gets its own tint and its own grain (noise streaked along the plank); a dark
    line separates planks and marks each plank's end joint.
    """
    planks = int(rng.choice([4, 8]))
    width = size // planks
    grain = tileable_noise(rng, size, (0.6, 12.0))
    brightness = 1.0 + 0.07 * grain + 0.03 * rng.standard_normal((size, size))
    for plank in range(planks):
        band = slice(plank * width, (plank + 1) * width)
        brightness[band] *= rng.uniform(0.82, 1.12)
        brightness[plank * width] *= 0.6
        joint = int(rng.integers(size))
        brightness[band, joint] *= 0.65
    return _image(_shade(color, brightness))


def tiles(
    rng: np.random.Generator,
    color: RGB,
    grout: RGB,
    per_side: int,
    checker: RGB | None = None,
    size: int = TEXTURE_SIZE,
) -> np.ndarray:
    """Square tiles with grout lines, each tile slightly tinted; optionally a checkerboard.

    Args:
        rng: random source.
        color: tile colour.
        grout: grout colour.
        per_side: tiles along each side of the image (divides ``size``).
        checker: colour of every other tile, or None for one colour.
        size: image side [px].
    """
    pitch = size // per_side
    index = np.arange(size) // pitch
    tile_row, tile_col = np.meshgrid(index, index, indexing="ij")
    tint = rng.uniform(0.93, 1.05, size=(per_side, per_side))[tile_row, tile_col]
    brightness = tint + 0.025 * tileable_noise(rng, size, (1.5, 1.5))
    image = _shade(color, brightness)
    if checker is not None:
        odd = (tile_row + tile_col) % 2 == 1
        image[odd] = _shade(checker, brightness)[odd]
    offset = np.arange(size) % pitch
    grout_width = max(1, pitch // 16)
    line = (offset < grout_width)[:, None] | (offset < grout_width)[None, :]
    image[line] = grout
    return _image(image)


def carpet(rng: np.random.Generator, color: RGB, size: int = TEXTURE_SIZE) -> np.ndarray:
    """Fibre noise over soft blotches."""
    brightness = (
        1.0
        + 0.06 * tileable_noise(rng, size, (6.0, 6.0))
        + 0.05 * tileable_noise(rng, size, (0.7, 0.7))
    )
    return _image(_shade(color, brightness))


CARPET_TILE = 0.5
"""Side of a carpet tile [m] (the common 50 x 50 cm)."""


def carpet_tiles(
    rng: np.random.Generator, color: RGB, per_side: int, size: int = TEXTURE_SIZE
) -> np.ndarray:
    """Carpet tiles laid quarter-turned, as offices lay them: each tile's pile streaks run
    across its neighbours', so alternate tiles catch the light differently, with a faint seam.

    Args:
        rng: random source.
        color: carpet colour.
        per_side: tiles along each side of the image (divides ``size``).
        size: image side [px].
    """
    pitch = size // per_side
    index = np.arange(size) // pitch
    tile_row, tile_col = np.meshgrid(index, index, indexing="ij")
    turned = (tile_row + tile_col) % 2 == 1
    along, across = tileable_noise(rng, size, (0.7, 4.0)), tileable_noise(rng, size, (4.0, 0.7))
    brightness = 1.0 + 0.05 * np.where(turned, across, along)
    brightness += 0.04 * tileable_noise(rng, size, (0.6, 0.6))
    brightness *= np.where(turned, rng.uniform(0.92, 0.97), 1.0)
    seam = np.arange(size) % pitch == 0
    brightness[seam[:, None] | seam[None, :]] *= 0.85
    return _image(_shade(color, brightness))


def vinyl(rng: np.random.Generator, color: RGB, fleck: RGB, size: int = TEXTURE_SIZE) -> np.ndarray:
    """Sheet vinyl: a smooth ground with small flecks of a second colour."""
    image = _shade(color, 1.0 + 0.02 * tileable_noise(rng, size, (6.0, 6.0)))
    flecks = tileable_noise(rng, size, (0.8, 0.8)) > rng.uniform(1.6, 2.2)
    image[flecks] = fleck
    return _image(image)


def paint(rng: np.random.Generator, color: RGB, size: int = TEXTURE_SIZE) -> np.ndarray:
    """A plain painted surface with a faint roller texture."""
    brightness = 1.0 + 0.02 * tileable_noise(rng, size, (4.0, 4.0))
    return _image(_shade(color, brightness))


def stripes(
    rng: np.random.Generator, color: RGB, accent: RGB, size: int = TEXTURE_SIZE
) -> np.ndarray:
    """Vertical wallpaper stripes (along v) in two colours."""
    count = int(rng.choice([2, 4, 8]))
    fraction = rng.uniform(0.2, 0.5)
    phase = (np.arange(size) % (size // count)) / (size // count)
    stripe = np.broadcast_to(phase < fraction, (size, size))
    image = _shade(color, 1.0 + 0.015 * tileable_noise(rng, size, (3.0, 3.0)))
    image[stripe] = _shade(accent, np.ones((size, size)))[stripe]
    return _image(image)


def wallpaper(
    rng: np.random.Generator, color: RGB, accent: RGB, size: int = TEXTURE_SIZE
) -> np.ndarray:
    """A repeating motif (dots or diamonds) on a plain ground."""
    count = int(rng.choice([4, 8]))
    pitch = size // count
    offset = (np.arange(size) % pitch) / pitch - 0.5
    du, dv = np.meshgrid(offset, offset, indexing="ij")
    if rng.random() < 0.5:
        motif = du**2 + dv**2 < rng.uniform(0.04, 0.1)
    else:
        motif = np.abs(du) + np.abs(dv) < rng.uniform(0.2, 0.4)
    image = _shade(color, 1.0 + 0.015 * tileable_noise(rng, size, (3.0, 3.0)))
    image[motif] = accent
    return _image(image)


def stone(rng: np.random.Generator, color: RGB, size: int = TEXTURE_SIZE) -> np.ndarray:
    """Speckled stone, for counter tops."""
    brightness = (
        1.0
        + 0.05 * tileable_noise(rng, size, (8.0, 8.0))
        + 0.06 * tileable_noise(rng, size, (0.6, 0.6))
    )
    return _image(_shade(color, brightness))


def draw_palette(rng: np.random.Generator) -> Palette:
    """A house's colour scheme: a base hue for the walls, wood tones, tiles, fabrics."""
    wall_hue = rng.random()
    wall_saturation = rng.uniform(0.03, 0.25)
    accent_hue = wall_hue + rng.choice([0.0, 0.5, 0.33]) + rng.uniform(-0.05, 0.05)
    wood_hue = rng.uniform(0.04, 0.11)
    return Palette(
        wall_tones=tuple(
            hsv(
                wall_hue + rng.uniform(-0.08, 0.08),
                wall_saturation * rng.uniform(0.5, 1.5),
                rng.uniform(0.75, 0.97),
            )
            for _ in range(4)
        ),
        accent_tones=tuple(
            hsv(
                accent_hue + rng.uniform(-0.06, 0.06),
                rng.uniform(0.25, 0.6),
                rng.uniform(0.45, 0.85),
            )
            for _ in range(3)
        ),
        wood_tones=tuple(
            hsv(wood_hue + rng.uniform(-0.02, 0.02), rng.uniform(0.3, 0.65), rng.uniform(0.3, 0.85))
            for _ in range(3)
        ),
        tile_tones=tuple(
            hsv(rng.random(), rng.uniform(0.0, 0.35), rng.uniform(0.45, 0.95)) for _ in range(3)
        ),
        carpet_tones=tuple(
            hsv(rng.random(), rng.uniform(0.1, 0.55), rng.uniform(0.35, 0.8)) for _ in range(3)
        ),
        fabric_tones=tuple(
            hsv(rng.random(), rng.uniform(0.15, 0.7), rng.uniform(0.25, 0.85)) for _ in range(3)
        ),
        paint_tones=tuple(
            hsv(rng.random(), rng.uniform(0.0, 0.4), rng.uniform(0.35, 0.95)) for _ in range(2)
        ),
    )


def _pick(rng: np.random.Generator, tones: tuple[RGB, ...]) -> RGB:
    return tones[int(rng.integers(len(tones)))]


_FLOOR_STYLES = {
    # room kind: probabilities of (planks, tiles, carpet, carpet tiles, vinyl)
    "living_room": (0.6, 0.25, 0.15, 0.0, 0.0),
    "bedroom": (0.45, 0.1, 0.45, 0.0, 0.0),
    "kitchen": (0.25, 0.75, 0.0, 0.0, 0.0),
    "bathroom": (0.0, 1.0, 0.0, 0.0, 0.0),
    "corridor": (0.6, 0.3, 0.1, 0.0, 0.0),
    "cellular_office": (0.0, 0.0, 0.2, 0.8, 0.0),
    "open_plan": (0.0, 0.0, 0.0, 0.9, 0.1),
    "meeting_room": (0.3, 0.0, 0.2, 0.5, 0.0),
    "toilets": (0.0, 1.0, 0.0, 0.0, 0.0),
    "stair_core": (0.0, 0.5, 0.0, 0.0, 0.5),
    "office_corridor": (0.0, 0.2, 0.0, 0.3, 0.5),
}

_WALL_STYLES = {
    # room kind: probabilities of (paint, stripes, wallpaper, tiles)
    "living_room": (0.5, 0.25, 0.25, 0.0),
    "bedroom": (0.45, 0.25, 0.3, 0.0),
    "kitchen": (0.45, 0.05, 0.05, 0.45),
    "bathroom": (0.2, 0.0, 0.0, 0.8),
    "corridor": (0.6, 0.25, 0.15, 0.0),
    "cellular_office": (0.85, 0.15, 0.0, 0.0),
    "open_plan": (0.85, 0.15, 0.0, 0.0),
    "meeting_room": (0.6, 0.2, 0.2, 0.0),
    "toilets": (0.2, 0.0, 0.0, 0.8),
    "stair_core": (1.0, 0.0, 0.0, 0.0),
    "office_corridor": (1.0, 0.0, 0.0, 0.0),
}
_WET_ROOMS = ("bathroom", "toilets")  # small floor tiles


def floor_surface(rng: np.random.Generator, name: str, kind: str, palette: Palette) -> Surface:
    """A floor material suited to a room of ``kind`` (wood, tiles, carpet, carpet tiles or
    vinyl)."""
    style = int(rng.choice(5, p=_FLOOR_STYLES[kind]))
    if style == 0:
        texture = wood_planks(rng, _pick(rng, palette.wood_tones))
        if rng.random() < 0.5:
            texture = np.ascontiguousarray(texture.transpose(1, 0, 2))
        return Surface(name, WHITE, texture, float(rng.uniform(0.8, 1.5)))
    if style == 1:
        per_side = int(rng.choice([2, 4])) if kind not in _WET_ROOMS else int(rng.choice([4, 8]))
        color = _pick(rng, palette.tile_tones)
        checker = _pick(rng, palette.tile_tones) if rng.random() < 0.3 else None
        grout = hsv(0.0, 0.0, rng.uniform(0.3, 0.9))
        texture = tiles(rng, color, grout, per_side, checker)
        return Surface(name, WHITE, texture, float(per_side * rng.uniform(0.2, 0.4)))
    if style == 2:
        texture = carpet(rng, _pick(rng, palette.carpet_tones))
        return Surface(name, WHITE, texture, float(rng.uniform(0.5, 1.0)))
    if style == 3:
        per_side = int(rng.choice([2, 4]))
        texture = carpet_tiles(rng, _pick(rng, palette.carpet_tones), per_side)
        return Surface(name, WHITE, texture, per_side * CARPET_TILE)
    fleck = hsv(0.0, 0.0, rng.uniform(0.2, 0.9))
    texture = vinyl(rng, _pick(rng, palette.tile_tones), fleck)
    return Surface(name, WHITE, texture, float(rng.uniform(1.0, 2.0)))


def wall_surface(rng: np.random.Generator, name: str, kind: str, palette: Palette) -> Surface:
    """A wall material suited to a room of ``kind`` (paint, stripes, wallpaper or tiles)."""
    style = int(rng.choice(4, p=_WALL_STYLES[kind]))
    ground = _pick(rng, palette.wall_tones)
    if style == 0:
        return Surface(name, WHITE, paint(rng, ground), float(rng.uniform(1.0, 1.5)))
    if style == 1:
        texture = stripes(rng, ground, _pick(rng, palette.accent_tones))
        return Surface(name, WHITE, texture, float(rng.uniform(0.6, 1.5)))
    if style == 2:
        texture = wallpaper(rng, ground, _pick(rng, palette.accent_tones))
        return Surface(name, WHITE, texture, float(rng.uniform(0.5, 1.0)))
    per_side = int(rng.choice([4, 8]))
    color = _pick(rng, palette.tile_tones + (ground,))
    texture = tiles(rng, color, hsv(0.0, 0.0, rng.uniform(0.6, 0.95)), per_side)
    return Surface(name, WHITE, texture, float(per_side * rng.uniform(0.1, 0.2)))


def structure_surfaces(rng: np.random.Generator, palette: Palette) -> dict[str, Surface]:
    """The house-wide materials: ceiling, door frames (jambs and lintel undersides), outside."""
    ceiling = paint(rng, hsv(0.0, 0.0, rng.uniform(0.85, 0.97)))
    return {
        "ceiling": Surface("ceiling", WHITE, ceiling, 1.0),
        "door_trim": Surface("door_trim", _pick(rng, palette.paint_tones + palette.wood_tones)),
        "exterior": Surface("exterior", hsv(rng.random(), 0.1, 0.6)),
    }


def furniture_surfaces(rng: np.random.Generator, palette: Palette) -> dict[str, Surface]:
    """Furniture materials keyed by role (``wood_0``, ``fabric_2``, ``white``, ...).

    Wood, stone and rugs are textured; the rest are plain base colours. Geometry names get a
    ``furniture_`` prefix.
    """

    def plain(role: str, color: RGB) -> Surface:
        return Surface(f"furniture_{role}", color)

    def textured(role: str, texture: np.ndarray, tile_size: float) -> Surface:
        return Surface(f"furniture_{role}", WHITE, texture, tile_size)

    counts = FURNITURE_SURFACE_COUNTS
    surfaces: list[tuple[str, Surface]] = []
    for i in range(counts["wood"]):
        texture = wood_planks(rng, palette.wood_tones[(i + 1) % len(palette.wood_tones)], 64)
        surfaces.append((f"wood_{i}", textured(f"wood_{i}", texture, 0.6)))
    for i in range(counts["fabric"]):
        surfaces.append((f"fabric_{i}", plain(f"fabric_{i}", palette.fabric_tones[i])))
    for i in range(counts["paint"]):
        surfaces.append((f"paint_{i}", plain(f"paint_{i}", palette.paint_tones[i])))
    for i in range(counts["book"]):
        color = hsv(rng.random(), rng.uniform(0.3, 0.8), rng.uniform(0.3, 0.8))
        surfaces.append((f"book_{i}", plain(f"book_{i}", color)))
    for i in range(counts["rug"]):
        texture = carpet(rng, palette.carpet_tones[(i + 1) % len(palette.carpet_tones)], 64)
        surfaces.append((f"rug_{i}", textured(f"rug_{i}", texture, 0.5)))
    stone_color = hsv(rng.random(), rng.uniform(0.0, 0.15), rng.uniform(0.25, 0.9))
    surfaces += [
        ("stone", textured("stone", stone(rng, stone_color, 64), 0.6)),
        ("white", plain("white", hsv(0.0, 0.0, rng.uniform(0.9, 0.98)))),
        ("metal", plain("metal", hsv(0.6, 0.03, rng.uniform(0.55, 0.75)))),
        ("dark", plain("dark", hsv(0.0, 0.0, rng.uniform(0.08, 0.18)))),
        ("bedding", plain("bedding", hsv(rng.random(), rng.uniform(0.0, 0.15), 0.92))),
        ("mirror", plain("mirror", hsv(0.55, 0.1, 0.8))),
        ("leaves", plain("leaves", hsv(rng.uniform(0.22, 0.4), rng.uniform(0.4, 0.8), 0.45))),
        ("pot", plain("pot", hsv(rng.uniform(0.0, 0.1), rng.uniform(0.3, 0.7), 0.55))),
    ]
    return dict(surfaces)
