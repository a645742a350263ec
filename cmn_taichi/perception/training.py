"""Training the local-occupancy predictor (paper IV-B): binary cross-entropy between the
predicted 32 x 32 map and the upsampled 3 x 3 label, Adam, a validation pass after every epoch
and the best epoch's weights kept (by the authors' rounded accuracy on the validation houses).

A run is deterministic for its seed: the initial weights, each epoch's shuffle, mirroring and
dropout come from seeds of (seed, epoch), so a run interrupted after epoch k and resumed from
its resume file ends as the uninterrupted run would. The resume file (``CKPT.resume.pt``,
written after every epoch) holds the last epoch's model and optimizer; it goes once the run
is done.

Mirroring (``flip``) doubles the data honestly: a house seen in a mirror is still a house. The
panorama's front and back views flip left to right, its left and right views swap (and flip),
and the egocentric label flips left to right.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from cmn_taichi.config import TrainConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.files import atomic_path, canonical
from cmn_taichi.filter.upsampling import upsample_labels
from cmn_taichi.perception import checkpoint
from cmn_taichi.perception.labels import accuracy, occupied_iou


@dataclass
class Split:
    """A split's samples in memory: ``inputs`` maps (indices, mirrored) to a network's input
    batch; ``labels`` (N, 3, 3) egocentric crops; ``targets`` (N, 32, 32) their upsampling."""

    inputs: Callable[[np.ndarray, bool], torch.Tensor]
    labels: np.ndarray
    targets: np.ndarray
    manifest: dict

    def __len__(self) -> int:
        return len(self.labels)


def read_split(folder: Path) -> tuple[dict, np.ndarray, np.ndarray]:
    """A finished dataset's manifest, (N, 4, H, W, 3) panoramas and (N, 3, 3) labels."""
    from cmn_taichi.perception.dataset import read_dataset

    manifest, load = read_dataset(folder)
    shards = [load(k) for k in range(len(manifest["shards"]))]
    panoramas = np.concatenate([s["panorama"] for s in shards])
    labels = np.concatenate([s["label"] for s in shards])
    return manifest, panoramas, labels


def mirror_panoramas(panoramas: np.ndarray) -> np.ndarray:
    """(N, 4, H, W, 3) front, left, back, right -> the mirrored house's panoramas."""
    return panoramas[:, [0, 3, 2, 1], :, ::-1]


def image_split(folder: Path) -> Split:
    """A dataset as raw panoramas (for :class:`SmallCNN`)."""
    from cmn_taichi.perception.model import to_input

    manifest, panoramas, labels = read_split(folder)

    def inputs(index: np.ndarray, mirrored: bool) -> torch.Tensor:
        chosen = panoramas[index]
        return to_input(np.ascontiguousarray(mirror_panoramas(chosen) if mirrored else chosen))

    return Split(inputs, labels, upsample_labels(labels), manifest)


def feature_split(
    folder: Path, features, with_mirrored: bool = True, batch: int = 64, progress=None
) -> Split:
    """A dataset as frozen features (for :class:`PretrainedFeatureHead`) of its panoramas and,
    ``with_mirrored`` (the training split), of their mirror images, computed once."""
    from cmn_taichi.perception.model import to_input

    manifest, panoramas, labels = read_split(folder)
    computed = {}
    for mirrored in (False, True) if with_mirrored else (False,):
        parts = []
        for start in range(0, len(panoramas), batch):
            chosen = panoramas[start : start + batch]
            chosen = np.ascontiguousarray(mirror_panoramas(chosen) if mirrored else chosen)
            parts.append(features(to_input(chosen)))
            if progress is not None:
                progress(len(chosen))
        computed[mirrored] = torch.cat(parts)

    def inputs(index: np.ndarray, mirrored: bool) -> torch.Tensor:
        return computed[mirrored][torch.as_tensor(index)]

    return Split(inputs, labels, upsample_labels(labels), manifest)


@torch.inference_mode()
def evaluate(model: torch.nn.Module, split: Split, batch: int = 256) -> dict:
    """Mean accuracy (the authors' rounded score), pooled occupied IoU and mean BCE loss."""
    model.eval()
    predictions, losses = [], []
    for start in range(0, len(split), batch):
        index = np.arange(start, min(start + batch, len(split)))
        logits = model(split.inputs(index, False))
        target = torch.from_numpy(split.targets[index])
        losses.append(
            float(torch.nn.functional.binary_cross_entropy_with_logits(logits, target)) * len(index)
        )
        predictions.append(torch.sigmoid(logits).numpy())
    predicted = np.concatenate(predictions)
    return {
        "accuracy": float(accuracy(predicted, split.targets).mean()),
        "iou": occupied_iou(predicted, split.targets),
        "loss": sum(losses) / len(split),
    }


def resume_path(out: Path) -> Path:
    return out.with_name(out.stem + ".resume.pt")


def train(
    model: torch.nn.Module,
    train_split: Split,
    val_split: Split,
    config: TrainConfig,
    out: Path,
    record: dict,
    progress: Callable[[int], None] | None = None,
    on_epoch: Callable[[dict], None] | None = None,
    more_scores: Callable[[torch.nn.Module], dict] | None = None,
) -> dict:
    """Train ``model`` and write the best validation epoch's checkpoint to ``out`` with
    ``record`` (what it is for: MPP, data), the training history, its validation scores and
    ``more_scores(model)`` of the weights as stored (e.g. on the test houses); resumes from
    :func:`resume_path` where a run with the same settings left one. Returns the record.

    The checkpoint is written once, whole, when everything in it is known, and the resume file
    goes only after it: a run killed at any point leaves either no checkpoint (and resumes) or
    the finished one. A resume file that cannot be read is a lost cache: the run starts over.

    Raises:
        CmnError: a resume file of a run with other settings.
    """
    out = Path(out)
    settings = _settings(record, config, model)
    # every architecture keeps its constructor's arguments in ``config`` (model.build)
    model.load_state_dict(_initial_state(type(model), cast(dict, model.config), config.seed))
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    state: dict[str, Any] = {"epoch": 0, "history": [], "best": None, "seconds": 0.0}
    best_state: dict[str, torch.Tensor] | None = None
    resume = resume_path(out)
    saved = _read_resume(resume)
    if saved is not None:
        if canonical(_without_epochs(saved["settings"])) != canonical(_without_epochs(settings)):
            raise CmnError(
                f"{resume} is left by a run with other settings; remove it or choose another out"
            )
        model.load_state_dict(saved["model"])
        optimizer.load_state_dict(saved["optimizer"])
        state, best_state = saved["state"], saved["best_model"]
    while state["epoch"] < config.epochs:
        epoch = state["epoch"]
        start = time.perf_counter()
        loss = _epoch(model, optimizer, train_split, config, epoch, progress)
        scores = evaluate(model, val_split)
        state["seconds"] += time.perf_counter() - start
        entry = {
            "epoch": epoch + 1,
            "train_loss": loss,
            **{f"val_{k}": v for k, v in scores.items()},
        }
        state["history"].append(entry)
        if state["best"] is None or scores["accuracy"] > state["best"]["val_accuracy"]:
            state["best"] = entry
            best_state = {k: v.clone() for k, v in model.state_dict().items()}
        state["epoch"] = epoch + 1
        with atomic_path(resume) as partial:
            torch.save(
                {
                    "settings": settings,
                    "model": model.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "state": state,
                    "best_model": best_state,
                },
                partial,
            )
        if on_epoch is not None:
            on_epoch(entry)
    assert best_state is not None  # epochs >= 1: one ran here or in the run resumed
    # the weights as the checkpoint stores them (float16), so that its scores are theirs
    model.load_state_dict(
        {k: v.half().float() if v.is_floating_point() else v for k, v in best_state.items()}
    )
    final = {
        **record,
        "train_config": {**asdict(config), "epochs": state["epoch"]},
        "epochs": state["epoch"],
        "best_epoch": state["best"]["epoch"],
        "history": state["history"],
        "train_seconds": state["seconds"],
        "threads": torch.get_num_threads(),
    }
    final["validation"] = evaluate(model, val_split)
    if more_scores is not None:
        final.update(more_scores(model))
    checkpoint.save(out, model, final)
    resume.unlink()
    return final


RESUME_KEYS = ("settings", "model", "optimizer", "state", "best_model")


def _read_resume(path: Path) -> dict | None:
    """The resume file at ``path``, or None where there is none or it cannot be read (said on
    stderr: its epochs are trained again)."""
    if not path.is_file():
        return None
    try:
        saved = torch.load(path, map_location="cpu", weights_only=True)
        if not isinstance(saved, dict) or any(k not in saved for k in RESUME_KEYS):
            raise ValueError("not a resume file of this version")
        if not isinstance(saved["state"], dict) or not isinstance(saved["state"].get("epoch"), int):
            raise ValueError("no epoch count")
    except Exception as exc:  # torch raises many kinds for a file that is no resume file
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        print(f"warning: {path} cannot be read ({first}); training from the start", file=sys.stderr)
        return None
    return saved


def _settings(record: dict, config: TrainConfig, model) -> dict:
    return {**record, "train_config": asdict(config), "architecture": model.architecture}


def _without_epochs(settings: dict | None) -> dict | None:
    """Settings a resumed run must share: all but the epoch count, which may grow (or shrink
    to the epochs done) since each epoch depends on the seed and its index alone."""
    if not isinstance(settings, dict) or not isinstance(settings.get("train_config"), dict):
        return None
    config = {k: v for k, v in settings["train_config"].items() if k != "epochs"}
    return {**settings, "train_config": config}


def _initial_state(cls, config: dict, seed: int) -> dict:
    torch.manual_seed(seed)
    return cls(**config).state_dict()


def _epoch(model, optimizer, split: Split, config: TrainConfig, epoch: int, progress) -> float:
    """One pass over the shuffled training samples; the mean loss."""
    model.train()
    rng = np.random.default_rng([config.seed, epoch])
    torch.manual_seed(int(rng.integers(2**62)))
    order = rng.permutation(len(split))
    mirrored = rng.random(len(order) // config.batch_size + 1) < 0.5 if config.flip else None
    total = 0.0
    for k, start in enumerate(range(0, len(order), config.batch_size)):
        index = order[start : start + config.batch_size]
        flip = bool(mirrored[k]) if mirrored is not None else False
        target = torch.from_numpy(split.targets[index])
        if flip:
            target = target.flip(-1)
        logits = model(split.inputs(index, flip))
        loss = torch.nn.functional.binary_cross_entropy_with_logits(logits, target)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        total += loss.item() * len(index)
        if progress is not None:
            progress(len(index))
    return total / len(order)
