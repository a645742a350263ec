"""Ray-casting speed, side by side: our Taichi ray caster vs Open3D (Embree) vs trimesh.

All contenders trace the same rays (the pixels of 4-view panoramas, 80 x 80 per view) against
the same triangles, in one process, on the same number of CPU threads where they let us choose.
Prints rays per second, our time over Open3D's, how often our hits agree with Open3D's, and the
BVH build time.

    python scripts/bench_raycast.py                       # the bundled house test_00
    python scripts/bench_raycast.py --subdivide 2         # same house, 16 x the triangles
    python scripts/bench_raycast.py --mesh house.glb --json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from cmn_taichi.errors import CmnError  # noqa: E402
from cmn_taichi.scene.mesh import TriangleMesh  # noqa: E402


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mesh", default=None, help="mesh file or bundled house (default test_00)")
    parser.add_argument("--up", choices=("auto", "x", "y", "z"), default="auto")
    parser.add_argument(
        "--subdivide", type=int, default=0, help="split every triangle in 4 this many times"
    )
    parser.add_argument("--batch", type=int, default=32, help="panoramas in the batch (default 32)")
    parser.add_argument("--size", type=int, default=80, help="pixels per view side (default 80)")
    parser.add_argument("--threads", type=int, default=2, help="CPU threads each (default 2)")
    parser.add_argument("--repeats", type=int, default=7, help="timed runs of each (default 7)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random poses")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    return parser.parse_args(argv)


def subdivide(mesh: TriangleMesh, levels: int) -> TriangleMesh:
    """Split every triangle into four at its edge midpoints, ``levels`` times (same surface,
    same colours; the mesh becomes a triangle soup)."""
    tri_xyz = mesh.vertices[mesh.faces]
    tri_rgb = mesh.vertex_colors[mesh.faces]
    tri_uv = mesh.uv[mesh.faces]
    materials = mesh.face_materials
    for _ in range(levels):
        parts = []
        for corners in (tri_xyz, tri_rgb, tri_uv):
            a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
            ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
            parts.append(
                np.stack(
                    [
                        np.stack(t, axis=1)
                        for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))
                    ],
                    axis=1,
                ).reshape(-1, 3, corners.shape[2])
            )
        tri_xyz, tri_rgb, tri_uv = parts
        materials = np.repeat(materials, 4)
    n = tri_xyz.shape[0]
    return TriangleMesh(
        vertices=tri_xyz.reshape(-1, 3).astype(np.float32),
        faces=np.arange(3 * n, dtype=np.int32).reshape(n, 3),
        vertex_colors=tri_rgb.reshape(-1, 3).astype(np.float32),
        uv=tri_uv.reshape(-1, 2).astype(np.float32),
        face_materials=materials.astype(np.int32),
        materials=mesh.materials,
        source=f"{mesh.source} (subdivided x{4**levels})",
        up_axis=mesh.up_axis,
    )


def random_poses(mesh_path: Path | None, mesh: TriangleMesh, count: int, seed: int) -> np.ndarray:
    """Poses inside the rooms of a generated house (from its sidecar), else inside the central
    80% of the mesh's footprint; random headings."""
    from cmn_taichi.scene.catalog import house_info

    rng = np.random.default_rng(seed)
    info = house_info(mesh_path) if mesh_path is not None else None
    if info and info.get("rooms"):
        rooms = np.array([r["bounds"] for r in info["rooms"]], np.float64)  # x0, y0, x1, y1
        pick = rooms[rng.integers(len(rooms), size=count)]
        margin = 0.2
        xy = rng.uniform(
            pick[:, :2] + margin, np.maximum(pick[:, 2:] - margin, pick[:, :2] + margin)
        )
    else:
        lo, hi = mesh.bounds[0, :2], mesh.bounds[1, :2]
        xy = rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), size=(count, 2))
    return np.concatenate([xy, rng.uniform(0, 2 * np.pi, (count, 1))], axis=1)


def timed(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(best, median) wall time of ``fn`` over ``repeats`` runs, after one warm-up run [s]."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times)


def interleaved(contenders: dict[str, Callable[[], object]], repeats: int) -> dict[str, tuple]:
    """Like :func:`timed` for several functions, taking turns so that load on a shared machine
    hits them alike."""
    for fn in contenders.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(repeats):
        for name, fn in contenders.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: (min(t), statistics.median(t)) for name, t in times.items()}


def trimesh_caster(mesh: TriangleMesh):
    """trimesh's ray module on the mesh and its backend: embreex where installed, else its
    NumPy fallback (which needs rtree), else (None, "unavailable")."""
    import trimesh

    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        return RayMeshIntersector(tm), "embreex"
    except ImportError:
        pass
    try:
        import rtree  # noqa: F401  (the NumPy fallback's spatial index)
    except ImportError:
        return None, "unavailable"
    from trimesh.ray.ray_triangle import RayMeshIntersector

    return RayMeshIntersector(tm), "numpy"


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from cmn_taichi.scene.catalog import resolve_house
    from cmn_taichi.scene.loading import load_mesh

    mesh_path = resolve_house(args.mesh)
    mesh = load_mesh(mesh_path, up=args.up)
    if args.subdivide:
        mesh = subdivide(mesh, args.subdivide)
    poses = random_poses(mesh_path, mesh, args.batch, args.seed)

    from cmn_taichi.open3d_loader import import_open3d
    from cmn_taichi.runtime import init_taichi

    o3d = import_open3d()

    init_taichi("cpu", args.threads)  # before the render modules import taichi (stdout stays JSON)
    from cmn_taichi.render.panorama import PanoramaCamera, PanoramaRenderer, camera_rays
    from cmn_taichi.render.raycast import RayCaster

    camera = PanoramaCamera(args.size, args.size)
    caster = RayCaster(mesh.triangles())
    renderer = PanoramaRenderer(mesh, camera, caster=caster)
    start = time.perf_counter()
    renderer.render(poses[:1])
    compile_s = time.perf_counter() - start

    origins, directions = camera_rays(poses, camera)
    origins, directions = origins.reshape(-1, 3), directions.reshape(-1, 3)
    rays_one = 4 * args.size * args.size
    scene = o3d.t.geometry.RaycastingScene(nthreads=args.threads)
    scene.add_triangles(
        o3d.core.Tensor(mesh.vertices.astype(np.float32)),
        o3d.core.Tensor(mesh.faces.astype(np.uint32)),
    )
    o3d_rays = o3d.core.Tensor(np.concatenate([origins, directions], axis=1))
    o3d_one = o3d.core.Tensor(np.concatenate([origins, directions], axis=1)[:rays_one])

    def open3d_batch():
        return scene.cast_rays(o3d_rays, nthreads=args.threads)

    batch = interleaved(
        {
            "ours": lambda: renderer.render(poses),
            "ours_cast": lambda: caster.cast(origins, directions),
            "open3d": open3d_batch,
        },
        args.repeats,
    )
    single = interleaved(
        {
            "ours": lambda: renderer.render(poses[:1]),
            "open3d": lambda: scene.cast_rays(o3d_one, nthreads=args.threads),
        },
        args.repeats,
    )

    # trimesh: the NumPy fallback is far too slow for the batch; it gets one panorama.
    tri_caster, tri_backend = trimesh_caster(mesh)
    tri_rays = origins.shape[0] if tri_backend == "embreex" else rays_one
    tri_mrays = None
    if tri_caster is not None:
        _, tri_median = timed(
            lambda: tri_caster.intersects_first(origins[:tri_rays], directions[:tri_rays]),
            args.repeats if tri_backend == "embreex" else 1,
        )
        tri_mrays = tri_rays / tri_median / 1e6

    reference = open3d_batch()
    ref_t = reference["t_hit"].numpy()
    ref_id = reference["primitive_ids"].numpy().astype(np.int64)
    ref_id[~np.isfinite(ref_t)] = -1
    hits = caster.cast(origins, directions)
    same_id = hits.triangle == ref_id
    # Coincident surfaces (a box on the floor, a face split in two) make ties at equal t.
    with np.errstate(invalid="ignore"):
        tie = np.abs(hits.t - ref_t) <= 1e-4 * ref_t
    both_hit = np.isfinite(ref_t) & np.isfinite(hits.t)
    rel_err = np.abs(hits.t[both_hit] - ref_t[both_hit]) / ref_t[both_hit]
    depth = renderer.render(poses).depth.reshape(-1)
    with np.errstate(invalid="ignore"):
        depth_ok = (np.abs(depth - ref_t) <= 1e-4 * ref_t) | (np.isinf(depth) & np.isinf(ref_t))

    n_batch = origins.shape[0]
    mrays = lambda n, t: n / t / 1e6  # noqa: E731
    result = {
        "mesh": mesh.source,
        "triangles": mesh.num_faces,
        "threads": args.threads,
        "repeats": args.repeats,
        "batch": args.batch,
        "rays_batch": n_batch,
        "rays_single": rays_one,
        "bvh_build_s": caster.build_time_s,
        "first_render_s": compile_s,
        "ours_mrays_per_s": mrays(n_batch, batch["ours"][1]),
        "ours_cast_mrays_per_s": mrays(n_batch, batch["ours_cast"][1]),
        "open3d_mrays_per_s": mrays(n_batch, batch["open3d"][1]),
        "ours_single_mrays_per_s": mrays(rays_one, single["ours"][1]),
        "open3d_single_mrays_per_s": mrays(rays_one, single["open3d"][1]),
        "time_ratio_vs_open3d": batch["ours"][1] / batch["open3d"][1],
        "time_ratio_vs_open3d_best": batch["ours"][0] / batch["open3d"][0],
        "time_ratio_single_vs_open3d": single["ours"][1] / single["open3d"][1],
        "trimesh_backend": tri_backend,
        "trimesh_rays": tri_rays,
        "trimesh_mrays_per_s": tri_mrays,
        "agreement": float(np.mean(same_id | tie)),
        "id_agreement": float(np.mean(same_id)),
        "depth_agreement": float(np.mean(depth_ok)),
        "max_rel_t_error": float(rel_err.max()) if rel_err.size else 0.0,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    r = result
    print(
        f"{r['mesh']}: {r['triangles']} triangles; BVH build {1e3 * r['bvh_build_s']:.0f} ms; "
        f"{args.threads} threads; median of {args.repeats} after a warm-up"
    )
    print(f"  {'':28s} {'1 panorama':>12s} {f'{args.batch} panoramas':>14s}   [Mrays/s]")
    print(
        f"  {'ours (render, shaded)':28s} {r['ours_single_mrays_per_s']:12.2f} "
        f"{r['ours_mrays_per_s']:14.2f}"
    )
    print(f"  {'ours (cast, NumPy rays)':28s} {'':12s} {r['ours_cast_mrays_per_s']:14.2f}")
    print(
        f"  {'Open3D RaycastingScene':28s} {r['open3d_single_mrays_per_s']:12.2f} "
        f"{r['open3d_mrays_per_s']:14.2f}"
    )
    if tri_mrays is None:
        print(f"  {'trimesh':28s} {'unavailable':>12s}   (needs embreex or rtree)")
    else:
        print(
            f"  {'trimesh (' + tri_backend + ', own threads)':28s} {tri_mrays:12.2f} "
            f"{'':14s}   ({tri_rays} rays)"
        )
    print(
        f"  time ours / Open3D: {r['time_ratio_vs_open3d']:.2f} (batch), "
        f"{r['time_ratio_single_vs_open3d']:.2f} (1 panorama)"
    )
    print(
        f"  agreement with Open3D: {100 * r['agreement']:.3f}% of rays (same triangle "
        f"{100 * r['id_agreement']:.3f}%, the rest ties at equal distance); depth "
        f"{100 * r['depth_agreement']:.3f}%; max relative t error {r['max_rel_t_error']:.1e}"
    )
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except CmnError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
