"""A local occupancy grid at the predictor's resolution (paper IV-B, the authors' code): the
3 x 3 coarse cells around the robot, each upsampled to a 32 x 32 map as the authors' decoder
outputs it. The filter scores a prediction against every cell's crop upsampled this way, and the
predictor is trained on labels made this way."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

PREDICTION_SIZE = 32
"""Side of the predicted local map [pixels] (the authors' decoder output)."""


def upsample_labels(labels: np.ndarray, size: int = PREDICTION_SIZE) -> np.ndarray:
    """(..., n, n) crops -> (..., size, size) float32 maps, bilinear with pixel centres aligned
    and edges reflected, as scikit-image's ``resize`` does."""
    labels = np.asarray(labels, dtype=np.float64)
    n = labels.shape[-1]
    centres = (np.arange(size) + 0.5) * n / size - 0.5
    rows, cols = np.meshgrid(centres, centres, indexing="ij")
    flat = labels.reshape(-1, n, n)
    out = np.stack(
        [ndimage.map_coordinates(crop, [rows, cols], order=1, mode="mirror") for crop in flat]
    )
    return out.reshape(*labels.shape[:-2], size, size).astype(np.float32)
