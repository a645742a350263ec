"""One loader for house meshes: .glb/.gltf/.obj/.ply into a flat, z-up :class:`TriangleMesh`.

Scene graphs are flattened with their transforms; colour is kept as vertex colours, textures
sampled at UVs, or material base colours. Real scans come in either up axis whatever their format
(glTF's specification says y up, yet Habitat takes gravity along -z for the .glb scenes of
Gibson and Matterport3D), so with ``up="auto"`` the loader decides by the geometry: floors and
ceilings are the large flat surfaces of a house, and a storey is 2-4 m high (a house of several
is a stack of them, floor above ceiling). It reports what it
took, and why, in ``TriangleMesh.up_axis`` and ``up_reason``. Lengths are in metres (``units``
scales files in millimetres or centimetres); a house of implausible size is refused with the
likely cause, and one placed far from the origin (surveyed coordinates) is recentred before its
coordinates become float32, its offset kept in ``TriangleMesh.offset``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from cmn_taichi.errors import CmnError
from cmn_taichi.scene.mesh import Material, TriangleMesh

SUPPORTED_SUFFIXES = (".glb", ".gltf", ".obj", ".ply")
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
"""Length units a mesh file may be in, and their size in metres."""

STOREY = (1.8, 4.0)
"""The height of one storey, floor to ceiling or wall top [m]: the up axis's plausible extent."""
MAX_FOOTPRINT = 500.0
"""A house's largest plausible side [m]; more, and the file is likely not in metres."""
RECENTRE_BEYOND = 1000.0
"""Coordinates farther than this from the origin [m] are recentred before becoming float32
(which resolves 6 cm at 1,000 km)."""
_FLAT = 0.95  # |normal . axis| above which a triangle faces along an axis

# Rotations that take a file's up axis to +z (right-handed, det = +1).
_TO_Z_UP = {
    "x": np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], dtype=np.float64),
    "y": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64),
    "z": np.eye(3),
}


def load_mesh(path: str | Path, up: str = "auto", units: str = "m") -> TriangleMesh:
    """Read a mesh file into a z-up :class:`TriangleMesh` in metres.

    Args:
        path: a .glb, .gltf, .obj or .ply file.
        up: the file's up axis: "x", "y", "z", or "auto" (decided by the geometry, see
            :func:`choose_up_axis`).
        units: the file's length unit, a key of :data:`UNITS`.

    Raises:
        CmnError: the file is missing, unsupported, unreadable, holds no triangles, or is of a
            size no house is.
    """
    import trimesh

    path = Path(path)
    if path.is_dir():
        raise CmnError(f"{path} is a folder, not a mesh file")
    if not path.is_file():
        raise CmnError(f"mesh file not found: {path}")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise CmnError(
            f"unsupported mesh format {path.suffix!r} ({path.name}); "
            f"use one of {', '.join(SUPPORTED_SUFFIXES)}"
        )
    if up not in ("auto", "x", "y", "z"):
        raise CmnError(f"unknown up axis {up!r}; use x, y, z or auto")
    if units not in UNITS:
        raise CmnError(f"unknown units {units!r}; use {', '.join(UNITS)}")
    if path.stat().st_size == 0:
        raise CmnError(f"cannot read mesh {path}: the file is empty")
    if path.suffix.lower() == ".gltf":
        _check_gltf_buffers(path)
    logging.getLogger("trimesh").setLevel(logging.ERROR)
    try:
        scene = trimesh.load(path, force="scene")
    except Exception as exc:  # trimesh raises many kinds of errors on corrupt files
        raise CmnError(
            f"cannot read mesh {path}: not a valid {path.suffix[1:].upper()} file "
            f"({_one_line(exc)})"
        ) from None
    return mesh_from_scene(scene, up=up, source=str(path), units=units)


def mesh_from_scene(scene, up: str = "auto", source: str = "", units: str = "m") -> TriangleMesh:
    """Flatten a ``trimesh.Scene`` (its graph transforms applied) into a z-up TriangleMesh in
    metres, recentred where it lies far from the origin."""
    parts = []
    for node in scene.graph.nodes_geometry:
        transform, geometry_name = scene.graph[node]
        geometry = scene.geometry.get(geometry_name)
        if geometry is None or not hasattr(geometry, "faces") or len(geometry.faces) == 0:
            continue
        parts.append(_part_from_trimesh(geometry, np.asarray(transform, dtype=np.float64)))
    if not parts:
        raise CmnError(f"mesh {source or '<scene>'} holds no triangles")

    materials: list[Material] = []
    material_index: dict[int, int] = {}
    vertices, faces, colors, uvs, face_materials = [], [], [], [], []
    first_vertex = 0
    for part in parts:
        key = id(part["material_key"])
        if key not in material_index:
            material_index[key] = len(materials)
            materials.append(part["material"])
        vertices.append(part["vertices"])
        faces.append(part["faces"] + first_vertex)
        colors.append(part["colors"])
        uvs.append(part["uv"])
        face_materials.append(np.full(len(part["faces"]), material_index[key], dtype=np.int32))
        first_vertex += len(part["vertices"])

    name = source or "<scene>"
    xyz = np.concatenate(vertices) * UNITS[units]
    all_faces = np.concatenate(faces).astype(np.int64)
    if not np.all(np.isfinite(xyz)):
        raise CmnError(f"mesh {name} has non-finite vertex coordinates")
    if up == "auto":
        up_axis, up_reason = choose_up_axis(xyz[all_faces])
    else:
        up_axis, up_reason = up, "given"
    xyz = xyz @ _TO_Z_UP[up_axis].T
    _check_size(xyz, name, units)
    offset = np.zeros(3)
    if np.abs(xyz).max() > RECENTRE_BEYOND:
        low, high = xyz.min(axis=0), xyz.max(axis=0)
        offset = np.array([(low[0] + high[0]) / 2, (low[1] + high[1]) / 2, low[2]])
        xyz = xyz - offset
    return TriangleMesh(
        vertices=xyz.astype(np.float32),
        faces=all_faces.astype(np.int32),
        vertex_colors=np.concatenate(colors).astype(np.float32),
        uv=np.concatenate(uvs).astype(np.float32),
        face_materials=np.concatenate(face_materials),
        materials=materials,
        source=source,
        up_axis=up_axis,
        up_reason=up_reason,
        offset=offset,
    )


def choose_up_axis(triangles: np.ndarray) -> tuple[str, str]:
    """The up axis of a house from its (F, 3, 3) triangles, and why.

    A storey is 2-4 m high (:data:`STOREY`) while a house, or even a room, is wider: up is the
    axis that spans a storey, the least extent where several do. Floors and ceilings are large
    and flat, so the axis must carry a fair share of the flat triangle area (a third of the most
    along any axis). A house of several storeys spans none: up is then the axis whose flat
    surfaces divide its extent into storeys (:func:`storeys_along`), the least extent where
    several do. Where no axis qualifies (an odd scan), up is the axis along which the most flat
    area faces. (Flat area alone is not enough: the walls of a house, both faces of each, often
    hold more area than its floor and ceiling; and so a house stacked on another was once read
    on its side.)
    """
    edges = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    double_area = np.linalg.norm(edges, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        normals = np.abs(edges / double_area[:, None])
    flat = np.array([double_area[normals[:, a] > _FLAT].sum() / 2 for a in range(3)])
    share = 100 * flat / max(flat.sum(), 1e-12)
    corners = triangles.reshape(-1, 3)
    low, high = corners.min(axis=0), corners.max(axis=0)
    extent = high - low
    fair = [a for a in range(3) if flat[a] >= flat.max() / 3]
    storey = [a for a in fair if STOREY[0] <= extent[a] <= STOREY[1]]
    if storey:
        a = min(storey, key=lambda k: extent[k])
        which = "the only extent" if len(storey) == 1 else "the least extent"
        return "xyz"[a], (
            f"auto: {which} a storey high ({extent[a]:.2f} m), {share[a]:.0f}% of the flat "
            "triangle area facing along it"
        )
    storeys = {}
    for a in fair:
        facing = normals[:, a] > _FLAT
        coordinate = triangles[facing][:, :, a].mean(axis=1)
        storeys[a] = storeys_along(coordinate, double_area[facing] / 2, low[a], high[a])
    stacked = [a for a in fair if storeys[a] >= 2]
    if stacked:
        a = min(stacked, key=lambda k: extent[k])
        which = "the only extent" if len(stacked) == 1 else "the least extent"
        return "xyz"[a], (
            f"auto: {which} that is a stack of storeys ({storeys[a]} in {extent[a]:.2f} m), "
            f"{share[a]:.0f}% of the flat triangle area facing along it"
        )
    a = int(np.argmax(flat))
    return "xyz"[a], (
        f"auto: no extent a storey high; {share[a]:.0f}% of the flat triangle area faces along it"
    )


def storeys_along(
    coordinate: np.ndarray, area: np.ndarray, low: float, high: float, bin_size: float = 0.05
) -> int:
    """How many storeys the flat surfaces facing along an axis divide its extent [``low``,
    ``high``] into, 0 where they divide it into no storeys.

    Floors and ceilings lie at levels: the heights (``coordinate``, the surfaces' own, with
    their ``area``) that hold at least a third of the area of the fullest. From one end, a
    storey ends at the nearest level a storey (:data:`STOREY`) from where the last one ended,
    ceiling to ceiling or floor to floor; what is left at the other end is a last storey, or a
    roof or slab where less than a storey high. A stack reads the same from both ends (the
    rooms along a horizontal axis seldom do), and so the count is the lesser of the two.
    """
    bins, inverse = np.unique(np.floor(coordinate / bin_size).astype(np.int64), return_inverse=True)
    area_per_bin = np.bincount(inverse, weights=area)
    levels = (bins[area_per_bin >= area_per_bin.max() / 3.0] + 0.5) * bin_size
    return min(_storeys_from(levels, low, high), _storeys_from(-levels[::-1], -high, -low))


def _storeys_from(levels: np.ndarray, low: float, high: float) -> int:
    """:func:`storeys_along` from ``low`` up, over ``levels`` in increasing order."""
    count, start = 0, low
    while high - start > STOREY[1]:
        ends = levels[(levels >= start + STOREY[0]) & (levels <= start + STOREY[1])]
        if len(ends) == 0:
            return 0
        count, start = count + 1, float(ends[0])
    return count + int(high - start >= STOREY[0])


def _check_size(xyz: np.ndarray, name: str, units: str) -> None:
    """Refuse a mesh of a size no house is, naming the likely cause."""
    extent = xyz.max(axis=0) - xyz.min(axis=0)
    side = float(extent[:2].max())
    if side > MAX_FOOTPRINT:
        guess = next(
            (u for u in ("mm", "cm") if side * UNITS[u] / UNITS[units] <= MAX_FOOTPRINT), None
        )
        hint = f"; if it is in {guess}, pass --units {guess}" if guess else ""
        raise CmnError(
            f"mesh {name} is {extent[0]:.0f} x {extent[1]:.0f} x {extent[2]:.1f} m, larger than "
            f"any house ({MAX_FOOTPRINT:.0f} m){hint}"
        )


def _check_gltf_buffers(path: Path) -> None:
    """A .gltf names its binary buffers (and images) by file name: they must lie beside it."""
    import json

    try:
        gltf = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CmnError(f"cannot read mesh {path}: not a valid glTF file ({exc})") from None
    for item in [*gltf.get("buffers", []), *gltf.get("images", [])]:
        uri = item.get("uri", "") if isinstance(item, dict) else ""
        if uri and not uri.startswith("data:") and not (path.parent / uri).is_file():
            raise CmnError(f"cannot read mesh {path}: it needs {uri} beside it, which is missing")


def _part_from_trimesh(geometry, transform: np.ndarray) -> dict:
    """Vertices (transformed), faces, vertex colours, UVs and material of one scene geometry."""
    vertices = np.asarray(geometry.vertices, dtype=np.float64)
    faces = np.asarray(geometry.faces, dtype=np.int64)
    vertices = vertices @ transform[:3, :3].T + transform[:3, 3]
    if np.linalg.det(transform[:3, :3]) < 0:  # a mirroring transform flips the winding
        faces = faces[:, ::-1]
    visual = geometry.visual
    n = len(vertices)
    uv = np.zeros((n, 2), dtype=np.float32)
    colors = np.ones((n, 3), dtype=np.float32)
    if visual.kind == "texture" or type(visual).__name__ == "TextureVisuals":
        material = visual.material
        if getattr(visual, "uv", None) is not None and len(visual.uv) == n:
            uv = np.asarray(visual.uv, dtype=np.float32)
        vertex_color = getattr(visual, "vertex_attributes", {}).get("color")
        if vertex_color is not None and len(vertex_color) == n:
            colors = _rgb01(vertex_color)
        return {
            "vertices": vertices,
            "faces": faces,
            "colors": colors,
            "uv": uv,
            "material": _material_from_trimesh(material),
            "material_key": material,
        }
    if visual.kind == "face":
        face_colors = _rgb01(visual.face_colors)
        vertices = vertices[faces].reshape(-1, 3)
        faces = np.arange(len(vertices)).reshape(-1, 3)
        colors = np.repeat(face_colors, 3, axis=0)
        uv = np.zeros((len(vertices), 2), dtype=np.float32)
    elif visual.kind == "vertex":
        colors = _rgb01(visual.vertex_colors)
    return {
        "vertices": vertices,
        "faces": faces,
        "colors": colors,
        "uv": uv,
        "material": _PLAIN,
        "material_key": _PLAIN,
    }


_PLAIN = Material(name="vertex colours", base_color=np.ones(3, dtype=np.float32))


def _material_from_trimesh(material) -> Material:
    """glTF: texture times baseColorFactor. OBJ/MTL: map_Kd as it is (exporters fill Kd with
    arbitrary defaults beside a texture), or Kd where there is no texture."""
    name = str(getattr(material, "name", None) or "material")
    if hasattr(material, "baseColorTexture"):
        image, factor = material.baseColorTexture, material.baseColorFactor
    else:
        image = getattr(material, "image", None)
        factor = getattr(material, "diffuse", None) if image is None else None
    base = np.ones(3, dtype=np.float32) if factor is None else _rgb01(np.asarray(factor)[None])[0]
    texture = None
    if image is not None:
        texture = np.ascontiguousarray(np.asarray(image.convert("RGB"), dtype=np.uint8))
    return Material(name=name, base_color=base, texture=texture)


def _rgb01(colors) -> np.ndarray:
    """RGB(A) colours as uint8 0-255 or float 0-1 into (N, 3) float32 in [0, 1]."""
    colors = np.asarray(colors)
    rgb = colors[:, :3].astype(np.float32)
    if colors.dtype.kind in "ui" or rgb.max(initial=0.0) > 1.0:
        rgb /= 255.0
    return np.clip(rgb, 0.0, 1.0)


def _one_line(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
