"""The robot's 4-view RGB panorama (paper section V-A), rendered by the Taichi ray caster.

A pose (x, y, heading) puts a camera at ``camera height`` above the floor. Its four
pinhole views look front, left, back and right (heading + 0, 90, 180, 270 degrees,
counter-clockwise; heading 0 looks east, along +x). Colour is the mesh's surface colour
(:meth:`cmn_taichi.scene.mesh.TriangleMesh.color_at`) lit by a headlight:
``colour * min(ambient + diffuse * |n . d|, 1)``, with ``n`` the face normal and ``d`` the unit
ray direction. Depth is planar: the distance along the view's axis [m]. A batch of poses renders in
one kernel launch, each 4 x 4 block of pixels traced as one ray packet.

(No ``from __future__ import annotations`` here: Taichi reads the kernels' annotations as types.)
"""

from dataclasses import dataclass

import numpy as np
import taichi as ti

from cmn_taichi.config import Lighting, PanoramaCamera
from cmn_taichi.errors import CmnError
from cmn_taichi.render.raycast import (
    BLOCK_DIM,
    NO_HIT,
    PACKET_SIZE,
    NodeArray,
    RayCaster,
    TriangleArray,
    new_packet,
    set_ray,
    trace_packet,
    triangle_index,
)
from cmn_taichi.runtime import TaichiCopies
from cmn_taichi.scene.mesh import TriangleMesh

VIEW_NAMES = ("front", "left", "back", "right")
"""The views of a panorama, in order; view k looks at heading + k * 90 degrees."""

_TILE = 4  # a ray packet covers _TILE x _TILE pixels
assert _TILE * _TILE == PACKET_SIZE


@dataclass
class Panoramas:
    """A batch of rendered panoramas.

    Attributes:
        rgb: (B, 4, H, W, 3) uint8 colour; black where a ray hits nothing.
        depth: (B, 4, H, W) float32 planar depth [m]; inf where a ray hits nothing.
    """

    rgb: np.ndarray
    depth: np.ndarray


def view_axes(poses: np.ndarray) -> np.ndarray:
    """(B, 4, 2) float32 (cos, sin) of the heading of every view of every pose.

    Each view's axis is the one before it turned by exactly 90 degrees, (c, s) -> (-s, c), and
    a heading of whole quarter turns has an exact axis (its cosine and sine 0 or +-1): a
    robot that turns in place sees the same four views in another order, bit for bit.

    Args:
        poses: (B, 3) x [m], y [m], heading [rad].
    """
    heading = np.asarray(poses, np.float64)[:, 2]
    axis = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    axis = np.where(np.abs(axis) < _ROUNDING, 0.0, axis)
    axis = np.where(np.abs(np.abs(axis) - 1.0) < _ROUNDING, np.sign(axis), axis)
    c, s = axis[:, 0], axis[:, 1]
    views = [(c, s), (-s, c), (-c, -s), (s, -c)]  # front, left, back, right
    return np.stack([np.stack(v, axis=-1) for v in views], axis=1).astype(np.float32)


_ROUNDING = 1e-12  # cos and sin of a quarter turn lie this close to 0 and +-1


def rotate_views(views: np.ndarray, quarter_turns: np.ndarray) -> np.ndarray:
    """(B, 4, ...) per-view arrays of poses -> the same poses turned by ``quarter_turns`` (B,)
    counter-clockwise: view k of the turned pose is view k + turns of the pose (mod 4)."""
    order = (np.arange(4)[None, :] + np.asarray(quarter_turns)[:, None]) % 4
    return views[np.arange(len(views))[:, None], order]


def camera_rays(poses: np.ndarray, camera: PanoramaCamera) -> tuple[np.ndarray, np.ndarray]:
    """The rays through the pixel centres of every view, as the renderer traces them.

    Args:
        poses: (B, 3) x [m], y [m], heading [rad].
        camera: the views' intrinsics and height.

    Returns:
        origins: (B, 4, H, W, 3) float32 [m].
        directions: (B, 4, H, W, 3) float32, with a unit component along the view's axis, so
            that a hit's ray parameter is its planar depth [m].
    """
    poses = _check_poses(poses)
    axes = view_axes(poses).astype(np.float64)
    tan_x, tan_y = camera.half_extent
    x = ((np.arange(camera.width) + 0.5) * (2.0 / camera.width) - 1.0) * tan_x
    y = (1.0 - (np.arange(camera.height) + 0.5) * (2.0 / camera.height)) * tan_y
    cos, sin = axes[..., 0, None, None], axes[..., 1, None, None]
    # forward (cos, sin, 0) plus x times right (sin, -cos, 0) plus y times up (0, 0, 1)
    directions = np.stack(np.broadcast_arrays(cos + x * sin, sin - x * cos, y[:, None]), axis=-1)
    eye = np.concatenate([poses[:, :2], np.full((len(poses), 1), camera.camera_height)], axis=1)
    origins = np.broadcast_to(eye[:, None, None, None, :], directions.shape)
    return np.ascontiguousarray(origins, np.float32), directions.astype(np.float32)


def _check_poses(poses: np.ndarray) -> np.ndarray:
    poses = np.asarray(poses, np.float64)
    if poses.ndim == 1:
        poses = poses[None]
    if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
        raise CmnError(f"poses must be finite (B, 3) rows of x, y, heading; got {poses.shape}")
    return poses


def _padded(data: np.ndarray, rows: int) -> np.ndarray:
    """``data`` zero-padded to ``rows`` rows (Taichi ndarrays need one row at least)."""
    padded = np.zeros((rows, *data.shape[1:]), data.dtype)
    padded[: data.shape[0]] = data
    return padded


def surface_colors(mesh: TriangleMesh) -> TaichiCopies:
    """The mesh's colour definition (:meth:`TriangleMesh.color_at`) as the rendering kernel
    reads it, in this order:

    - corner_colors: (F, 9) float32 vertex colours of each face's corners.
    - corner_uvs: (F, 6) float32 texture coordinates of each face's corners (OBJ convention).
    - materials: (F,) int32 material of each face.
    - normals: (F, 3) float32 unit face normals.
    - base_colors: (M, 3) float32 material base colours.
    - textures: (M, 3) int32 per material: first texel in ``texels``, width, height (0: none).
    - texels: (T, 3) uint8 every texture's texels, row by row.
    """
    if not mesh.materials:
        raise CmnError("the mesh has no materials")
    faces = mesh.faces.astype(np.int64)
    rows = max(mesh.num_faces, 1)
    textures = np.zeros((len(mesh.materials), 3), np.int32)
    texels = [np.zeros((1, 3), np.uint8)]  # texel 0 unused: no texture has offset 0
    offset = 1
    for m, material in enumerate(mesh.materials):
        if material.texture is not None:
            h, w = material.texture.shape[:2]
            textures[m] = offset, w, h
            texels.append(material.texture[..., :3].reshape(-1, 3).astype(np.uint8))
            offset += w * h
    base = np.stack([np.asarray(m.base_color, np.float32)[:3] for m in mesh.materials])
    return TaichiCopies(
        _padded(mesh.vertex_colors[faces].reshape(-1, 9).astype(np.float32), rows),
        _padded(mesh.uv[faces].reshape(-1, 6).astype(np.float32), rows),
        _padded(mesh.face_materials.astype(np.int32), rows),
        _padded(mesh.face_normals().astype(np.float32), rows),
        base,
        textures,
        np.concatenate(texels),
    )


@ti.func
def _surface_color(
    corner_colors: ti.template(),
    corner_uvs: ti.template(),
    materials: ti.template(),
    base_colors: ti.template(),
    textures: ti.template(),
    texels: ti.template(),
    face: ti.i32,
    u: ti.f32,
    v: ti.f32,
):
    """Colour of a surface point, as :meth:`TriangleMesh.color_at` defines it."""
    w0 = 1.0 - u - v
    cc = corner_colors[face]
    uvs = corner_uvs[face]
    color = ti.Vector([w0 * cc[k] + u * cc[3 + k] + v * cc[6 + k] for k in ti.static(range(3))])
    material = materials[face]
    color *= base_colors[material]
    texture = textures[material]
    if texture[1] > 0:
        tu = w0 * uvs[0] + u * uvs[2] + v * uvs[4]
        tv = w0 * uvs[1] + u * uvs[3] + v * uvs[5]
        col = ti.min(ti.cast((tu - ti.floor(tu)) * texture[1], ti.i32), texture[1] - 1)
        row = ti.min(ti.cast((1.0 - (tv - ti.floor(tv))) * texture[2], ti.i32), texture[2] - 1)
        texel = texels[texture[0] + row * texture[1] + col]
        color *= ti.Vector([ti.cast(texel[k], ti.f32) for k in ti.static(range(3))]) / 255.0
    return ti.math.clamp(color, 0.0, 1.0)


@ti.kernel
def _render(
    nodes: NodeArray,
    tris: TriangleArray,
    corner_colors: ti.types.ndarray(dtype=ti.types.vector(9, ti.f32), ndim=1),
    corner_uvs: ti.types.ndarray(dtype=ti.types.vector(6, ti.f32), ndim=1),
    materials: ti.types.ndarray(dtype=ti.i32, ndim=1),
    normals: ti.types.ndarray(dtype=ti.math.vec3, ndim=1),
    base_colors: ti.types.ndarray(dtype=ti.math.vec3, ndim=1),
    textures: ti.types.ndarray(dtype=ti.math.ivec3, ndim=1),
    texels: ti.types.ndarray(dtype=ti.types.vector(3, ti.u8), ndim=1),
    eyes: ti.types.ndarray(dtype=ti.math.vec3, ndim=1),
    axes: ti.types.ndarray(dtype=ti.math.vec2, ndim=2),
    tan_x: ti.f32,
    tan_y: ti.f32,
    ambient: ti.f32,
    diffuse: ti.f32,
    rgb: ti.types.ndarray(dtype=ti.types.vector(3, ti.u8), ndim=4),
    depth: ti.types.ndarray(dtype=ti.f32, ndim=4),
):
    num_poses, height, width = depth.shape[0], depth.shape[2], depth.shape[3]
    tile_rows = (height + _TILE - 1) // _TILE
    tile_cols = (width + _TILE - 1) // _TILE
    ti.loop_config(block_dim=BLOCK_DIM)
    for b, view, tile_row, tile_col in ti.ndrange(num_poses, 4, tile_rows, tile_cols):
        forward = axes[b, view]
        packet = new_packet()
        for lane in range(PACKET_SIZE):
            # Lanes past the image's edge repeat its last row or column.
            row = ti.min(tile_row * _TILE + lane // _TILE, height - 1)
            col = ti.min(tile_col * _TILE + lane % _TILE, width - 1)
            x = ((col + 0.5) * (2.0 / width) - 1.0) * tan_x
            y = (1.0 - (row + 0.5) * (2.0 / height)) * tan_y
            direction = ti.Vector([forward[0] + x * forward[1], forward[1] - x * forward[0], y])
            set_ray(packet, lane, eyes[b], direction, NO_HIT)
        trace_packet(nodes, tris, packet)
        for lane in range(PACKET_SIZE):
            row = tile_row * _TILE + lane // _TILE
            col = tile_col * _TILE + lane % _TILE
            if row < height and col < width:
                face = triangle_index(tris, packet.slot[lane])
                color = ti.Vector([0.0, 0.0, 0.0])
                d = ti.Vector([packet.direction[k, lane] for k in ti.static(range(3))])
                if face >= 0:
                    color = _surface_color(
                        corner_colors,
                        corner_uvs,
                        materials,
                        base_colors,
                        textures,
                        texels,
                        face,
                        packet.u[lane],
                        packet.v[lane],
                    )
                    cosine = ti.abs(normals[face].dot(d.normalized()))
                    color *= ti.min(ambient + diffuse * cosine, 1.0)
                rgb[b, view, row, col] = ti.cast(color * 255.0 + 0.5, ti.u8)
                depth[b, view, row, col] = ti.select(face >= 0, packet.t[lane], ti.math.inf)


class PanoramaRenderer:
    """Renders batches of panoramas of one mesh.

    Taichi is initialised on the CPU if nothing did before (:func:`cmn_taichi.runtime.init_taichi`
    chooses another backend). A renderer pickles: its Taichi ndarrays are made again where it is
    next used (:class:`~cmn_taichi.runtime.TaichiCopies`).
    """

    def __init__(
        self,
        mesh: TriangleMesh,
        camera: PanoramaCamera | None = None,
        lighting: Lighting | None = None,
        caster: RayCaster | None = None,
        floor_height: float = 0.0,
    ) -> None:
        """Upload ``mesh`` (its BVH comes from ``caster`` if given, else is built here);
        cameras stand ``camera.camera_height`` above ``floor_height`` [m]."""
        self.mesh = mesh
        self.floor_height = float(floor_height)
        self.camera = camera or PanoramaCamera()
        self.lighting = lighting or Lighting()
        self.caster = caster or RayCaster(mesh.triangles())
        self.surface = surface_colors(mesh)

    def render(self, poses: np.ndarray) -> Panoramas:
        """Render the panorama of every pose, in one kernel launch.

        Args:
            poses: (B, 3) or (3,) x [m], y [m], heading [rad].

        Returns:
            The panoramas, B of them.
        """
        poses = _check_poses(poses)
        cam = self.camera
        out = Panoramas(
            np.zeros((len(poses), 4, cam.height, cam.width, 3), np.uint8),
            np.zeros((len(poses), 4, cam.height, cam.width), np.float32),
        )
        eye_z = self.floor_height + cam.camera_height
        eyes = np.concatenate([poses[:, :2], np.full((len(poses), 1), eye_z)], axis=1)
        tan_x, tan_y = cam.half_extent
        _render(
            *self.caster.scene.ndarrays(),
            *self.surface.ndarrays(),
            eyes.astype(np.float32),
            view_axes(poses),
            tan_x,
            tan_y,
            self.lighting.ambient,
            self.lighting.diffuse,
            out.rgb,
            out.depth,
        )
        return out


def compose_image(rgb: np.ndarray, depth: np.ndarray, max_depth: float | None = None) -> np.ndarray:
    """One panorama as a picture: the four views side by side, their depth beneath.

    Args:
        rgb: (4, H, W, 3) uint8 views (front, left, back, right).
        depth: (4, H, W) planar depth [m], inf where nothing was hit.
        max_depth: depth shown at the top of the colour map [m]; default the largest finite.

    Returns:
        (2H, 4W, 3) uint8 image; depth in matplotlib's ``turbo`` map, misses black.
    """
    from matplotlib import colormaps

    if rgb.shape[0] != len(VIEW_NAMES) or depth.shape != rgb.shape[:3]:
        raise CmnError(f"need {len(VIEW_NAMES)} views of rgb and depth, got {rgb.shape}")
    finite = np.isfinite(depth)
    if max_depth is None:
        max_depth = float(depth[finite].max()) if np.any(finite) else 1.0
    scaled = np.clip(np.where(finite, depth, 0.0) / max(max_depth, 1e-6), 0.0, 1.0)
    depth_rgb = (colormaps["turbo"](scaled)[..., :3] * 255.0 + 0.5).astype(np.uint8)
    depth_rgb[~finite] = 0
    top = np.concatenate(list(rgb), axis=1)
    bottom = np.concatenate(list(depth_rgb), axis=1)
    return np.concatenate([top, bottom], axis=0)
