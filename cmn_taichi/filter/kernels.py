"""Taichi kernels of the modified Bayes filter, batched: B beliefs on one coarse map, each kernel
launch updating all of them (parallel over episodes, layers and rows).

The maths is :mod:`cmn_taichi.filter.bayes`; tests hold the two together. The likelihood (eq. 2)
unrolls small observations (3 x 3, 5 x 5) and runs one kernel, n read at run time, for larger
ones. A predicted local map (32 x 32, the authors' score on rounded maps) is scored by lookup:
its score against each of the 512 possible 3 x 3 crops is a count of mismatched bits (the maps
packed 64 pixels to a word), and the kernel reads each cell's entry by the code of its crop.

The filter's kernels (eqs. 1 and 3, the bump, the resets) work on layered beliefs: L maps over
the cells per episode, one (L B, H, W) ndarray whose map L b + k is layer k of episode b (the
memory order of (B, L, H, W)), each layer one hypothesis about what the robot is not told; the
kernels that sum or mask per episode take L as a compile-time argument (``layers``).
:class:`LayeredBayesFilter` holds what the grid filters share; :class:`BatchBayesFilter` is
its one layer (the heading known), :class:`cmn_taichi.filter.heading_kernels.HeadingBayesFilter`
its four (one per heading). Beliefs stay on the Taichi side between steps: a reset, a
correction or a bump of some episodes rewrites only theirs, the others masked inside the
kernel by a (B,) mask, and only ``belief()`` copies them out. Observations may be NumPy arrays
or CPU torch tensors (passed to the kernels without a copy when float32 and contiguous). No
float atomics: sums run per (episode, layer, row), then in a fixed order per episode, so
results are the same from run to run. (No ``from __future__ import annotations`` here: Taichi
reads the annotations as objects.)
"""

import sys

import numpy as np
import taichi as ti

from cmn_taichi.actions import STEP
from cmn_taichi.config import AgentConfig
from cmn_taichi.filter.bayes import (
    EXACT_MATCH,
    EXACT_TOLERANCE,
    LOG_FLOOR,
    MISMATCH,
    PREDICTED_CROP,
)
from cmn_taichi.filter.upsampling import upsample_labels

_STEP_ROW = STEP[:, 0].astype(np.int32)
_STEP_COL = STEP[:, 1].astype(np.int32)


@ti.func
def _is_free(coarse_map: ti.template(), r: int, c: int) -> bool:
    rows, cols = coarse_map.shape[0], coarse_map.shape[1]
    return 0 <= r < rows and 0 <= c < cols and coarse_map[r, c] == 0


# The per-cell kernels run parallel over (episode[, layer], row, chunk of CHUNK columns) with a
# serial loop along the chunk: measured here 3 x faster than a parallel loop over every cell, whose
# index arithmetic dominates such light per-cell work, while a batch of one large map still
# has more than 512 iterations (Taichi runs smaller parallel loops on one thread).
CHUNK = 64


@ti.kernel
def noisy_transition(
    belief: ti.types.ndarray(dtype=ti.f32, ndim=3),
    out: ti.types.ndarray(dtype=ti.f32, ndim=3),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    d_row: ti.types.ndarray(dtype=ti.i32, ndim=1),
    d_col: ti.types.ndarray(dtype=ti.i32, ndim=1),
    p: ti.types.ndarray(dtype=ti.f32, ndim=1),
):
    """Eq. 1 for every belief map i (layer k of episode b where i = L b + k, L layers): move
    with probability p[i] along (d_row[i], d_col[i])."""
    cols = belief.shape[2]
    for b, r, chunk in ti.ndrange(belief.shape[0], belief.shape[1], (cols + CHUNK - 1) // CHUNK):
        dr, dc, move = d_row[b], d_col[b], p[b]
        for c in range(chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)):
            value = 0.0
            if coarse_map[r, c] == 0:
                stay = 1.0 - move
                if not _is_free(coarse_map, r + dr, c + dc):
                    stay = 1.0  # facing a wall or the map's edge: the mass stays
                value = stay * belief[b, r, c]
                if _is_free(coarse_map, r - dr, c - dc):
                    value += move * belief[b, r - dr, c - dc]
            out[b, r, c] = value


@ti.func
def _score(mean_difference: ti.f32, exact: ti.template()) -> ti.f32:
    """Eq. 2 of a crop whose mean absolute difference from the observation is given, or the
    authors' exact-match score."""
    score = 1.0 - mean_difference
    if ti.static(exact):
        score = ti.select(mean_difference < EXACT_TOLERANCE, EXACT_MATCH, MISMATCH)
    return score


# n x n observations up to this size unroll into registers; larger ones (RMN's rescaled views,
# n = 7 to 11) would unroll past the 32 iterations where Taichi warns, and compile once per n.
UNROLL_MAX_CELLS = 25


def measurement_likelihood(
    local_occupancy, padded_map: ti.Ndarray, out: ti.Ndarray, exact: bool = False
) -> None:
    """Eq. 2 for every episode b and cell: 1 - |m_hat[b] - crop| / n^2 (with ``exact``, the
    authors' exact-match score, see :func:`cmn_taichi.filter.bayes.measurement_likelihood`).

    ``local_occupancy`` is (B, n, n) float32 (NumPy or CPU torch), n odd; ``padded_map`` is the
    coarse map with an occupied border of n // 2 cells (the outside of the map counts as
    occupied), so crops need no bounds checks.
    """
    n = local_occupancy.shape[-1]
    if n * n <= UNROLL_MAX_CELLS:
        _likelihood_unrolled(local_occupancy, padded_map, out, n, exact)
    else:
        _likelihood_any_n(local_occupancy, padded_map, out, exact)


@ti.kernel
def _likelihood_unrolled(
    local_occupancy: ti.types.ndarray(dtype=ti.f32, ndim=3),
    padded_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    out: ti.types.ndarray(dtype=ti.f32, ndim=3),
    n: ti.template(),
    exact: ti.template(),
):
    """Small n, a compile-time constant: the n x n loops unroll and each episode's observation
    stays in registers along a chunk."""
    cols = out.shape[2]
    for b, r, chunk in ti.ndrange(out.shape[0], out.shape[1], (cols + CHUNK - 1) // CHUNK):
        observed = ti.Matrix.zero(ti.f32, n, n)
        for i, j in ti.static(ti.ndrange(n, n)):
            observed[i, j] = local_occupancy[b, i, j]
        for c in range(chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)):
            value = 0.0
            if padded_map[r + n // 2, c + n // 2] == 0:
                difference = 0.0
                for i, j in ti.static(ti.ndrange(n, n)):
                    difference += ti.abs(observed[i, j] - ti.cast(padded_map[r + i, c + j], ti.f32))
                value = _score(difference / (n * n), exact)
            out[b, r, c] = value


# The any-n kernel scores LANES neighbouring cells at once: independent sums, and one load of
# each observed value for all of them: measured 1.5-1.9 x faster than one cell at a time, and
# within 10-25% of kernels unrolled for each n (one thread, n = 7 to 11).
LANES = 8


@ti.kernel
def _likelihood_any_n(
    local_occupancy: ti.types.ndarray(dtype=ti.f32, ndim=3),
    padded_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    out: ti.types.ndarray(dtype=ti.f32, ndim=3),
    exact: ti.template(),
):
    """Any n, read from the observation's shape at run time: one compiled kernel for all sizes."""
    n = local_occupancy.shape[2]
    cols = out.shape[2]
    for b, r, chunk in ti.ndrange(out.shape[0], out.shape[1], (cols + CHUNK - 1) // CHUNK):
        start, end = chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)
        for block in range((end - start + LANES - 1) // LANES):
            first = start + block * LANES
            difference = ti.Vector.zero(ti.f32, LANES)
            for i in range(n):
                for j in range(n):
                    observed = local_occupancy[b, i, j]
                    for lane in ti.static(range(LANES)):
                        c = ti.min(first + lane, cols - 1)  # lanes past the map repeat its edge
                        m = ti.cast(padded_map[r + i, c + j], ti.f32)
                        difference[lane] += ti.abs(observed - m)
            for lane in ti.static(range(LANES)):
                c = first + lane
                if c < end:
                    value = 0.0
                    if padded_map[r + n // 2, c + n // 2] == 0:
                        value = _score(difference[lane] / (n * n), exact)
                    out[b, r, c] = value


def crop_codes(padded_map: np.ndarray, n: int = PREDICTED_CROP) -> np.ndarray:
    """(H, W) int32: the code of each cell's n x n crop of a map padded by n // 2 cells, bit
    ``i * n + j`` set where crop cell (i, j) is occupied."""
    rows, cols = padded_map.shape[0] - n + 1, padded_map.shape[1] - n + 1
    codes = np.zeros((rows, cols), dtype=np.int32)
    for i in range(n):
        for j in range(n):
            codes |= (padded_map[i : i + rows, j : j + cols].astype(np.int32) != 0) << (i * n + j)
    return codes


def crop_patterns(size: int, n: int = PREDICTED_CROP) -> np.ndarray:
    """(2^(n^2), size^2 / 64) uint64: every n x n crop, by code, upsampled to size x size as the
    labels are, rounded to 0 / 1 and packed 64 pixels to a word (:func:`pack_pixels`)."""
    codes = np.arange(2 ** (n * n))
    crops = (codes[:, None] >> np.arange(n * n)) & 1
    upsampled = upsample_labels(crops.reshape(-1, n, n), size)
    return pack_pixels(np.round(upsampled) > 0.5)


def pack_pixels(maps: np.ndarray) -> np.ndarray:
    """(B, s, s) 0 / 1 maps -> (B, s^2 / 64) uint64, pixel k at bit k % 64 of word k // 64
    (in the byte order of :func:`numpy.packbits`: the pixels' order is the same for all)."""
    flat = np.asarray(maps, dtype=bool).reshape(len(maps), -1)
    return np.packbits(flat, axis=1).view(np.uint64)


def pattern_scores(prediction: np.ndarray, patterns: np.ndarray) -> np.ndarray:
    """(B, s, s) predictions -> (B, 2^(n^2)) float32 eq. 2 scores against every crop pattern
    (:func:`crop_patterns`): for 0 / 1 maps the summed |a - b| is the number of set bits of
    a XOR b. Integer counts: no BLAS call, whose idle threads spin on the ray caster's cores."""
    size = np.asarray(prediction).shape[-1]
    rounded = pack_pixels(np.round(np.asarray(prediction, dtype=np.float32)) > 0.5)
    mismatches = np.bitwise_count(rounded[:, None, :] ^ patterns[None]).sum(-1, dtype=np.int32)
    return 1.0 - mismatches.astype(np.float32) / np.float32(size * size)


@ti.kernel
def _likelihood_from_table(
    table: ti.types.ndarray(dtype=ti.f32, ndim=2),
    codes: ti.types.ndarray(dtype=ti.i32, ndim=2),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    out: ti.types.ndarray(dtype=ti.f32, ndim=3),
):
    """Every episode b and free cell: the score of that cell's crop, ``table[b, code]``."""
    cols = out.shape[2]
    for b, r, chunk in ti.ndrange(out.shape[0], out.shape[1], (cols + CHUNK - 1) // CHUNK):
        for c in range(chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)):
            value = 0.0
            if coarse_map[r, c] == 0:
                value = table[b, codes[r, c]]
            out[b, r, c] = value


@ti.kernel
def _weigh(
    predictive: ti.types.ndarray(dtype=ti.f32, ndim=3),
    likelihood: ti.types.ndarray(dtype=ti.f32, ndim=3),
    out: ti.types.ndarray(dtype=ti.f32, ndim=3),
    row_sums: ti.types.ndarray(dtype=ti.f32, ndim=3),
    w_obs: ti.f32,
    w_trans: ti.f32,
    layers: ti.template(),
):
    """exp(w_obs log lik + w_trans log pred) written as powers (eq. 3 before normalising) for
    every map i = L b + k of the (L B, H, W) predictive beliefs and likelihoods, with
    per-(episode, layer, row) sums."""
    for b, k, r in ti.ndrange(row_sums.shape[0], layers, out.shape[1]):
        i = b * layers + k
        total = 0.0
        for c in range(out.shape[2]):
            weight = 0.0
            lik = likelihood[i, r, c]
            if lik > 0.0:
                weight = ti.pow(ti.max(lik, LOG_FLOOR), w_obs) * ti.pow(
                    ti.max(predictive[i, r, c], LOG_FLOOR), w_trans
                )
            out[i, r, c] = weight
            total += weight
        row_sums[b, k, r] = total


@ti.func
def _episode_totals(row_sums: ti.template(), totals: ti.template(), layers: ti.template()):
    """Each episode's total, its (layer, row) sums added layer by layer (a parallel loop over
    episodes where it stands at a kernel's top level). One layer's rows are added in a single
    loop, several layers' in nested loops: under fast math LLVM may reorder a loop's float sums,
    and it orders these two differently, so each filter keeps the order it always had (the same
    from run to run)."""
    for b in range(row_sums.shape[0]):
        total = 0.0
        if ti.static(layers == 1):
            for r in range(row_sums.shape[2]):
                total += row_sums[b, 0, r]
        else:
            for k in range(row_sums.shape[1]):
                for r in range(row_sums.shape[2]):
                    total += row_sums[b, k, r]
        totals[b] = total


@ti.kernel
def _normalise(
    weights: ti.types.ndarray(dtype=ti.f32, ndim=3),
    row_sums: ti.types.ndarray(dtype=ti.f32, ndim=3),
    predictive: ti.types.ndarray(dtype=ti.f32, ndim=3),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    totals: ti.types.ndarray(dtype=ti.f32, ndim=1),
    layers: ti.template(),
):
    """The chosen episodes' weights over their total (all layers and cells); an episode not
    chosen, or one whose observation no (layer, cell) explains, gets its predictive belief back
    as it is (already normalised: eq. 1 and the turns keep the mass)."""
    _episode_totals(row_sums, totals, layers)
    cols = weights.shape[2]
    for b, k, r in ti.ndrange(totals.shape[0], layers, weights.shape[1]):
        i = b * layers + k
        if chosen[b] != 0 and totals[b] > 0.0:
            for c in range(cols):
                weights[i, r, c] = weights[i, r, c] / totals[b]
        else:
            for c in range(cols):
                weights[i, r, c] = predictive[i, r, c]


@ti.kernel
def _weigh_bump(
    belief: ti.types.ndarray(dtype=ti.f32, ndim=3),
    out: ti.types.ndarray(dtype=ti.f32, ndim=3),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    d_row: ti.types.ndarray(dtype=ti.i32, ndim=1),
    d_col: ti.types.ndarray(dtype=ti.i32, ndim=1),
    bumped: ti.types.ndarray(dtype=ti.u8, ndim=1),
    free_ahead: ti.f32,
    row_sums: ti.types.ndarray(dtype=ti.f32, ndim=3),
    totals: ti.types.ndarray(dtype=ti.f32, ndim=1),
    layers: ti.template(),
):
    """A bump's evidence: in the bumped episodes b, each belief map i's mass (layer k, i = L b +
    k) times ``free_ahead`` on every cell whose next cell along (d_row[i], d_col[i]) is free,
    normalised over all layers and cells; the others' copied as they are."""
    cols = belief.shape[2]
    for b, k, r in ti.ndrange(totals.shape[0], layers, belief.shape[1]):
        i = b * layers + k
        total = 0.0
        for c in range(cols):
            weight = belief[i, r, c]
            if bumped[b] != 0 and _is_free(coarse_map, r + d_row[i], c + d_col[i]):
                weight *= free_ahead
            out[i, r, c] = weight
            total += weight
        row_sums[b, k, r] = total
    _episode_totals(row_sums, totals, layers)
    for b, k, r in ti.ndrange(totals.shape[0], layers, belief.shape[1]):
        i = b * layers + k
        if bumped[b] != 0 and totals[b] > 0.0:
            for c in range(cols):
                out[i, r, c] = out[i, r, c] / totals[b]


@ti.kernel
def _reset_uniform(
    belief: ti.types.ndarray(dtype=ti.f32, ndim=3),
    coarse_map: ti.types.ndarray(dtype=ti.u8, ndim=2),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    uniform: ti.f32,
    layers: ti.template(),
):
    """The chosen episodes' beliefs to ``uniform`` (1 / (L x free cells)) on every free cell of
    every layer."""
    cols = belief.shape[2]
    for b, k, r, chunk in ti.ndrange(
        chosen.shape[0], layers, belief.shape[1], (cols + CHUNK - 1) // CHUNK
    ):
        if chosen[b] != 0:
            for c in range(chunk * CHUNK, ti.min(cols, (chunk + 1) * CHUNK)):
                belief[b * layers + k, r, c] = uniform if coarse_map[r, c] == 0 else 0.0


@ti.kernel
def _reset_to_likelihood(
    likelihood: ti.types.ndarray(dtype=ti.f32, ndim=3),
    belief: ti.types.ndarray(dtype=ti.f32, ndim=3),
    chosen: ti.types.ndarray(dtype=ti.u8, ndim=1),
    row_sums: ti.types.ndarray(dtype=ti.f32, ndim=3),
    totals: ti.types.ndarray(dtype=ti.f32, ndim=1),
    layers: ti.template(),
):
    """The chosen episodes' beliefs to their likelihood normalised over all layers and cells;
    where the likelihood has no mass (sums to zero or less) the belief stays as it is."""
    cols = belief.shape[2]
    for b, k, r in ti.ndrange(chosen.shape[0], layers, belief.shape[1]):
        i = b * layers + k
        if chosen[b] != 0:
            total = 0.0
            for c in range(cols):
                total += likelihood[i, r, c]
            row_sums[b, k, r] = total
    _episode_totals(row_sums, totals, layers)  # the others' totals are not read
    for b, k, r in ti.ndrange(chosen.shape[0], layers, belief.shape[1]):
        i = b * layers + k
        if chosen[b] != 0 and totals[b] > 0.0:
            for c in range(cols):
                belief[i, r, c] = likelihood[i, r, c] / totals[b]


def _as_f32(array):
    """A C-contiguous float32 array for a kernel: a CPU torch tensor that already is one goes
    as it is (torch is looked up only if the caller has imported it), NumPy otherwise."""
    torch = sys.modules.get("torch")
    if torch is not None and isinstance(array, torch.Tensor):
        return array.to("cpu", torch.float32).contiguous()  # no copy when already so
    return np.ascontiguousarray(array, dtype=np.float32)


class MeasurementModel:
    """Eq. 2 of B observations at every cell of one coarse map, kept on the Taichi side: the
    grid filter weighs its cells with it, MCSE's particle filter its particles. Call
    :func:`cmn_taichi.runtime.init_taichi` first."""

    def __init__(self, coarse_map: np.ndarray, batch: int, exact: bool = False):
        self.coarse_map = np.ascontiguousarray(coarse_map, dtype=np.uint8)
        self.exact = exact
        self.map = ti.ndarray(ti.u8, self.coarse_map.shape)
        self.map.from_numpy(self.coarse_map)
        self.values = ti.ndarray(ti.f32, (batch, *self.coarse_map.shape))  # the last likelihoods
        self._padded_maps: dict[int, ti.Ndarray] = {}  # per observation size n
        self._patterns: np.ndarray | None = None  # predicted maps: crop patterns and codes
        self._codes: ti.Ndarray | None = None

    def compute(self, local_occupancy) -> None:
        """:attr:`values` for ``local_occupancy``, (B, n, n) in the map frame, a NumPy array or
        a CPU torch tensor: n odd, the local grid itself; n even, a predicted local map of the
        3 x 3 crop (32 x 32), scored as the authors score it."""
        local_occupancy = _as_f32(local_occupancy)
        n = local_occupancy.shape[-1]
        if n % 2 == 0:
            self._predicted_likelihood(np.asarray(local_occupancy))
        else:
            measurement_likelihood(local_occupancy, self.padded_map(n), self.values, self.exact)

    def padded_map(self, n: int) -> ti.Ndarray:
        """The coarse map with an occupied border of n // 2 cells, for n x n observations."""
        if n not in self._padded_maps:
            padded = np.pad(self.coarse_map, n // 2, constant_values=1)
            self._padded_maps[n] = ti.ndarray(ti.u8, padded.shape)
            self._padded_maps[n].from_numpy(padded)
        return self._padded_maps[n]

    def _predicted_likelihood(self, prediction: np.ndarray) -> None:
        size = prediction.shape[-1]
        if self._patterns is None or self._patterns.shape[1] * 64 != size * size:
            self._patterns = crop_patterns(size)
            codes = crop_codes(np.pad(self.coarse_map, PREDICTED_CROP // 2, constant_values=1))
            self._codes = ti.ndarray(ti.i32, codes.shape)
            self._codes.from_numpy(codes)
        table = pattern_scores(prediction, self._patterns)
        _likelihood_from_table(table, self._codes, self.map, self.values)


class LayeredBayesFilter:
    """B beliefs over L layers of one coarse map's cells, kept on the Taichi side across the
    steps of an episode batch: what the grid filters share. The beliefs are one (L B, H, W)
    float32 ndarray, map i = L b + k layer k of episode b (the memory order of (B, L, H, W), and
    the order of the measurement model's L B likelihoods). A subclass says what differs:
    :attr:`layers`, the direction each layer of each episode moves along (its ``predict`` and
    ``bump`` hand (L B,) tables to :meth:`_predict` and :meth:`_bump`), how an episode's
    observation reaches its layers (:meth:`_layer_observations`) and the shape :meth:`belief`
    and :meth:`likelihood` give. Eq. 3, the bump and the restart normalise each episode over
    its layers and cells together. Call :func:`cmn_taichi.runtime.init_taichi` first."""

    layers = 1

    def __init__(
        self,
        coarse_map: np.ndarray,
        batch: int,
        w_obs: float = AgentConfig.w_obs,
        w_trans: float = AgentConfig.w_trans,
        exact: bool = False,
    ):
        self.measurement = MeasurementModel(coarse_map, self.layers * batch, exact)
        self.coarse_map = self.measurement.coarse_map
        self.batch = batch
        self.w_obs, self.w_trans = float(w_obs), float(w_trans)
        rows = self.coarse_map.shape[0]
        self._map = self.measurement.map
        self._belief = ti.ndarray(ti.f32, self.measurement.values.shape)
        self._scratch = ti.ndarray(ti.f32, self.measurement.values.shape)
        self._row_sums = ti.ndarray(ti.f32, (batch, self.layers, rows))
        self._totals = ti.ndarray(ti.f32, (batch,))
        self.reset()

    def reset(self, episodes: np.ndarray | None = None) -> None:
        """Uniform belief over the free cells of every layer, for all episodes or the given ones
        (indices or a boolean mask)."""
        free_cells = np.float32(np.count_nonzero(self.coarse_map == 0))
        uniform = np.float32(1.0) / (np.float32(self.layers) * free_cells)
        chosen = mask(self.batch, episodes)
        _reset_uniform(self._belief, self._map, chosen, uniform, self.layers)

    def correct(self, local_occupancy, chosen: np.ndarray | None = None) -> None:
        """Eqs. 2 and 3 for every episode, or only the ``chosen`` ones ((B,) booleans or
        indices): the kernel gives the others their beliefs back bit for bit.
        ``local_occupancy`` is (B, n, n), NumPy or CPU torch, as :meth:`_layer_observations`
        takes it; the L B likelihoods are computed in one launch."""
        self.measurement.compute(self._layer_observations(local_occupancy))
        _weigh(
            self._belief,
            self.measurement.values,
            self._scratch,
            self._row_sums,
            self.w_obs,
            self.w_trans,
            self.layers,
        )
        _normalise(
            self._scratch,
            self._row_sums,
            self._belief,
            mask(self.batch, chosen),
            self._totals,
            self.layers,
        )
        self._belief, self._scratch = self._scratch, self._belief

    def _layer_observations(self, local_occupancy):
        """The (L B, n, n) observations :meth:`MeasurementModel.compute` scores, row L b + k for
        layer k of episode b: here (one layer) ``local_occupancy`` as it is, in the map frame."""
        return local_occupancy

    def reset_to_likelihood(self, episodes: np.ndarray) -> None:
        """Restart the given episodes' beliefs from their last measurement likelihood alone,
        normalised over all layers and cells, kept where it has no mass (the authors' move when
        the location estimate reaches the goal but the robot has not)."""
        chosen = mask(self.batch, episodes)
        if chosen.any():
            _reset_to_likelihood(
                self.measurement.values,
                self._belief,
                chosen,
                self._row_sums,
                self._totals,
                self.layers,
            )

    def _predict(self, d_row: np.ndarray, d_col: np.ndarray, p) -> None:
        """Eq. 1, belief map i (layer k of episode b, i = L b + k) moving along (d_row[i],
        d_col[i]) with probability p[i], all (L B,), p NumPy or CPU torch; p = 0 leaves a map as
        it is."""
        noisy_transition(self._belief, self._scratch, self._map, d_row, d_col, _as_f32(p))
        self._belief, self._scratch = self._scratch, self._belief

    def _bump(self, d_row: np.ndarray, d_col: np.ndarray, bumped, free_ahead: float) -> None:
        """A blocked forward step of the ``bumped`` (B,) episodes (:func:`_weigh_bump`), belief
        map i facing (d_row[i], d_col[i]), (L B,) int32; the other episodes keep their beliefs
        bit for bit."""
        _weigh_bump(
            self._belief,
            self._scratch,
            self._map,
            d_row,
            d_col,
            mask(self.batch, np.asarray(bumped, dtype=bool)),
            float(free_ahead),
            self._row_sums,
            self._totals,
            self.layers,
        )
        self._belief, self._scratch = self._scratch, self._belief

    def belief(self) -> np.ndarray:
        """(B, L, H, W) float32 copy of the beliefs."""
        return self._belief.to_numpy().reshape(self.batch, self.layers, *self.coarse_map.shape)

    def likelihood(self) -> np.ndarray:
        """(B, L, H, W) float32 copy of the last measurement likelihoods, layer by layer."""
        values = self.measurement.values.to_numpy()
        return values.reshape(self.batch, self.layers, *self.coarse_map.shape)


class BatchBayesFilter(LayeredBayesFilter):
    """B beliefs over the cells of one coarse map, the heading known: the layered filter with
    one layer, each episode moving along its own heading."""

    def predict(self, headings, p) -> None:
        """Eq. 1 for every episode; p = 0 leaves an episode's belief as it is (a turn).
        ``headings`` and ``p`` are (B,) NumPy arrays or CPU torch tensors."""
        headings = np.asarray(headings, dtype=np.int64)
        self._predict(_STEP_ROW[headings], _STEP_COL[headings], p)

    def bump(self, headings, bumped: np.ndarray, free_ahead: float) -> None:
        """The evidence of a blocked forward step for the ``bumped`` (B,) episodes facing
        ``headings`` (B,): their belief of each cell whose next cell ahead is free times
        ``free_ahead`` (P(blocked | free ahead) / P(blocked | occupied ahead)), normalised."""
        headings = np.asarray(headings, dtype=np.int64)
        self._bump(_STEP_ROW[headings], _STEP_COL[headings], bumped, free_ahead)

    def belief(self) -> np.ndarray:
        """(B, H, W) float32 copy of the beliefs."""
        return self._belief.to_numpy()

    def likelihood(self) -> np.ndarray:
        """(B, H, W) float32 copy of the last measurement likelihoods."""
        return self.measurement.values.to_numpy()


def mask(batch: int, episodes: np.ndarray | None) -> np.ndarray:
    """(B,) uint8, 1 for the given episodes (indices or a boolean mask), all if None."""
    if episodes is None:
        return np.ones(batch, dtype=np.uint8)
    episodes = np.asarray(episodes)
    out = np.zeros(batch, dtype=np.uint8)
    out[episodes if episodes.dtype == bool else episodes.astype(np.int64)] = 1
    return out
