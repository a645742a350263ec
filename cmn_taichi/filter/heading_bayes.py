"""The modified discrete Bayes filter (paper IV-C) over (cell, heading), in NumPy, for a robot
that is not told its heading.

The belief is (4, H, W): layer k is the robot standing on a cell and facing heading k
(:mod:`cmn_taichi.actions`: 0 east, 1 north, 2 west, 3 south). Each step is the heading-observed
filter's (:mod:`cmn_taichi.filter.bayes`) applied layer by layer, with that layer's heading:
eq. 1 moves layer k along heading k, eq. 2 scores the egocentric observation rotated as a robot
facing k would see it, and eq. 3 normalises over all 4 layers and cells together, so that the
observations and bumps weigh the headings against one another. A turn moves mass between layers
and none between cells. This is the reference the Taichi kernels
(:mod:`cmn_taichi.filter.heading_kernels`) are tested against.
"""

from __future__ import annotations

import numpy as np

from cmn_taichi.actions import STEP, egocentric_to_map
from cmn_taichi.config import AgentConfig
from cmn_taichi.filter import bayes

HEADINGS = len(STEP)  # 4


def uniform_heading_belief(coarse_map: np.ndarray) -> np.ndarray:
    """The initial belief: uniform over the free cells and the 4 headings (neither is known)."""
    return np.stack([bayes.uniform_belief(coarse_map)] * HEADINGS) / HEADINGS


def heading_predictive_belief(belief: np.ndarray, coarse_map: np.ndarray, p: float) -> np.ndarray:
    """Eq. 1 after one move_forward: layer k moves along heading k with probability ``p``
    (:func:`cmn_taichi.filter.bayes.predictive_belief`); no mass changes layer."""
    return np.stack([bayes.predictive_belief(belief[k], coarse_map, k, p) for k in range(HEADINGS)])


def turned_belief(belief: np.ndarray, turn: int) -> np.ndarray:
    """A turn of ``turn`` quarter turns counter-clockwise (+1 turn_left, -1 turn_right, 0 none):
    layer k's mass goes to layer (k + turn) % 4, each cell's mass staying on its cell."""
    return np.roll(belief, turn, axis=0)


def heading_likelihood(
    egocentric_obs: np.ndarray, coarse_map: np.ndarray, exact: bool = False
) -> np.ndarray:
    """Eq. 2 of every (heading, cell): layer k scores the observation as a robot facing k sees
    it, ``egocentric_to_map(egocentric_obs, k)``, with
    :func:`cmn_taichi.filter.bayes.measurement_likelihood` (``exact``: the authors' score).

    Args:
        egocentric_obs: (n, n) local occupancy, forward at the top row, n odd.
        coarse_map: (H, W) 1 = occupied.

    Returns:
        (4, H, W) likelihood, 0 on occupied cells.
    """
    return np.stack(
        [
            bayes.measurement_likelihood(egocentric_to_map(egocentric_obs, k), coarse_map, exact)
            for k in range(HEADINGS)
        ]
    )


def heading_predicted_likelihood(prediction: np.ndarray, coarse_map: np.ndarray) -> np.ndarray:
    """Eq. 2 of every (heading, cell) for a predicted local map: layer k scores
    ``egocentric_to_map(prediction, k)`` with :func:`cmn_taichi.filter.bayes.predicted_likelihood`.

    Args:
        prediction: (s, s) predicted occupancy, forward at the top row, s even (32).
        coarse_map: (H, W) 1 = occupied.

    Returns:
        (4, H, W) likelihood, 0 on occupied cells.
    """
    return np.stack(
        [
            bayes.predicted_likelihood(egocentric_to_map(prediction, k), coarse_map)
            for k in range(HEADINGS)
        ]
    )


def heading_corrected_belief(
    predictive: np.ndarray,
    likelihood: np.ndarray,
    w_obs: float = AgentConfig.w_obs,
    w_trans: float = AgentConfig.w_trans,
) -> np.ndarray:
    """Eq. 3, normalised over all (heading, cell) together. The correction of
    :func:`cmn_taichi.filter.bayes.corrected_belief` is elementwise but for its normaliser,
    maximum and test for support, all taken over the whole array: on the 4 layers stacked as
    one (4H, W) grid it is the joint correction exactly, fallbacks included (where no
    (heading, cell) is allowed, the predictive belief is kept, normalised over all layers)."""
    headings, rows, cols = predictive.shape
    corrected = bayes.corrected_belief(
        predictive.reshape(headings * rows, cols),
        likelihood.reshape(headings * rows, cols),
        w_obs,
        w_trans,
    )
    return corrected.reshape(headings, rows, cols)


def heading_bump_belief(
    belief: np.ndarray, coarse_map: np.ndarray, free_ahead: float
) -> np.ndarray:
    """The evidence of a blocked forward step: in each layer k, the mass of every cell whose
    next cell along heading k is free times ``free_ahead`` (P(blocked | free ahead) /
    P(blocked | occupied ahead)), then normalised over all layers and cells (left as it is
    where that leaves no mass). A robot that bumps is more likely facing a wall, so the bump
    weighs the headings as well as the cells."""
    free = coarse_map == 0
    weights = np.empty_like(belief, dtype=np.float64)
    for k, (d_row, d_col) in enumerate(STEP):
        free_next = bayes._shift(free, -d_row, -d_col, fill=False)  # the next cell along k
        weights[k] = belief[k] * np.where(free_next, free_ahead, 1.0)
    total = weights.sum()
    return weights / total if total > 0 else weights
