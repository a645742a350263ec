"""Monte-Carlo Scale Estimation (MCSE, Behzadian et al., IROS 2015), one function per step, in
NumPy: the reference the Taichi kernels (:mod:`cmn_taichi.filter.particle_kernels`) are tested
against.

A particle is a position on the map, ``(row, col)`` in cells (cell ``(r, c)`` covers
``[r, r + 1) x [c, c + 1)``), and the map's local scale ``s`` [m per cell]. The heading is the
robot's own, observed. Every random draw is an argument (standard normals, uniforms), so that
the reference and the kernels see the same ones: the kernels draw them from the counter-based
generator of :mod:`cmn_taichi.filter.counter_rng`, and :func:`placement_draws`,
:func:`motion_noise` and :func:`resampling_pointer` replay those draws here.
"""

from __future__ import annotations

import numpy as np

from cmn_taichi.actions import STEP
from cmn_taichi.filter import counter_rng
from cmn_taichi.filter.bayes import LOG_FLOOR

INSET = 1e-3  # a placed particle's margin from its cell's edges [cells]


def placement_draws(key: int, event: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The draws of a placement of ``count`` particles, the episode's ``event``-th random event:
    (N,) uniforms that pick each particle's cell (:func:`draw_cells`) and (N, 3) uniforms of its
    point and scale (:func:`place`). Particle i's 4 uniforms are those of its draws 0 and 1
    (counter_rng's counters), in that order."""
    u = _uniforms(key, event, count, draws=2)
    return u[:, 0], u[:, 1:]


def motion_noise(key: int, event: int, count: int) -> np.ndarray:
    """(N, 3) standard normals of a move of ``count`` particles, the episode's ``event``-th random
    event: the Box-Muller pairs of particle i's draws 0 and 1, the fourth normal unused."""
    u = _uniforms(key, event, count, draws=2)
    z0, z1 = counter_rng.box_muller(u[:, 0], u[:, 1])
    z2, _ = counter_rng.box_muller(u[:, 2], u[:, 3])
    return np.stack([z0, z1, z2], axis=1)


def resampling_pointer(key: int, event: int) -> float:
    """The pointer ``u`` of a resampling (:func:`low_variance_resample`), the episode's
    ``event``-th random event: the first uniform of particle 0's draw 0."""
    return float(counter_rng.uniforms(key, counter_rng.counter(event, 0, 0))[0])


def _uniforms(key: int, event: int, count: int, draws: int) -> np.ndarray:
    """(N, 2 x draws) the uniforms of each particle's first ``draws`` draws in an event."""
    counters = counter_rng.counter(event, np.arange(count)[:, None], np.arange(draws))
    return counter_rng.uniforms(key, counters).reshape(count, 2 * draws)


def draw_cells(cumulative: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
    """Cells drawn in proportion to their mass, given its cumulative sum over the cells (float64):
    for each uniform u, the first cell whose cumulative mass exceeds u times the total."""
    pointers = np.asarray(uniforms, dtype=np.float64) * cumulative[-1]
    return np.searchsorted(cumulative, pointers, side="right")


def place(
    cells: np.ndarray, uniforms: np.ndarray, columns: int, scale_range: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N,) particles in the given cells (flat indices ``row * columns + col``), each at a
    uniform point of its cell (kept :data:`INSET` inside its edges, so that float32 rounding
    cannot carry it into the next cell), with a scale drawn log-uniformly from
    ``scale_range``; ``uniforms`` is (N, 3) in [0, 1)."""
    uniforms = np.asarray(uniforms, dtype=np.float32)
    offsets = np.float32(INSET) + np.float32(1.0 - 2.0 * INSET) * uniforms[:, :2]
    rows = (cells // columns).astype(np.float32) + offsets[:, 0]
    cols = (cells % columns).astype(np.float32) + offsets[:, 1]
    low, high = np.log(np.float32(scale_range[0])), np.log(np.float32(scale_range[1]))
    return rows, cols, np.exp(low + uniforms[:, 2] * (high - low)).astype(np.float32)


def move(
    rows: np.ndarray,
    cols: np.ndarray,
    scales: np.ndarray,
    coarse_map: np.ndarray,
    heading: int,
    step: float,
    noise: np.ndarray,
    scale_walk: float,
    along_noise: float,
    lateral_noise: float,
    scale_range: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One move_forward of ``step`` metres along ``heading`` for (N,) particles.

    ``noise`` is (N, 3) standard normals. Each particle's scale first drifts,
    ``s' = clip(s exp(scale_walk z0), scale_range)``; it then moves ``step / s' (1 +
    along_noise z1)`` cells along the heading and ``lateral_noise z2`` cells across it. A
    particle whose new cell is occupied or off the map stays where it was (as eq. 1 keeps the
    mass that faces a wall), keeping its new scale.
    """
    noise = np.asarray(noise, dtype=np.float32)
    new_scales = np.clip(
        scales * np.exp(np.float32(scale_walk) * noise[:, 0]), *scale_range
    ).astype(np.float32)
    d_row, d_col = (np.float32(v) for v in STEP[heading])
    stretch = np.float32(1.0) + np.float32(along_noise) * noise[:, 1]
    along = np.float32(step) / new_scales * stretch
    across = np.float32(lateral_noise) * noise[:, 2]
    new_rows = rows + along * d_row + across * d_col
    new_cols = cols + along * d_col - across * d_row
    free = is_free(coarse_map, new_rows, new_cols)
    return np.where(free, new_rows, rows), np.where(free, new_cols, cols), new_scales


def is_free(coarse_map: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Whether each point lies in a free cell of the map."""
    r, c = np.floor(rows).astype(np.int64), np.floor(cols).astype(np.int64)
    inside = (r >= 0) & (r < coarse_map.shape[0]) & (c >= 0) & (c < coarse_map.shape[1])
    free = np.zeros(r.shape, dtype=bool)
    free[inside] = coarse_map[r[inside], c[inside]] == 0
    return free


def weigh(
    weights: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    likelihood: np.ndarray,
    w_obs: float,
) -> np.ndarray:
    """(N,) weights times the likelihood of each particle's cell to the power ``w_obs`` (the
    tempering of eq. 3), normalised; a cell of zero likelihood (occupied) gives zero. If no
    particle keeps any weight, the weights stay as they were."""
    r, c = np.floor(rows).astype(np.int64), np.floor(cols).astype(np.int64)
    new = weights * tempered(likelihood, w_obs)[r, c]
    total = new.sum(dtype=np.float64)
    return (new / total).astype(np.float32) if total > 0 else weights


def tempered(likelihood: np.ndarray, w_obs: float) -> np.ndarray:
    """The factor a particle's weight takes in each cell (float32): the likelihood to the power
    ``w_obs``, the likelihood floored at LOG_FLOOR; 0 where the likelihood is 0. It is also the
    mass of each cell when the particles restart from the likelihood."""
    lik = np.asarray(likelihood, dtype=np.float32)
    factor = np.where(lik > 0, np.power(np.maximum(lik, np.float32(LOG_FLOOR)), w_obs), 0.0)
    return factor.astype(np.float32)


def effective_sample_size(weights: np.ndarray) -> float:
    """1 / sum w^2 of normalised weights: N when all are equal, 1 when one holds everything."""
    return float(1.0 / np.sum(np.square(weights, dtype=np.float64)))


def low_variance_resample(weights: np.ndarray, u: float) -> np.ndarray:
    """(N,) indices of the particles drawn by low-variance (systematic) resampling: N pointers
    ``(u + i) / N``, ``u`` in [0, 1), each taking the particle whose cumulative weight it falls
    under (Thrun et al., Probabilistic Robotics, table 4.4)."""
    count = len(weights)
    cumulative = np.cumsum(weights, dtype=np.float64)
    pointers = (u + np.arange(count)) / count * cumulative[-1]
    return np.minimum(np.searchsorted(cumulative, pointers, side="right"), count - 1)


def belief(weights: np.ndarray, rows: np.ndarray, cols: np.ndarray, shape) -> np.ndarray:
    """(H, W) the weight of the particles in each cell: the particle filter's belief over the
    cells, whose most probable cell is the location estimate."""
    index = np.floor(rows).astype(np.int64) * shape[1] + np.floor(cols).astype(np.int64)
    return np.bincount(index, weights=weights, minlength=shape[0] * shape[1]).reshape(shape)
