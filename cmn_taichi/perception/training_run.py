"""What a training of the local-occupancy predictor is, in one frozen object:
:class:`TrainingSpec`; a :class:`TrainingRun` trains it (paper IV-B). The ``train`` command
parses its options into a spec; a notebook or a script builds one directly::

    from cmn_taichi import TrainingRun, TrainingSpec
    spec = TrainingSpec(out="models/m.pt", mpp=0.4, samples=4224, epochs=6, seeds=(0, 1))
    results = TrainingRun(spec).run()
    print(results.summary["test_accuracy_mean"])

The spec's rules are checked when it is made, with the command line's one-line messages. A run
renders the train, val and test datasets into ``data`` where they are missing (resumable), keeps
a checkpoint that this very spec already finished (on the datasets ``data`` now holds), resumes
an interrupted training from its last epoch, and scores each checkpoint on the unseen test
houses beside the trivial predictors.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import statistics
import time
from dataclasses import dataclass, fields
from pathlib import Path

from cmn_taichi.config import CROP_AT, MAX_SAMPLES, MAX_SEED, MAX_THREADS, TrainConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.files import spec_fields
from cmn_taichi.folders import check_writable, checkpoint_lock, hold
from cmn_taichi.perception.inputs import ARCHITECTURE_NAMES

DATA_SEEDS = {"train": 0, "val": 1, "test": 2}
"""The datasets' own seeds: every training seed sees the same samples."""
MAX_EPOCHS = 1000


@dataclass(frozen=True)
class TrainingSpec:
    """One training: the checkpoint it writes, the datasets it trains on and how it trains.

    Attributes:
        out: the checkpoint to write (.pt); with ``seeds``, ``OUT_seed<S>.pt`` for each.
        mpp: the coarse maps' MPP [m].
        seed: the training seed (initial weights, shuffles, mirroring, dropout).
        seeds: several training seeds, one checkpoint each; None: ``seed`` alone, into ``out``.
        data: where the datasets are, as ``train_<mpp>``, ``val_<mpp>``, ``test_<mpp>``
            (rendered there where missing).
        samples, val_samples, test_samples: each dataset's samples.
        label_at: the datasets' labels (:data:`~cmn_taichi.config.CROP_AT`).
        architecture: a name of :data:`~cmn_taichi.perception.inputs.ARCHITECTURE_NAMES`.
        epochs, lr, flip: as :class:`~cmn_taichi.config.TrainConfig`'s.
        threads: torch threads; None: torch's own choice.
    """

    out: Path
    mpp: float = 0.3
    seed: int = 0
    seeds: tuple[int, ...] | None = None
    data: Path = Path("cmn_data")
    samples: int = 16896
    val_samples: int = 1536
    test_samples: int = 2304
    label_at: str = "sample"
    architecture: str = "small-cnn"
    epochs: int = TrainConfig.epochs
    lr: float = TrainConfig.lr
    flip: bool = True
    threads: int | None = None

    def __post_init__(self) -> None:
        # paths and tuples as given from Python (strings, lists) in the form the run reads
        for name in ("out", "data"):
            try:
                object.__setattr__(self, name, Path(getattr(self, name)))
            except TypeError:
                raise CmnError(f"{name} is a path, got {getattr(self, name)!r}") from None
        if self.seeds is not None and not isinstance(self.seeds, (int, str)):
            object.__setattr__(self, "seeds", tuple(self.seeds))
        self.validate()

    def validate(self) -> None:
        """Every rule that ties the fields together, and each field's range.

        Raises:
            CmnError: one line saying what to change.
        """
        if self.out.suffix != ".pt":
            raise CmnError(f"--out must name a .pt file, got {self.out}")
        if not _number(self.mpp) or not self.mpp > 0:
            raise CmnError(f"meters per cell must be positive, got {self.mpp}")
        if self.seeds is not None and (not isinstance(self.seeds, tuple) or not self.seeds):
            raise CmnError(f"--seeds needs one seed or more, got {self.seeds!r}")
        named = [("--seed", self.seed), *(("--seeds", s) for s in self.seeds or ())]
        for option, seed in named:
            _whole(option, seed, 0, MAX_SEED, "seeds are 32-bit, as NumPy's and torch's own")
        if self.seeds is not None and len(set(self.seeds)) != len(self.seeds):
            raise CmnError(f"a seed is named twice in --seeds {','.join(map(str, self.seeds))}")
        for option, count in (
            ("--samples", self.samples),
            ("--val-samples", self.val_samples),
            ("--test-samples", self.test_samples),
        ):
            _whole(option, count, 1, MAX_SAMPLES, "a million panoramas take 77 GB to train on")
        _whole("--epochs", self.epochs, 1, MAX_EPOCHS)
        if self.threads is not None:
            _whole("--threads", self.threads, 1, MAX_THREADS, "CPU threads")
        if not _number(self.lr) or not self.lr > 0:
            raise CmnError(f"--lr must be a positive number, got {self.lr}")
        if not isinstance(self.flip, bool):
            raise CmnError(f"flip is True or False, got {self.flip!r}")
        if self.label_at not in CROP_AT:
            places = ", ".join(CROP_AT)
            raise CmnError(f"unknown --label-at {self.label_at!r}; choose from {places}")
        if self.architecture not in ARCHITECTURE_NAMES:
            names = ", ".join(ARCHITECTURE_NAMES)
            raise CmnError(f"unknown architecture {self.architecture!r}; choose from {names}")

    @property
    def seed_values(self) -> tuple[int, ...]:
        """The training seeds, one checkpoint each."""
        return self.seeds or (self.seed,)

    @property
    def checkpoints(self) -> list[Path]:
        """The checkpoint of each seed of :attr:`seed_values`, in their order."""
        if self.seeds is None:
            return [self.out]
        return [self.out.with_name(f"{self.out.stem}_seed{s}.pt") for s in self.seeds]

    def config(self, seed: int) -> TrainConfig:
        """How the checkpoint of ``seed`` is trained."""
        return TrainConfig(epochs=self.epochs, lr=self.lr, flip=self.flip, seed=seed)

    def data_folder(self, split: str) -> Path:
        """Where the dataset of ``split`` (train, val or test) of the spec's MPP lies."""
        return self.data / f"{split}_{self.mpp:g}"

    def sizes(self) -> dict[str, int]:
        """Each split's samples."""
        return {"train": self.samples, "val": self.val_samples, "test": self.test_samples}

    def to_json(self) -> dict:
        """The spec as JSON (paths as strings, tuples as lists); :meth:`from_json` reads it."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        return json.loads(json.dumps(out, default=str))

    @classmethod
    def from_json(cls, data: dict) -> TrainingSpec:
        """The spec that :meth:`to_json` wrote, validated.

        Raises:
            CmnError: an unknown or missing field, or a value of the wrong kind.
        """
        values = spec_fields(data, cls, "training spec")
        if "out" not in values:
            raise CmnError("a training spec names its checkpoint: 'out'")
        try:
            values["out"] = Path(values["out"])
            if "data" in values:
                values["data"] = Path(values["data"])
            if values.get("seeds") is not None:
                values["seeds"] = tuple(values["seeds"])
        except TypeError as exc:
            raise CmnError(f"not a training spec: {exc}") from None
        return cls(**values)


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _whole(option: str, value, low: int, high: int, why: str = "") -> None:
    if not isinstance(value, int) or isinstance(value, bool):
        raise CmnError(f"{option} must be a whole number, got {value!r}")
    if not low <= value <= high:
        raise CmnError(f"{option} must be {low} to {high}{f' ({why})' if why else ''}, got {value}")


@dataclass(frozen=True)
class TrainingResults:
    """What a run gave: each checkpoint's record, in the order of the spec's seeds, with its
    ``out`` and ``wall_seconds`` (0.0 for a checkpoint kept as this spec had finished it)."""

    spec: TrainingSpec
    records: tuple[dict, ...]

    @property
    def paths(self) -> list[Path]:
        """The checkpoints."""
        return [Path(r["out"]) for r in self.records]

    @property
    def summary(self) -> dict:
        """The run as the ``train`` command's ``--json`` prints it: MPP, architecture, each
        model's record and, over several seeds, the test accuracy's mean and spread."""
        report: dict = {
            "mpp": self.spec.mpp,
            "architecture": self.spec.architecture,
            "models": list(self.records),
        }
        if len(self.records) > 1:
            accuracies = [r["test"]["accuracy"] for r in self.records]
            report["test_accuracy_mean"] = statistics.mean(accuracies)
            report["test_accuracy_stdev"] = statistics.stdev(accuracies)
        return report


class TrainingRun:
    """A :class:`TrainingSpec` trained: a checkpoint the spec finished before is kept (a run
    over several seeds resumes at the first unfinished one), one of another run is refused
    unless ``force`` (which trains it again)."""

    def __init__(self, spec: TrainingSpec, force: bool = False):
        self.spec, self.force = spec, force

    def run(self, progress: bool = True) -> TrainingResults:
        """Render the datasets that are missing, train each seed's checkpoint that is not
        finished, score it on the test houses and write it; the results.

        Args:
            progress: show progress bars on stderr.

        Raises:
            CmnError: a checkpoint in use by another run, one of another run (without
                ``force``), or a data folder holding other datasets.
        """
        import torch

        spec = self.spec
        outs = spec.checkpoints
        configs = [spec.config(seed) for seed in spec.seed_values]
        if spec.threads is not None:
            torch.set_num_threads(spec.threads)
        with contextlib.ExitStack() as held:  # each checkpoint and its resume file: this run's
            for out in outs:
                held.enter_context(hold(out.parent, f"--out {out}", checkpoint_lock(out)))
            # a checkpoint this very run finished before it was stopped is kept, as evaluate
            # keeps its finished jobs: a run over several seeds resumes at the first unfinished
            finished = (
                {}
                if self.force
                else {out: self.finished(out, c) for out, c in zip(outs, configs, strict=True)}
            )
            for out in outs:
                if finished.get(out) is None:
                    check_writable(out, self.force, (".pt",))
            todo = [out for out in outs if finished.get(out) is None]
            splits = _load_splits(spec, self.datasets(progress), progress) if todo else {}
            records = []
            for config, out in zip(configs, outs, strict=True):
                kept = finished.get(out)
                if kept is not None:
                    records.append({**kept, "out": str(out), "wall_seconds": 0.0})
                else:
                    records.append(_train_one(spec, config, splits, out, progress))
        return TrainingResults(spec, tuple(records))

    def finished(self, out: Path, config: TrainConfig) -> dict | None:
        """The record of the checkpoint at ``out`` where it is this run's, finished: the same
        network, MPP, training settings and seed, trained and scored on the datasets that
        ``data`` now holds for this run (their shards' hashes); None otherwise (none there, or
        another)."""
        from cmn_taichi.files import canonical
        from cmn_taichi.perception.checkpoint import load
        from cmn_taichi.perception.dataset import read_dataset

        spec = self.spec
        if not out.is_file():
            return None
        try:
            record = load(out).record
            shards = {
                split: [
                    s["sha256"] for s in read_dataset(spec.data_folder(split), False)[0]["shards"]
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
                    record.get("data", {}).get(split, {}).get(k)
                    for k in ("label_at", "shards_sha256")
                ]
                for split in DATA_SEEDS
            },
            "scored": "test" in record,
        }
        asked = {
            "architecture": spec.architecture,
            "mpp": spec.mpp,
            "train_config": dataclasses.asdict(config),
            "data": {split: [spec.label_at, shards[split]] for split in DATA_SEEDS},
            "scored": True,
        }
        return record if canonical(ran) == canonical(asked) else None

    def datasets(self, progress: bool = True) -> dict[str, Path]:
        """The train, val and test datasets of the spec's MPP under ``data``, rendered where
        missing or unfinished.

        Raises:
            CmnError: a folder holding another dataset (never replaced from here: it may be
                someone's long render).
        """
        from tqdm import tqdm

        from cmn_taichi.perception.dataset import check_folder, intact_shards, plan, write_dataset
        from cmn_taichi.runtime import init_taichi

        spec = self.spec
        folders = {}
        todo = []
        for split, samples in spec.sizes().items():
            folder = spec.data_folder(split)
            manifest = plan(split, spec.mpp, samples, DATA_SEEDS[split], label_at=spec.label_at)
            remedy = (
                f"this run needs {samples} {split} samples with seed {DATA_SEEDS[split]}, labels "
                f"at the {spec.label_at} cell: choose another --data, or remove that folder"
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
                        disable=not progress,
                    ) as bar,
                ):
                    write_dataset(folder, manifest, progress=bar.update)
        return folders


def _load_splits(spec: TrainingSpec, folders: dict[str, Path], progress: bool) -> dict:
    """The datasets in memory as the architecture takes them: panoramas for the small CNN;
    frozen features (computed once, with the training samples' mirror images) otherwise."""
    from tqdm import tqdm

    from cmn_taichi.perception import training
    from cmn_taichi.perception.model import PretrainedFeatures

    if spec.architecture == "small-cnn":
        return {name: training.image_split(folder) for name, folder in folders.items()}
    features = PretrainedFeatures()
    splits = {}
    for name, folder in folders.items():
        with tqdm(desc=f"{name} features", unit="sample", disable=not progress) as bar:
            splits[name] = training.feature_split(
                folder, features, with_mirrored=name == "train", progress=bar.update
            )
    return splits


def _train_one(
    spec: TrainingSpec, config: TrainConfig, splits: dict, out: Path, progress: bool
) -> dict:
    """Train one seed's checkpoint, then score it on the test houses beside the trivial
    predictors and store the scores in it."""
    from tqdm import tqdm

    from cmn_taichi.perception import training
    from cmn_taichi.perception.dataset import label_placement
    from cmn_taichi.perception.labels import accuracy, occupied_iou, trivial_predictors
    from cmn_taichi.perception.model import build

    model = build(spec.architecture)  # its initial weights come from the seed in train()
    record = {
        "mpp": spec.mpp,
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
        disable=not progress,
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


def list_models(paths: list[Path] | tuple[Path, ...] = ()) -> list[dict]:
    """The checkpoints at ``paths``, or none given the bundled ones, each as the ``models``
    command lists it: its path, whether bundled, MPP, architecture, training and scores.

    Raises:
        CmnError: a checkpoint that is missing or cannot be read.
    """
    from cmn_taichi.perception.checkpoint import bundled, load

    models = []
    for path in list(paths) or bundled():
        checkpoint = load(path)
        r = checkpoint.record
        models.append(
            {
                "path": str(path),
                "bundled": not paths,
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
    return models
