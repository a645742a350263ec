"""The loader against files written by trimesh and by Open3D, in every format and up axis."""

import numpy as np
import pytest
import trimesh
from helpers import flatten, room_scene, rotate_to_up
from PIL import Image

from cmn_taichi.errors import CmnError
from cmn_taichi.open3d_loader import import_open3d
from cmn_taichi.scene.loading import load_mesh

o3d = import_open3d()


def _unique_rows(a: np.ndarray) -> np.ndarray:
    return np.unique(np.round(np.asarray(a, dtype=np.float64), 4), axis=0)


@pytest.mark.parametrize("suffix", [".glb", ".obj", ".ply"])
@pytest.mark.parametrize("up", ["y", "z", "x"])
def test_trimesh_files_in_every_up_axis_come_back_z_up(tmp_path, suffix, up):
    room = flatten(room_scene())
    path = tmp_path / f"room{suffix}"
    rotate_to_up(room, up).export(path)
    mesh = load_mesh(path, up=up)
    assert mesh.up_axis == up
    assert mesh.num_faces == len(room.faces)
    np.testing.assert_allclose(mesh.bounds, room.bounds, atol=1e-5)
    np.testing.assert_allclose(
        _unique_rows(mesh.vertices),
        _unique_rows(room.vertices),
        atol=1e-4,
    )


def _open3d_room(width: float, depth: float, height: float = 2.5) -> o3d.geometry.TriangleMesh:
    """A z-up room of Open3D boxes: a floor slab and four 0.12 m walls, no ceiling."""
    parts = [((width, depth, 0.02), (0.0, 0.0, -0.02))]
    parts += [
        ((width, 0.12, height), (0.0, -0.12, 0.0)),
        ((width, 0.12, height), (0.0, depth, 0.0)),
    ]
    parts += [
        ((0.12, depth, height), (-0.12, 0.0, 0.0)),
        ((0.12, depth, height), (width, 0.0, 0.0)),
    ]
    room = o3d.geometry.TriangleMesh()
    for (w, d, h), corner in parts:
        room += o3d.geometry.TriangleMesh.create_box(w, d, h).translate(corner)
    return room


_UP_ROTATION = {  # z-up -> this up axis, as rotate_to_up
    "z": np.eye(3),
    "y": np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float),
    "x": np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float),
}


@pytest.mark.parametrize("suffix", [".glb", ".obj", ".ply"])
@pytest.mark.parametrize("up", ["y", "z", "x"])
@pytest.mark.parametrize(("width", "depth", "table"), [(6.0, 4.0, False), (4.0, 3.0, True)])
def test_auto_up_reads_the_geometry_of_trimesh_rooms(tmp_path, suffix, up, width, depth, table):
    # a room without a ceiling: its walls face along a horizontal axis with more area than
    # its floor, so only the storey height tells the axes apart (6 x 4 x 2.5 m: the room)
    room = flatten(room_scene(width=width, depth=depth, table=table))
    path = tmp_path / f"room{suffix}"
    rotate_to_up(room, up).export(path)
    mesh = load_mesh(path)
    assert mesh.up_axis == up and mesh.up_reason.startswith("auto: ")
    np.testing.assert_allclose(mesh.bounds, room.bounds, atol=1e-5)


@pytest.mark.parametrize("suffix", [".glb", ".obj", ".ply"])
@pytest.mark.parametrize("up", ["y", "z"])
def test_auto_up_reads_the_geometry_of_open3d_rooms(tmp_path, suffix, up):
    room = _open3d_room(5.0, 3.5)
    room.rotate(_UP_ROTATION[up], center=(0.0, 0.0, 0.0))
    path = tmp_path / f"room{suffix}"
    assert o3d.io.write_triangle_mesh(str(path), room)
    mesh = load_mesh(path)
    assert mesh.up_axis == up, mesh.up_reason
    np.testing.assert_allclose(mesh.bounds[:, 2], [-0.02, 2.5], atol=1e-5)


def test_a_z_up_glb_house_is_read_z_up(tmp_path):
    """Habitat takes gravity along -z for the .glb scenes of Gibson and Matterport3D: a house
    written z-up in a .glb is read z-up, whatever glTF's specification says."""
    from cmn_taichi.scene.houses import generate_house

    house = generate_house(3001, "z_up")
    path = tmp_path / "z_up.glb"
    house.scene.export(path)  # the world frame as it is: z up
    mesh = load_mesh(path)
    assert mesh.up_axis == "z", mesh.up_reason
    x0, y0, x1, y1 = house.info["bounds"]
    np.testing.assert_allclose(mesh.bounds[:, :2], [[x0, y0], [x1, y1]], atol=1e-4)


def test_a_house_in_millimetres_is_refused_with_its_likely_unit_or_scaled(tmp_path):
    room = flatten(room_scene(width=6.0, depth=4.0))
    millimetres = room.copy()
    millimetres.vertices = room.vertices * 1000.0
    millimetres.export(tmp_path / "mm.ply")
    with pytest.raises(CmnError, match="--units mm"):
        load_mesh(tmp_path / "mm.ply")
    mesh = load_mesh(tmp_path / "mm.ply", units="mm")
    np.testing.assert_allclose(mesh.bounds, room.bounds, atol=1e-4)
    with pytest.raises(CmnError, match="unknown units"):
        load_mesh(tmp_path / "mm.ply", units="inch")


def test_a_house_at_surveyed_coordinates_is_recentred_and_keeps_its_geometry(tmp_path):
    from cmn_taichi.scene.navigable import compute_navigable_space

    room = flatten(room_scene(width=6.0, depth=4.0))
    shift = np.array([512_345.678, 4_101_234.567, 0.0])  # UTM-like
    far = room.copy()
    far.vertices = room.vertices + shift
    far.export(tmp_path / "far.obj")  # text, all digits (trimesh writes .ply in float32)
    room.export(tmp_path / "near.obj")
    near_mesh, far_mesh = load_mesh(tmp_path / "near.obj"), load_mesh(tmp_path / "far.obj")
    centre = (room.bounds[0] + room.bounds[1]) / 2
    np.testing.assert_allclose(far_mesh.offset[:2], shift[:2] + centre[:2], atol=1e-3)
    # float32 at 4,100 km resolves 0.5 m; recentred, the room is intact to a millimetre
    np.testing.assert_allclose(
        far_mesh.bounds + far_mesh.offset - shift, near_mesh.bounds, atol=1e-3
    )
    near_space, far_space = compute_navigable_space(near_mesh), compute_navigable_space(far_mesh)
    assert abs(int(near_space.navigable.sum()) - int(far_space.navigable.sum())) <= 4


def test_a_box_seen_from_outside_and_walls_without_a_floor_have_no_floor(tmp_path):
    from cmn_taichi.scene.navigable import compute_navigable_space

    box = o3d.geometry.TriangleMesh.create_box(6.0, 4.0, 2.5)  # outward normals: a roof on top
    assert o3d.io.write_triangle_mesh(str(tmp_path / "box.ply"), box)
    with pytest.raises(CmnError, match="no floor"):
        compute_navigable_space(load_mesh(tmp_path / "box.ply", up="z"))
    walls = trimesh.Scene()
    for name, geometry in room_scene(table=False).geometry.items():
        if name != "floor":
            walls.add_geometry(geometry, geom_name=name)
    flatten(walls).export(tmp_path / "walls.obj")
    with pytest.raises(CmnError, match="no floor"):
        compute_navigable_space(load_mesh(tmp_path / "walls.obj", up="z"))


@pytest.mark.parametrize("suffix", [".glb", ".obj", ".ply"])
def test_open3d_files_keep_vertex_colours(tmp_path, suffix):
    box = o3d.geometry.TriangleMesh.create_box(2.0, 3.0, 1.0)
    colors = np.random.default_rng(0).uniform(0, 1, size=(8, 3))
    box.vertex_colors = o3d.utility.Vector3dVector(colors)
    path = tmp_path / f"box{suffix}"
    assert o3d.io.write_triangle_mesh(str(path), box)
    mesh = load_mesh(path, up="z")
    assert mesh.num_faces == 12
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 0], [2, 3, 1]], atol=1e-6)
    # every loaded vertex carries the colour Open3D gave the vertex at that position
    original = {
        tuple(np.round(p, 4)): c for p, c in zip(np.asarray(box.vertices), colors, strict=True)
    }
    for p, c in zip(mesh.vertices, mesh.vertex_colors, strict=True):
        np.testing.assert_allclose(c, original[tuple(np.round(p, 4))], atol=1 / 255 + 1e-6)


def _textured_quad() -> trimesh.Trimesh:
    """A 1 x 1 quad in the z = 0 plane whose texture is red on its top half, blue below."""
    texture = np.zeros((8, 8, 3), dtype=np.uint8)
    texture[:4] = [255, 0, 0]
    texture[4:] = [0, 0, 255]
    material = trimesh.visual.material.PBRMaterial(baseColorTexture=Image.fromarray(texture))
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    return trimesh.Trimesh(vertices, [[0, 1, 2], [0, 2, 3]], visual=visual, process=False)


@pytest.mark.parametrize("suffix", [".glb", ".obj"])
def test_textures_are_sampled_at_uvs(tmp_path, suffix):
    path = tmp_path / f"quad{suffix}"
    _textured_quad().export(path)
    mesh = load_mesh(path, up="z")
    assert mesh.materials[0].texture is not None
    # face 0 is (v0, v1, v2); barycentric (u, v) -> point (1-u-v) v0 + u v1 + v v2
    near_top = mesh.color_at(np.array([0]), np.array([[0.1, 0.85]]))  # y = 0.85
    near_bottom = mesh.color_at(np.array([0]), np.array([[0.8, 0.1]]))  # y = 0.1
    np.testing.assert_allclose(near_top[0], [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(near_bottom[0], [0, 0, 1], atol=1e-6)


def test_material_base_colour_and_scene_graph_transforms(tmp_path):
    scene = trimesh.Scene()
    box = trimesh.creation.box([1, 1, 1])
    box.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(baseColorFactor=[255, 128, 0, 255])
    )
    moved = trimesh.transformations.translation_matrix([5.0, 0.0, 2.0])
    scene.add_geometry(box, node_name="a", transform=moved)
    scene.add_geometry(box, node_name="b")  # the same geometry instanced twice
    scene.export(tmp_path / "two.glb")
    mesh = load_mesh(tmp_path / "two.glb", up="y")
    assert mesh.num_faces == 24
    # glTF (x, y, z) -> z-up (x, -z, y): the moved copy sits at x = 5, y = -2
    np.testing.assert_allclose(mesh.bounds, [[-0.5, -2.5, -0.5], [5.5, 0.5, 0.5]], atol=1e-6)
    np.testing.assert_allclose(mesh.materials[0].base_color, [1.0, 128 / 255, 0.0], atol=1e-6)
    color = mesh.color_at(np.arange(3), np.full((3, 2), 1 / 3))
    np.testing.assert_allclose(color, np.tile([1.0, 128 / 255, 0.0], (3, 1)), atol=1e-6)


def test_face_colours_become_per_corner_colours(tmp_path):
    box = trimesh.creation.box([1, 1, 1])
    face_colors = np.zeros((12, 4), dtype=np.uint8)
    face_colors[:, 3] = 255
    face_colors[:6, 0] = 255
    face_colors[6:, 1] = 255
    box.visual.face_colors = face_colors
    box.export(tmp_path / "box.ply")
    mesh = load_mesh(tmp_path / "box.ply", up="z")
    colors = mesh.color_at(np.arange(12), np.full((12, 2), 1 / 3))
    np.testing.assert_allclose(colors[:6], np.tile([1, 0, 0], (6, 1)), atol=1e-6)
    np.testing.assert_allclose(colors[6:], np.tile([0, 1, 0], (6, 1)), atol=1e-6)


def test_missing_corrupt_empty_and_unsupported_files_are_clear_errors(tmp_path):
    with pytest.raises(CmnError, match="not found"):
        load_mesh(tmp_path / "nothing.glb")
    (tmp_path / "bad.glb").write_bytes(b"this is not a glb file")
    with pytest.raises(CmnError, match="cannot read mesh"):
        load_mesh(tmp_path / "bad.glb")
    (tmp_path / "empty.obj").write_text("# no geometry\n")
    with pytest.raises(CmnError, match="(no triangles|cannot read)"):
        load_mesh(tmp_path / "empty.obj")
    (tmp_path / "points.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n"
    )
    with pytest.raises(CmnError, match="(no triangles|cannot read)"):
        load_mesh(tmp_path / "points.ply")
    (tmp_path / "house.stl").write_text("solid x\nendsolid x\n")
    with pytest.raises(CmnError, match="unsupported"):
        load_mesh(tmp_path / "house.stl")
    with pytest.raises(CmnError, match="up axis"):
        load_mesh(tmp_path / "bad.glb", up="w")
