"""Taichi kernels of MCSE's particle filter, batched: B particle sets of N on one coarse map,
each launch updating all of them, parallel over (episode, chunk of particles) with a serial
loop along the chunk (as the grid filter's kernels run along chunks of columns).

The maths is :mod:`cmn_taichi.filter.particles`; tests hold the two together. Every random
draw is made inside the kernels by the counter-based generator of
:mod:`cmn_taichi.filter.counter_rng`, from the episode's key (drawn once from its NumPy
generator at :meth:`BatchParticleFilter.reset`, so that its seed fixes the episode) and the
number of random events the episode has drawn so far: an episode's draws depend on nothing
else, whatever the slot it runs in and whatever runs beside it.

A particle's cell is its position truncated (``int``, not ``floor``: Taichi's generic x86-64
code calls a library function for a floor), as positions on the map are never negative.

Results are the same from run to run, whatever the number of threads (no float atomics): a sum
over an episode's particles is a sum of per-chunk partial sums, each chunk's in order, then of
the chunk sums in order; resampling's cumulative weights are a chunked prefix sum (float64),
each chunk of drawn particles finding its first source by binary search and the next ones by
walking on; the belief per cell adds the weights as fixed-point integers (integer addition
gives the same sum in any order). The likelihood is CMN's own
(:class:`cmn_taichi.filter.kernels.MeasurementModel`), read at each particle's cell. (No
``from __future__ import annotations`` here: Taichi reads the annotations as objects.)
"""

from collections.abc import Sequence

import numpy as np
import taichi as ti

from cmn_taichi.config import AgentConfig, MCSEConfig
from cmn_taichi.filter import counter_rng, particles
from cmn_taichi.filter.bayes import LOG_FLOOR
from cmn_taichi.filter.counter_rng import ti_box_muller, ti_counter, ti_uniforms
from cmn_taichi.filter.kernels import _STEP_COL, _STEP_ROW, CHUNK, MeasurementModel, mask
from cmn_taichi.filter.particles import INSET

# Particles per chunk: 63 chunks of MCSE's 4,000. Taichi's CPU backend gives each thread at
# least 512 iterations of a parallel loop: a batch of 16 makes 1,008, work for two threads
# (chunks of 128 made 512, for one).
PARTICLE_CHUNK = 64
FIXED_POINT_BITS = 40  # a weight w adds round(w 2^40) to its cell's belief: 1e-12 resolution


@ti.func
def _cell_is_free(coarse_map: ti.template(), row: ti.f32, col: ti.f32) -> bool:
    """Whether the point lies in a free cell of the map (particles.is_free): its cell is the
    point truncated, once it is known not to be negative."""
    free = False
    if row >= 0.0 and col >= 0.0:
        r, c = int(row), int(col)
        free = r < coarse_map.shape[0] and c < coarse_map.shape[1] and coarse_map[r, c] == 0
    return free


@ti.func
def _first_above(cumulative: ti.template(), b: int, value: ti.f64) -> int:
    """The first index j with ``cumulative[b, j] > value``, the last index if none: NumPy's
    ``searchsorted(side="right")`` by binary search, kept inside the array."""
    low, high = 0, cumulative.shape[1] - 1
    while low < high:
        middle = (low + high) // 2
        if cumulative[b, middle] > value:
            high = middle
        else:
            low = middle + 1
    return low


@ti.func
def _chunks(count: int) -> int:
    """How many chunks of PARTICLE_CHUNK an episode's ``count`` particles make."""
    return (count + PARTICLE_CHUNK - 1) // PARTICLE_CHUNK


@ti.kernel
def _place(
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    scales: ti.types.ndarray(dtype=ti.f32, ndim=2),
    weights: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cumulative: ti.types.ndarray(dtype=ti.f64, ndim=2),
    keys: ti.types.ndarray(dtype=ti.u64, ndim=1),
    events: ti.types.ndarray(dtype=ti.u64, ndim=1),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    columns: ti.i32,
    log_low: ti.f32,
    log_high: ti.f32,
):
    """The chosen episodes' particles drawn afresh, equally weighted: each one's cell in
    proportion to the mass whose cumulative sum over the cells is ``cumulative[b]``
    (particles.draw_cells), then its point in the cell and its scale (particles.place), from
    the uniforms of particles.placement_draws."""
    count = rows.shape[1]
    for b, chunk in ti.ndrange(rows.shape[0], _chunks(count)):
        if chosen[b] != 0:
            key, event = keys[b], events[b]
            total = cumulative[b, cumulative.shape[1] - 1]
            span = ti.cast(1.0 - 2.0 * INSET, ti.f32)
            for i in range(chunk * PARTICLE_CHUNK, ti.min(count, (chunk + 1) * PARTICLE_CHUNK)):
                first = ti_uniforms(key, ti_counter(event, i, 0))
                second = ti_uniforms(key, ti_counter(event, i, 1))
                cell = _first_above(cumulative, b, ti.cast(first[0], ti.f64) * total)
                rows[b, i] = ti.cast(cell // columns, ti.f32) + (INSET + span * first[1])
                cols[b, i] = ti.cast(cell % columns, ti.f32) + (INSET + span * second[0])
                scales[b, i] = ti.exp(log_low + second[1] * (log_high - log_low))
                weights[b, i] = 1.0 / count


@ti.func
def _motion_noise(
    key: ti.u64, event: ti.u64, i: int, log_table: ti.template(), angle_table: ti.template()
) -> ti.math.vec3:
    """The 3 standard normals of particle i's move (particles.motion_noise)."""
    first = ti_uniforms(key, ti_counter(event, i, 0))
    second = ti_uniforms(key, ti_counter(event, i, 1))
    z01 = ti_box_muller(first[0], first[1], log_table, angle_table)
    z23 = ti_box_muller(second[0], second[1], log_table, angle_table)
    return ti.math.vec3(z01[0], z01[1], z23[0])


@ti.kernel
def _move(
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    scales: ti.types.ndarray(dtype=ti.f32, ndim=2),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    d_row: ti.types.ndarray(dtype=ti.i32, ndim=1),
    d_col: ti.types.ndarray(dtype=ti.i32, ndim=1),
    moved: ti.types.ndarray(dtype=ti.u8, ndim=1),
    keys: ti.types.ndarray(dtype=ti.u64, ndim=1),
    events: ti.types.ndarray(dtype=ti.u64, ndim=1),
    log_table: ti.types.ndarray(dtype=ti.f32, ndim=2),
    angle_table: ti.types.ndarray(dtype=ti.f32, ndim=2),
    step: ti.f32,
    scale_walk: ti.f32,
    along_noise: ti.f32,
    lateral_noise: ti.f32,
    scale_low: ti.f32,
    scale_high: ti.f32,
):
    """One move_forward for the particles of the episodes that ``moved`` (particles.move)."""
    count = rows.shape[1]
    for b, chunk in ti.ndrange(rows.shape[0], _chunks(count)):
        if moved[b] != 0:
            key, event = keys[b], events[b]
            dr, dc = ti.cast(d_row[b], ti.f32), ti.cast(d_col[b], ti.f32)
            for i in range(chunk * PARTICLE_CHUNK, ti.min(count, (chunk + 1) * PARTICLE_CHUNK)):
                noise = _motion_noise(key, event, i, log_table, angle_table)
                scale = ti.math.clamp(
                    scales[b, i] * ti.exp(scale_walk * noise[0]), scale_low, scale_high
                )
                along = step / scale * (1.0 + along_noise * noise[1])
                across = lateral_noise * noise[2]
                row = rows[b, i] + along * dr + across * dc
                col = cols[b, i] + along * dc - across * dr
                if _cell_is_free(coarse_map, row, col):
                    rows[b, i], cols[b, i] = row, col
                scales[b, i] = scale


@ti.func
def _zero64() -> ti.f64:
    """0 as a float64 accumulator (a literal 0.0 would be float32, Taichi's default)."""
    return ti.cast(0.0, ti.f64)


@ti.func
def _reweighted(
    weights: ti.template(),
    rows: ti.template(),
    cols: ti.template(),
    factors: ti.template(),
    b: int,
    i: int,
) -> ti.f64:
    """Particle i's weight times its cell's factor (in float32, as particles.weigh)."""
    factor = factors[b, int(rows[b, i]), int(cols[b, i])]
    return ti.cast(weights[b, i] * factor, ti.f64)


@ti.func
def _add_to_belief(fixed: ti.template(), b: int, row: ti.f32, col: ti.f32, weight: ti.f32):
    """A particle's weight onto its cell's belief, in fixed point (an integer atomic)."""
    units = ti.cast(ti.cast(weight, ti.f64) * 2.0**FIXED_POINT_BITS + 0.5, ti.i64)
    ti.atomic_add(fixed[b, int(row), int(col)], units)


@ti.func
def _zero_belief(fixed: ti.template()):
    """Every cell's fixed-point belief to 0."""
    cells = fixed.shape[2]
    for b, r, chunk in ti.ndrange(fixed.shape[0], fixed.shape[1], (cells + CHUNK - 1) // CHUNK):
        for c in range(chunk * CHUNK, ti.min(cells, (chunk + 1) * CHUNK)):
            fixed[b, r, c] = 0


@ti.func
def _belief_to_float(fixed: ti.template(), belief: ti.template(), chosen: ti.template()):
    """The chosen episodes' fixed-point belief into ``belief``, as float32."""
    cells = fixed.shape[2]
    for b, r, chunk in ti.ndrange(fixed.shape[0], fixed.shape[1], (cells + CHUNK - 1) // CHUNK):
        if chosen[b] != 0:
            for c in range(chunk * CHUNK, ti.min(cells, (chunk + 1) * CHUNK)):
                units = ti.cast(fixed[b, r, c], ti.f64)
                belief[b, r, c] = ti.cast(units * 2.0**-FIXED_POINT_BITS, ti.f32)


@ti.kernel
def _weigh(
    weights: ti.types.ndarray(dtype=ti.f32, ndim=2),
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    likelihood: ti.types.ndarray(dtype=ti.f32, ndim=3),
    factors: ti.types.ndarray(dtype=ti.f32, ndim=3),
    sums: ti.types.ndarray(dtype=ti.f64, ndim=3),
    cumulative: ti.types.ndarray(dtype=ti.f64, ndim=2),
    fixed: ti.types.ndarray(dtype=ti.i64, ndim=3),
    held: ti.types.ndarray(dtype=ti.u8, ndim=1),
    w_obs: ti.f32,
    resample_below: ti.f64,
    ess: ti.types.ndarray(dtype=ti.f32, ndim=1),
    kept: ti.types.ndarray(dtype=ti.u8, ndim=1),
    belief: ti.types.ndarray(dtype=ti.f32, ndim=3),
):
    """Weights times the likelihood at each particle's cell ^ w_obs, normalised per episode
    (kept as they were where none is left: particles.weigh), and each episode's effective
    sample size, ``total^2 / sum (w f)^2`` of the reweighted weights w f (particles.
    effective_sample_size of the normalised ones, but for rounding). The episodes that keep
    their particles (``kept``: not held, or of an effective sample size of at least
    ``resample_below`` of the particles) get their belief; the others the cumulative sums of
    their weights within each chunk and the chunk's sum (``sums[3]``), for :func:`_resample`.

    Scratch: ``sums`` per chunk the sums of w f, (w f)^2 and w^2; ``fixed`` the belief in
    fixed point. Each chunk adds up its episode's chunk sums itself, in order: the same totals
    in every chunk, without a loop of its own.
    """
    cells = likelihood.shape[2]
    for b, r, chunk in ti.ndrange(factors.shape[0], factors.shape[1], (cells + CHUNK - 1) // CHUNK):
        for c in range(chunk * CHUNK, ti.min(cells, (chunk + 1) * CHUNK)):
            lik = likelihood[b, r, c]  # each cell's factor (particles.tempered), once
            factor = 0.0
            if lik > 0.0:
                factor = ti.pow(ti.max(lik, LOG_FLOOR), w_obs)
            factors[b, r, c] = factor
            fixed[b, r, c] = 0
    batch, count = weights.shape[0], weights.shape[1]
    chunks = _chunks(count)
    for b, chunk in ti.ndrange(batch, chunks):
        total, squares, old_squares = _zero64(), _zero64(), _zero64()
        for i in range(chunk * PARTICLE_CHUNK, ti.min(count, (chunk + 1) * PARTICLE_CHUNK)):
            reweighted = _reweighted(weights, rows, cols, factors, b, i)
            weight = ti.cast(weights[b, i], ti.f64)
            total += reweighted
            squares += reweighted * reweighted
            old_squares += weight * weight
        sums[0, b, chunk], sums[1, b, chunk], sums[2, b, chunk] = total, squares, old_squares
    for b, chunk in ti.ndrange(batch, chunks):
        total, squares, old_squares = _zero64(), _zero64(), _zero64()
        for k in range(chunks):
            total += sums[0, b, k]
            squares += sums[1, b, k]
            old_squares += sums[2, b, k]
        size = 1.0 / old_squares  # none left: the weights stay, and so does their size
        if total > 0.0:
            size = total * total / squares
        keep = held[b] == 0 or size >= resample_below * count
        if chunk == 0:
            ess[b], kept[b] = ti.cast(size, ti.f32), ti.cast(keep, ti.u8)
        running = _zero64()
        for i in range(chunk * PARTICLE_CHUNK, ti.min(count, (chunk + 1) * PARTICLE_CHUNK)):
            if total > 0.0:
                reweighted = _reweighted(weights, rows, cols, factors, b, i)
                weights[b, i] = ti.cast(reweighted / total, ti.f32)
            if keep:
                _add_to_belief(fixed, b, rows[b, i], cols[b, i], weights[b, i])
            else:
                running += ti.cast(weights[b, i], ti.f64)
                cumulative[b, i] = running
        sums[3, b, chunk] = running
    _belief_to_float(fixed, belief, kept)


@ti.kernel
def _resample(
    weights: ti.types.ndarray(dtype=ti.f32, ndim=2),
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    scales: ti.types.ndarray(dtype=ti.f32, ndim=2),
    drawn_rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    drawn_cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    drawn_scales: ti.types.ndarray(dtype=ti.f32, ndim=2),
    sums: ti.types.ndarray(dtype=ti.f64, ndim=3),
    cumulative: ti.types.ndarray(dtype=ti.f64, ndim=2),
    fixed: ti.types.ndarray(dtype=ti.i64, ndim=3),
    keys: ti.types.ndarray(dtype=ti.u64, ndim=1),
    events: ti.types.ndarray(dtype=ti.u64, ndim=1),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    belief: ti.types.ndarray(dtype=ti.f32, ndim=3),
):
    """Low-variance resampling of the chosen episodes (particles.low_variance_resample), after
    :func:`_weigh`: their particles drawn into the ``drawn_`` arrays, copied back equally
    weighted, and their belief."""
    batch, count = weights.shape[0], weights.shape[1]
    chunks = _chunks(count)
    for b, chunk in ti.ndrange(batch, chunks):  # the cumulative sums, plus the chunks before
        if chosen[b] != 0:
            offset = _zero64()
            for k in range(chunk):
                offset += sums[3, b, k]
            for i in range(chunk * PARTICLE_CHUNK, ti.min(count, (chunk + 1) * PARTICLE_CHUNK)):
                cumulative[b, i] += offset
    for b, chunk in ti.ndrange(batch, chunks):
        if chosen[b] != 0:
            start, stop = chunk * PARTICLE_CHUNK, ti.min(count, (chunk + 1) * PARTICLE_CHUNK)
            u = ti.cast(ti_uniforms(keys[b], ti_counter(events[b], 0, 0))[0], ti.f64)
            total = cumulative[b, count - 1]
            source = _first_above(cumulative, b, (u + start) / count * total)
            for i in range(start, stop):
                pointer = (u + i) / count * total  # its source: the first cumulative above it
                while cumulative[b, source] <= pointer and source < count - 1:
                    source += 1
                drawn_rows[b, i] = rows[b, source]
                drawn_cols[b, i] = cols[b, source]
                drawn_scales[b, i] = scales[b, source]
                _add_to_belief(fixed, b, rows[b, source], cols[b, source], 1.0 / count)
    for b, chunk in ti.ndrange(batch, chunks):
        if chosen[b] != 0:
            for i in range(chunk * PARTICLE_CHUNK, ti.min(count, (chunk + 1) * PARTICLE_CHUNK)):
                rows[b, i], cols[b, i] = drawn_rows[b, i], drawn_cols[b, i]
                scales[b, i], weights[b, i] = drawn_scales[b, i], 1.0 / count
    _belief_to_float(fixed, belief, chosen)


@ti.kernel
def _belief(
    weights: ti.types.ndarray(dtype=ti.f32, ndim=2),
    rows: ti.types.ndarray(dtype=ti.f32, ndim=2),
    cols: ti.types.ndarray(dtype=ti.f32, ndim=2),
    fixed: ti.types.ndarray(dtype=ti.i64, ndim=3),
    belief: ti.types.ndarray(dtype=ti.f32, ndim=3),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
):
    """The weight of the chosen episodes' particles in each cell (particles.belief)."""
    _zero_belief(fixed)
    count = weights.shape[1]
    for b, chunk in ti.ndrange(weights.shape[0], _chunks(count)):
        if chosen[b] != 0:
            for i in range(chunk * PARTICLE_CHUNK, ti.min(count, (chunk + 1) * PARTICLE_CHUNK)):
                _add_to_belief(fixed, b, rows[b, i], cols[b, i], weights[b, i])
    _belief_to_float(fixed, belief, chosen)


class BatchParticleFilter:
    """B sets of MCSE particles on one coarse map, kept on the Taichi side across the steps of
    an episode batch. Each slot holds its episode's key (drawn from the generator that
    :meth:`reset` hands over) and counts the random events the episode has drawn, so that an
    episode's particles are the same whatever else runs in the batch. Call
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
        self.keys = np.zeros(batch, dtype=np.uint64)  # each slot's episode's key
        self.events = np.zeros(batch, dtype=np.uint64)  # the random events it has drawn
        self.holds_episode = np.zeros(batch, dtype=bool)
        self.free_cumulative = np.cumsum(self.coarse_map.ravel() == 0, dtype=np.float64)
        if self.free_cumulative[-1] == 0:
            raise ValueError("MCSE needs a map with a free cell")
        shape, cells = (batch, config.particles), (batch, *self.coarse_map.shape)
        self._rows, self._cols, self._scales, self._weights = (
            ti.ndarray(ti.f32, shape) for _ in range(4)
        )
        self._drawn = [ti.ndarray(ti.f32, shape) for _ in range(3)]  # resampling's draws
        self._cumulative = ti.ndarray(ti.f64, shape)
        self._sums = ti.ndarray(ti.f64, (4, batch, -(-config.particles // PARTICLE_CHUNK)))
        self._factors = ti.ndarray(ti.f32, cells)
        self._fixed = ti.ndarray(ti.i64, cells)  # the belief in fixed point
        self._ess = np.zeros(batch, dtype=np.float32)
        self._kept = np.ones(batch, dtype=np.uint8)  # not resampled by the last correction
        self._belief: np.ndarray | None = None  # of the particles as they are, once known

    def reset(self, episodes: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        """Particles spread uniformly over the free cells for ``episodes`` (K,), each episode's
        key drawn from its generator in ``rngs`` (K)."""
        episodes = np.asarray(episodes, dtype=np.int64)
        for b, rng in zip(episodes, rngs, strict=True):
            self.keys[b] = rng.integers(2**64, dtype=np.uint64)
        self.events[episodes] = 0
        self.holds_episode[episodes] = True
        cumulative = np.zeros((self.batch, self.free_cumulative.size))
        cumulative[episodes] = self.free_cumulative
        self._place(cumulative, mask(self.batch, episodes))

    def reset_to_likelihood(self, episodes: np.ndarray) -> None:
        """The given episodes' particles drawn afresh in proportion to their last likelihood to
        the power w_obs (the observation alone); where it has no mass, they stay as they are."""
        chosen = mask(self.batch, episodes)
        if not chosen.any():
            return
        self._check_held(chosen)
        likelihood = self.measurement.values.to_numpy().reshape(self.batch, -1)
        cumulative = np.zeros(likelihood.shape)
        for b in np.flatnonzero(chosen):
            cumulative[b] = np.cumsum(particles.tempered(likelihood[b], self.w_obs), dtype=float)
            chosen[b] = cumulative[b, -1] > 0
        self._place(cumulative, chosen)

    def _place(self, cumulative: np.ndarray, chosen: np.ndarray) -> None:
        low, high = np.log(self.config.scale_range)
        _place(
            self._rows,
            self._cols,
            self._scales,
            self._weights,
            cumulative,
            self.keys,
            self.events,
            chosen,
            self.coarse_map.shape[1],
            low,
            high,
        )
        self.events[chosen != 0] += np.uint64(1)
        self._belief = None

    def predict(self, headings: np.ndarray, moved: np.ndarray, step: float) -> None:
        """The episodes ``moved`` (B,) took a move_forward of ``step`` metres along ``headings``."""
        headings = np.asarray(headings, dtype=np.int64)
        moved = np.asarray(moved, dtype=bool)
        self._check_held(moved)
        c = self.config
        _move(
            self._rows,
            self._cols,
            self._scales,
            self.measurement.map,
            _STEP_ROW[headings],
            _STEP_COL[headings],
            moved.astype(np.uint8),
            self.keys,
            self.events,
            counter_rng.LOG_TABLE,
            counter_rng.ANGLE_TABLE,
            step,
            c.scale_walk,
            c.along_noise,
            c.lateral_noise,
            c.scale_range[0],
            c.scale_range[1],
        )
        self.events[moved] += np.uint64(1)
        self._belief = None

    def correct(self, local_occupancy) -> None:
        """Weigh every episode's particles by its observation (as
        :meth:`MeasurementModel.compute` takes it), then resample the episodes whose effective
        sample size fell below ``resample_below`` of the particles. The belief of the
        particles that come out is made on the way (:meth:`belief` until the next move)."""
        self.measurement.compute(local_occupancy)
        self._belief = np.empty((self.batch, *self.coarse_map.shape), dtype=np.float32)
        _weigh(
            self._weights,
            self._rows,
            self._cols,
            self.measurement.values,
            self._factors,
            self._sums,
            self._cumulative,
            self._fixed,
            self.holds_episode.astype(np.uint8),
            self.w_obs,
            self.config.resample_below,
            self._ess,
            self._kept,
            self._belief,
        )
        resampled = self._kept == 0
        if resampled.any():
            _resample(
                self._weights,
                self._rows,
                self._cols,
                self._scales,
                *self._drawn,
                self._sums,
                self._cumulative,
                self._fixed,
                self.keys,
                self.events,
                resampled.astype(np.uint8),
                self._belief,
            )
            self.events[resampled] += np.uint64(1)

    def _check_held(self, chosen: np.ndarray) -> None:
        """Raise unless every chosen slot holds an episode (has been reset)."""
        empty = np.flatnonzero(np.asarray(chosen, dtype=bool) & ~self.holds_episode)
        if empty.size:
            raise ValueError(f"slot {empty[0]} holds no episode; reset it first")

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
        return self._ess.copy()

    def resampled(self) -> np.ndarray:
        """(B,) bool: which episodes the last correction resampled."""
        return self._kept == 0

    def belief(self) -> np.ndarray:
        """(B, H, W) float32: the particles' weight in each cell."""
        if self._belief is None:
            self._belief = np.empty((self.batch, *self.coarse_map.shape), dtype=np.float32)
            every = np.ones(self.batch, dtype=np.uint8)
            _belief(self._weights, self._rows, self._cols, self._fixed, self._belief, every)
        return self._belief.copy()

    def likelihood(self) -> np.ndarray:
        """(B, H, W) float32 copy of the last measurement likelihoods."""
        return self.measurement.values.to_numpy()
