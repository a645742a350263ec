"""``predict``: the local occupancy the model predicts from one panorama, rendered at a pose of a
house (with the label it should match) or read from a photo, as a figure like Fig. 4."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from cmn_taichi.cli.common import (
    add_force_flag,
    add_json_flag,
    add_mesh_argument,
    emit,
    length,
    load_world_arg,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.folders import check_writable
from cmn_taichi.perception.inputs import VIEWS


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "predict",
        help="predict the local occupancy from a panorama (rendered at a pose, or a photo)",
        description="Predict the 3 x 3 coarse cells around the robot from its 4-view panorama "
        "and draw the panorama, the prediction and, for a rendered pose, the label (the coarse "
        "map's crop), like the paper's Fig. 4. Give a house and --pose, or --panorama IMAGE: "
        "four views side by side, any size (each is resized to the model's input).",
    )
    add_mesh_argument(parser)
    parser.add_argument(
        "--pose",
        default=None,
        metavar="X,Y,HEADING",
        help="the robot's position [m] and heading [deg counter-clockwise from east: 0, 90, "
        "180 or 270] in the house (default: none; give it or --panorama)",
    )
    parser.add_argument(
        "--panorama",
        type=Path,
        default=None,
        help="an image of four views side by side instead of a rendered one (default: none)",
    )
    parser.add_argument(
        "--order",
        default=",".join(VIEWS),
        help="the views of --panorama from left to right (default %(default)s)",
    )
    parser.add_argument(
        "--mpp", type=length, default=0.3, help="the coarse map's MPP (default %(default)s)"
    )
    parser.add_argument(
        "--model",
        type=Path,
        default=None,
        help="a checkpoint, or a folder of them (default: the bundled model of --mpp)",
    )
    parser.add_argument("--out", type=Path, required=True, help="the figure to write (.png)")
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmn_taichi.perception.checkpoint import for_map
    from cmn_taichi.perception.inputs import read_panorama

    out = check_writable(args.out, args.force, (".png",))
    if (args.pose is None) == (args.panorama is None):
        raise CmnError("give --pose (a view rendered in the house) or --panorama IMAGE, not both")
    if args.panorama is not None and args.house is not None:
        raise CmnError("--panorama is a photo: it takes no house")
    checkpoint = for_map(args.mpp, args.model)  # a wrong model is refused before any work
    if args.panorama is not None:
        panorama = read_panorama(args.panorama, _order(args.order))
        label, where = None, f"{args.panorama.name}"
        data: dict = {"panorama": str(args.panorama)}
    else:
        panorama, label, where, data = _rendered(args)

    from cmn_taichi.filter.upsampling import upsample_labels
    from cmn_taichi.perception.figures import prediction_figure
    from cmn_taichi.perception.labels import accuracy, cell_means
    from cmn_taichi.perception.model import predict

    prediction = predict(checkpoint.model, panorama[None])[0]
    target = None if label is None else upsample_labels(label)
    title = f"{where}, MPP {args.mpp:g}"
    prediction_figure(panorama, prediction, target, title, out)
    cells = cell_means(prediction)
    data.update(
        {
            "mpp": args.mpp,
            "model": str(checkpoint.path),
            "out": str(out),
            "predicted_cells": cells.round(3).tolist(),
            "label": None if label is None else label.astype(int).tolist(),
            "accuracy": None if target is None else float(accuracy(prediction, target)),
        }
    )
    rows = ["  " + " ".join("#" if v >= 0.5 else "." for v in row) for row in cells]
    lines = [f"predicted 3 x 3 cells around the robot (forward up, # occupied), {where}:", *rows]
    if label is not None:
        lines.append(f"label: {label.astype(int).tolist()}; accuracy {100 * data['accuracy']:.1f}%")
    lines.append(f"wrote {out}")
    emit(args, data, lines)
    return 0


def _order(text: str) -> list[int]:
    names = [p.strip().lower() for p in text.split(",")]
    if sorted(names) != sorted(VIEWS):
        raise CmnError(f"--order must name each of {', '.join(VIEWS)} once, got {text!r}")
    return [names.index(view) for view in VIEWS]


def _rendered(args):
    """The panorama at --pose in the house, its label and a description."""
    from cmn_taichi.actions import heading_index
    from cmn_taichi.cli.common import parse_pose
    from cmn_taichi.config import PanoramaCamera
    from cmn_taichi.runtime import init_taichi
    from cmn_taichi.sim.sensors import GridSensor

    x, y, heading = parse_pose(args.pose)
    index = heading_index(heading)
    world = load_world_arg(args)
    wx, wy = world.from_file_frame(x, y)
    if not world.space.is_navigable(wx, wy):
        raise CmnError(
            f"the pose ({x:g}, {y:g}) is off the house's navigable space (outside it, or in an "
            "obstacle); choose a free place"
        )
    init_taichi("cpu")
    renderer = world.renderer(PanoramaCamera())
    panorama = renderer.render(np.array([[wx, wy, index * math.pi / 2]])).rgb[0]
    coarse = world.coarse_map(args.mpp)
    label = GridSensor(coarse, 3).observe(np.array([[wx, wy]]), np.array([index]))["grid"][0]
    heading_name = ("east", "north", "west", "south")[index]
    where = f"{world.name} at ({x:g}, {y:g}) facing {heading_name}"
    return panorama, label, where, {"mesh": world.name, "pose": [x, y, index * 90.0]}
