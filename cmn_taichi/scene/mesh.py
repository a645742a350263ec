"""The triangle soup every part of cmn_taichi works on, with its surface colour.

A :class:`TriangleMesh` is flat (scene graphs are resolved by the loader), in metres, z up. The
colour of a surface point is ``vertex colour (interpolated) * material base colour * texture at the
point's UV``; a missing texture counts as white. This one definition serves the top-down views,
the ray caster and its tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Material:
    """Surface appearance of a group of faces.

    Attributes:
        name: the material's name in the source file (for messages only).
        base_color: (3,) float32 RGB in [0, 1].
        texture: (H, W, 3) uint8 RGB image, sampled with wrap-around, or None.
    """

    name: str
    base_color: np.ndarray
    texture: np.ndarray | None = None


@dataclass
class TriangleMesh:
    """A flattened, coloured triangle mesh in the world frame (metres, z up).

    Attributes:
        vertices: (V, 3) float32 positions [m].
        faces: (F, 3) int32 vertex indices.
        vertex_colors: (V, 3) float32 RGB in [0, 1] (white where the file has none).
        uv: (V, 2) float32 texture coordinates, OBJ convention (v = 0 at the image's bottom row).
        face_materials: (F,) int32 index into ``materials``.
        materials: at least one material.
        source: where the mesh came from (a path, or a generator seed).
        up_axis: the source file's up axis that the loader assumed ("x", "y" or "z").
        up_reason: why ("given", or what the geometry showed).
        offset: (3,) where this frame's origin lies in the file's frame, rotated z up and in
            metres [m]; non-zero for a mesh recentred from far away.
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_colors: np.ndarray
    uv: np.ndarray
    face_materials: np.ndarray
    materials: list[Material] = field(default_factory=list)
    source: str = ""
    up_axis: str = "z"
    up_reason: str = "given"
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def num_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) array of the min and max corner [m]."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    def triangles(self) -> np.ndarray:
        """(F, 3, 3) float32 corner positions of every face."""
        return self.vertices[self.faces]

    def face_normals(self) -> np.ndarray:
        """(F, 3) unit normals (right-hand rule); zero for degenerate faces."""
        tri = self.triangles().astype(np.float64)
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        norm = np.linalg.norm(n, axis=1, keepdims=True)
        return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0).astype(np.float32)

    def color_at(self, face_ids: np.ndarray, barycentric: np.ndarray) -> np.ndarray:
        """Surface colour at points given by face and barycentric coordinates.

        Args:
            face_ids: (N,) face indices.
            barycentric: (N, 2) coordinates (u, v) with point = (1-u-v) p0 + u p1 + v p2
                (Open3D's ``primitive_uvs`` convention).

        Returns:
            (N, 3) float32 RGB in [0, 1].
        """
        face_ids = np.asarray(face_ids, dtype=np.int64)
        bu, bv = barycentric[:, 0:1].astype(np.float32), barycentric[:, 1:2].astype(np.float32)
        corners = self.faces[face_ids]
        weights = (1.0 - bu - bv, bu, bv)
        color = sum(w * self.vertex_colors[corners[:, i]] for i, w in enumerate(weights))
        uv = sum(w * self.uv[corners[:, i]] for i, w in enumerate(weights))
        mat_ids = self.face_materials[face_ids]
        for m, material in enumerate(self.materials):
            sel = mat_ids == m
            if not np.any(sel):
                continue
            color[sel] *= material.base_color
            if material.texture is not None:
                color[sel] *= sample_texture(material.texture, uv[sel])
        return np.clip(color, 0.0, 1.0)


def sample_texture(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Nearest-texel lookup with wrap-around; ``uv`` in OBJ convention (v up).

    Returns (N, 3) float32 RGB in [0, 1].
    """
    h, w = texture.shape[:2]
    u = uv[:, 0] - np.floor(uv[:, 0])
    v = uv[:, 1] - np.floor(uv[:, 1])
    col = np.minimum((u * w).astype(np.int64), w - 1)
    row = np.minimum(((1.0 - v) * h).astype(np.int64), h - 1)
    return texture[row, col, :3].astype(np.float32) / 255.0


def mesh_frame(mesh) -> tuple[dict, str]:
    """How a mesh was read: its up axis and why, and any recentring offset (JSON and text)."""
    offset = [float(v) for v in mesh.offset]
    data = {"up_axis": mesh.up_axis, "up_reason": mesh.up_reason, "offset": offset}
    text = f"up axis {mesh.up_axis} ({mesh.up_reason})"
    if any(offset):
        text += (
            f", recentred by ({offset[0]:.2f}, {offset[1]:.2f}, {offset[2]:.2f}) m inside; "
            "positions given and reported are in the file's frame"
        )
    return data, text
