"""Taichi kernels of MCSE's particle filter, batched: B particle sets of N on one coarse map,
each launch updating all of them. Motion runs parallel over (episode, particle); weighting,
resampling and the per-cell belief run parallel over episodes and serially over each one's
particles, so that their sums come out the same from run to run (no float atomics).

The maths is :mod:`cmn_taichi.filter.particles`; tests hold the two together. Every random
draw comes from the episode's own NumPy generator, so that its seed fixes an episode. The likelihood
is CMN's own (:class:`cmn_taichi.filter.kernels.MeasurementModel`), read at each particle's cell.
(No ``from __future__ import annotations`` here: Taichi reads the annotations as objects.)
"""

from collections.abc import Sequence

import numpy as np
import taichi as ti

from cmn_taichi.config import AgentConfig, MCSEConfig
from cmn_taichi.filter.bayes import LOG_FLOOR
from cmn_taichi.filter.kernels import _STEP_COL, _STEP_ROW, CHUNK, MeasurementModel, mask
from cmn_taichi.filter.particles import INSET


@ti.func
def _cell_is_free(coarse_map: ti.template(), row: ti.f32, col: ti.f32) -> bool:
    r, c = int(ti.floor(row)), int(ti.floor(col))
    rows, cols = coarse_map.shape[0], coarse_map.shape[1]
    return 0 <= r < rows and 0 <= c < cols and coarse_map[r, c] == 0


@ti.kernel
def _place(
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    scales: ti.types.ndarray(dtype=ti.f32, ndim=2),
    weights: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cells: ti.types.ndarray(dtype=ti.i32, ndim=2),
    uniforms: ti.types.ndarray(dtype=ti.f32, ndim=3),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    columns: ti.i32,
    log_low: ti.f32,
    log_high: ti.f32,
):
    """The chosen episodes' particles into their given cells, equally weighted (particles.place)."""
    count = rows.shape[1]
    for b, i in ti.ndrange(rows.shape[0], count):
        if chosen[b] != 0:
            cell = cells[b, i]
            span = ti.cast(1.0 - 2.0 * INSET, ti.f32)
            rows[b, i] = ti.cast(cell // columns, ti.f32) + (INSET + span * uniforms[b, i, 0])
            cols[b, i] = ti.cast(cell % columns, ti.f32) + (INSET + span * uniforms[b, i, 1])
            scales[b, i] = ti.exp(log_low + uniforms[b, i, 2] * (log_high - log_low))
            weights[b, i] = 1.0 / count


@ti.kernel
def _move(
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    scales: ti.types.ndarray(dtype=ti.f32, ndim=2),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    d_row: ti.types.ndarray(dtype=ti.i32, ndim=1),
    d_col: ti.types.ndarray(dtype=ti.i32, ndim=1),
    moved: ti.types.ndarray(dtype=ti.u8, ndim=1),
    noise: ti.types.ndarray(dtype=ti.f32, ndim=3),
    step: ti.f32,
    scale_walk: ti.f32,
    along_noise: ti.f32,
    lateral_noise: ti.f32,
    scale_low: ti.f32,
    scale_high: ti.f32,
):
    """One move_forward for the particles of the episodes that ``moved`` (particles.move)."""
    for b, i in ti.ndrange(rows.shape[0], rows.shape[1]):
        if moved[b] != 0:
            scale = ti.math.clamp(
                scales[b, i] * ti.exp(scale_walk * noise[b, i, 0]), scale_low, scale_high
            )
            along = step / scale * (1.0 + along_noise * noise[b, i, 1])
            across = lateral_noise * noise[b, i, 2]
            dr, dc = ti.cast(d_row[b], ti.f32), ti.cast(d_col[b], ti.f32)
            row = rows[b, i] + along * dr + across * dc
            col = cols[b, i] + along * dc - across * dr
            if _cell_is_free(coarse_map, row, col):
                rows[b, i], cols[b, i] = row, col
            scales[b, i] = scale


@ti.func
def _reweighting(
    likelihood: ti.template(), b: int, row: ti.f32, col: ti.f32, w_obs: ti.f32
) -> ti.f32:
    """The factor a particle's weight takes: its cell's likelihood ^ w_obs, 0 where it is 0."""
    lik = likelihood[b, int(ti.floor(row)), int(ti.floor(col))]
    factor = 0.0
    if lik > 0.0:
        factor = ti.pow(ti.max(lik, LOG_FLOOR), w_obs)
    return factor


@ti.kernel
def _weigh(
    weights: ti.types.ndarray(dtype=ti.f32, ndim=2),
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    likelihood: ti.types.ndarray(dtype=ti.f32, ndim=3),
    w_obs: ti.f32,
    ess: ti.types.ndarray(dtype=ti.f32, ndim=1),
):
    """Weights times the likelihood at each particle's cell ^ w_obs, normalised per episode
    (kept as they were where none is left: particles.weigh); then each episode's effective
    sample size."""
    for b in range(weights.shape[0]):
        total = 0.0
        for i in range(weights.shape[1]):
            total += weights[b, i] * _reweighting(likelihood, b, rows[b, i], cols[b, i], w_obs)
        squares = 0.0
        for i in range(weights.shape[1]):
            if total > 0.0:
                factor = _reweighting(likelihood, b, rows[b, i], cols[b, i], w_obs)
                weights[b, i] = weights[b, i] * factor / total
            squares += weights[b, i] * weights[b, i]
        ess[b] = 1.0 / squares


@ti.kernel
def _resample(
    weights: ti.types.ndarray(dtype=ti.f32, ndim=2),
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    scales: ti.types.ndarray(dtype=ti.f32, ndim=2),
    new_rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    new_cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    new_scales: ti.types.ndarray(dtype=ti.f32, ndim=2),
    u: ti.types.ndarray(dtype=ti.f32, ndim=1),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
):
    """Low-variance resampling of the chosen episodes into the ``new_`` arrays, equally
    weighted (particles.low_variance_resample); the others are copied as they are."""
    count = weights.shape[1]
    for b in range(weights.shape[0]):
        if chosen[b] != 0:
            total = 0.0
            for i in range(count):
                total += weights[b, i]
            source = 0
            cumulative = weights[b, 0]
            for i in range(count):
                pointer = (u[b] + i) / count * total
                while cumulative <= pointer and source < count - 1:
                    source += 1
                    cumulative += weights[b, source]
                new_rows[b, i] = rows[b, source]
                new_cols[b, i] = cols[b, source]
                new_scales[b, i] = scales[b, source]
            for i in range(count):
                weights[b, i] = 1.0 / count
        else:
            for i in range(count):
                new_rows[b, i] = rows[b, i]
                new_cols[b, i] = cols[b, i]
                new_scales[b, i] = scales[b, i]


@ti.kernel
def _belief(
    weights: ti.types.ndarray(dtype=ti.f32, ndim=2),
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    out: ti.types.ndarray(dtype=ti.f32, ndim=3),
):
    """The weight of each episode's particles in each cell (particles.belief)."""
    cells = out.shape[2]
    for b, r, chunk in ti.ndrange(out.shape[0], out.shape[1], (cells + CHUNK - 1) // CHUNK):
        for c in range(chunk * CHUNK, ti.min(cells, (chunk + 1) * CHUNK)):
            out[b, r, c] = 0.0
    for b in range(weights.shape[0]):
        for i in range(weights.shape[1]):
            r, c = int(ti.floor(rows[b, i])), int(ti.floor(cols[b, i]))
            out[b, r, c] += weights[b, i]


class BatchParticleFilter:
    """B sets of MCSE particles on one coarse map, kept on the Taichi side across the steps of
    an episode batch. Each episode's draws come from its own generator (handed over by
    :meth:`reset`), and only its own state decides how many it takes, so that an episode's
    particles are the same whatever else runs in the batch. Call
    :func:`cmn_taichi.runtime.init_taichi` first."""

    def __init__(
        self,
        coarse_map: np.ndarray,
        batch: int,
        config: MCSEConfig = MCSEConfig(),
        w_obs: float = AgentConfig.w_obs,
        exact: bool = False,
    ):
        self.measurement = MeasurementModel(coarse_map, batch, exact)
        self.coarse_map = self.measurement.coarse_map
        self.batch, self.config, self.w_obs = batch, config, float(w_obs)
        self.rngs: list[np.random.Generator | None] = [None] * batch
        self.free_cells = np.flatnonzero(self.coarse_map.ravel() == 0).astype(np.int32)
        if self.free_cells.size == 0:
            raise ValueError("MCSE needs a map with a free cell")
        shape = (batch, config.particles)
        self._rows, self._cols, self._scales, self._weights = (
            ti.ndarray(ti.f32, shape) for _ in range(4)
        )
        self._spare = [ti.ndarray(ti.f32, shape) for _ in range(3)]  # resampling's output
        self._ess = ti.ndarray(ti.f32, (batch,))
        self._belief = ti.ndarray(ti.f32, (batch, *self.coarse_map.shape))

    def reset(self, episodes: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        """Particles spread uniformly over the free cells for ``episodes`` (K,), whose draws
        come from ``rngs`` (K) from now on."""
        episodes = np.asarray(episodes, dtype=np.int64)
        cells = np.zeros((self.batch, self.config.particles), dtype=np.int32)
        for b, rng in zip(episodes, rngs, strict=True):
            self.rngs[b] = rng
            cells[b] = self.free_cells[rng.integers(0, self.free_cells.size, cells.shape[1])]
        self._place(cells, mask(self.batch, episodes))

    def reset_to_likelihood(self, episodes: np.ndarray) -> None:
        """The given episodes' particles drawn afresh in proportion to their last likelihood to
        the power w_obs (the observation alone); where it has no mass, they stay as they are."""
        chosen = mask(self.batch, episodes)
        if not chosen.any():
            return
        likelihood = self.measurement.values.to_numpy().reshape(self.batch, -1).astype(np.float64)
        cells = np.zeros((self.batch, self.config.particles), dtype=np.int32)
        for b in np.flatnonzero(chosen):
            p = np.where(likelihood[b] > 0, np.maximum(likelihood[b], LOG_FLOOR), 0.0)
            p = p**self.w_obs
            if p.sum() > 0:
                cells[b] = self._rng(b).choice(p.size, self.config.particles, p=p / p.sum())
            else:
                chosen[b] = 0
        self._place(cells, chosen)

    def _place(self, cells: np.ndarray, chosen: np.ndarray) -> None:
        low, high = np.log(self.config.scale_range)
        uniforms = np.zeros((self.batch, self.config.particles, 3), dtype=np.float32)
        for b in np.flatnonzero(chosen):
            uniforms[b] = self._rng(b).random(uniforms.shape[1:], dtype=np.float32)
        _place(
            self._rows,
            self._cols,
            self._scales,
            self._weights,
            np.ascontiguousarray(cells, dtype=np.int32),
            uniforms,
            chosen,
            self.coarse_map.shape[1],
            low,
            high,
        )

    def predict(self, headings: np.ndarray, moved: np.ndarray, step: float) -> None:
        """The episodes ``moved`` (B,) took a move_forward of ``step`` metres along ``headings``."""
        headings = np.asarray(headings, dtype=np.int64)
        moved = np.asarray(moved, dtype=bool)
        noise = np.zeros((self.batch, self.config.particles, 3), dtype=np.float32)
        for b in np.flatnonzero(moved):
            noise[b] = self._rng(b).standard_normal(noise.shape[1:], np.float32)
        c = self.config
        _move(
            self._rows,
            self._cols,
            self._scales,
            self.measurement.map,
            _STEP_ROW[headings],
            _STEP_COL[headings],
            moved.astype(np.uint8),
            noise,
            step,
            c.scale_walk,
            c.along_noise,
            c.lateral_noise,
            c.scale_range[0],
            c.scale_range[1],
        )

    def correct(self, local_occupancy) -> None:
        """Weigh every episode's particles by its observation (as
        :meth:`MeasurementModel.compute` takes it), then resample the episodes whose effective
        sample size fell below ``resample_below`` of the particles."""
        self.measurement.compute(local_occupancy)
        _weigh(
            self._weights,
            self._rows,
            self._cols,
            self.measurement.values,
            self.w_obs,
            self._ess,
        )
        low = self._ess.to_numpy() < self.config.resample_below * self.config.particles
        low &= np.array([rng is not None for rng in self.rngs])  # slots that hold an episode
        if low.any():
            u = np.zeros(self.batch, dtype=np.float32)
            for b in np.flatnonzero(low):
                u[b] = self._rng(b).random(dtype=np.float32)
            spare = self._spare
            _resample(
                self._weights, self._rows, self._cols, self._scales, *spare, u, low.astype(np.uint8)
            )
            old = [self._rows, self._cols, self._scales]
            self._rows, self._cols, self._scales = spare
            self._spare = old

    def _rng(self, b: int | np.integer) -> np.random.Generator:
        rng = self.rngs[b]
        if rng is None:
            raise ValueError(f"slot {b} holds no episode; reset it first")
        return rng

    def particles(self) -> dict[str, np.ndarray]:
        """(B, N) copies of the particles: rows, cols [cells], scales [m per cell], weights."""
        return {
            "rows": self._rows.to_numpy(),
            "cols": self._cols.to_numpy(),
            "scales": self._scales.to_numpy(),
            "weights": self._weights.to_numpy(),
        }

    def effective_sample_size(self) -> np.ndarray:
        """(B,) after the last correction, before any resampling."""
        return self._ess.to_numpy()

    def belief(self) -> np.ndarray:
        """(B, H, W) float32: the particles' weight in each cell."""
        _belief(self._weights, self._rows, self._cols, self._belief)
        return self._belief.to_numpy()

    def likelihood(self) -> np.ndarray:
        """(B, H, W) float32 copy of the last measurement likelihoods."""
        return self.measurement.values.to_numpy()
