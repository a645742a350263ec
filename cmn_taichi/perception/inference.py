"""The local-occupancy predictor prepared for the navigation loop, once, from a loaded network.

Preparing changes how the network computes, not what: every batch norm, a fixed affine map per
channel at inference, is folded into the weights and bias of the convolution before it; dropout,
the identity at inference, is removed; the convolutions' weights are laid out channels-last, the
layout of the panoramas themselves, so that no call reorders them. The prepared copy predicts
what the network does in evaluation mode up to float rounding (within 1e-5) and cannot be
trained; the network handed in is left as it is.

A :class:`Predictor` runs a :class:`~cmn_taichi.perception.model.SmallCNN` in ONNX Runtime
where ``onnxruntime`` and ``onnx`` (its exporter's dependency) are installed, two to four times
faster than torch on a CPU of two threads (``scripts/bench_predictor.py``); it is optional, and
without it (or for other networks) torch runs the prepared copy.
"""

from __future__ import annotations

import copy
import importlib
import importlib.util
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

from cmn_taichi.filter.upsampling import PREDICTION_SIZE
from cmn_taichi.perception.inputs import INPUT_SIZE, VIEWS
from cmn_taichi.perception.model import SmallCNN, predict, to_input

RUNTIMES = ("onnxruntime", "torch")
TORCH_BATCH = 32
"""Panoramas per forward pass in torch: above it the activations outgrow the cache and a
panorama takes longer on a CPU (ONNX Runtime keeps its time per panorama at any batch)."""


def prepare(model: nn.Module) -> nn.Module:
    """A copy of ``model`` for inference: in evaluation mode, without gradients, its batch norms
    folded into the convolutions before them, without dropout, its weights channels-last."""
    prepared = copy.deepcopy(model).eval()
    fold_batch_norms(prepared)
    remove_dropout(prepared)
    prepared.requires_grad_(False)
    return prepared.to(memory_format=torch.channels_last)  # type: ignore[call-overload]


@torch.no_grad()
def fold_batch_norms(model: nn.Module) -> nn.Module:
    """Fold each ``BatchNorm2d`` that follows a ``Conv2d`` in an ``nn.Sequential`` of ``model``
    into that convolution (in place): the batch norm's y = (x - mean) * g + b with
    g = weight / sqrt(var + eps) becomes the convolution's weight * g and bias
    (bias - mean) * g + b, and the batch norm the identity. Returns ``model``, in evaluation mode.

    Raises:
        ValueError: a batch norm that follows no convolution, which cannot be folded.
    """
    model.eval()
    for sequence in model.modules():
        if not isinstance(sequence, nn.Sequential):
            continue
        layers = list(sequence.children())
        for index, layer in enumerate(layers):
            if not isinstance(layer, nn.BatchNorm2d):
                continue
            conv = layers[index - 1] if index else None
            if not isinstance(conv, nn.Conv2d):
                raise ValueError("a batch norm that follows no convolution cannot be folded")
            _fold(conv, layer)
            sequence[index] = nn.Identity()
    if any(isinstance(m, nn.modules.batchnorm._BatchNorm) for m in model.modules()):
        raise ValueError("a batch norm outside an nn.Sequential after a convolution is left")
    return model


def _fold(conv: nn.Conv2d, norm: nn.BatchNorm2d) -> None:
    assert norm.running_mean is not None and norm.running_var is not None  # tracked statistics
    gain = torch.rsqrt(norm.running_var + norm.eps)
    shift = -norm.running_mean * gain
    if norm.affine:
        gain, shift = gain * norm.weight, shift * norm.weight + norm.bias
    bias = conv.bias if conv.bias is not None else torch.zeros_like(norm.running_mean)
    conv.weight.copy_(conv.weight * gain.view(-1, 1, 1, 1))
    conv.bias = nn.Parameter(bias * gain + shift)


def remove_dropout(model: nn.Module) -> nn.Module:
    """Replace every dropout of ``model`` by the identity (in place), what it is at inference."""
    for sequence in model.modules():
        for name, layer in sequence.named_children():
            if isinstance(layer, nn.modules.dropout._DropoutNd):
                setattr(sequence, name, nn.Identity())
    return model


def onnxruntime_available() -> bool:
    """Whether ONNX Runtime and the ONNX exporter's ``onnx`` are installed."""
    return all(importlib.util.find_spec(name) is not None for name in ("onnxruntime", "onnx"))


class Predictor:
    """:func:`~cmn_taichi.perception.model.predict` of one network, prepared once:
    ``predictor(panoramas)``, (B, 4, H, W, 3) uint8 -> (B, 32, 32) float32 probabilities, is
    ``predict(model, panoramas)`` up to float rounding.

    ``runtime`` (one of :data:`RUNTIMES`): ``onnxruntime``, the network with its input
    normalisation and sigmoid exported to ONNX and run by ONNX Runtime on torch's number of
    threads; ``torch``, :func:`prepare`'s copy; None, ONNX Runtime for a
    :class:`~cmn_taichi.perception.model.SmallCNN` where it is installed, else torch.
    """

    def __init__(self, model: nn.Module, runtime: str | None = None) -> None:
        if runtime is None:
            ort = isinstance(model, SmallCNN) and onnxruntime_available()
            runtime = "onnxruntime" if ort else "torch"
        if runtime not in RUNTIMES:
            raise ValueError(f"unknown runtime {runtime!r}; choose one of {', '.join(RUNTIMES)}")
        self.runtime = runtime
        self.model = prepare(model)
        self._session = _session(self.model) if runtime == "onnxruntime" else None

    def __call__(self, panoramas: np.ndarray) -> np.ndarray:
        if self._session is None:
            return predict(self.model, panoramas, TORCH_BATCH)
        if len(panoramas) == 0:
            return np.zeros((0, PREDICTION_SIZE, PREDICTION_SIZE), np.float32)
        inputs = {"panoramas": np.ascontiguousarray(panoramas, np.uint8)}
        return self._session.run(None, inputs)[0]


class _Probabilities(nn.Module):
    """uint8 panoramas -> probabilities: what ONNX Runtime runs."""

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(self, panoramas: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.model(to_input(panoramas)))


def _session(model: nn.Module):
    """An ONNX Runtime session of ``model`` for any batch."""
    onnxruntime = importlib.import_module("onnxruntime")  # optional: typed as Any
    example = torch.zeros((2, len(VIEWS), INPUT_SIZE, INPUT_SIZE, 3), dtype=torch.uint8)
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = torch.get_num_threads()
    options.inter_op_num_threads = 1
    # the loop hands the cores to the ray caster between predictions: idle threads sleep
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        path = Path(folder) / "predictor.onnx"
        torch.onnx.export(
            _Probabilities(model),
            (example,),
            path,
            input_names=["panoramas"],
            output_names=["probabilities"],
            dynamic_axes={"panoramas": {0: "batch"}, "probabilities": {0: "batch"}},
            dynamo=False,
        )
        return onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def runtime_version() -> str:
    """The runtime, with its version, that a :class:`Predictor` of a
    :class:`~cmn_taichi.perception.model.SmallCNN` takes here (as evaluate records it)."""
    if onnxruntime_available():
        import onnxruntime

        return f"onnxruntime {onnxruntime.__version__}"
    return f"torch {torch.__version__}"
