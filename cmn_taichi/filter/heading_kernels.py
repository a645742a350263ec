"""Taichi kernels of the Bayes filter over (cell, heading), batched: B beliefs on one coarse map
for robots that are not told their heading. The maths is
:mod:`cmn_taichi.filter.heading_bayes`; tests hold the two together.

Layout: the belief is a (B, 4, H, W) float32 ndarray kept on the Taichi side, layer k of
episode b the robot facing heading k (0 east, 1 north, 2 west, 3 south). Each kernel runs
parallel over (episode, layer, row), or chunks of a row, for all episodes and all 4 layers in
one launch; a layer's heading is data, read from ``_STEP_ROW`` / ``_STEP_COL`` by the layer
index. The likelihoods (eq. 2) of the 4 hypotheses come from one
:class:`cmn_taichi.filter.kernels.MeasurementModel` of 4B observations, each episode's
observation rotated into the map frame once per heading: its (4B, H, W) values are row 4b + k
for episode b and heading k, the memory order of (B, 4, H, W). Eq. 3 and the bump normalise
each episode over its 4 layers and cells together. No float atomics: sums run per (episode,
layer, row), then in a fixed order per episode, so results are the same from run to run. (No
``from __future__ import annotations`` here: Taichi reads the annotations as objects.)
"""

import numpy as np
import taichi as ti

from cmn_taichi.actions import egocentric_to_map
from cmn_taichi.config import AgentConfig
from cmn_taichi.filter.bayes import LOG_FLOOR
from cmn_taichi.filter.heading_bayes import HEADINGS
from cmn_taichi.filter.kernels import (
    _STEP_COL,
    _STEP_ROW,
    CHUNK,
    MeasurementModel,
    _as_f32,
    _is_free,
    mask,
)


@ti.kernel
def _heading_transition(
    belief: ti.types.ndarray(dtype=ti.f32, ndim=4),
    out: ti.types.ndarray(dtype=ti.f32, ndim=4),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    d_row: ti.types.ndarray(dtype=ti.i32, ndim=1),
    d_col: ti.types.ndarray(dtype=ti.i32, ndim=1),
    p: ti.types.ndarray(dtype=ti.f32, ndim=1),
):
    """Eq. 1 for every episode b and layer k: move with probability p[b] along heading k."""
    cols = belief.shape[3]
    for b, k, r, chunk in ti.ndrange(
        belief.shape[0], belief.shape[1], belief.shape[2], (cols + CHUNK - 1) // CHUNK
    ):
        dr, dc, move = d_row[k], d_col[k], p[b]
        for c in range(chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)):
            value = 0.0
            if coarse_map[r, c] == 0:
                stay = 1.0 - move
                if not _is_free(coarse_map, r + dr, c + dc):
                    stay = 1.0  # facing a wall or the map's edge: the mass stays
                value = stay * belief[b, k, r, c]
                if _is_free(coarse_map, r - dr, c - dc):
                    value += move * belief[b, k, r - dr, c - dc]
            out[b, k, r, c] = value


@ti.kernel
def _turn(
    belief: ti.types.ndarray(dtype=ti.f32, ndim=4),
    out: ti.types.ndarray(dtype=ti.f32, ndim=4),
    turns: ti.types.ndarray(dtype=ti.i32, ndim=1),
):
    """Layer k of episode b to layer (k + turns[b]) % 4, turns[b] in 0..3: a copy, no cell's
    mass changes."""
    cols = belief.shape[3]
    for b, k, r, chunk in ti.ndrange(
        belief.shape[0], belief.shape[1], belief.shape[2], (cols + CHUNK - 1) // CHUNK
    ):
        source = (k - turns[b] + HEADINGS) % HEADINGS
        for c in range(chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)):
            out[b, k, r, c] = belief[b, source, r, c]


@ti.func
def _episode_totals(row_sums: ti.template(), totals: ti.template()):
    """Each episode's total, its (layer, row) sums added in order, layer by layer (a parallel
    loop over episodes where it stands at a kernel's top level)."""
    for b in range(row_sums.shape[0]):
        total = 0.0
        for k in range(row_sums.shape[1]):
            for r in range(row_sums.shape[2]):
                total += row_sums[b, k, r]
        totals[b] = total


@ti.kernel
def _weigh(
    predictive: ti.types.ndarray(dtype=ti.f32, ndim=4),
    likelihood: ti.types.ndarray(dtype=ti.f32, ndim=3),
    out: ti.types.ndarray(dtype=ti.f32, ndim=4),
    row_sums: ti.types.ndarray(dtype=ti.f32, ndim=3),
    w_obs: ti.f32,
    w_trans: ti.f32,
):
    """exp(w_obs log lik + w_trans log pred) written as powers (eq. 3 before normalising), with
    per-(episode, layer, row) sums; the likelihood of (b, k) is row 4b + k of the (4B, H, W)
    measurement values."""
    for b, k, r in ti.ndrange(out.shape[0], out.shape[1], out.shape[2]):
        total = 0.0
        for c in range(out.shape[3]):
            weight = 0.0
            lik = likelihood[b * HEADINGS + k, r, c]
            if lik > 0.0:
                weight = ti.pow(ti.max(lik, LOG_FLOOR), w_obs) * ti.pow(
                    ti.max(predictive[b, k, r, c], LOG_FLOOR), w_trans
                )
            out[b, k, r, c] = weight
            total += weight
        row_sums[b, k, r] = total


@ti.kernel
def _normalise(
    weights: ti.types.ndarray(dtype=ti.f32, ndim=4),
    row_sums: ti.types.ndarray(dtype=ti.f32, ndim=3),
    predictive: ti.types.ndarray(dtype=ti.f32, ndim=4),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    totals: ti.types.ndarray(dtype=ti.f32, ndim=1),
):
    """The chosen episodes' weights over their total (all layers and cells); an episode not
    chosen, or one whose observation allows no (heading, cell), gets its predictive belief
    back as it is (already normalised: eq. 1 and the turns keep the mass)."""
    _episode_totals(row_sums, totals)
    cols = weights.shape[3]
    for b, k, r in ti.ndrange(weights.shape[0], weights.shape[1], weights.shape[2]):
        if chosen[b] != 0 and totals[b] > 0.0:
            for c in range(cols):
                weights[b, k, r, c] = weights[b, k, r, c] / totals[b]
        else:
            for c in range(cols):
                weights[b, k, r, c] = predictive[b, k, r, c]


@ti.kernel
def _weigh_bump(
    belief: ti.types.ndarray(dtype=ti.f32, ndim=4),
    out: ti.types.ndarray(dtype=ti.f32, ndim=4),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    d_row: ti.types.ndarray(dtype=ti.i32, ndim=1),
    d_col: ti.types.ndarray(dtype=ti.i32, ndim=1),
    bumped: ti.types.ndarray(dtype=ti.u8, ndim=1),
    free_ahead: ti.f32,
    row_sums: ti.types.ndarray(dtype=ti.f32, ndim=3),
    totals: ti.types.ndarray(dtype=ti.f32, ndim=1),
):
    """A bump's evidence: in the bumped episodes, layer k's mass times ``free_ahead`` on every
    cell whose next cell along heading k is free, normalised over all layers and cells; the
    others' copied as they are."""
    cols = belief.shape[3]
    for b, k, r in ti.ndrange(belief.shape[0], belief.shape[1], belief.shape[2]):
        total = 0.0
        for c in range(cols):
            weight = belief[b, k, r, c]
            if bumped[b] != 0 and _is_free(coarse_map, r + d_row[k], c + d_col[k]):
                weight *= free_ahead
            out[b, k, r, c] = weight
            total += weight
        row_sums[b, k, r] = total
    _episode_totals(row_sums, totals)
    for b, k, r in ti.ndrange(belief.shape[0], belief.shape[1], belief.shape[2]):
        if bumped[b] != 0 and totals[b] > 0.0:
            for c in range(cols):
                out[b, k, r, c] = out[b, k, r, c] / totals[b]


@ti.kernel
def _reset_uniform(
    belief: ti.types.ndarray(dtype=ti.f32, ndim=4),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    uniform: ti.f32,
):
    """The chosen episodes' beliefs to ``uniform`` (1 / (4 x free cells)) on every free cell
    of every layer."""
    cols = belief.shape[3]
    for b, k, r, chunk in ti.ndrange(
        belief.shape[0], belief.shape[1], belief.shape[2], (cols + CHUNK - 1) // CHUNK
    ):
        if chosen[b] != 0:
            for c in range(chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)):
                belief[b, k, r, c] = uniform if coarse_map[r, c] == 0 else 0.0


@ti.kernel
def _reset_to_likelihood(
    likelihood: ti.types.ndarray(dtype=ti.f32, ndim=3),
    belief: ti.types.ndarray(dtype=ti.f32, ndim=4),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    row_sums: ti.types.ndarray(dtype=ti.f32, ndim=3),
    totals: ti.types.ndarray(dtype=ti.f32, ndim=1),
):
    """The chosen episodes' beliefs to their (4, H, W) likelihood normalised over all layers
    and cells; where the likelihood has no mass (sums to zero or less) the belief stays."""
    cols = belief.shape[3]
    for b, k, r in ti.ndrange(belief.shape[0], belief.shape[1], belief.shape[2]):
        total = 0.0
        for c in range(cols):
            total += likelihood[b * HEADINGS + k, r, c]
        row_sums[b, k, r] = total
    _episode_totals(row_sums, totals)
    for b, k, r in ti.ndrange(belief.shape[0], belief.shape[1], belief.shape[2]):
        if chosen[b] != 0 and totals[b] > 0.0:
            for c in range(cols):
                belief[b, k, r, c] = likelihood[b * HEADINGS + k, r, c] / totals[b]


class HeadingBayesFilter:
    """B beliefs over (heading, cell) of one coarse map, kept on the Taichi side across the
    steps of an episode batch; the methods mirror
    :class:`cmn_taichi.filter.kernels.BatchBayesFilter`, with no heading given. Call
    :func:`cmn_taichi.runtime.init_taichi` first."""

    def __init__(
        self,
        coarse_map: np.ndarray,
        batch: int,
        w_obs: float = AgentConfig.w_obs,
        w_trans: float = AgentConfig.w_trans,
        exact: bool = False,
    ):
        self.measurement = MeasurementModel(coarse_map, HEADINGS * batch, exact)
        self.coarse_map = self.measurement.coarse_map
        self.batch = batch
        self.w_obs, self.w_trans = float(w_obs), float(w_trans)
        shape = (batch, HEADINGS, *self.coarse_map.shape)
        self._map = self.measurement.map
        self._belief = ti.ndarray(ti.f32, shape)
        self._scratch = ti.ndarray(ti.f32, shape)
        self._row_sums = ti.ndarray(ti.f32, shape[:3])
        self._totals = ti.ndarray(ti.f32, (batch,))
        self.reset()

    def reset(self, episodes: np.ndarray | None = None) -> None:
        """Uniform belief over the free cells and the 4 headings, for all episodes or the given
        ones (indices or a boolean mask)."""
        free_cells = np.float32(np.count_nonzero(self.coarse_map == 0))
        uniform = np.float32(1.0) / (np.float32(HEADINGS) * free_cells)
        _reset_uniform(self._belief, self._map, mask(self.batch, episodes), uniform)

    def predict(self, p) -> None:
        """Eq. 1 after a move_forward of every episode, each layer along its own heading;
        ``p`` (B,), NumPy or CPU torch; p = 0 leaves an episode's belief as it is."""
        _heading_transition(
            self._belief, self._scratch, self._map, _STEP_ROW, _STEP_COL, _as_f32(p)
        )
        self._belief, self._scratch = self._scratch, self._belief

    def turn(self, turns) -> None:
        """Quarter turns counter-clockwise, (B,) integers: +1 turn_left, -1 turn_right, 0 none
        (the belief kept bit for bit). Layer k's mass goes to layer (k + turn) % 4."""
        quarter_turns = np.mod(np.asarray(turns, dtype=np.int64), HEADINGS).astype(np.int32)
        _turn(self._belief, self._scratch, quarter_turns)
        self._belief, self._scratch = self._scratch, self._belief

    def correct(self, egocentric_local_occupancy, chosen: np.ndarray | None = None) -> None:
        """Eqs. 2 and 3 for every episode, or only the ``chosen`` (B,) ones (the others keep
        their beliefs bit for bit). ``egocentric_local_occupancy`` is (B, n, n), forward at the
        top row, NumPy or CPU torch: n odd, the local grid; n even, a predicted local map (32 x
        32). Each is rotated into the map frame once per heading and the 4B likelihoods are
        computed in one launch."""
        local = np.asarray(egocentric_local_occupancy, dtype=np.float32)
        rotated = np.stack([egocentric_to_map(local, k) for k in range(HEADINGS)], axis=1)
        self.measurement.compute(rotated.reshape(-1, *local.shape[1:]))  # row 4b + k
        _weigh(
            self._belief,
            self.measurement.values,
            self._scratch,
            self._row_sums,
            self.w_obs,
            self.w_trans,
        )
        _normalise(
            self._scratch, self._row_sums, self._belief, mask(self.batch, chosen), self._totals
        )
        self._belief, self._scratch = self._scratch, self._belief

    def bump(self, bumped: np.ndarray, free_ahead: float) -> None:
        """The evidence of a blocked forward step for the ``bumped`` (B,) episodes: in each
        layer, the belief of each cell whose next cell along that layer's heading is free times
        ``free_ahead`` (P(blocked | free ahead) / P(blocked | occupied ahead)), normalised over
        all layers and cells; the other episodes keep their beliefs bit for bit."""
        _weigh_bump(
            self._belief,
            self._scratch,
            self._map,
            _STEP_ROW,
            _STEP_COL,
            mask(self.batch, np.asarray(bumped, dtype=bool)),
            float(free_ahead),
            self._row_sums,
            self._totals,
        )
        self._belief, self._scratch = self._scratch, self._belief

    def reset_to_likelihood(self, episodes: np.ndarray) -> None:
        """Restart the given episodes' beliefs from their last (4, H, W) likelihood alone,
        normalised over all layers and cells (kept where it has no mass)."""
        chosen = mask(self.batch, episodes)
        if chosen.any():
            _reset_to_likelihood(
                self.measurement.values, self._belief, chosen, self._row_sums, self._totals
            )

    def belief(self) -> np.ndarray:
        """(B, 4, H, W) float32 copy of the beliefs."""
        return self._belief.to_numpy()

    def likelihood(self) -> np.ndarray:
        """(B, 4, H, W) float32 copy of the last likelihoods, layer k for heading k."""
        return self.measurement.values.to_numpy().reshape(
            self.batch, HEADINGS, *self.coarse_map.shape
        )
