"""Checkpoints of the local-occupancy predictor: the network's weights with what it is (its
architecture and MPP, input size, view order, prediction size, the code's version), how it was
trained (data, seed, epochs, time) and how well it predicts (validation and test scores), in one
``.pt`` file that ``torch.load(weights_only=True)`` reads. Weights are stored as float16 (half
the size; every reported score is measured on the weights as stored).

The bundled checkpoints live in this package's ``models`` folder, one per MPP, and ship in the
wheel; :func:`bundled` lists them and :func:`for_map` picks the one of a coarse map's MPP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import torch

from cmn_taichi.errors import CmnError
from cmn_taichi.filter.upsampling import PREDICTION_SIZE
from cmn_taichi.perception.inputs import INPUT_SIZE, VIEWS
from cmn_taichi.perception.model import SmallCNN, build

FORMAT = "cmn_taichi.local_occupancy/1"
BUNDLED = Path(__file__).with_name("models")
MPP_TOLERANCE = 1e-6


@dataclass
class Checkpoint:
    """A loaded predictor and its record (everything the file holds but the weights)."""

    model: torch.nn.Module
    record: dict
    path: Path | None = None

    @property
    def mpp(self) -> float:
        """The MPP of the coarse maps it was trained for.

        Raises:
            CmnError: the record holds none, or one that is not a positive number.
        """
        where = f"checkpoint {self.path or ''}"
        if "mpp" not in self.record:
            raise CmnError(f"{where} is damaged: it has no 'mpp'")
        mpp = self.record["mpp"]
        number = isinstance(mpp, (int, float)) and not isinstance(mpp, bool)
        if not (number and math.isfinite(mpp) and mpp > 0):
            raise CmnError(f"{where} is damaged: its MPP is {mpp!r}, not a positive number")
        return float(mpp)

    def check_mpp(self, mpp: float) -> None:
        """Raises CmnError unless the checkpoint was trained for coarse maps of ``mpp``."""
        if abs(self.mpp - mpp) > MPP_TOLERANCE:
            raise CmnError(
                f"checkpoint {self.path or ''} predicts the local occupancy of MPP "
                f"{self.mpp:g} maps, not {mpp:g}; pass a checkpoint trained at MPP {mpp:g}"
            )


def save(path: Path, model: torch.nn.Module, record: dict) -> None:
    """Write ``model`` (float16 weights) and ``record`` to ``path`` whole or not at all."""
    from cmn_taichi import __version__
    from cmn_taichi.files import atomic_path

    state = {k: (v.half() if v.is_floating_point() else v) for k, v in model.state_dict().items()}
    payload = {
        "format": FORMAT,
        "code_version": __version__,
        "architecture": model.architecture,
        "config": model.config,
        "input_size": INPUT_SIZE,
        "views": list(VIEWS),
        "prediction_size": PREDICTION_SIZE,
        **record,
        "state_dict": state,
    }
    with atomic_path(path) as partial:
        torch.save(payload, partial)


def load(path: str | Path) -> Checkpoint:
    """The checkpoint in ``path``, its network in evaluation mode with float32 weights.

    Raises:
        CmnError: no such file, not a checkpoint of this format, one without the entries of
            :data:`ENTRIES` (or with values of other types), weights that are not finite (NaN
            or inf: training diverged, or the file is damaged) or that do not fit.
    """
    path = Path(path)
    if not path.is_file():
        raise CmnError(f"no checkpoint at {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for a file that is no checkpoint
        raise CmnError(f"cannot read checkpoint {path}: {str(exc).splitlines()[0]}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CmnError(f"{path} is not a cmn_taichi local-occupancy checkpoint")
    _check_entries(payload, path)
    if tuple(payload["views"]) != VIEWS or payload["input_size"] != INPUT_SIZE:
        raise CmnError(
            f"{path} takes views {payload['views']} of {payload['input_size']} px; this version "
            f"takes {list(VIEWS)} of {INPUT_SIZE} px"
        )
    state = payload["state_dict"]
    bad = [name for name, value in state.items() if not torch.isfinite(value).all()]
    if bad:
        more = f" and {len(bad) - 3} more" if len(bad) > 3 else ""
        raise CmnError(
            f"checkpoint {path} holds weights that are not finite (NaN or inf) in "
            f"{', '.join(bad[:3])}{more}: its training diverged or the file is damaged"
        )
    try:
        model = build(payload["architecture"], payload["config"])
        model.load_state_dict({k: v.float() for k, v in state.items()})
    except (KeyError, TypeError, RuntimeError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise CmnError(f"checkpoint {path} does not fit its network: {first}") from None
    record = {k: v for k, v in payload.items() if k != "state_dict"}
    return Checkpoint(model.eval(), record, path)


ENTRIES: dict[str, type | tuple] = {
    "architecture": (str,),
    "config": (dict,),
    "input_size": (int,),
    "views": (list, tuple),
    "state_dict": (dict,),
}
"""The entries a checkpoint must hold to be loaded, and their types (its ``mpp``, which only
some uses read, is checked where it is read: :attr:`Checkpoint.mpp`)."""


def _check_entries(payload: dict, path: Path) -> None:
    """Refuse a checkpoint missing an entry of :data:`ENTRIES`, or with one of another type, or
    with weights that are not tensors."""
    from cmn_taichi.files import shape_error

    wrong = shape_error(payload, ENTRIES)
    if wrong:
        raise CmnError(f"checkpoint {path} is damaged: {wrong}")
    strays = [str(k) for k, v in payload["state_dict"].items() if not isinstance(v, torch.Tensor)]
    if strays:
        raise CmnError(f"checkpoint {path} is damaged: not a tensor: {', '.join(strays[:3])}")


def bundled() -> list[Path]:
    """The bundled checkpoints, by MPP."""
    return sorted(BUNDLED.glob("*.pt"))


def for_map(mpp: float, path: str | Path | None = None) -> Checkpoint:
    """The checkpoint for coarse maps of ``mpp``: the file ``path``; in the folder ``path``, or
    among the bundled ones (no ``path``), the one named :func:`bundled_name`.

    Raises:
        CmnError: no checkpoint for ``mpp`` there, or one trained for another MPP.
    """
    return load_checked(find(mpp, path), mpp)


def find(mpp: float, path: str | Path | None = None) -> Path:
    """Where :func:`for_map` reads the checkpoint of ``mpp`` from.

    Raises:
        CmnError: the folder (or the bundle) has none for ``mpp``.
    """
    folder = BUNDLED if path is None else Path(path)
    if path is not None and not folder.is_dir():
        return folder
    name = folder / bundled_name(mpp)
    if not name.is_file():
        have = sorted(p.name for p in folder.glob("*.pt"))
        where = "bundled" if path is None else f"in {folder}"
        raise CmnError(
            f"no local-occupancy model for MPP {mpp:g} {where} (have: "
            f"{', '.join(have) or 'none'}); train one with `python -m cmn_taichi train "
            f"--mpp {mpp:g}` and put it there as {name.name}"
        )
    return name


def load_checked(path: str | Path, mpp: float) -> Checkpoint:
    """:func:`load`, refusing a checkpoint trained for another MPP than ``mpp``, or one whose
    network does not read panoramas (the pretrained head reads EfficientNet features, which
    only the predictor comparison computes)."""
    checkpoint = load(path)
    checkpoint.check_mpp(mpp)
    architecture = checkpoint.record["architecture"]
    if architecture != SmallCNN.architecture:
        raise CmnError(
            f"checkpoint {path} is a {architecture} head, which reads EfficientNet features, "
            f"not panoramas; navigate, evaluate and predict take {SmallCNN.architecture} "
            "checkpoints (train --architecture small-cnn)"
        )
    return checkpoint


def bundled_name(mpp: float) -> str:
    return f"local_occupancy_mpp{mpp:g}.pt"
