"""``train``: train the local-occupancy predictor of one MPP (paper IV-B), and ``models``: list
the bundled checkpoints (or given ones) with their scores."""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from pathlib import Path

from cmn_taichi.cli.common import (
    add_force_flag,
    add_json_flag,
    emit,
    integer,
    length,
    sample_count,
    seed_number,
    thread_count,
)
from cmn_taichi.config import CROP_AT, TrainConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.folders import check_writable, checkpoint_lock, hold
from cmn_taichi.perception.inputs import ARCHITECTURE_NAMES

DATA_SEEDS = {"train": 0, "val": 1, "test": 2}
"""The datasets' own seeds: every training seed sees the same samples."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train the local-occupancy predictor of one MPP",
        description="Train the predictor of the local occupancy (the 3 x 3 coarse cells around "
        "the robot) from panoramas, on the train houses, keeping the epoch that scores best on "
        "the validation houses, then score it on the unseen test houses. The datasets are "
        "rendered into --data first where missing (resumable); an interrupted training resumes "
        "from its last epoch when run again.",
    )
    parser.add_argument(
        "--mpp", type=length, default=0.3, help="the coarse maps' MPP (default %(default)s)"
    )
    parser.add_argument("--seed", type=seed_number, default=0, help="(default %(default)s)")
    parser.add_argument(
        "--seeds",
        type=_seeds,
        default=None,
        help="several training seeds (e.g. 0,1,2,3): one checkpoint each, OUT_seed<S>.pt, and "
        "their mean and spread (default: --seed alone)",
    )
    parser.add_argument("--out", type=Path, required=True, help="the checkpoint to write (.pt)")
    parser.add_argument(
        "--data",
        type=Path,
        default=Path("cmn_data"),
        help="where the datasets are, as train_<mpp>, val_<mpp>, test_<mpp> (default %(default)s)",
    )
    parser.add_argument(
        "--samples",
        type=sample_count,
        default=16896,
        help="training samples (default %(default)s: 512 per train house)",
    )
    parser.add_argument(
        "--val-samples", type=sample_count, default=1536, help="(default %(default)s)"
    )
    parser.add_argument(
        "--test-samples", type=sample_count, default=2304, help="(default %(default)s)"
    )
    parser.add_argument(
        "--label-at",
        choices=CROP_AT,
        default="sample",
        help="the datasets' labels (see dataset --label-at; default %(default)s)",
    )
    parser.add_argument(
        "--architecture",
        choices=ARCHITECTURE_NAMES,
        default="small-cnn",
        help="small-cnn (from scratch, fast enough for the navigation loop) or the authors' "
        "head on frozen EfficientNet-Lite0 ImageNet features (default %(default)s)",
    )
    parser.add_argument(
        "--epochs",
        type=integer(1, 1000),
        default=TrainConfig.epochs,
        help="(default %(default)s)",
    )
    parser.add_argument(
        "--lr", type=length, default=TrainConfig.lr, help="Adam's step (default %(default)s)"
    )
    parser.add_argument(
        "--no-flip",
        action="store_true",
        help="do not mirror samples (default: half the batches are mirrored)",
    )
    parser.add_argument(
        "--threads",
        type=thread_count,
        default=None,
        help="torch threads (default: torch's own choice)",
    )
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)

    models = subparsers.add_parser(
        "models",
        help="list the bundled local-occupancy models (or given checkpoints) and their scores",
        description="The bundled checkpoints, or those given, with their MPP, architecture, "
        "training and their accuracy and occupied-cell IoU on the unseen test houses.",
    )
    models.add_argument("checkpoints", nargs="*", type=Path, metavar="CKPT")
    add_json_flag(models)
    models.set_defaults(func=run_models)


def _seeds(text: str) -> tuple[int, ...]:
    parse = seed_number
    seeds = tuple(dict.fromkeys(parse(part) for part in text.split(",") if part.strip()))
    if not seeds:
        raise argparse.ArgumentTypeError(f"no seeds in {text!r}")
    return seeds


def run(args: argparse.Namespace) -> int:
    import torch

    if args.out.suffix != ".pt":
        raise CmnError(f"--out must name a .pt file, got {args.out}")
    seeds = args.seeds or (args.seed,)
    outs = (
        [args.out]
        if args.seeds is None
        else [args.out.with_name(f"{args.out.stem}_seed{s}.pt") for s in seeds]
    )
    configs = [
        TrainConfig(epochs=args.epochs, lr=args.lr, flip=not args.no_flip, seed=seed)
        for seed in seeds
    ]
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    with contextlib.ExitStack() as held:  # each checkpoint and its resume file: this run's
        for out in outs:
            held.enter_context(hold(out.parent, f"--out {out}", checkpoint_lock(out)))
        # a checkpoint this very run finished before it was stopped is kept, as evaluate keeps
        # its finished jobs: a run over several seeds resumes at the first unfinished one
        finished = (
            {}
            if args.force
            else {out: _finished(out, args, c) for out, c in zip(outs, configs, strict=True)}
        )
        for out in outs:
            if finished.get(out) is None:
                check_writable(out, args.force, (".pt",))
        todo = [(c, out) for c, out in zip(configs, outs, strict=True) if finished.get(out) is None]
        splits = _load_splits(args, _datasets(args)) if todo else {}  # once for every seed
        records = []
        for config, out in zip(configs, outs, strict=True):
            kept = finished.get(out)
            if kept is not None:
                records.append({**kept, "out": str(out), "wall_seconds": 0.0})
            else:
                records.append(_train_one(args, config, splits, out))
    report = {"mpp": args.mpp, "architecture": args.architecture, "models": records}
    lines = [
        f"{r['out']}: seed {r['seed']}, best epoch {r['best_epoch']}/{r['epochs']}, "
        f"{r['train_seconds'] / 60:.1f} min; validation accuracy "
        f"{100 * r['validation']['accuracy']:.1f}%, test accuracy "
        f"{100 * r['test']['accuracy']:.1f}% (IoU {r['test']['iou']:.3f}; all free "
        f"{100 * r['test']['trivial']['all free']['accuracy']:.1f}%, training mean "
        f"{100 * r['test']['trivial']['training mean']['accuracy']:.1f}%)"
        for r in records
    ]
    if len(records) > 1:
        accuracies = [r["test"]["accuracy"] for r in records]
        report["test_accuracy_mean"] = statistics.mean(accuracies)
        report["test_accuracy_stdev"] = statistics.stdev(accuracies)
        lines.append(
            f"test accuracy over {len(records)} seeds: {100 * statistics.mean(accuracies):.1f} "
            f"+- {100 * statistics.stdev(accuracies):.1f}%"
        )
    emit(args, report, lines)
    return 0


def _finished(out: Path, args: argparse.Namespace, config: TrainConfig) -> dict | None:
    """The record of the checkpoint at ``out`` where it is this run's, finished: the same
    network, MPP, training settings and seed, trained and scored on the datasets that ``--data``
    now holds for this run (their shards' hashes); None otherwise (none there, or another)."""
    from dataclasses import asdict

    from cmn_taichi.files import canonical
    from cmn_taichi.perception.checkpoint import load
    from cmn_taichi.perception.dataset import read_dataset

    if not out.is_file():
        return None
    try:
        record = load(out).record
        shards = {
            split: [
                s["sha256"] for s in read_dataset(_data_folder(args, split), False)[0]["shards"]
            ]
            for split in DATA_SEEDS
        }
    except CmnError:
        return None
    ran = {
        "architecture": record.get("architecture"),
        "mpp": record.get("mpp"),
        "train_config": record.get("train_config"),
        "data": {
            split: [
                record.get("data", {}).get(split, {}).get(k) for k in ("label_at", "shards_sha256")
            ]
            for split in DATA_SEEDS
        },
        "scored": "test" in record,
    }
    asked = {
        "architecture": args.architecture,
        "mpp": args.mpp,
        "train_config": asdict(config),
        "data": {split: [args.label_at, shards[split]] for split in DATA_SEEDS},
        "scored": True,
    }
    return record if canonical(ran) == canonical(asked) else None


def _data_folder(args: argparse.Namespace, split: str) -> Path:
    return args.data / f"{split}_{args.mpp:g}"


def _datasets(args: argparse.Namespace) -> dict[str, Path]:
    """The train, val and test datasets of ``args.mpp`` under ``--data``, rendered where
    missing or unfinished."""
    from tqdm import tqdm

    from cmn_taichi.perception.dataset import check_folder, intact_shards, plan, write_dataset
    from cmn_taichi.runtime import init_taichi

    sizes = {"train": args.samples, "val": args.val_samples, "test": args.test_samples}
    folders = {}
    todo = []
    for split, samples in sizes.items():
        folder = _data_folder(args, split)
        manifest = plan(split, args.mpp, samples, DATA_SEEDS[split], label_at=args.label_at)
        remedy = (
            f"this run needs {samples} {split} samples with seed {DATA_SEEDS[split]}, labels at "
            f"the {args.label_at} cell: choose another --data, or remove that folder"
        )  # never replaced from here: it may be someone's long render
        previous = check_folder(folder, manifest, force=False, remedy=remedy)
        whole = previous is not None and len(intact_shards(folder, previous)) == len(
            previous["shards"]
        )
        if not whole:  # unfinished, or a shard damaged since: rendered where it lacks
            todo.append((folder, manifest))
        folders[split] = folder
    if todo:
        init_taichi("cpu")
        for folder, manifest in todo:
            with (
                hold(folder, f"dataset folder {folder}"),
                tqdm(
                    total=manifest["samples"],
                    desc=f"{manifest['split']} data",
                    unit="sample",
                    disable=args.json,
                ) as bar,
            ):
                write_dataset(folder, manifest, progress=bar.update)
    return folders


def _load_splits(args: argparse.Namespace, folders: dict[str, Path]) -> dict:
    """The datasets in memory as the architecture takes them: panoramas for the small CNN;
    frozen features (computed once, with the training samples' mirror images) otherwise."""
    from tqdm import tqdm

    from cmn_taichi.perception import training
    from cmn_taichi.perception.model import PretrainedFeatures

    if args.architecture == "small-cnn":
        return {name: training.image_split(folder) for name, folder in folders.items()}
    features = PretrainedFeatures()
    splits = {}
    for name, folder in folders.items():
        with tqdm(desc=f"{name} features", unit="sample", disable=args.json) as bar:
            splits[name] = training.feature_split(
                folder, features, with_mirrored=name == "train", progress=bar.update
            )
    return splits


def _train_one(args, config, splits: dict, out: Path) -> dict:
    """Train one seed's checkpoint, then score it on the test houses beside the trivial
    predictors and store the scores in it."""
    from tqdm import tqdm

    from cmn_taichi.perception import training
    from cmn_taichi.perception.dataset import label_placement
    from cmn_taichi.perception.labels import accuracy, occupied_iou, trivial_predictors
    from cmn_taichi.perception.model import build

    model = build(args.architecture)  # its initial weights come from the seed in train()
    record = {
        "mpp": args.mpp,
        "seed": config.seed,
        "data": {
            name: {
                "samples": len(split),
                "houses": sorted({s["house"] for s in split.manifest["shards"]}),
                "seed": split.manifest["seed"],
                "label_at": label_placement(split.manifest),
                "shards_sha256": [s["sha256"] for s in split.manifest["shards"]],
            }
            for name, split in splits.items()
        },
    }
    start = time.perf_counter()
    with tqdm(
        total=config.epochs * len(splits["train"]),
        desc=f"train seed {config.seed}",
        unit="sample",
        disable=args.json,
    ) as bar:

        def on_epoch(entry: dict) -> None:
            bar.set_postfix(epoch=entry["epoch"], val_acc=f"{entry['val_accuracy']:.3f}")

        def test_scores(trained) -> dict:  # the stored weights' on the test houses
            trivial = {
                name: {
                    "accuracy": float(accuracy(prediction, splits["test"].targets).mean()),
                    "iou": occupied_iou(prediction, splits["test"].targets),
                }
                for name, prediction in trivial_predictors(splits["train"].labels).items()
            }
            return {"test": {**training.evaluate(trained, splits["test"]), "trivial": trivial}}

        result = training.train(
            model,
            splits["train"],
            splits["val"],
            config,
            out,
            record,
            progress=bar.update,
            on_epoch=on_epoch,
            more_scores=test_scores,
        )
    return {**result, "out": str(out), "wall_seconds": time.perf_counter() - start}


def run_models(args: argparse.Namespace) -> int:
    from cmn_taichi.perception.checkpoint import bundled, load

    paths = args.checkpoints or bundled()
    models = []
    for path in paths:
        checkpoint = load(path)
        r = checkpoint.record
        models.append(
            {
                "path": str(path),
                "bundled": not args.checkpoints,
                "mpp": checkpoint.mpp,
                "architecture": r["architecture"],
                "seed": r.get("seed"),
                "epochs": r.get("epochs"),
                "best_epoch": r.get("best_epoch"),
                "train_seconds": r.get("train_seconds"),
                "train_samples": r.get("data", {}).get("train", {}).get("samples"),
                "val_accuracy": r.get("validation", {}).get("accuracy"),
                "test_accuracy": r.get("test", {}).get("accuracy"),
                "test_iou": r.get("test", {}).get("iou"),
                "test_trivial": r.get("test", {}).get("trivial"),
            }
        )
    lines = [
        f"MPP {m['mpp']:g}  {m['architecture']}  test accuracy "
        f"{100 * m['test_accuracy']:.1f}%  IoU {m['test_iou']:.3f}  ({m['path']})"
        if m["test_accuracy"] is not None
        else f"MPP {m['mpp']:g}  {m['architecture']}  not scored on the test houses  ({m['path']})"
        for m in models
    ] or ["no bundled models"]
    emit(args, {"models": models}, lines)
    return 0
