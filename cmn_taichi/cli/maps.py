"""``maps``: the metric and coarse-grid maps of a house, or what a map file holds."""

from __future__ import annotations

import argparse
from pathlib import Path

from cmn_taichi.cli.common import (
    OldSpelling,
    add_coarse_options,
    add_force_flag,
    add_json_flag,
    add_mesh_argument,
    add_metric_map_options,
    add_navigable_options,
    add_navmesh_options,
    coarse_config,
    emit,
    load_world_arg,
    mpp_list,
    navigable_config,
    parse_xy,
)
from cmn_taichi.config import DEFAULT_MPPS
from cmn_taichi.errors import CmnError
from cmn_taichi.folders import check_output_folder, check_writable, refuse_run_folder
from cmn_taichi.scene.mesh import mesh_frame


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "maps",
        help="write a house's metric and coarse-grid maps, or inspect a map file",
        description="Compute the metric map (navigable space at --cell-size) and coarse-grid maps "
        "at each MPP of a house and write them to --out as .npy (1 = occupied), .png (black = "
        "occupied), .json (grid placement) and the ROS map_server pair .yaml + .pgm. Given a "
        ".npy, .png or ROS .yaml map instead of a mesh, report what the map holds; with "
        "--metric, take it as the house's metric map and write coarse maps from it.",
    )
    add_mesh_argument(parser)
    add_navmesh_options(parser)
    parser.add_argument(
        "--mpp",
        type=mpp_list,
        default=None,
        help="coarse-map meters per cell, comma-separated (default "
        f"{','.join(map(str, DEFAULT_MPPS))}); for a map file without a sidecar, its cell size",
    )
    add_coarse_options(parser)
    add_metric_map_options(parser)
    parser.add_argument(
        "--metric",
        action="store_true",
        help="the map file is a metric map (e.g. a robot's ROS map): write coarse maps from it",
    )
    parser.add_argument(
        "--map-origin",
        default=None,
        metavar="X,Y",
        help="--metric with a .npy or .png map: world position of its top-left corner [m] "
        "(default: its .json sidecar's, else 0,0; its cell size is --cell-size)",
    )
    parser.add_argument("--origin", action=OldSpelling, new="--map-origin", dest="map_origin")
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: none, inspect a map file)"
    )
    add_navigable_options(parser)
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmn_taichi.maps.io import MAP_SUFFIXES
    from cmn_taichi.scene.loading import SUPPORTED_SUFFIXES
    from cmn_taichi.sim.world import NAVMESH_SUFFIX

    suffix = Path(args.house).suffix.lower() if args.house is not None else ""
    if suffix and suffix not in (*MAP_SUFFIXES, *SUPPORTED_SUFFIXES, NAVMESH_SUFFIX):
        raise CmnError(
            f"cannot read {args.house}: maps reads meshes ({', '.join(SUPPORTED_SUFFIXES)}), "
            f"Habitat navmeshes ({NAVMESH_SUFFIX}) and maps ({', '.join(MAP_SUFFIXES)})"
        )
    is_map = suffix in MAP_SUFFIXES
    if args.deskew and not args.metric:
        raise CmnError(
            "--deskew turns a metric map and the coarse maps made from it; add --metric "
            "(a map file alone is inspected: its walls' direction is reported)"
        )
    if args.metric and not is_map:
        raise CmnError(f"--metric takes a map file ({', '.join(MAP_SUFFIXES)}), not {args.house}")
    if is_map and not args.metric:
        return _inspect(args)
    from cmn_taichi.maps.io import map_paths, save_map

    if args.out is None:
        raise CmnError("give an output folder with --out")
    check_output_folder(args.out)
    refuse_run_folder(args.out)
    mpps = args.mpp or DEFAULT_MPPS
    stems = {"metric": args.out / "metric"}
    stems.update({f"{mpp:g}": args.out / f"coarse_{mpp:g}" for mpp in mpps})
    for stem in stems.values():
        for path in map_paths(stem):
            check_writable(path, args.force)

    world = _world(args)
    space, metric = world.space, world.metric
    coarse = {mpp: world.coarse_map(mpp) for mpp in mpps}
    # written placed in the mesh file's frame, as the user knows the house
    files = [str(p) for p in save_map(world.map_in_file_frame(metric), stems["metric"])]
    for mpp, occupancy in coarse.items():
        files += [str(p) for p in save_map(world.map_in_file_frame(occupancy), stems[f"{mpp:g}"])]

    source = str(args.house) if world.mesh is None else world.mesh.source
    frame, frame_text = ({"up_axis": None}, "") if world.mesh is None else mesh_frame(world.mesh)
    report = {
        "mesh": source,
        **frame,
        "floor_height": space.floor_height,
        "navmesh": world.navmesh_note or None,
        "largest_component_fraction": space.largest_component_fraction,
        "metric": _summary(metric),
        "coarse": {f"{mpp:g}": _summary(occ) for mpp, occ in coarse.items()},
        "files": files,
    }
    if world.turn is not None:
        report["turn"] = world.turn.to_dict()
    if world.mesh is None and world.navmesh_floor is None:  # a metric map
        where = f"obstacles grown by {args.inflate:g} m"
        if args.deskew:
            where += f", turned by {-world.turn.angle_deg:+.2f} degrees to its walls"
    else:
        where = ", ".join(filter(None, [frame_text, f"floor at z = {space.floor_height:.2f} m"]))
    lines = [
        f"{source}: {where}, largest navigable component "
        f"{100 * space.largest_component_fraction:.1f}% of free floor",
        _line("metric", metric),
    ]
    lines += [_line(f"coarse MPP {mpp:g}", occ) for mpp, occ in coarse.items()]
    lines.append(f"wrote {len(files)} files to {args.out}")
    emit(args, report, lines)
    return 0


def _world(args: argparse.Namespace):
    """The world of the mesh, or with --metric of the metric map file."""
    if not args.metric:
        return load_world_arg(args, navigable_config(args), coarse_config(args))
    from cmn_taichi.sim.world_spec import WorldSpec

    return WorldSpec(
        metric_map=Path(args.house),
        coarse=coarse_config(args),
        inflate=args.inflate,
        metric_cell_size=navigable_config(args).cell_size,
        metric_origin=parse_xy(args.map_origin, "--map-origin"),
        deskew=args.deskew,
    ).build()


def _inspect(args: argparse.Namespace) -> int:
    from cmn_taichi.maps.deskew import wall_direction
    from cmn_taichi.maps.io import load_map

    if args.mpp is not None and len(args.mpp) != 1:
        raise CmnError("a map file has one cell size; give a single --mpp")
    occupancy = load_map(args.house, meters_per_cell=args.mpp[0] if args.mpp else None)
    walls = wall_direction(occupancy.grid)
    line = f"{_line(args.house, occupancy)}, walls at {walls:+.1f} degrees to its axes"
    report = {"map": args.house, **_summary(occupancy), "wall_direction_deg": walls}
    emit(args, report, [line])
    return 0


def _summary(occupancy) -> dict:
    return {
        "shape": list(occupancy.grid.shape),
        "cell_size": occupancy.spec.cell_size,
        "free_fraction": occupancy.free_fraction,
        "grid": occupancy.spec.to_dict(),
    }


def _line(label: str, occupancy) -> str:
    rows, cols = occupancy.grid.shape
    return (
        f"{label}: {rows} x {cols} cells of {occupancy.spec.cell_size:g} m, "
        f"{100 * occupancy.free_fraction:.1f}% free"
    )
