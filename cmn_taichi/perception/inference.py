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
without it torch runs the prepared copy.
"""

from __future__ import annotations

import copy
import importlib
import importlib.util
import tempfile
import warnings
from pathlib import Path
from typing import cast

import numpy as np
import torch
from torch import nn

from cmn_taichi.filter.upsampling import PREDICTION_SIZE
from cmn_taichi.perception.inputs import INPUT_SIZE, VIEWS
from cmn_taichi.perception.model import SmallCNN, to_input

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
    """:func:`~cmn_taichi.perception.model.predict` of one network of an encoder and a decoder
    (a :class:`~cmn_taichi.perception.model.SmallCNN`), prepared once: ``predictor(panoramas)``,
    (B, 4, H, W, 3) uint8 -> (B, 32, 32) float32 probabilities, is ``predict(model, panoramas)``
    up to float rounding. It runs in two halves, as the network is built: :meth:`encode`, the
    encoder on single views, and :meth:`decode`, the decoder on the four views' features, so
    that a caller holding a view's features need not encode it again (a robot that turned in
    place sees its last views in another order).

    ``runtime`` (one of :data:`RUNTIMES`): ``onnxruntime``, each half (the encoder with the input
    normalisation, the decoder with the sigmoid) exported to ONNX and run by ONNX Runtime on
    torch's number of threads; ``torch``, :func:`prepare`'s copy; None, ONNX Runtime for a
    SmallCNN where it is installed, else torch. Either way a view's features do not depend on
    the views encoded with it.
    """

    def __init__(self, model: nn.Module, runtime: str | None = None) -> None:
        if not all(isinstance(getattr(model, h, None), nn.Module) for h in ("encoder", "decoder")):
            raise ValueError(f"a {type(model).__name__} has no encoder and decoder to run")
        if runtime is None:
            ort = isinstance(model, SmallCNN) and onnxruntime_available()
            runtime = "onnxruntime" if ort else "torch"
        if runtime not in RUNTIMES:
            raise ValueError(f"unknown runtime {runtime!r}; choose one of {', '.join(RUNTIMES)}")
        self.runtime = runtime
        self.model = prepare(model)
        self._encoder, self._decoder = _halves(self.model)
        self._sessions = None
        # F, each view's: what the encoder gives a view (one view never reads it back)
        self.features = self.encode(np.zeros((1, INPUT_SIZE, INPUT_SIZE, 3), np.uint8)).shape[1]
        if runtime == "onnxruntime":
            self._sessions = _sessions(self.model, self.features)

    def __call__(self, panoramas: np.ndarray) -> np.ndarray:
        panoramas = np.asarray(panoramas)
        features = self.encode(panoramas.reshape(-1, *panoramas.shape[2:]))
        return self.decode(features.reshape(len(panoramas), len(VIEWS), self.features))

    def encode(self, views: np.ndarray) -> np.ndarray:
        """(N, H, W, 3) uint8 views -> (N, F) float32 features, each view's on its own."""
        if len(views) == 0:
            return np.zeros((0, self.features), np.float32)
        if self._sessions is None:
            with torch.inference_mode():
                out = [
                    self._encoder(_view_input(views[i : i + TORCH_BATCH * len(VIEWS)]))
                    for i in range(0, len(views), TORCH_BATCH * len(VIEWS))
                ]
                return torch.cat(out).flatten(1).numpy()
        return self._sessions[0].run(None, {"views": np.ascontiguousarray(views, np.uint8)})[0]

    def decode(self, features: np.ndarray) -> np.ndarray:
        """(B, 4, F) features of the views front, left, back, right -> (B, 32, 32) float32
        probabilities."""
        if len(features) == 0:
            return np.zeros((0, PREDICTION_SIZE, PREDICTION_SIZE), np.float32)
        flat = np.ascontiguousarray(features, np.float32).reshape(len(features), -1)
        if self._sessions is None:
            with torch.inference_mode():
                return torch.sigmoid(self._decoder(torch.from_numpy(flat))).numpy()
        return self._sessions[1].run(None, {"features": flat})[0]


def _halves(model: nn.Module) -> tuple[nn.Module, nn.Module]:
    """The encoder and the decoder of ``model``."""
    return cast(nn.Module, model.encoder), cast(nn.Module, model.decoder)


def _view_input(views) -> torch.Tensor:
    """(N, H, W, 3) uint8 views -> (N, 3, H, W) normalised float32, as :func:`to_input`."""
    x = views if torch.is_tensor(views) else torch.as_tensor(np.asarray(views))
    return to_input(x[:, None])[:, 0]


class _Encode(nn.Module):
    """uint8 views -> features: the first half ONNX Runtime runs."""

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.encoder = _halves(model)[0]

    def forward(self, views: torch.Tensor) -> torch.Tensor:
        return self.encoder(_view_input(views)).flatten(1)


class _Decode(nn.Module):
    """Features -> probabilities: the second half."""

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.decoder = _halves(model)[1]

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.decoder(features))


def _sessions(model: nn.Module, features_per_view: int) -> tuple:
    """ONNX Runtime sessions of the encoder and the decoder of ``model``, for any batch."""
    onnxruntime = importlib.import_module("onnxruntime")  # optional: typed as Any
    views = torch.zeros((2, INPUT_SIZE, INPUT_SIZE, 3), dtype=torch.uint8)
    features = torch.zeros((2, len(VIEWS) * features_per_view))
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = torch.get_num_threads()
    options.inter_op_num_threads = 1
    # the loop hands the cores to the ray caster between predictions: idle threads sleep
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    sessions = []
    halves = ((_Encode(model), views, "views"), (_Decode(model), features, "features"))
    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        for index, (half, example, name) in enumerate(halves):
            path = Path(folder) / f"half{index}.onnx"
            torch.onnx.export(
                half,
                (example,),
                path,
                input_names=[name],
                output_names=["out"],
                dynamic_axes={name: {0: "batch"}, "out": {0: "batch"}},
                dynamo=False,
            )
            session = onnxruntime.InferenceSession(
                str(path), options, providers=["CPUExecutionProvider"]
            )
            sessions.append(session)
    return tuple(sessions)


def runtime_version() -> str:
    """The runtime, with its version, that a :class:`Predictor` of a
    :class:`~cmn_taichi.perception.model.SmallCNN` takes here (as evaluate records it)."""
    if onnxruntime_available():
        import onnxruntime

        return f"onnxruntime {onnxruntime.__version__}"
    return f"torch {torch.__version__}"
