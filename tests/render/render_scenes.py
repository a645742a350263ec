"""Scenes and the Open3D oracle shared by the renderer's tests."""

import numpy as np


def box_triangles(lo, hi) -> np.ndarray:
    """(12, 3, 3) triangles of the closed axis-aligned box [lo, hi], outward normals."""
    import trimesh

    box = trimesh.creation.box(bounds=np.array([lo, hi], np.float64))
    return np.asarray(box.triangles, np.float32)


def sphere_triangles(center, radius: float, subdivisions: int = 2) -> np.ndarray:
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(sphere.triangles + np.asarray(center), np.float32)


def room_scene(seed: int = 0) -> np.ndarray:
    """A 6 m x 5 m room: floor, four walls, floating boxes and spheres (no two faces coplanar
    and overlapping, so that every ray has one closest triangle), about 3k triangles."""
    rng = np.random.default_rng(seed)
    parts = [
        box_triangles([-0.5, -0.5, -0.1], [6.5, 5.5, 0.0]),  # floor
        box_triangles([-0.5, -0.5, 0.0], [6.5, -0.1, 2.4]),  # south wall
        box_triangles([-0.5, 5.1, 0.0], [6.5, 5.5, 2.5]),  # north wall
        box_triangles([-0.5, -0.1, 0.0], [-0.1, 5.1, 2.3]),  # west wall
        box_triangles([6.1, -0.1, 0.0], [6.5, 5.1, 2.2]),  # east wall
    ]
    for _ in range(25):
        size = rng.uniform(0.2, 0.9, 3)
        corner = np.array([rng.uniform(0.1, 5.9 - size[0]), rng.uniform(0.1, 4.9 - size[1]), 0])
        corner[2] = rng.uniform(0.01, 0.5)
        parts.append(box_triangles(corner, corner + size))
    for _ in range(8):
        center = [rng.uniform(0.5, 5.5), rng.uniform(0.5, 4.5), rng.uniform(0.3, 1.8)]
        parts.append(sphere_triangles(center, rng.uniform(0.1, 0.35), subdivisions=3))
    return np.concatenate(parts)


def random_directions(rng: np.random.Generator, count: int) -> np.ndarray:
    d = rng.normal(size=(count, 3))
    return (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)


def open3d_cast(triangles: np.ndarray, origins: np.ndarray, directions: np.ndarray):
    """Open3D's RaycastingScene (Embree) on the same triangles and rays: (t, ids, uvs), with
    id -1 and t inf on a miss."""
    from cmn_taichi.open3d_loader import import_open3d

    o3d = import_open3d()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(triangles, np.float32).reshape(-1, 3)),
        o3d.core.Tensor(np.arange(3 * len(triangles), dtype=np.uint32).reshape(-1, 3)),
    )
    rays = np.concatenate([origins, directions], axis=1).astype(np.float32)
    result = scene.cast_rays(o3d.core.Tensor(rays))
    t = result["t_hit"].numpy()
    ids = result["primitive_ids"].numpy().astype(np.int64)
    ids[~np.isfinite(t)] = -1
    return t, ids, result["primitive_uvs"].numpy()


def soup_mesh(triangles, face_materials=None, materials=None, vertex_colors=None, uv=None):
    """A TriangleMesh whose faces are the given (F, 3, 3) triangles, each with its own three
    vertices; white vertex colours, zero UVs and one white material unless given."""
    from cmn_taichi.scene.mesh import Material, TriangleMesh

    triangles = np.asarray(triangles, np.float32)
    n = len(triangles)
    return TriangleMesh(
        vertices=triangles.reshape(-1, 3),
        faces=np.arange(3 * n, dtype=np.int32).reshape(n, 3),
        vertex_colors=np.ones((3 * n, 3), np.float32) if vertex_colors is None else vertex_colors,
        uv=np.zeros((3 * n, 2), np.float32) if uv is None else uv,
        face_materials=np.zeros(n, np.int32) if face_materials is None else face_materials,
        materials=materials or [Material("white", np.ones(3, np.float32))],
        source="test",
    )


def quad(corner, edge_u, edge_v) -> np.ndarray:
    """(2, 3, 3) triangles of the parallelogram corner + [0, 1] edge_u + [0, 1] edge_v."""
    p0 = np.asarray(corner, np.float64)
    p1, p2, p3 = p0 + edge_u, p0 + edge_u + edge_v, p0 + edge_v
    return np.array([[p0, p1, p2], [p0, p2, p3]], np.float32)
