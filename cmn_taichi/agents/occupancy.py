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
    robot, from the panorama, turned into the map frame by the heading; one batched pass for
    all active episodes, of the network prepared once for inference
    (:class:`~cmn_taichi.perception.inference.Predictor`: batch norms folded, in ONNX Runtime
    where it is installed); ``model`` itself is left as it is.

    A robot that turned in place since its last panorama sees the same views in another order
    (its heading says by how many quarter turns); where its panorama is its last one's views
    turned, pixel for pixel, their features are taken from the last pass and only the decoder
    runs: the prediction is the one a fresh pass gives, the views' encoding saved."""

    def __init__(self, model: torch.nn.Module) -> None:
        from cmn_taichi.perception.inference import Predictor

        self.predictor = Predictor(model)
        self.last: np.ndarray | None = None
        self.encoded = 0  # panoramas whose views were encoded (the rest were turned)
        # each slot's last panorama, its views' features and the heading it was seen at
        self._panoramas = self._features = self._headings = self._seen = np.zeros(0)

    def __call__(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        from cmn_taichi.render.panorama import rotate_views

        panoramas = observations["panorama"]
        headings = np.asarray(observations["heading"], dtype=np.int64)
        batch, views = panoramas.shape[:2]
        if self.last is None or len(self.last) != batch:
            self.last = np.zeros((batch, PREDICTION_SIZE, PREDICTION_SIZE), np.float32)
            self._panoramas = np.zeros_like(panoramas)
            self._features = np.zeros((batch, views, self.predictor.features), np.float32)
            self._headings = np.zeros(batch, np.int64)
            self._seen = np.zeros(batch, bool)
        chosen = np.flatnonzero(active)
        turns = (headings[chosen] - self._headings[chosen]) % 4
        before = rotate_views(self._panoramas[chosen], turns)
        same = (before == panoramas[chosen]).reshape(chosen.size, -1).all(axis=1)
        turned = self._seen[chosen] & same
        fresh = chosen[~turned]
        features = rotate_views(self._features[chosen], turns)
        encoded = self.predictor.encode(panoramas[fresh].reshape(-1, *panoramas.shape[2:]))
        features[~turned] = encoded.reshape(fresh.size, views, self.predictor.features)
        self.encoded += fresh.size
        if chosen.size:
            predicted = self.predictor.decode(features)
            self.last[chosen] = egocentric_to_map(predicted, headings[chosen])
        self._panoramas[chosen] = panoramas[chosen]
        self._features[chosen] = features
        self._headings[chosen] = headings[chosen]
        self._seen[chosen] = True
        return self.last.copy()
