"""``houses``: generate the fixed Gibson-style house set and the office set, list them, and
picture a house."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cmn_taichi.cli.common import (
    add_force_flag,
    add_json_flag,
    add_navigable_options,
    add_sketch_style_option,
    add_up_flag,
    emit,
    integer,
    navigable_config,
    seed_number,
)
from cmn_taichi.config import DEFAULT_MPPS
from cmn_taichi.errors import CmnError
from cmn_taichi.folders import check_output_folder, check_writable, refuse_run_folder
from cmn_taichi.scene.mesh import mesh_frame

SPLIT_CHOICES = ("train", "val", "test", "all", "office_train", "office_test")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "houses", help="generate, list and show Gibson-style houses and office buildings"
    )
    commands = parser.add_subparsers(dest="houses_command", metavar="ACTION", required=True)

    generate = commands.add_parser(
        "generate",
        help="write a split of the fixed 45-house set, or of the office set, as .glb + .json",
        description="Write the houses of a split (33 train, 3 val, 9 test; fixed seeds; all: "
        "the 45), or the office buildings of office_train (8) or office_test (9). Houses "
        "already in --out with the same seed are kept, so an interrupted run resumes.",
    )
    generate.add_argument(
        "--split", choices=SPLIT_CHOICES, default="all", help="which houses (default %(default)s)"
    )
    # offices are splits of their own: a --kind is refused with the spelling to use
    generate.add_argument("--kind", help=argparse.SUPPRESS)
    generate.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(generate)
    add_json_flag(generate)
    generate.set_defaults(func=run_generate)

    listing = commands.add_parser(
        "list", help="list the houses of a split: seeds, rooms and floor areas"
    )
    listing.add_argument(
        "--split", choices=SPLIT_CHOICES, default="all", help="which houses (default %(default)s)"
    )
    add_json_flag(listing)
    listing.set_defaults(func=run_list)

    show = commands.add_parser(
        "show",
        help="picture a house: top-down view, metric map, coarse maps (like the paper's Fig. 3)",
    )
    show.add_argument(
        "house",
        metavar="HOUSE",
        nargs="?",
        default=None,
        help="a house name or mesh file (default: the bundled house test_00)",
    )
    add_up_flag(show)
    show.add_argument(
        "--houses-dir",
        type=Path,
        action="append",
        default=[],
        help="folder to look for HOUSE.glb in before the bundled houses (repeatable; default: "
        "none)",
    )
    show.add_argument("--out", type=Path, required=True, help="output PNG")
    add_navigable_options(show)
    add_force_flag(show)
    add_json_flag(show)
    show.set_defaults(func=run_show)

    sketch = commands.add_parser(
        "sketch",
        help="draw a generated house as a person would, photograph the drawing, import it",
        description="Draw a generated house from its layout with the errors people make (each "
        "stretch between walls at its own scale, wobbly walls, doors moved, small furniture "
        "left out, large furniture as rough boxes), photograph the sheet on a table (slant, "
        "uneven light, shadow, noise) and import the photo as `maps import` does. Style "
        "`filled` draws as with a marker on a notebook page: walls as thick bands, furniture "
        "hatched, doorways left open in the outer wall, a lined page with a header, a margin "
        "line and punched holes. Style `pad` draws as with one broad marker on a squared pad "
        "sheet: thick outer walls coloured in with streaky strokes, desks with chairs, "
        "pillars, a grid, a header and holes along the top, the back's writing showing "
        "through, photographed square-on under warm light. Writes HOUSE_sheet.png and "
        "HOUSE_photo.jpg, then imports the photo and writes HOUSE_drawn.npy (the grid) and "
        "HOUSE_preview.png.",
    )
    sketch.add_argument(
        "house",
        metavar="HOUSE",
        nargs="?",
        default="test_00",
        help="a generated house's name (default %(default)s)",
    )
    sketch.add_argument(
        "--seed", type=seed_number, default=0, help="seed of the drawing (default %(default)s)"
    )
    sketch.add_argument(
        "--cells",
        type=integer(8, 400),
        default=40,
        help="cells on the grid's long side (default %(default)s)",
    )
    add_sketch_style_option(sketch, "--style", "how the house is drawn")
    sketch.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(sketch)
    add_json_flag(sketch)
    sketch.set_defaults(func=run_sketch)


def run_generate(args: argparse.Namespace) -> int:
    from cmn_taichi.scene.houses import generate_houses, house_names

    if args.kind is not None:
        raise CmnError(
            f"houses generate takes no --kind: offices are splits of their own (--split "
            f"office_train or office_test), not a --kind {args.kind}"
        )
    names = house_names(args.split)
    start = time.perf_counter()
    todo = generate_houses(names, args.out, args.force, progress=not args.json)
    seconds = time.perf_counter() - start
    report = {
        "split": args.split,
        "out": str(args.out),
        "written": todo,
        "kept": [n for n in names if n not in todo],
        "seconds": seconds,
    }
    emit(
        args,
        report,
        [
            f"wrote {len(todo)} houses to {args.out} in {seconds:.1f} s "
            f"({len(names) - len(todo)} already there)"
        ],
    )
    return 0


def run_list(args: argparse.Namespace) -> int:
    from cmn_taichi.scene.catalog import bundled_houses
    from cmn_taichi.scene.houses import OFFICE_SPLITS, SPLITS, floor_plan

    bundled = set(bundled_houses())
    every = {**SPLITS, **OFFICE_SPLITS}
    splits = SPLITS if args.split == "all" else {args.split: every[args.split]}
    rows = [
        {"name": name, "split": split, "seed": seed, **floor_plan(name), "bundled": name in bundled}
        for split, houses in splits.items()
        for name, seed in houses
    ]
    lines = [f"{'name':<16} {'split':<12} {'seed':>6} {'rooms':>5} {'floor m²':>9}  bundled"]
    lines += [
        f"{r['name']:<16} {r['split']:<12} {r['seed']:>6} {r['rooms']:>5} "
        f"{r['floor_area']:>9.1f}  {'yes' if r['bundled'] else ''}"
        for r in rows
    ]
    emit(args, {"houses": rows}, lines)
    return 0


def run_show(args: argparse.Namespace) -> int:
    from cmn_taichi.runtime import init_taichi
    from cmn_taichi.scene.catalog import house_info, resolve_house
    from cmn_taichi.scene.houses import generate_named, is_generated
    from cmn_taichi.sim.world import load_world

    check_writable(args.out, args.force, (".png",))
    try:
        path = resolve_house(args.house, args.houses_dir)
        info, source = house_info(path), path
    except CmnError:  # one of the generated houses, built on demand as every command builds it
        if not is_generated(args.house):
            raise
        info = generate_named(args.house).info
        source = args.house
    world = load_world(
        source, up=args.up, units=args.units, navigable_config=navigable_config(args)
    )
    init_taichi("cpu")  # before taichi is imported, so that its banner goes to stderr
    from cmn_taichi.render.topdown import house_overview

    shown = house_overview(world, info, DEFAULT_MPPS, args.out)
    report = {"house": str(source), "figure": str(args.out), **shown}
    shapes = ", ".join(f"MPP {m}: {r} x {c}" for m, (r, c) in shown["coarse_shapes"].items())
    rows, cols = shown["metric_shape"]
    emit(
        args,
        report,
        [
            f"{world.name}: {shown['triangles']} triangles, {mesh_frame(world.mesh)[1]}",
            f"metric map {rows} x {cols}, coarse maps {shapes}",
            f"wrote {args.out}",
        ],
    )
    return 0


def run_sketch(args: argparse.Namespace) -> int:
    from cmn_taichi.maps.sketch import write_sketch
    from cmn_taichi.scene.houses import generate_named, is_generated

    if not is_generated(args.house):
        raise CmnError(
            f"no generated house named {args.house!r}: a sketch is drawn from a generated "
            "house's layout (train_00 .. test_08, office_train_00 .. office_test_08)"
        )
    check_output_folder(args.out)
    refuse_run_folder(args.out)
    info = generate_named(args.house).info
    imported, files = write_sketch(
        info, args.seed, args.style, args.cells, args.out / args.house, args.force
    )
    rows, cols = imported.grid.shape
    free = float((imported.grid == 0).mean())
    report = {
        "house": args.house,
        "seed": args.seed,
        "style": args.style,
        "shape": [rows, cols],
        "free_fraction": free,
        "files": [str(p) for p in files],
    }
    styled = "" if args.style == "thin" else f", in the {args.style} style"
    lines = [
        f"{args.house}: drawn and photographed (seed {args.seed}{styled}), imported as {rows} x "
        f"{cols} cells, {100 * free:.1f}% free",
        f"wrote {', '.join(str(p) for p in files)}",
    ]
    emit(args, report, lines)
    return 0
