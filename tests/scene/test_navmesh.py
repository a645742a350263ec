"""Habitat navmeshes: files written from the format, read back to their known polygons, and
navigability and the top-down view against worked examples of Habitat's rules."""

import numpy as np
import pytest
from navmesh_files import Poly, Tile, square, write_navmesh

from cmn_taichi.errors import CmnError
from cmn_taichi.scene import habitat_frame
from cmn_taichi.scene.navmesh import read_navmesh


@pytest.fixture
def room(tmp_path):
    """A 4 x 3 m floor at y = 0 in two polygons, an unwalkable and an off-mesh polygon beside
    it, a zero-area sliver, and the scene's bounds (wider than the floor) in the tile header."""
    polys = [
        square(0, 0, 2, 3),
        square(2, 0, 4, 3),
        square(5, 0, 6, 1, flags=0x04),  # disabled: not walkable
        Poly([(7, 0, 0), (7, 0, 1)], off_mesh=True),
        Poly([(8, 0, 0), (8, 0, 1), (8, 0, 2)]),  # three corners in a line: no area
    ]
    tile = Tile(polys, bounds=((-0.5, -0.1, -0.5), (9.0, 2.5, 3.5)))
    return write_navmesh(tmp_path / "room.navmesh", [tile])


def test_the_walkable_polygons_and_the_bounds_are_read(room):
    mesh = read_navmesh(room)
    assert len(mesh.polygons) == 2
    np.testing.assert_array_equal(
        mesh.polygons[1].corners[:, [0, 2]], [[2, 0], [2, 3], [4, 3], [4, 0]]
    )
    np.testing.assert_array_equal(mesh.bounds[0], np.float32([-0.5, -0.1, -0.5]))
    np.testing.assert_array_equal(mesh.bounds[1], np.float32([9.0, 2.5, 3.5]))
    assert mesh.version == 1 and mesh.settings is None
    assert mesh.polygons[0].area == pytest.approx(6.0)


def test_version_2_files_carry_their_settings(tmp_path):
    path = write_navmesh(tmp_path / "v2.navmesh", [Tile([square(0, 0, 1, 1)])], version=2)
    mesh = read_navmesh(path)
    assert mesh.version == 2
    assert mesh.settings["agent_radius"] == pytest.approx(0.1)
    assert mesh.settings["cell_size"] == pytest.approx(0.05)
    assert mesh.settings["filter_ledge_spans"] is True


def test_navigable_within_habitats_tolerances(room):
    """Over the floor within 0.5 m of it; beside it within 1 cm; nothing over the disabled
    polygon or the off-mesh connection."""
    mesh = read_navmesh(room)
    points = {
        (1.0, 0.0, 1.0): True,
        (3.0, 0.45, 2.9): True,
        (1.0, 0.55, 1.0): False,
        (1.0, -0.45, 1.0): True,
        (4.008, 0.0, 1.5): True,  # 8 mm beyond the floor's edge
        (4.012, 0.0, 1.5): False,
        (2.0, 0.0, -0.006): True,
        (5.5, 0.0, 0.5): False,  # over the disabled polygon
        (7.0, 0.0, 0.5): False,
        (8.0, 0.0, 1.0): False,
    }
    got = mesh.is_navigable(np.array(list(points)))
    assert got.tolist() == list(points.values())


def test_the_nearest_polygon_decides_as_detours_find_nearest_poly(tmp_path):
    """A point 0.45 m over the floor (0.25 m beyond the 0.2 m climb) has a platform 0.45 m up
    only 0.2 m away: the platform is nearer (0.2^2 < 0.25^2), its nearest point 0.2 m off, so
    the point is not navigable, though the floor under it is within 0.5 m."""
    floor = square(0, 0, 4, 4)
    platform = square(2.2, 0, 3, 1, y=0.45)
    mesh = read_navmesh(write_navmesh(tmp_path / "p.navmesh", [Tile([floor, platform])]))
    assert mesh.is_navigable([[2.0, 0.45, 0.5], [1.0, 0.45, 0.5], [2.5, 0.45, 0.5]]).tolist() == [
        False,  # the platform is nearest, 0.2 m away
        True,  # 1.2 m from the platform: the floor is nearest
        True,  # on the platform
    ]


def test_heights_come_from_the_detail_mesh(tmp_path):
    """A polygon whose detail vertex rises 0.3 m at its centre: 0.7 m over its corners' plane
    at the centre is 0.4 m over the detail surface, navigable; at a corner it is not."""
    hump = square(0, 0, 2, 2)
    hump.centre = (1.0, 0.3, 1.0)
    mesh = read_navmesh(write_navmesh(tmp_path / "h.navmesh", [Tile([hump])]))
    assert mesh.is_navigable([[1.0, 0.7, 1.0], [0.05, 0.7, 0.05]]).tolist() == [True, False]
    heights = mesh.navigable_heights([[1.0, 0.7, 1.0], [0.5, 0.0, 1.0], [0.05, 0.7, 0.05]])
    np.testing.assert_allclose(heights[:2], [0.3, 0.15], atol=1e-6)  # on the fan's faces
    assert np.isnan(heights[2])


def test_two_floors_are_two_levels_and_each_is_navigable_at_its_height(tmp_path):
    ground = Tile([square(0, 0, 6, 5)])
    upstairs = Tile([square(0, 0, 3, 5, y=2.8)])
    mesh = read_navmesh(write_navmesh(tmp_path / "two.navmesh", [ground, upstairs]))
    levels = mesh.levels()
    assert [round(level.height, 2) for level in levels] == [0.0, 2.8]
    assert [round(level.area, 1) for level in levels] == [30.0, 15.0]
    assert mesh.is_navigable([[1, 0, 1], [1, 2.8, 1], [1, 1.4, 1], [5, 2.8, 1]]).tolist() == [
        True,
        True,
        False,
        False,
    ]


def test_the_topdown_view_samples_as_habitats_loop(room):
    """int(span / mpp) samples along each axis from the bounds' minimum corner, stepped by
    float32 addition; a sample is free where it lies on the floor or within 1 cm of it."""
    mesh = read_navmesh(room)
    mpp = 0.1
    grid, xs, zs = mesh.topdown_view(mpp, height=float(mesh.bounds[0][1]))
    span_x = np.float32(9.0) - np.float32(-0.5)
    assert len(xs) == int(span_x / np.float32(mpp))  # float32 division, as in C++
    expected, current = [], np.float32(-0.5)
    for _ in range(len(xs)):
        expected.append(current)
        current = np.float32(current + np.float32(mpp))
    np.testing.assert_array_equal(xs, np.array(expected, np.float32))
    assert grid.shape == (len(zs), len(xs))
    x, z = np.meshgrid(xs.astype(float), zs.astype(float))
    outside = np.hypot(np.maximum(0, np.maximum(-x, x - 4)), np.maximum(0, np.maximum(-z, z - 3)))
    np.testing.assert_array_equal(grid, outside <= 0.01)


def test_bad_files_get_one_clear_error(tmp_path):
    with pytest.raises(CmnError, match="not found"):
        read_navmesh(tmp_path / "none.navmesh")
    junk = tmp_path / "junk.navmesh"
    junk.write_bytes(b"not a navmesh at all, just some bytes here")
    with pytest.raises(CmnError, match="not a Habitat navmesh"):
        read_navmesh(junk)
    good = write_navmesh(tmp_path / "good.navmesh", [Tile([square(0, 0, 1, 1)])])
    cut = tmp_path / "cut.navmesh"
    cut.write_bytes(good.read_bytes()[:-40])
    with pytest.raises(CmnError, match="cut short or corrupt"):
        read_navmesh(cut)


def test_the_frames_turn_both_ways():
    """Habitat's -z is our north and its +y our up; a heading survives the quaternion."""
    np.testing.assert_allclose(habitat_frame.from_habitat([[1.0, 2.0, -3.0]]), [[1.0, 3.0, 2.0]])
    rng = np.random.default_rng(0)
    p = rng.normal(size=(20, 3))
    np.testing.assert_allclose(habitat_frame.to_habitat(habitat_frame.from_habitat(p)), p)
    assert habitat_frame.heading_from_rotation([0, 0, 0, 1]) == pytest.approx(
        np.pi / 2
    )  # -z: north
    for heading in rng.uniform(0, 2 * np.pi, 10):
        q = habitat_frame.rotation_from_heading(heading)
        assert habitat_frame.heading_from_rotation(q) == pytest.approx(heading)
    # a quarter turn left about +y looks along -x: west
    s = np.sqrt(0.5)
    assert habitat_frame.heading_from_rotation([0, s, 0, s]) == pytest.approx(np.pi)


def test_navigability_matches_detours_rules_point_by_point(tmp_path):
    """Random navmeshes (convex polygons of 3-6 corners on floors 0, 0.15, 0.45 and 2.8 m up,
    overlapping, some with a raised or sunk detail vertex) against a plain per-point transcript
    of Detour's findNearestPoly and Habitat's isNavigable that searches every polygon in the
    query box: the same answer at random points and at points within 2 cm of edges."""
    from detour_oracle import is_navigable as oracle

    rng = np.random.default_rng(7)
    for trial in range(4):
        polys = []
        for _ in range(25):
            n = int(rng.integers(3, 7))
            centre = rng.uniform(0, 6, 2)
            y = float(rng.choice([0.0, 0.15, 0.45, 2.8]) + rng.normal(0, 0.01))
            angles = np.sort(rng.uniform(0, 2 * np.pi, n))
            radius = rng.uniform(0.3, 1.2)
            corners = [
                (centre[0] + radius * np.cos(a), y, centre[1] + radius * np.sin(a)) for a in angles
            ]
            poly = Poly(corners)
            if rng.random() < 0.4:
                poly.centre = (float(centre[0]), y + float(rng.normal(0, 0.15)), float(centre[1]))
            polys.append(poly)
        mesh = read_navmesh(write_navmesh(tmp_path / f"r{trial}.navmesh", [Tile(polys)]))
        points = [
            np.append(rng.uniform(-1, 7, 1), [rng.uniform(-0.6, 3.4), rng.uniform(-1, 7)])
            for _ in range(300)
        ]
        for polygon in mesh.polygons[:10]:  # beside edges, within the 1 cm tolerance and beyond
            for a, b in polygon.edges[polygon.boundary][:3].astype(float):
                t = rng.uniform()
                on = a + t * (b - a)
                normal = np.array([b[2] - a[2], 0.0, a[0] - b[0]])
                normal /= np.linalg.norm(normal) + 1e-12
                for offset in (-0.02, -0.009, 0.009, 0.02):
                    points.append(on + offset * normal + [0, rng.uniform(-0.3, 0.3), 0])
        points = np.array(points)
        got = mesh.is_navigable(points)
        want = [oracle(mesh, p) for p in points]
        assert got.tolist() == want, f"trial {trial}: {np.flatnonzero(got != np.array(want))}"
        assert 0.1 < np.mean(want) < 0.9  # both answers occur
