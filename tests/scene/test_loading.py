"""The loader against files written by trimesh and by Open3D, in every format and up axis."""

import numpy as np
import open3d as o3d
import pytest
import trimesh
from helpers import flatten, room_scene, rotate_to_up
from PIL import Image

from cmn_taichi.errors import CmnError
from cmn_taichi.scene.loading import load_mesh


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


@pytest.mark.parametrize(("suffix", "expected"), [(".glb", "y"), (".obj", "z"), (".ply", "z")])
def test_auto_up_is_y_for_gltf_and_the_flat_axis_otherwise(tmp_path, suffix, expected):
    room = flatten(room_scene(width=6.0, depth=5.0))
    path = tmp_path / f"room{suffix}"
    rotate_to_up(room, expected).export(path)
    mesh = load_mesh(path)  # up="auto"
    assert mesh.up_axis == expected
    np.testing.assert_allclose(mesh.bounds, room.bounds, atol=1e-5)


def test_auto_up_finds_a_y_up_obj_by_its_flat_extent(tmp_path):
    room = flatten(room_scene(width=6.0, depth=5.0))
    rotate_to_up(room, "y").export(tmp_path / "room.obj")
    assert load_mesh(tmp_path / "room.obj").up_axis == "y"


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
