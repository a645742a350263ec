"""``render``: the panorama the robot sees from one pose, as a PNG."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from cmn_taichi.cli.common import (
    add_arch_option,
    add_force_flag,
    add_json_flag,
    add_mesh_argument,
    emit,
    integer,
    load_world_arg,
    number,
    parse_pose,
    thread_count,
)
from cmn_taichi.config import PanoramaCamera
from cmn_taichi.files import atomic_path
from cmn_taichi.folders import check_writable
from cmn_taichi.scene.mesh import mesh_frame


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "render",
        help="render the 4-view panorama seen from a pose",
        description="Render the front, left, back and right views seen from a pose, side by "
        "side, with their depth (colour-mapped) beneath, and say how long it took.",
    )
    add_mesh_argument(parser)
    parser.add_argument(
        "--pose",
        required=True,
        metavar="X,Y,HEADING",
        help="camera position [m] and heading [deg, counter-clockwise from east (+x)]",
    )
    parser.add_argument("--out", required=True, type=Path, help="the PNG to write")
    parser.add_argument(
        "--camera-height",
        type=number(0.0, 5.0, low_open=True),
        default=PanoramaCamera.camera_height,
        help="above the floor [m] (default %(default)s)",
    )
    parser.add_argument(
        "--size",
        type=integer(8, 4096),
        default=PanoramaCamera.width,
        help="pixels per view side (default %(default)s)",
    )
    parser.add_argument(
        "--fov",
        type=number(1.0, 179.0),
        default=PanoramaCamera.fov_deg,
        help="horizontal field of view [deg] (default %(default)s)",
    )
    add_arch_option(parser)
    parser.add_argument(
        "--threads", type=thread_count, default=None, help="CPU threads (default all)"
    )
    add_json_flag(parser)
    add_force_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    pose = parse_pose(args.pose)
    out = check_writable(args.out, args.force, (".png", ".jpg", ".jpeg"))
    start = time.perf_counter()
    world = load_world_arg(args)
    mesh = world.mesh
    load_s = time.perf_counter() - start
    given = pose
    # --pose is in the file's frame, its heading in degrees
    pose = (*world.from_file_frame(pose[0], pose[1]), math.radians(pose[2]))
    if not world.space.is_navigable(pose[0], pose[1]):
        print(
            f"warning: the pose ({given[0]:g}, {given[1]:g}) is off the house's navigable space "
            "(outside it, or in an obstacle)",
            file=sys.stderr,
        )

    import numpy as np
    from PIL import Image

    from cmn_taichi.runtime import init_taichi

    arch = init_taichi(args.arch, args.threads)  # before the render modules import taichi
    from cmn_taichi.render.panorama import compose_image

    camera = PanoramaCamera(args.size, args.size, args.fov, args.camera_height)
    floor = world.floor_height
    renderer = world.renderer(camera)
    start = time.perf_counter()
    panorama = renderer.render(np.array([pose]))
    first_s = time.perf_counter() - start  # includes compiling the kernel (cached on disk)
    start = time.perf_counter()
    panorama = renderer.render(np.array([pose]))
    render_s = time.perf_counter() - start

    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as partial:
        Image.fromarray(compose_image(panorama.rgb[0], panorama.depth[0])).save(partial)
    hit_fraction = float(np.isfinite(panorama.depth).mean())
    frame, frame_text = mesh_frame(mesh)
    data = {
        "mesh": mesh.source,
        **frame,
        "triangles": mesh.num_faces,
        "pose": {"x": given[0], "y": given[1], "heading_deg": given[2]},
        "floor_height_m": floor,
        "camera": {
            "size": args.size,
            "fov_deg": args.fov,
            "camera_height_m": args.camera_height,
        },
        "arch": arch,
        "out": str(out),
        "load_s": load_s,
        "bvh_build_s": renderer.caster.build_time_s,
        "first_render_s": first_s,
        "render_s": render_s,
        "rays": int(panorama.depth.size),
        "hit_fraction": hit_fraction,
    }
    lines = [
        f"wrote {out}: 4 views of {args.size} x {args.size} from ({given[0]:g}, {given[1]:g}) "
        f"heading {math.degrees(pose[2]):g} deg, {100 * hit_fraction:.1f}% of rays hit",
        f"render {1e3 * render_s:.1f} ms ({panorama.depth.size / render_s / 1e6:.1f} Mrays/s); "
        f"first render {1e3 * first_s:.0f} ms (with kernel compile), "
        f"BVH build {1e3 * renderer.caster.build_time_s:.0f} ms over {mesh.num_faces} triangles, "
        f"mesh load {1e3 * load_s:.0f} ms",
        f"{mesh.source}: {frame_text}",
    ]
    emit(args, data, lines)
    return 0
