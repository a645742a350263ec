"""``dataset``: render the local-occupancy dataset of a split (panoramas and their labels)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cmn_taichi.cli.common import (
    add_executor_options,
    add_force_flag,
    add_json_flag,
    emit,
    executor,
    integer,
    length,
    sample_count,
    seed_number,
)
from cmn_taichi.config import CROP_AT
from cmn_taichi.folders import check_output_folder


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "dataset",
        help="render panoramas and local-occupancy labels of a split, in shards",
        description="Render panoramas at random navigable poses of a split's houses with their "
        "labels (the 3 x 3 coarse-map crop around the robot, forward at the top), in shards with "
        "a manifest. The same seed gives the same dataset; an interrupted run resumes.",
    )
    parser.add_argument(
        "--split",
        choices=("train", "val", "test", "office_train", "office_test"),
        default="train",
        help="whose houses (default %(default)s)",
    )
    parser.add_argument(
        "--mpp", type=length, default=0.3, help="the coarse maps' MPP (default %(default)s)"
    )
    parser.add_argument(
        "--samples", type=sample_count, default=1024, help="samples in all (default %(default)s)"
    )
    parser.add_argument("--seed", type=seed_number, default=0, help="(default %(default)s)")
    parser.add_argument(
        "--shard-size",
        type=integer(1),
        default=256,
        help="samples per shard, one house each (default %(default)s)",
    )
    parser.add_argument(
        "--label-at",
        choices=CROP_AT,
        default="sample",
        help="the label: the crop around the robot's cell (default %(default)s), or around "
        "the free cell nearest to it where that one is occupied, as the authors place it",
    )
    add_executor_options(parser, "the shards")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from cmn_taichi.folders import hold
    from cmn_taichi.perception.dataset import check_folder, plan, write_dataset

    manifest = plan(
        args.split, args.mpp, args.samples, args.seed, args.shard_size, label_at=args.label_at
    )
    run_shards = executor(args).map  # here, in --workers processes or on Ray
    check_output_folder(args.out)

    start = time.perf_counter()
    with hold(args.out):  # for the run's life: a second run into the folder is refused
        check_folder(args.out, manifest, args.force)  # before the progress bar starts
        with tqdm(total=args.samples, desc="dataset", unit="sample", disable=args.json) as bar:
            written = write_dataset(
                args.out,
                manifest,
                force=args.force,
                progress=bar.update,
                run=run_shards,
            )
    seconds = time.perf_counter() - start
    houses = sorted({s["house"] for s in written["shards"]})
    report = {
        "out": str(args.out),
        "split": args.split,
        "mpp": args.mpp,
        "samples": args.samples,
        "shards": len(written["shards"]),
        "houses": houses,
        "seconds": seconds,
    }
    emit(
        args,
        report,
        [
            f"wrote {args.samples} samples of {len(houses)} {args.split} houses at MPP "
            f"{args.mpp:g} in {len(written['shards'])} shards to {args.out} ({seconds:.1f} s)"
        ],
    )
    return 0
