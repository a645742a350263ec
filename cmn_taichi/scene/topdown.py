"""A top-down view of a house with the ceiling cut away (the paper's Fig. 3 (d))."""

from __future__ import annotations

import numpy as np

from cmn_taichi.grid import GridSpec
from cmn_taichi.scene.mesh import TriangleMesh

SECTION_COLOR = np.array([0.18, 0.18, 0.2], dtype=np.float32)  # surfaces above the cut plane
BACKGROUND = np.array([1.0, 1.0, 1.0], dtype=np.float32)
_MAX_LAYERS = 6  # downward faces a ray may pass through (ceilings, undersides)


def top_down_view(mesh: TriangleMesh, spec: GridSpec, cut_height: float) -> np.ndarray:
    """Orthographic view from above, one pixel per cell of ``spec``.

    Rays look straight down from above the mesh and pass through faces seen from behind (the
    ceiling's underside). The first face seen from the front is drawn in its colour, shaded by
    its slope, or in the section colour when it lies above ``cut_height`` (wall tops), as an
    architect's plan draws what the cut plane passes through.

    Returns:
        (rows, cols, 3) uint8 RGB image.
    """
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(mesh.vertices.astype(np.float32)),
        o3d.core.Tensor(mesh.faces.astype(np.uint32)),
    )
    rows, cols = np.indices(spec.shape)
    x, y = spec.cell_to_world(rows.ravel(), cols.ravel())
    rays = np.zeros((x.size, 6), dtype=np.float32)
    rays[:, 0], rays[:, 1], rays[:, 5] = x, y, -1.0
    rays[:, 2] = float(mesh.bounds[1, 2]) + 1.0
    image = np.tile(BACKGROUND, (x.size, 1))
    pending = np.arange(x.size)
    for _ in range(_MAX_LAYERS):
        hits = scene.cast_rays(o3d.core.Tensor(rays[pending]))
        t = hits["t_hit"].numpy()
        normal_z = hits["primitive_normals"].numpy()[:, 2]
        hit = np.isfinite(t)
        front = hit & (normal_z >= 0)
        height = rays[pending, 2] - t
        drawn = pending[front]
        above_cut = height[front] > cut_height
        face = hits["primitive_ids"].numpy().astype(np.int64)[front]
        shade = 0.55 + 0.45 * normal_z[front, None]  # flat floors bright, slopes darker
        color = mesh.color_at(face, hits["primitive_uvs"].numpy()[front]) * shade
        image[drawn] = np.where(above_cut[:, None], SECTION_COLOR, color)
        behind = hit & (normal_z < 0)
        rays[pending[behind], 2] = height[behind] - 1e-4
        pending = pending[behind]
        if pending.size == 0:
            break
    return (image.reshape(*spec.shape, 3) * 255).round().astype(np.uint8)
