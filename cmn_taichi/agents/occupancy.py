"""Occupancy sources: where an agent's local occupancy grid comes from (paper IV-B, V-A).

A source turns the stacked observations of B robots into local occupancy in the map frame
(north at the top), values in [0, 1]: the true (B, n, n) crop in Task CG; in Tasks CI and HD the
perception model's (B, 32, 32) prediction of the 3 x 3 crop from the panorama, which the
localizer scores as the authors do (rounded, at 32 x 32).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from cmn_taichi.actions import egocentric_to_map
from cmn_taichi.filter.upsampling import PREDICTION_SIZE

if TYPE_CHECKING:  # for annotations only: this module never imports torch itself
    import torch


class OccupancySource(Protocol):
    def __call__(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        """(B, n, n) float32 local occupancy in the map frame; rows of episodes not ``active``
        (B,) may hold anything."""


class TrueLocalOccupancy:
    """Task CG: the grid observation is the true local occupancy; the robot turns it into the
    map frame with its known heading."""

    def __call__(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        grids = egocentric_to_map(observations["grid"], np.asarray(observations["heading"]))
        return grids.astype(np.float32)


class PredictedLocalOccupancy:
    """Tasks CI and HD: the predictor's egocentric 32 x 32 map of the 3 x 3 cells around the
    robot, from the panorama, turned into the map frame by the heading; one batched forward pass
    for all active episodes, of the network prepared once for inference
    (:class:`~cmn_taichi.perception.inference.Predictor`: batch norms folded, in ONNX Runtime
    where it is installed); ``model`` itself is left as it is."""

    def __init__(self, model: torch.nn.Module) -> None:
        from cmn_taichi.perception.inference import Predictor

        self.predictor = Predictor(model)
        self.last: np.ndarray | None = None

    def __call__(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        panoramas = observations["panorama"]
        if self.last is None or len(self.last) != len(panoramas):
            self.last = np.zeros((len(panoramas), PREDICTION_SIZE, PREDICTION_SIZE), np.float32)
        chosen = np.flatnonzero(active)
        if chosen.size:
            predicted = self.predictor(panoramas[chosen])
            headings = np.asarray(observations["heading"])[chosen]
            self.last[chosen] = egocentric_to_map(predicted, headings)
        return self.last.copy()
