"""The Bayes filter over (cell, heading), batched: B beliefs on one coarse map for robots that are
not told their heading. The maths is :mod:`cmn_taichi.filter.heading_bayes`; tests hold the two
together.

Layout: the beliefs are a (4B, H, W) float32 ndarray kept on the Taichi side, map 4b + k
(the memory order of (B, 4, H, W)) episode b's layer k, the robot facing heading k (0 east,
1 north, 2 west, 3 south): the layered filter of :mod:`cmn_taichi.filter.kernels`
(:class:`~cmn_taichi.filter.kernels.LayeredBayesFilter`, whose kernels run parallel over
(episode, layer, row) for all episodes and all 4 layers in one launch) with four layers, layer
k moving along heading k. What is its own: the turns, a kernel that passes each layer's mass to
another, and the observations, each episode's rotated into the map frame once per heading: the
likelihoods (eq. 2) of the 4 hypotheses come from one
:class:`~cmn_taichi.filter.kernels.MeasurementModel` of 4B observations, row 4b + k for episode
b and heading k. Eq. 3 and the bump normalise each episode over its 4 layers and cells
together. (No ``from __future__ import annotations`` here: Taichi reads the annotations as
objects.)
"""

from functools import cached_property

import numpy as np
import taichi as ti

from cmn_taichi.actions import egocentric_to_map
from cmn_taichi.filter.heading_bayes import HEADINGS
from cmn_taichi.filter.kernels import _STEP_COL, _STEP_ROW, CHUNK, LayeredBayesFilter, _as_f32


@ti.kernel
def _turn(
    belief: ti.types.ndarray(dtype=ti.f32, ndim=3),
    out: ti.types.ndarray(dtype=ti.f32, ndim=3),
    turns: ti.types.ndarray(dtype=ti.i32, ndim=1),
):
    """Layer k of episode b (belief map 4b + k) to layer (k + turns[b]) % 4, turns[b] in 0..3:
    a copy, no cell's mass changes."""
    cols = belief.shape[2]
    for b, k, r, chunk in ti.ndrange(
        turns.shape[0], HEADINGS, belief.shape[1], (cols + CHUNK - 1) // CHUNK
    ):
        source = b * HEADINGS + (k - turns[b] + HEADINGS) % HEADINGS
        for c in range(chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)):
            out[b * HEADINGS + k, r, c] = belief[source, r, c]


class HeadingBayesFilter(LayeredBayesFilter):
    """B beliefs over (heading, cell) of one coarse map, kept on the Taichi side across the
    steps of an episode batch: :class:`~cmn_taichi.filter.kernels.LayeredBayesFilter` with a
    layer per heading. The methods mirror :class:`cmn_taichi.filter.kernels.BatchBayesFilter`,
    with no heading given, and :meth:`correct` takes *egocentric* observations (forward at the
    top row). Call :func:`cmn_taichi.runtime.init_taichi` first."""

    layers = HEADINGS

    @cached_property
    def _layer_steps(self) -> tuple[np.ndarray, np.ndarray]:
        """(4B,) int32 row and column steps: layer k of every episode moves along heading k."""
        return np.tile(_STEP_ROW, self.batch), np.tile(_STEP_COL, self.batch)

    def predict(self, p) -> None:
        """Eq. 1 after a move_forward of every episode, each layer along its own heading;
        ``p`` (B,), NumPy or CPU torch; p = 0 leaves an episode's belief as it is."""
        self._predict(*self._layer_steps, np.repeat(np.asarray(_as_f32(p)), HEADINGS))

    def turn(self, turns) -> None:
        """Quarter turns counter-clockwise, (B,) integers: +1 turn_left, -1 turn_right, 0 none
        (the belief kept bit for bit). Layer k's mass goes to layer (k + turn) % 4."""
        quarter_turns = np.mod(np.asarray(turns, dtype=np.int64), HEADINGS).astype(np.int32)
        _turn(self._belief, self._scratch, quarter_turns)
        self._belief, self._scratch = self._scratch, self._belief

    def _layer_observations(self, local_occupancy):
        """(B, n, n) *egocentric* observations, forward at the top row (n odd, the local grid;
        n even, a predicted local map, 32 x 32), each rotated into the map frame once per
        heading: row 4b + k, episode b's observation were it facing heading k."""
        local = np.asarray(local_occupancy, dtype=np.float32)
        rotated = np.stack([egocentric_to_map(local, k) for k in range(HEADINGS)], axis=1)
        return rotated.reshape(-1, *local.shape[1:])

    def bump(self, bumped: np.ndarray, free_ahead: float) -> None:
        """The evidence of a blocked forward step for the ``bumped`` (B,) episodes: in each
        layer, the belief of each cell whose next cell along that layer's heading is free times
        ``free_ahead`` (P(blocked | free ahead) / P(blocked | occupied ahead)), normalised over
        all layers and cells; the other episodes keep their beliefs bit for bit."""
        self._bump(*self._layer_steps, bumped, free_ahead)
