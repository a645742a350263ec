"""One loader for house meshes: .glb/.gltf/.obj/.ply into a flat, z-up :class:`TriangleMesh`.

Scene graphs are flattened with their transforms; colour is kept as vertex colours, textures
sampled at UVs, or material base colours. Real scans come in either up axis (Habitat's .glb files
are y-up, as glTF requires; Gibson's .obj files are z-up), so the loader takes ``up`` and reports
what it assumed in ``TriangleMesh.up_axis``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from cmn_taichi.errors import CmnError
from cmn_taichi.scene.mesh import Material, TriangleMesh

SUPPORTED_SUFFIXES = (".glb", ".gltf", ".obj", ".ply")

# Rotations that take a file's up axis to +z (right-handed, det = +1).
_TO_Z_UP = {
    "x": np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], dtype=np.float64),
    "y": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64),
    "z": np.eye(3),
}


def load_mesh(path: str | Path, up: str = "auto") -> TriangleMesh:
    """Read a mesh file into a z-up :class:`TriangleMesh`.

    Args:
        path: a .glb, .gltf, .obj or .ply file.
        up: the file's up axis: "x", "y", "z", or "auto" (y for glTF, as its specification
            requires; otherwise the clearly smallest extent, else z as in Gibson's .obj files).

    Raises:
        CmnError: the file is missing, unsupported, unreadable or holds no triangles.
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise CmnError(f"mesh file not found: {path}")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise CmnError(
            f"unsupported mesh format {path.suffix!r} ({path.name}); "
            f"use one of {', '.join(SUPPORTED_SUFFIXES)}"
        )
    if up not in ("auto", "x", "y", "z"):
        raise CmnError(f"unknown up axis {up!r}; use x, y, z or auto")
    logging.getLogger("trimesh").setLevel(logging.ERROR)
    try:
        scene = trimesh.load(path, force="scene")
    except Exception as exc:  # trimesh raises many kinds of errors on corrupt files
        raise CmnError(f"cannot read mesh {path}: {_one_line(exc)}") from None
    return mesh_from_scene(
        scene, up=up, source=str(path), gltf=path.suffix.lower() in (".glb", ".gltf")
    )


def mesh_from_scene(scene, up: str = "auto", source: str = "", gltf: bool = False) -> TriangleMesh:
    """Flatten a ``trimesh.Scene`` (its graph transforms applied) into a z-up TriangleMesh."""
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
    offset = 0
    for part in parts:
        key = id(part["material_key"])
        if key not in material_index:
            material_index[key] = len(materials)
            materials.append(part["material"])
        vertices.append(part["vertices"])
        faces.append(part["faces"] + offset)
        colors.append(part["colors"])
        uvs.append(part["uv"])
        face_materials.append(np.full(len(part["faces"]), material_index[key], dtype=np.int32))
        offset += len(part["vertices"])

    xyz = np.concatenate(vertices)
    if not np.all(np.isfinite(xyz)):
        raise CmnError(f"mesh {source or '<scene>'} has non-finite vertex coordinates")
    up_axis = _choose_up_axis(xyz, gltf) if up == "auto" else up
    xyz = xyz @ _TO_Z_UP[up_axis].T
    return TriangleMesh(
        vertices=xyz.astype(np.float32),
        faces=np.concatenate(faces).astype(np.int32),
        vertex_colors=np.concatenate(colors).astype(np.float32),
        uv=np.concatenate(uvs).astype(np.float32),
        face_materials=np.concatenate(face_materials),
        materials=materials,
        source=source,
        up_axis=up_axis,
    )


def _choose_up_axis(xyz: np.ndarray, gltf: bool) -> str:
    if gltf:
        return "y"
    extent = xyz.max(axis=0) - xyz.min(axis=0)
    order = np.argsort(extent)
    if extent[order[0]] <= 0.6 * extent[order[1]]:
        return "xyz"[order[0]]
    return "z"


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
