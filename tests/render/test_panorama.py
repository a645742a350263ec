"""Panoramas: camera geometry by hand, colours against TriangleMesh.color_at on Open3D's hits."""

import numpy as np
import pytest
from render_scenes import open3d_cast, quad, soup_mesh

from cmn_taichi.errors import CmnError
from cmn_taichi.render.panorama import (
    Lighting,
    PanoramaCamera,
    PanoramaRenderer,
    camera_rays,
    compose_image,
)
from cmn_taichi.scene.mesh import Material


def pixel_grid(camera: PanoramaCamera):
    """Hand-worked image-plane coordinates (x right, y up) of the pixel centres."""
    tan_x = np.tan(np.radians(camera.fov_deg) / 2)
    tan_y = tan_x * camera.height / camera.width
    x = (2 * (np.arange(camera.width) + 0.5) / camera.width - 1) * tan_x
    y = (1 - 2 * (np.arange(camera.height) + 0.5) / camera.height) * tan_y
    return np.meshgrid(x, y)


def test_camera_rays_by_hand():
    camera = PanoramaCamera(width=2, height=2, fov_deg=90.0, camera_height=0.4)
    origins, directions = camera_rays(np.array([[1.0, 2.0, 0.0]]), camera)
    assert origins.shape == directions.shape == (1, 4, 2, 2, 3)
    np.testing.assert_allclose(origins[0, 3, 1, 0], [1.0, 2.0, 0.4])
    # Front view (east): top-left pixel looks forward, left (+y) and up.
    np.testing.assert_allclose(directions[0, 0, 0, 0], [1.0, 0.5, 0.5], atol=1e-6)
    np.testing.assert_allclose(directions[0, 0, 1, 1], [1.0, -0.5, -0.5], atol=1e-6)
    # Left view looks north; its left is west.
    np.testing.assert_allclose(directions[0, 1, 0, 0], [-0.5, 1.0, 0.5], atol=1e-6)
    np.testing.assert_allclose(directions[0, 2, 0, 0], [-1.0, -0.5, 0.5], atol=1e-6)
    np.testing.assert_allclose(directions[0, 3, 0, 0], [0.5, -1.0, 0.5], atol=1e-6)
    wide = PanoramaCamera(width=4, height=2, fov_deg=90.0)
    _, directions = camera_rays(np.array([0.0, 0.0, 0.0]), wide)
    np.testing.assert_allclose(directions[0, 0, 0, :, 2], 0.25, atol=1e-6)  # half the tan_x


WALL_COLORS = {
    "east, left half": (0.9, 0.1, 0.1),
    "east, right half": (0.1, 0.9, 0.1),
    "north": (0.1, 0.1, 0.9),
    "west": (0.9, 0.9, 0.1),
    "south": (0.1, 0.9, 0.9),
}


def four_walls():
    """Walls 2 m from the origin on every side, one colour each (the east wall two, split
    at y = 0), from z = -3 to 4 m."""
    up = np.array([0.0, 0.0, 7.0])
    walls = [
        quad([2, 0, -3], [0, 2, 0], up),  # east, y > 0
        quad([2, -2, -3], [0, 2, 0], up),  # east, y < 0
        quad([-2, 2, -3], [4, 0, 0], up),  # north
        quad([-2, -2, -3], [0, 4, 0], up),  # west
        quad([-2, -2, -3], [4, 0, 0], up),  # south
    ]
    materials = [Material(name, np.array(c, np.float32)) for name, c in WALL_COLORS.items()]
    return soup_mesh(np.concatenate(walls), np.repeat(np.arange(5), 2), materials)


def test_flat_walls_render_their_colour_in_view_order(taichi_cpu):
    camera, lighting = PanoramaCamera(), Lighting(ambient=0.3, diffuse=0.7)
    renderer = PanoramaRenderer(four_walls(), camera, lighting)
    x, y = pixel_grid(camera)
    cosine = 1.0 / np.sqrt(1 + x**2 + y**2)  # the wall faces the view head on
    shade = np.minimum(lighting.ambient + lighting.diffuse * cosine, 1.0)
    colors = np.array(list(WALL_COLORS.values()))
    expected_walls = {0.0: [(0, 1), 2, 3, 4], np.pi / 2: [2, 3, 4, (0, 1)]}
    half = camera.width // 2
    for heading, walls in expected_walls.items():
        pano = renderer.render(np.array([[0.0, 0.0, heading]]))
        np.testing.assert_allclose(pano.depth[0], 2.0, rtol=1e-5)  # planar depth
        for view, wall in enumerate(walls):
            color = np.empty((camera.height, camera.width, 3))
            if isinstance(wall, tuple):  # the split east wall: +y is on the left
                color[:, :half], color[:, half:] = colors[wall[0]], colors[wall[1]]
            else:
                color[:] = colors[wall]
            expected = np.floor(255 * color * shade[..., None] + 0.5)
            np.testing.assert_allclose(pano.rgb[0, view], expected, atol=1)


def test_floor_seen_from_the_camera_height(taichi_cpu):
    camera = PanoramaCamera(width=16, height=12, fov_deg=90.0, camera_height=0.3)
    floor = soup_mesh(quad([-60, -60, 0], [120, 0, 0], [0, 120, 0]))
    pano = PanoramaRenderer(floor, camera).render(np.array([[0.5, -1.0, 1.0]]))
    _, y = pixel_grid(camera)
    below = y < 0
    for view in range(4):
        depth = pano.depth[0, view]
        np.testing.assert_allclose(depth[below], 0.3 / -y[below], rtol=1e-5)
        assert np.all(np.isinf(depth[~below]))
        assert np.all(pano.rgb[0, view][~below] == 0)
        assert np.all(pano.rgb[0, view][below] > 0)


def textured_room_mesh(room):
    rng = np.random.default_rng(11)
    n = len(room)
    materials = [
        Material("plain", np.array([0.8, 0.7, 0.6], np.float32)),
        Material("tiles", np.ones(3, np.float32), rng.integers(0, 256, (4, 4, 3), np.uint8)),
        Material(
            "wood", np.array([1.0, 0.9, 0.8], np.float32), rng.integers(0, 256, (3, 5, 3), np.uint8)
        ),
    ]
    return soup_mesh(
        room,
        face_materials=rng.integers(0, 3, n).astype(np.int32),
        materials=materials,
        vertex_colors=rng.uniform(0.3, 1.0, (3 * n, 3)).astype(np.float32),
        uv=rng.uniform(-1.5, 2.5, (3 * n, 2)).astype(np.float32),
    )


def test_colours_and_depth_match_color_at_on_open3d_hits(taichi_cpu, room):
    mesh = textured_room_mesh(room)
    camera, lighting = PanoramaCamera(), Lighting()
    poses = np.array([[1.0, 1.0, 0.3], [3.0, 2.5, 2.0], [5.5, 4.5, -2.5]])
    pano = PanoramaRenderer(mesh, camera, lighting).render(poses)
    origins, directions = camera_rays(poses, camera)
    t, ids, uvs = open3d_cast(room, origins.reshape(-1, 3), directions.reshape(-1, 3))
    depth = pano.depth.reshape(-1)
    np.testing.assert_array_equal(np.isfinite(depth), ids >= 0)
    hit = ids >= 0
    np.testing.assert_allclose(depth[hit], t[hit], rtol=1e-4)

    d = directions.reshape(-1, 3)[hit].astype(np.float64)
    cosine = np.abs(np.sum(mesh.face_normals()[ids[hit]] * d, axis=1)) / np.linalg.norm(d, axis=1)
    shade = np.minimum(lighting.ambient + lighting.diffuse * cosine, 1.0)
    expected = np.floor(255 * mesh.color_at(ids[hit], uvs[hit]) * shade[:, None] + 0.5)
    rgb = pano.rgb.reshape(-1, 3)
    close = np.all(np.abs(rgb[hit] - expected) <= 1, axis=1)
    assert close.mean() >= 0.995  # the rest sit on texel borders, where Open3D's u, v differ
    assert np.all(rgb[~hit] == 0)


def test_a_batch_renders_like_single_poses(taichi_cpu, room):
    renderer = PanoramaRenderer(textured_room_mesh(room), PanoramaCamera(width=20, height=12))
    poses = np.array([[1.0, 1.0, 0.3], [3.0, 2.5, 2.0], [5.5, 4.5, -2.5], [2.0, 4.0, 7.0]])
    batch = renderer.render(poses)
    assert batch.rgb.shape == (4, 4, 12, 20, 3) and batch.rgb.dtype == np.uint8
    assert batch.depth.shape == (4, 4, 12, 20) and batch.depth.dtype == np.float32
    for b, pose in enumerate(poses):
        single = renderer.render(pose)
        np.testing.assert_array_equal(single.rgb[0], batch.rgb[b])
        np.testing.assert_array_equal(single.depth[0], batch.depth[b])


def test_compose_image_puts_views_side_by_side_and_depth_beneath():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (4, 6, 5, 3), np.uint8)
    depth = rng.uniform(1, 3, (4, 6, 5)).astype(np.float32)
    depth[2, 1, 3] = np.inf
    image = compose_image(rgb, depth)
    assert image.shape == (12, 20, 3) and image.dtype == np.uint8
    for view in range(4):
        np.testing.assert_array_equal(image[:6, 5 * view : 5 * (view + 1)], rgb[view])
    bottom = image[6:].reshape(6, 4, 5, 3).transpose(1, 0, 2, 3)  # back to (view, row, col)
    np.testing.assert_array_equal(bottom[2, 1, 3], 0)  # a miss is black
    finite = np.isfinite(depth)
    assert np.all(bottom[finite].max(axis=1) > 0)


def test_bad_poses_and_cameras_are_refused(taichi_cpu, room):
    renderer = PanoramaRenderer(soup_mesh(room))
    with pytest.raises(CmnError):
        renderer.render(np.zeros((2, 2)))
    with pytest.raises(CmnError):
        renderer.render(np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(CmnError):
        PanoramaCamera(fov_deg=180.0)
    with pytest.raises(CmnError):
        PanoramaCamera(width=0)
