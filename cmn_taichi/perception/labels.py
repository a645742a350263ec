"""Local-occupancy labels as the predictor sees them, and the scores of a prediction.

The label of a sample is its 3 x 3 coarse-map crop upsampled to the predictor's 32 x 32 map
(:func:`cmn_taichi.filter.upsampling.upsample_labels`). A prediction is scored as the authors
score it (eq. 2 on the rounded maps), ``accuracy = 1 - sum |round(pred) - round(label)| / 32^2``,
and by the intersection over union of the occupied pixels over a whole set of samples.
"""

from __future__ import annotations

import numpy as np

from cmn_taichi.filter.upsampling import upsample_labels


def accuracy(predictions: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """The authors' score of each (..., s, s) prediction against its upsampled label: the share
    of pixels that agree once both are rounded."""
    agree = np.round(predictions) == np.round(labels)
    return agree.mean(axis=(-2, -1))


def occupied_iou(predictions: np.ndarray, labels: np.ndarray) -> float:
    """Intersection over union of the occupied (rounded to 1) pixels, pooled over all samples
    (a prediction of all free scores 0, however many crops are empty); 1 if none has any."""
    predicted = np.broadcast_to(np.round(predictions) >= 1, np.shape(labels))
    true = np.round(labels) >= 1
    union = int((predicted | true).sum())
    return float((predicted & true).sum() / union) if union else 1.0


def trivial_predictors(train_labels: np.ndarray) -> dict[str, np.ndarray]:
    """The two predictions a model must beat: every pixel free, and the training set's mean
    upsampled label (the same map for every sample)."""
    mean = upsample_labels(train_labels).mean(axis=0)
    return {"all free": np.zeros_like(mean), "training mean": mean}


def cell_means(prediction: np.ndarray) -> np.ndarray:
    """(32, 32) -> (3, 3): each coarse cell's mean predicted occupancy, pixels taken by the
    cell under their centres."""
    size = prediction.shape[-1]
    cell = np.floor((np.arange(size) + 0.5) * 3 / size).astype(int)
    out = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = prediction[np.ix_(cell == i, cell == j)].mean()
    return out
