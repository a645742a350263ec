"""The modified discrete Bayes filter of the paper (IV-C), one function per equation, in NumPy.

This is the reference the Taichi kernels (:mod:`cmn_taichi.filter.kernels`) are tested against.
States are the free cells of the coarse map (``coarse_map == 0``); occupied cells hold no mass.
"""

from __future__ import annotations

import numpy as np

from cmn_taichi.actions import STEP
from cmn_taichi.config import AgentConfig
from cmn_taichi.filter.upsampling import upsample_labels

LOG_FLOOR = 1e-12  # keeps log(0) finite: a cell that matches nothing keeps a tiny weight
EXACT_TOLERANCE = 1e-6  # mean absolute difference below which a crop equals the observation
PREDICTED_CROP = 3  # a predicted local map shows the 3 x 3 coarse cells around the robot


def uniform_belief(coarse_map: np.ndarray) -> np.ndarray:
    """The initial belief: uniform over the free cells (the start is unknown)."""
    free = coarse_map == 0
    return free / free.sum()


def predictive_belief(
    belief: np.ndarray, coarse_map: np.ndarray, heading: int, p: float
) -> np.ndarray:
    """The "noisy" transition update (eq. 1) after one move_forward along ``heading``.

    Mass moves one cell along the heading with probability ``p`` and stays with ``1 - p``; mass
    whose next cell is occupied or off the map stays where it is.
    """
    free = coarse_map == 0
    d_row, d_col = STEP[heading]
    blocked = ~_shift(free, -d_row, -d_col, fill=False)  # the next cell is not free
    moving = p * belief * ~blocked
    arrived = _shift(moving, d_row, d_col, fill=0.0)
    return (belief - moving + arrived) * free


EXACT_MATCH, MISMATCH = 1.01, 0.01  # the authors' scores of an exact grid match and any other


def measurement_likelihood(
    local_occupancy: np.ndarray, coarse_map: np.ndarray, exact: bool = False
) -> np.ndarray:
    """The measurement model (eq. 2) of every cell: ``1 - |m_hat - m| / n^2``; with ``exact``,
    the authors' grid-observation score instead: 1.01 where the crop equals the observation,
    0.01 elsewhere.

    Args:
        local_occupancy: (n, n) observed local occupancy in the map frame, n odd; values in [0, 1].
        coarse_map: (H, W) 1 = occupied; the outside of the map counts as occupied.

    Returns:
        (H, W) likelihood, 0 on occupied cells.
    """
    n = local_occupancy.shape[0]
    half = n // 2
    padded = np.pad(coarse_map.astype(np.float64), half, constant_values=1.0)
    rows, cols = coarse_map.shape
    windows = np.lib.stride_tricks.sliding_window_view(padded, (n, n))[:rows, :cols]
    difference = np.abs(windows - local_occupancy).sum(axis=(-2, -1)) / n**2
    score = (
        np.where(difference < EXACT_TOLERANCE, EXACT_MATCH, MISMATCH) if exact else 1 - difference
    )
    return score * (coarse_map == 0)


def predicted_likelihood(prediction: np.ndarray, coarse_map: np.ndarray) -> np.ndarray:
    """Eq. 2 as the authors score a predicted local map (Tasks CI and HD): every free cell's
    3 x 3 crop upsampled bilinearly to the prediction's size, both rounded to 0 / 1, and
    ``1 - mean |round(prediction) - round(upsampled crop)|``; one cell at a time (the plain
    reference of the Taichi kernel, which looks the 512 possible crops up instead).

    Args:
        prediction: (s, s) predicted occupancy probabilities in the map frame, s even (32).
        coarse_map: (H, W) 1 = occupied; the outside of the map counts as occupied.
    """
    n = PREDICTED_CROP
    padded = np.pad(coarse_map, n // 2, constant_values=1)
    predicted = np.round(prediction)
    out = np.zeros(coarse_map.shape)
    for r, c in zip(*np.nonzero(coarse_map == 0), strict=True):
        crop = upsample_labels(padded[r : r + n, c : c + n], prediction.shape[-1])
        out[r, c] = 1.0 - np.abs(predicted - np.round(crop)).mean()
    return out


def corrected_belief(
    predictive: np.ndarray,
    likelihood: np.ndarray,
    w_obs: float = AgentConfig.w_obs,
    w_trans: float = AgentConfig.w_trans,
) -> np.ndarray:
    """The correction (eq. 3) in log space: ``belief ~ exp(w_obs log p(m|s) + w_trans log Bel^-)``,
    normalised over the cells the observation allows (likelihood > 0). Both logs are floored at
    ``LOG_FLOOR``: where the predictive belief has no mass on any allowed cell, the likelihood
    to the power ``w_obs`` alone decides, so the belief starts afresh from the observation.
    Where the observation allows no cell at all, the predictive belief is kept, normalised."""
    support = likelihood > 0
    log_belief = w_obs * np.log(np.maximum(likelihood, LOG_FLOOR)) + w_trans * np.log(
        np.maximum(predictive, LOG_FLOOR)
    )
    log_belief = np.where(support, log_belief, -np.inf)
    if not np.any(support):
        return predictive / predictive.sum()
    weights = np.exp(log_belief - log_belief.max())
    return weights / weights.sum()


def _shift(array: np.ndarray, d_row: int, d_col: int, fill) -> np.ndarray:
    """``out[r, c] = array[r - d_row, c - d_col]`` (values move by (d_row, d_col))."""
    out = np.full_like(array, fill)
    rows, cols = array.shape
    src_r = slice(max(0, -d_row), rows - max(0, d_row))
    dst_r = slice(max(0, d_row), rows - max(0, -d_row))
    src_c = slice(max(0, -d_col), cols - max(0, d_col))
    dst_c = slice(max(0, d_col), cols - max(0, -d_col))
    out[dst_r, dst_c] = array[src_r, src_c]
    return out
