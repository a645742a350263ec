"""Habitat .navmesh files written from the format (habitat-sim's PathFinder.cpp, Detour's
DetourNavMesh.h) for the tests: tiles of known polygons, with the sections a real file has."""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SET_MAGIC = ord("M") << 24 | ord("S") << 16 | ord("E") << 8 | ord("T")
TILE_MAGIC = ord("D") << 24 | ord("N") << 16 | ord("A") << 8 | ord("V")


@dataclass
class Poly:
    """A convex polygon's corners (Habitat frame, in order), its flags and type, and an
    optional detail vertex inside it (the polygon is then a fan around it)."""

    corners: list[tuple[float, float, float]]
    flags: int = 0x01
    off_mesh: bool = False
    centre: tuple[float, float, float] | None = None


@dataclass
class Tile:
    polys: list[Poly]
    climb: float = 0.2
    bounds: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    links: int = 4  # unused link slots, as Detour allocates them
    bv_nodes: int = 3  # a bounding-volume tree's worth of bytes (the reader skips it)
    off_mesh_cons: int = field(default=0)


def _align4(b: bytes) -> bytes:
    return b + b"\0" * (-len(b) % 4)


def tile_data(tile: Tile) -> bytes:
    verts: list[tuple[float, float, float]] = []
    index: dict[tuple[float, float, float], int] = {}
    polys, details, detail_verts, detail_tris = [], [], [], []
    ground = [p for p in tile.polys if not p.off_mesh]
    off_mesh = [p for p in tile.polys if p.off_mesh]
    for p in ground + off_mesh:
        ids = []
        for c in p.corners:
            key = tuple(float(v) for v in c)
            if key not in index:
                index[key] = len(verts)
                verts.append(key)
            ids.append(index[key])
        n = len(ids)
        area_and_type = (1 << 6) if p.off_mesh else 0
        polys.append(
            struct.pack(
                "<I6H6HHBB",
                0xFFFFFFFF,
                *(ids + [0] * (6 - n)),
                *([0] * 6),
                p.flags,
                n,
                area_and_type,
            )
        )
        if p.off_mesh:
            continue
        tri_base, vert_base = len(detail_tris), len(detail_verts)
        if p.centre is None:
            for i in range(1, n - 1):
                flags = (1 if i == 1 else 0) | (1 << 2) | ((1 if i + 1 == n - 1 else 0) << 4)
                detail_tris.append((0, i, i + 1, flags))
        else:
            detail_verts.append(tuple(float(v) for v in p.centre))
            for i in range(n):
                detail_tris.append((i, (i + 1) % n, n, 1))  # edge (i, i + 1) on the boundary
        details.append(
            struct.pack(
                "<IIBBH",
                vert_base,
                tri_base,
                len(detail_verts) - vert_base,
                len(detail_tris) - tri_base,
                0,
            )
        )
    corners = np.array([c for p in tile.polys for c in p.corners], np.float32)
    low, high = (
        tile.bounds if tile.bounds is not None else (corners.min(axis=0), corners.max(axis=0))
    )
    header = struct.pack(
        "<5iI9i3f3f3ff",
        TILE_MAGIC, 7, 0, 0, 0, 0,
        len(polys), len(verts), tile.links, len(details), len(detail_verts), len(detail_tris),
        tile.bv_nodes, len(off_mesh), len(ground),
        2.0, 0.1, tile.climb, *low, *high, 1.0,
    )  # fmt: skip
    sections = [
        header,
        np.array(verts, "<f4").tobytes(),
        b"".join(polys),
        b"\x07" * (12 * tile.links),
        b"".join(details),
        np.array(detail_verts, "<f4").reshape(-1, 3).tobytes(),
        bytes(np.array(detail_tris, np.uint8).reshape(-1, 4).tobytes()),
        b"\x05" * (16 * tile.bv_nodes),
        b"\x03" * (36 * len(off_mesh)),
    ]
    return b"".join(_align4(s) for s in sections)


def write_navmesh(
    path: Path, tiles: list[Tile], version: int = 1, settings: bytes | None = None
) -> Path:
    """Write ``tiles`` as habitat-sim saves a navmesh (set version 1, or 2 with settings)."""
    out = [struct.pack("<3i3f2f2i", SET_MAGIC, version, len(tiles), 0, 0, 0, 10.0, 10.0, 16, 1024)]
    if version == 2:
        out.append(settings if settings is not None else default_settings())
    for i, tile in enumerate(tiles):
        data = tile_data(tile)
        out.append(struct.pack("<Ii", 1 + i, len(data)))
        out.append(data)
    path.write_bytes(b"".join(out))
    return path


def default_settings() -> bytes:
    """habitat-sim's NavMeshSettings defaults, as a version-2 file stores them."""
    return struct.pack(
        "<13f4?",
        0.05,
        0.2,
        1.5,
        0.1,
        0.2,
        45.0,
        20,
        20,
        12.0,
        1.3,
        6.0,
        6.0,
        1.0,
        True,
        True,
        True,
        False,
    )


def square(x0: float, z0: float, x1: float, z1: float, y: float = 0.0, **kwargs) -> Poly:
    """The rectangle [x0, x1] x [z0, z1] at height y, corners counterclockwise seen from above."""
    return Poly([(x0, y, z0), (x0, y, z1), (x1, y, z1), (x1, y, z0)], **kwargs)
