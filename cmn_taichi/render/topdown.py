"""A top-down view of a house with the ceiling cut away (the paper's Fig. 3 (d))."""

from __future__ import annotations

import numpy as np

from cmn_taichi.grid import GridSpec
from cmn_taichi.render.raycast import RayCaster
from cmn_taichi.scene.mesh import TriangleMesh

SECTION_COLOR = np.array([0.18, 0.18, 0.2], dtype=np.float32)  # solids the cut passes through
BACKGROUND = np.array([1.0, 1.0, 1.0], dtype=np.float32)
_MAX_LAYERS = 6  # faces seen from behind that a downward ray may pass through


def top_down_view(mesh: TriangleMesh, spec: GridSpec, cut_height: float) -> np.ndarray:
    """Orthographic view from above of what lies below a horizontal cut, one pixel per cell.

    From each pixel's point on the cut plane one ray looks up and one looks down. The upward
    ray's first face, seen from behind (its normal points up: the top of a wall the plane cuts
    through), means the point lies inside a solid: the pixel gets the section colour, as an
    architect's plan draws cut walls. Otherwise the downward ray passes through faces seen from
    behind and the pixel gets the colour of the first face seen from the front, shaded by its
    slope. (Where a wall's top touches a ceiling at exactly the same height both faces are
    nearest, and the pixel may show either.)

    Taichi must be initialised (:func:`cmn_taichi.runtime.init_taichi`).

    Returns:
        (rows, cols, 3) uint8 RGB image.
    """
    caster = RayCaster(mesh.triangles())
    normals_z = mesh.face_normals()[:, 2]
    rows, cols = np.indices(spec.shape)
    x, y = spec.cell_to_world(rows.ravel(), cols.ravel())
    origins = np.stack([x, y, np.full(x.size, cut_height)], axis=1)
    up = np.tile(np.array([0.0, 0.0, 1.0], dtype=np.float32), (x.size, 1))
    above = caster.cast(origins, up).triangle
    inside = (above >= 0) & (normals_z[np.maximum(above, 0)] > 0)

    image = np.tile(BACKGROUND, (x.size, 1))
    image[inside] = SECTION_COLOR
    pending = np.flatnonzero(~inside)
    for _ in range(_MAX_LAYERS):
        hits = caster.cast(origins[pending], -up[pending])
        hit = hits.triangle >= 0
        normal_z = np.where(hit, normals_z[np.maximum(hits.triangle, 0)], 0.0)
        drawn = hit & (normal_z >= 0)
        shade = 0.55 + 0.45 * normal_z[drawn, None]  # flat floors bright, slopes darker
        face = hits.triangle[drawn].astype(np.int64)
        image[pending[drawn]] = mesh.color_at(face, hits.barycentric[drawn]) * shade
        behind = hit & (normal_z < 0)
        origins[pending[behind], 2] -= hits.t[behind] + 1e-4
        pending = pending[behind]
        if pending.size == 0:
            break
    return (image.reshape(*spec.shape, 3) * 255).round().astype(np.uint8)


def house_overview(world, info: dict | None, mpps, out) -> dict:
    """The figure of ``world`` that ``houses show`` writes to ``out``: its top-down view cut
    below the ceiling (0.9 of the wall height its ``info`` gives, else 2 m above the floor),
    its metric map and its coarse maps at ``mpps``; what the figure shows, as a report.

    Taichi must be initialised (:func:`cmn_taichi.runtime.init_taichi`).
    """
    from cmn_taichi.maps.figures import house_figure
    from cmn_taichi.scene.mesh import mesh_frame

    mesh, space, metric = world.mesh, world.space, world.metric
    coarse = {mpp: world.coarse_map(mpp) for mpp in mpps}
    x0, x1, y0, y1 = metric.spec.extent
    view_spec = GridSpec.covering(x0, x1, y0, y1, cell_size=0.02)
    wall = info.get("wall_height") if info else None
    cut = space.floor_height + (0.9 * float(wall) if isinstance(wall, (int, float)) else 2.0)
    view = top_down_view(mesh, view_spec, cut_height=cut)
    house_figure(view, view_spec.extent, metric, coarse, title=world.name, out=out)
    frame, _ = mesh_frame(mesh)
    return {
        "triangles": mesh.num_faces,
        **frame,
        "floor_height": space.floor_height,
        "largest_component_fraction": space.largest_component_fraction,
        "metric_shape": list(metric.grid.shape),
        "coarse_shapes": {f"{m:g}": list(c.grid.shape) for m, c in coarse.items()},
    }
