"""The textured meshes of a generated house or office: its floors, ceilings, walls and
furniture as quads (4 own vertices each, for planar UVs) grouped by material, one mesh per
material, and the building's surfaces under those materials' names (``floor_<room>``,
``wall_<room>``, ``furniture_<role>``, drawn by :mod:`cmn_taichi.scene.textures`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import trimesh
from PIL import Image

from cmn_taichi.scene import textures
from cmn_taichi.scene.furniture import Box, Rect
from cmn_taichi.scene.layout import _Room, _Wall
from cmn_taichi.scene.textures import Surface

# (normal axis, sign): corners (choice of min/max per axis), anticlockwise seen from outside.
_BOX_FACES = {
    (0, 1): ((1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)),
    (0, -1): ((0, 1, 0), (0, 0, 0), (0, 0, 1), (0, 1, 1)),
    (1, 1): ((1, 1, 0), (0, 1, 0), (0, 1, 1), (1, 1, 1)),
    (1, -1): ((0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)),
    (2, 1): ((0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)),
    (2, -1): ((0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)),
}

FaceMaterial = Callable[[int, int, np.ndarray], str | None]
"""(normal axis, normal sign, face centre) -> material name, or None to leave the face out."""


@dataclass
class _MeshBuilder:
    """Collects quads per material and turns them into one textured mesh per material."""

    quads: dict[str, list[tuple[np.ndarray, int, int]]] = field(default_factory=dict)

    def add_face(self, material: str, box: Box, axis: int, sign: int) -> None:
        lo, hi = np.array(box[:3]), np.array(box[3:])
        pick = np.array(_BOX_FACES[(axis, sign)])
        corners = np.where(pick == 1, hi[None, :], lo[None, :])
        self.quads.setdefault(material, []).append((corners, axis, sign))

    def add_box(self, box: Box, material_of: FaceMaterial) -> None:
        lo, hi = np.array(box[:3]), np.array(box[3:])
        for axis, sign in _BOX_FACES:
            centre = (lo + hi) / 2
            centre[axis] = hi[axis] if sign > 0 else lo[axis]
            material = material_of(axis, sign, centre)
            if material is not None:
                self.add_face(material, box, axis, sign)

    def scene(self, surfaces: dict[str, Surface]) -> trimesh.Scene:
        scene = trimesh.Scene()
        for name in sorted(self.quads):
            scene.add_geometry(
                self._mesh(surfaces[name], self.quads[name]), geom_name=name, node_name=name
            )
        return scene

    @staticmethod
    def _mesh(surface: Surface, quads: list[tuple[np.ndarray, int, int]]) -> trimesh.Trimesh:
        corners = np.stack([q[0] for q in quads])
        axis = np.repeat([q[1] for q in quads], 4)
        sign = np.repeat([q[2] for q in quads], 4).astype(np.float64)
        vertices = corners.reshape(-1, 3)
        x, y, z = vertices.T
        # u runs to the right as seen from outside the face, v up (or along y on floors).
        u = np.where(axis == 0, sign * y, np.where(axis == 1, -sign * x, x))
        v = np.where(axis == 2, sign * y, z)
        uv = np.stack([u, v], axis=1) / surface.tile_size
        first = 4 * np.arange(len(quads))[:, None]
        faces = (first + np.array([[0, 1, 2], [0, 2, 3]]).reshape(1, 6)).reshape(-1, 3)
        material = trimesh.visual.material.PBRMaterial(
            name=surface.name,
            baseColorFactor=[*surface.color, 255],
            baseColorTexture=None if surface.texture is None else Image.fromarray(surface.texture),
            metallicFactor=0.0,
            roughnessFactor=0.9,
        )
        return trimesh.Trimesh(
            vertices=vertices,
            faces=faces,
            visual=trimesh.visual.TextureVisuals(uv=uv, material=material),
            process=False,
        )


def _in_rect(point: np.ndarray, rect: Rect) -> bool:
    return rect[0] < point[0] < rect[2] and rect[1] < point[1] < rect[3]


def _wall_face_material(rooms: list[_Room], wall: _Wall) -> FaceMaterial:
    """Faces towards a room get that room's wall surface; jambs, lintel undersides and wall
    ends the door trim; tops and outside faces the exterior surface; bottoms on the floor are
    left out."""

    def material_of(axis: int, sign: int, centre: np.ndarray) -> str | None:
        if axis == 2 and sign > 0:
            return "exterior"
        if axis == 2:
            return "door_trim" if centre[2] > 0.0 else None
        if axis != wall.axis:
            return "door_trim"
        probe = centre.copy()
        probe[axis] += 0.01 * sign
        for room in rooms:
            if _in_rect(probe, room.cell):
                return f"wall_{room.name}"
        return "exterior"

    return material_of


def _furniture_face_material(material: str, box: Box) -> FaceMaterial:
    """Every face of a part in its material, except a bottom resting on the floor."""
    on_floor = box[2] <= 0.0

    def material_of(axis: int, sign: int, centre: np.ndarray) -> str | None:
        return None if (on_floor and axis == 2 and sign < 0) else f"furniture_{material}"

    return material_of


def _surfaces(rng: np.random.Generator, rooms: list[_Room]) -> dict[str, Surface]:
    palette = textures.draw_palette(rng)
    surfaces = textures.structure_surfaces(rng, palette)
    for room in rooms:
        floor, wall = f"floor_{room.name}", f"wall_{room.name}"
        surfaces[floor] = textures.floor_surface(rng, floor, room.kind, palette)
        surfaces[wall] = textures.wall_surface(rng, wall, room.kind, palette)
    for role, surface in textures.furniture_surfaces(rng, palette).items():
        surfaces[f"furniture_{role}"] = surface
    return surfaces


def _surfaces_by_kind(rng: np.random.Generator, rooms: list[_Room]) -> dict[str, Surface]:
    """As :func:`_surfaces`, but every room of a kind has the same floor and walls, drawn once
    for the kind: an office building is fitted out at once (one carpet in every office, one
    paint in every corridor). A .glb stores each texture once, however many rooms show it."""
    palette = textures.draw_palette(rng)
    surfaces = textures.structure_surfaces(rng, palette)
    finishes: dict[str, tuple[Surface, Surface]] = {}
    for room in rooms:
        if room.kind not in finishes:
            floor = textures.floor_surface(rng, f"floor_{room.kind}", room.kind, palette)
            wall = textures.wall_surface(rng, f"wall_{room.kind}", room.kind, palette)
            finishes[room.kind] = floor, wall
        floor, wall = finishes[room.kind]
        surfaces[f"floor_{room.name}"] = replace(floor, name=f"floor_{room.name}")
        surfaces[f"wall_{room.name}"] = replace(wall, name=f"wall_{room.name}")
    for role, surface in textures.furniture_surfaces(rng, palette).items():
        surfaces[f"furniture_{role}"] = surface
    return surfaces
