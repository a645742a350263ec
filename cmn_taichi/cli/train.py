"""``train``: train the local-occupancy predictor of one MPP (paper IV-B), and ``models``: list
the bundled checkpoints (or given ones) with their scores. The options are parsed into a
:class:`~cmn_taichi.perception.training_run.TrainingSpec`, which a
:class:`~cmn_taichi.perception.training_run.TrainingRun` trains."""

from __future__ import annotations

import argparse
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
from cmn_taichi.config import CROP_AT
from cmn_taichi.perception.inputs import ARCHITECTURE_NAMES
from cmn_taichi.perception.training_run import (
    MAX_EPOCHS,
    TrainingRun,
    TrainingSpec,
    list_models,
)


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
        "--mpp",
        type=length,
        default=TrainingSpec.mpp,
        help="the coarse maps' MPP (default %(default)s)",
    )
    parser.add_argument(
        "--seed", type=seed_number, default=TrainingSpec.seed, help="(default %(default)s)"
    )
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
        default=TrainingSpec.data,
        help="where the datasets are, as train_<mpp>, val_<mpp>, test_<mpp> (default %(default)s)",
    )
    parser.add_argument(
        "--samples",
        type=sample_count,
        default=TrainingSpec.samples,
        help="training samples (default %(default)s: 512 per train house)",
    )
    parser.add_argument(
        "--val-samples",
        type=sample_count,
        default=TrainingSpec.val_samples,
        help="(default %(default)s)",
    )
    parser.add_argument(
        "--test-samples",
        type=sample_count,
        default=TrainingSpec.test_samples,
        help="(default %(default)s)",
    )
    parser.add_argument(
        "--label-at",
        choices=CROP_AT,
        default=TrainingSpec.label_at,
        help="the datasets' labels (see dataset --label-at; default %(default)s)",
    )
    parser.add_argument(
        "--architecture",
        choices=ARCHITECTURE_NAMES,
        default=TrainingSpec.architecture,
        help="small-cnn (from scratch, fast enough for the navigation loop) or the authors' "
        "head on frozen EfficientNet-Lite0 ImageNet features (default %(default)s)",
    )
    parser.add_argument(
        "--epochs",
        type=integer(1, MAX_EPOCHS),
        default=TrainingSpec.epochs,
        help="(default %(default)s)",
    )
    parser.add_argument(
        "--lr", type=length, default=TrainingSpec.lr, help="Adam's step (default %(default)s)"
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
    results = TrainingRun(spec_of(args), args.force).run(progress=not args.json)
    records, report = results.records, results.summary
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
        lines.append(
            f"test accuracy over {len(records)} seeds: {100 * report['test_accuracy_mean']:.1f} "
            f"+- {100 * report['test_accuracy_stdev']:.1f}%"
        )
    emit(args, report, lines)
    return 0


def spec_of(args: argparse.Namespace) -> TrainingSpec:
    """The training that ``args`` asks for, checked."""
    return TrainingSpec(
        out=args.out,
        mpp=args.mpp,
        seed=args.seed,
        seeds=args.seeds,
        data=args.data,
        samples=args.samples,
        val_samples=args.val_samples,
        test_samples=args.test_samples,
        label_at=args.label_at,
        architecture=args.architecture,
        epochs=args.epochs,
        lr=args.lr,
        flip=not args.no_flip,
        threads=args.threads,
    )


def run_models(args: argparse.Namespace) -> int:
    models = list_models(args.checkpoints)
    lines = [
        f"MPP {m['mpp']:g}  {m['architecture']}  test accuracy "
        f"{100 * m['test_accuracy']:.1f}%  IoU {m['test_iou']:.3f}  ({m['path']})"
        if m["test_accuracy"] is not None
        else f"MPP {m['mpp']:g}  {m['architecture']}  not scored on the test houses  ({m['path']})"
        for m in models
    ] or ["no bundled models"]
    emit(args, {"models": models}, lines)
    return 0
