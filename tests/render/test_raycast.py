"""The Taichi ray caster against Open3D's RaycastingScene (Embree) and hand-worked hits."""

import numpy as np
import pytest
from render_scenes import box_triangles, open3d_cast, random_directions, room_scene

from cmn_taichi.errors import CmnError
from cmn_taichi.render.panorama import PanoramaCamera, camera_rays
from cmn_taichi.render.raycast import PACKET_SIZE, RayCaster


def assert_matches_open3d(triangles, origins, directions, min_agreement=0.999):
    hits = RayCaster(triangles).cast(origins, directions)
    t_ref, id_ref, uv_ref = open3d_cast(triangles, origins, directions)
    same = hits.triangle == id_ref
    assert same.mean() >= min_agreement, f"ids agree on {same.mean():.5f}"
    hit = same & (id_ref >= 0)
    np.testing.assert_allclose(hits.t[hit], t_ref[hit], rtol=1e-4)
    np.testing.assert_allclose(hits.barycentric[hit], uv_ref[hit], atol=1e-3)
    assert np.all(np.isinf(hits.t[hits.triangle < 0]))
    return hits, id_ref


def test_random_rays_in_a_room(taichi_cpu, room):
    rng = np.random.default_rng(0)
    origins = rng.uniform([0, 0, 0.05], [6, 5, 2.2], size=(20000, 3)).astype(np.float32)
    _, id_ref = assert_matches_open3d(room, origins, random_directions(rng, len(origins)))
    assert 0.5 < np.mean(id_ref >= 0) < 1.0  # some rays escape over the walls


def test_panorama_rays_in_a_room(taichi_cpu, room):
    poses = np.array([[1.0, 1.0, 0.3], [3.0, 2.5, 2.0], [5.5, 4.5, -2.5], [0.5, 4.0, 1.2]])
    origins, directions = camera_rays(poses, PanoramaCamera())
    assert_matches_open3d(room, origins.reshape(-1, 3), directions.reshape(-1, 3))


def test_other_seeds_and_leaf_sizes(taichi_cpu):
    rng = np.random.default_rng(1)
    for seed, leaf in ((5, 1), (6, 8)):
        triangles = room_scene(seed)
        origins = rng.uniform([0, 0, 0.05], [6, 5, 2.0], size=(3000, 3)).astype(np.float32)
        directions = random_directions(rng, len(origins))
        hits = RayCaster(triangles, max_leaf_size=leaf).cast(origins, directions)
        _, id_ref, _ = open3d_cast(triangles, origins, directions)
        assert np.mean(hits.triangle == id_ref) >= 0.999


def test_rays_grazing_box_edges(taichi_cpu):
    """Rays aimed 0.1 mm inside a face of a 1 m box from its edge (they hit that face), or
    0.1 mm beyond the edge (they miss the box), from in front of the face and behind the
    plane of the face across the edge."""
    rng = np.random.default_rng(2)
    triangles = box_triangles([0, 0, 0], [1, 1, 1])
    n = 4000
    axes = np.array([(f, g) for f in range(3) for g in range(3) if f != g])[rng.integers(6, size=n)]
    normal_f = np.zeros((n, 3))  # outward normal of the face aimed at
    normal_g = np.zeros((n, 3))  # outward normal of the face across the edge
    rows = np.arange(n)
    normal_f[rows, axes[:, 0]] = rng.choice([-1.0, 1.0], n)
    normal_g[rows, axes[:, 1]] = rng.choice([-1.0, 1.0], n)
    along = np.cross(normal_f, normal_g)
    edge_point = 0.5 + 0.5 * (normal_f + normal_g) + rng.uniform(-0.45, 0.45, (n, 1)) * along
    inside = rng.random(n) < 0.5
    target = edge_point + np.where(inside, -1e-4, 1e-4)[:, None] * normal_g
    origins = target + 3.0 * (
        rng.uniform(0.3, 1.0, (n, 1)) * normal_f
        - rng.uniform(0.3, 1.0, (n, 1)) * normal_g
        + rng.uniform(-0.5, 0.5, (n, 1)) * along
    )
    origins, directions = origins.astype(np.float32), (target - origins).astype(np.float32)
    hits, id_ref = assert_matches_open3d(triangles, origins, directions)
    np.testing.assert_array_equal(hits.triangle >= 0, inside)
    np.testing.assert_allclose(hits.t[inside], 1.0, rtol=1e-4)


def test_rays_skimming_a_face(taichi_cpu):
    """Rays parallel to a box's top face, 0.1 mm above it or below it."""
    rng = np.random.default_rng(3)
    triangles = box_triangles([0, 0, 0], [1, 1, 1])
    n = 2000
    height = 1.0 + rng.choice([-1e-4, 1e-4], n)
    angle = rng.uniform(0, 2 * np.pi, n)
    target = np.stack([rng.uniform(0.1, 0.9, n), rng.uniform(0.1, 0.9, n), height], axis=1)
    directions = np.stack([np.cos(angle), np.sin(angle), np.zeros(n)], axis=1)
    origins = target - 3.0 * directions
    hits, id_ref = assert_matches_open3d(
        triangles, origins.astype(np.float32), directions.astype(np.float32)
    )
    np.testing.assert_array_equal(id_ref >= 0, height < 1.0)


def test_rays_from_inside_a_closed_box_hit_its_walls(taichi_cpu):
    rng = np.random.default_rng(4)
    lo, hi = np.array([1.0, 2.0, 3.0]), np.array([1.8, 2.6, 3.9])  # above the room
    triangles = np.concatenate([box_triangles(lo, hi), room_scene(0)])
    origins = rng.uniform(lo + 0.01, hi - 0.01, size=(5000, 3))
    directions = random_directions(rng, len(origins)).astype(np.float64)
    # Hand-worked: the exit distance through the nearest of the six faces.
    with np.errstate(divide="ignore"):
        t_exit = np.where(directions > 0, (hi - origins) / directions, (lo - origins) / directions)
    expected = t_exit.min(axis=1)
    hits = RayCaster(triangles).cast(origins.astype(np.float32), directions.astype(np.float32))
    assert np.all(hits.triangle >= 0) and np.all(hits.triangle < 12)
    np.testing.assert_allclose(hits.t, expected, rtol=1e-4, atol=1e-6)
    assert_matches_open3d(triangles, origins.astype(np.float32), directions.astype(np.float32))


def test_rays_that_miss_everything(taichi_cpu, room):
    rng = np.random.default_rng(5)
    directions = random_directions(rng, 1000)
    directions[:, 2] = np.abs(directions[:, 2]) + 0.1  # upwards, from above the walls
    origins = rng.uniform([0, 0, 3], [6, 5, 4], size=(1000, 3)).astype(np.float32)
    hits = RayCaster(room).cast(origins, directions)
    np.testing.assert_array_equal(hits.triangle, -1)
    assert np.all(np.isinf(hits.t))
    np.testing.assert_array_equal(hits.barycentric, 0.0)


def test_t_max_cuts_hits_off(taichi_cpu):
    triangles = box_triangles([0, 0, 0], [1, 1, 1])
    origins = np.array([[-2.0, 0.5, 0.5], [-2.0, 0.5, 0.5]], np.float32)
    directions = np.array([[1.0, 0, 0], [2.0, 0, 0]], np.float32)
    caster = RayCaster(triangles)
    np.testing.assert_allclose(caster.cast(origins, directions).t, [2.0, 1.0], rtol=1e-6)
    hits = caster.cast(origins, directions, t_max=1.5)
    np.testing.assert_array_equal(hits.triangle >= 0, [False, True])


def test_one_triangle_by_hand(taichi_cpu):
    triangle = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], np.float32)
    origins = np.array([[0.25, 0.125, 1.0], [0.75, 0.75, 1.0], [0.1, 0.1, -1.0]], np.float32)
    directions = np.array([[0, 0, -1.0], [0, 0, -1.0], [0, 0, -1.0]], np.float32)
    hits = RayCaster(triangle).cast(origins, directions)
    np.testing.assert_array_equal(hits.triangle, [0, -1, -1])
    np.testing.assert_allclose(hits.t[0], 1.0, rtol=1e-6)
    np.testing.assert_allclose(hits.barycentric[0], [0.25, 0.125], atol=1e-6)


def test_degenerate_triangles_never_hit_and_change_nothing(taichi_cpu, room):
    rng = np.random.default_rng(6)
    origins = rng.uniform([0, 0, 0.05], [6, 5, 2.2], size=(4000, 3)).astype(np.float32)
    directions = random_directions(rng, len(origins))
    # Zero-area triangles where the rays go: repeated corners, and corners on one line.
    points = origins[:300] + 0.5 * directions[:300]
    repeated = np.repeat(points[:150, None], 3, axis=1)
    line = points[150:, None] + np.array([[0.0], [0.3], [0.7]]) * directions[150:300, None]
    degenerate = np.concatenate([repeated, line]).astype(np.float32)
    triangles = np.concatenate([room, degenerate])
    hits = RayCaster(triangles).cast(origins, directions)
    assert not np.any(hits.triangle >= len(room))
    _, id_ref, _ = open3d_cast(room, origins, directions)
    assert np.mean(hits.triangle == id_ref) >= 0.999
    only_degenerate = RayCaster(degenerate).cast(origins, directions)
    np.testing.assert_array_equal(only_degenerate.triangle, -1)


def test_empty_mesh_and_odd_batch_sizes(taichi_cpu, room):
    rng = np.random.default_rng(7)
    n = 3 * PACKET_SIZE + 5  # the last packet is short
    origins = rng.uniform([0, 0, 0.05], [6, 5, 2.2], size=(n, 3)).astype(np.float32)
    directions = random_directions(rng, n)
    empty = RayCaster(np.zeros((0, 3, 3), np.float32)).cast(origins, directions)
    np.testing.assert_array_equal(empty.triangle, -1)
    assert_matches_open3d(room, origins, directions, min_agreement=1.0)
    assert RayCaster(room).cast(origins[:0], directions[:0]).t.shape == (0,)


def test_direction_length_scales_t(taichi_cpu, room):
    rng = np.random.default_rng(8)
    origins = rng.uniform([0, 0, 0.05], [6, 5, 2.2], size=(500, 3)).astype(np.float32)
    directions = random_directions(rng, 500)
    caster = RayCaster(room)
    unit, double = caster.cast(origins, directions), caster.cast(origins, 2 * directions)
    np.testing.assert_array_equal(unit.triangle, double.triangle)
    np.testing.assert_allclose(double.t, unit.t / 2, rtol=1e-5)


def test_bad_ray_batches_are_refused(taichi_cpu, room):
    caster = RayCaster(room)
    with pytest.raises(CmnError):
        caster.cast(np.zeros((4, 3)), np.ones((5, 3)))
    with pytest.raises(CmnError):
        caster.cast(np.zeros((4, 3)), np.ones((4, 3)), t_max=0.0)
