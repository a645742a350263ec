"""MCSE's particle filter: the batched Taichi kernels against the NumPy reference
(:mod:`cmn_taichi.filter.particles`), and worked corridors whose true scale is known."""

import numpy as np
import pytest

from cmn_taichi.config import AgentConfig, MCSEConfig
from cmn_taichi.filter import bayes, particles

CONFIG = MCSEConfig(particles=500)
W_OBS = AgentConfig.w_obs  # MCSE's weights are tempered by CMN's w_obs


def _random_map(rng, shape=(14, 23)):
    grid = (rng.random(shape) < 0.25).astype(np.uint8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 1
    return grid


def _streams(seed, batch):
    """Each episode's own generator."""
    return [np.random.default_rng([seed, b]) for b in range(batch)]


def _filter(coarse_map, batch, seed, config=CONFIG):
    from cmn_taichi.filter.particle_kernels import BatchParticleFilter

    taichi_filter = BatchParticleFilter(coarse_map, batch, config)
    taichi_filter.reset(np.arange(batch), _streams(seed, batch))
    return taichi_filter


def _replayed(seed, coarse_map, batch, count=CONFIG.particles):
    """Each episode's generator in the state of the filter's after its placing draws (the free
    cells, then the uniforms), to replay what it draws next."""
    streams = _streams(seed, batch)
    for rng in streams:
        rng.integers(0, np.count_nonzero(coarse_map == 0), count)
        rng.random((count, 3), dtype=np.float32)
    return streams


def test_placing_matches_numpy_and_fills_only_free_cells(taichi_cpu):
    coarse_map = _random_map(np.random.default_rng(0))
    taichi_filter = _filter(coarse_map, 3, seed=1)
    # the reference with the filter's own draws: each episode's generator, replayed
    free = np.flatnonzero(coarse_map.ravel() == 0)
    got = taichi_filter.particles()
    for b, rng in enumerate(_streams(1, 3)):
        cells = free[rng.integers(0, free.size, CONFIG.particles)]
        uniforms = rng.random((CONFIG.particles, 3), dtype=np.float32)
        rows, cols, scales = particles.place(
            cells, uniforms, coarse_map.shape[1], CONFIG.scale_range
        )
        np.testing.assert_allclose(got["rows"][b], rows, atol=1e-5)
        np.testing.assert_allclose(got["cols"][b], cols, atol=1e-5)
        np.testing.assert_allclose(got["scales"][b], scales, rtol=1e-5)
    assert particles.is_free(coarse_map, got["rows"], got["cols"]).all()
    low, high = CONFIG.scale_range
    assert got["scales"].min() >= low - 1e-6 and got["scales"].max() <= high + 1e-6
    np.testing.assert_allclose(got["weights"], 1.0 / CONFIG.particles)
    # log-uniform: half the particles below the geometric mean of the range
    assert np.mean(got["scales"] < np.sqrt(low * high)) == pytest.approx(0.5, abs=0.05)


def test_motion_matches_numpy_per_episode_heading_and_leaves_still_episodes(taichi_cpu):
    rng = np.random.default_rng(3)
    coarse_map = _random_map(rng)
    taichi_filter = _filter(coarse_map, 4, seed=4)
    headings, moved = np.array([0, 1, 2, 3]), np.array([True, True, True, False])
    before = taichi_filter.particles()
    # only the episodes that moved draw noise, each from its own generator
    noise = [
        rng.standard_normal((CONFIG.particles, 3), np.float32)
        for rng in _replayed(4, coarse_map, 3)
    ]
    taichi_filter.predict(headings, moved, step=0.15)
    after = taichi_filter.particles()
    c = CONFIG
    blocked = 0
    for b in range(3):
        rows, cols, scales = particles.move(
            before["rows"][b], before["cols"][b], before["scales"][b], coarse_map, headings[b],
            0.15, noise[b], c.scale_walk, c.along_noise, c.lateral_noise, c.scale_range,
        )  # fmt: skip
        np.testing.assert_allclose(after["rows"][b], rows, atol=1e-4)
        np.testing.assert_allclose(after["cols"][b], cols, atol=1e-4)
        np.testing.assert_allclose(after["scales"][b], scales, rtol=1e-5)
        blocked += np.sum((rows == before["rows"][b]) & (cols == before["cols"][b]))
    assert 0 < blocked < 3 * CONFIG.particles  # some particles faced a wall and stayed
    for key in ("rows", "cols", "scales"):  # the episode that turned keeps its particles
        np.testing.assert_array_equal(after[key][3], before[key][3])
    assert particles.is_free(coarse_map, after["rows"], after["cols"]).all()


def test_a_step_moves_particles_by_the_step_over_their_scale():
    coarse_map = np.zeros((5, 40), np.uint8)
    rows = np.full(3, 2.5, np.float32)
    cols = np.full(3, 1.5, np.float32)
    scales = np.array([0.15, 0.3, 0.5], np.float32)
    noise = np.zeros((3, 3), np.float32)
    new_rows, new_cols, new_scales = particles.move(
        rows, cols, scales, coarse_map, 0, 0.15, noise, 0.02, 0.1, 0.1, (0.1, 1.0)
    )
    np.testing.assert_allclose(new_cols - cols, [1.0, 0.5, 0.3], rtol=1e-6)  # east: columns
    np.testing.assert_array_equal(new_rows, rows)
    np.testing.assert_array_equal(new_scales, scales)  # no drift without noise
    north_rows, north_cols, _ = particles.move(
        rows, cols, scales, coarse_map, 1, 0.15, noise, 0.02, 0.1, 0.1, (0.1, 1.0)
    )
    np.testing.assert_allclose(rows - north_rows, [1.0, 0.5, 0.3], rtol=1e-6)  # north: row - 1
    np.testing.assert_array_equal(north_cols, cols)


def test_weighing_matches_numpy_and_the_effective_sample_size(taichi_cpu):
    rng = np.random.default_rng(5)
    coarse_map = _random_map(rng)
    no_resampling = MCSEConfig(particles=CONFIG.particles, resample_below=0.0)
    taichi_filter = _filter(coarse_map, 3, seed=6, config=no_resampling)
    local = (rng.random((3, 3, 3)) < 0.4).astype(np.float32)
    weights = taichi_filter.particles()["weights"]
    for _ in range(2):  # two corrections: the second weighs unequal weights
        before = taichi_filter.particles()
        taichi_filter.correct(local)
        after = taichi_filter.particles()
        for b in range(3):
            likelihood = bayes.measurement_likelihood(local[b], coarse_map)
            weights[b] = particles.weigh(
                weights[b], before["rows"][b], before["cols"][b], likelihood, W_OBS
            )
            np.testing.assert_allclose(after["weights"][b], weights[b], rtol=1e-4, atol=1e-9)
            assert taichi_filter.effective_sample_size()[b] == pytest.approx(
                particles.effective_sample_size(weights[b]), rel=1e-4
            )
    assert (taichi_filter.effective_sample_size() < CONFIG.particles).all()


def test_weighing_with_no_weight_left_keeps_the_weights():
    weights = np.full(4, 0.25, np.float32)
    rows, cols = np.full(4, 0.5, np.float32), np.arange(4, dtype=np.float32) + 0.5
    kept = particles.weigh(weights, rows, cols, np.zeros((1, 4)), 2.0)
    np.testing.assert_array_equal(kept, weights)
    halved = particles.weigh(weights, rows, cols, np.array([[0.5, 0.5, 0.0, 0.0]]), 2.0)
    np.testing.assert_allclose(halved, [0.5, 0.5, 0.0, 0.0])


def test_low_variance_resampling_worked_example():
    # pointers (u + i) / 4 = 0.1, 0.35, 0.6, 0.85 against cumulative weights 0.5, 0.5, 0.8, 1.0
    indices = particles.low_variance_resample(np.array([0.5, 0.0, 0.3, 0.2]), u=0.4)
    np.testing.assert_array_equal(indices, [0, 0, 2, 3])


def test_resampling_matches_numpy_to_one_particle_per_source(taichi_cpu):
    rng = np.random.default_rng(7)
    coarse_map = _random_map(rng)
    always = MCSEConfig(particles=CONFIG.particles, resample_below=1.0)
    taichi_filter = _filter(coarse_map, 3, seed=8, config=always)
    local = (rng.random((3, 3, 3)) < 0.4).astype(np.float32)
    before = taichi_filter.particles()
    u = [rng.random(dtype=np.float32) for rng in _replayed(8, coarse_map, 3)]
    taichi_filter.correct(local)
    after = taichi_filter.particles()
    np.testing.assert_allclose(after["weights"], 1.0 / CONFIG.particles)
    for b in range(3):
        likelihood = bayes.measurement_likelihood(local[b], coarse_map)
        weights = particles.weigh(
            before["weights"][b], before["rows"][b], before["cols"][b], likelihood, W_OBS
        )
        expected = np.bincount(
            particles.low_variance_resample(weights.astype(np.float64), float(u[b])),
            minlength=CONFIG.particles,
        )
        # which particle each resampled one copies, read back by its unique position
        source = {
            (r, c): i
            for i, (r, c) in enumerate(zip(before["rows"][b], before["cols"][b], strict=True))
        }
        got = np.bincount(
            [source[(r, c)] for r, c in zip(after["rows"][b], after["cols"][b], strict=True)],
            minlength=CONFIG.particles,
        )
        # float32 sums in the kernel can move a pointer across a boundary: one copy at most
        assert np.abs(got - expected).max() <= 1
        assert np.abs(got - expected).sum() <= 0.01 * CONFIG.particles
        assert got[weights == 0].sum() == 0  # a particle of no weight is never drawn


def test_belief_is_the_weight_per_cell(taichi_cpu):
    rng = np.random.default_rng(9)
    coarse_map = _random_map(rng)
    taichi_filter = _filter(coarse_map, 2, seed=10, config=MCSEConfig(particles=300))
    taichi_filter.correct((rng.random((2, 3, 3)) < 0.4).astype(np.float32))
    got, state = taichi_filter.belief(), taichi_filter.particles()
    for b in range(2):
        expected = particles.belief(
            state["weights"][b], state["rows"][b], state["cols"][b], coarse_map.shape
        )
        np.testing.assert_allclose(got[b], expected, atol=1e-6)
        assert got[b].sum() == pytest.approx(1.0, abs=1e-5)
        assert got[b][coarse_map == 1].sum() == 0


def test_restarting_draws_particles_where_the_last_observation_fits(taichi_cpu):
    rng = np.random.default_rng(11)
    coarse_map = _random_map(rng)
    taichi_filter = _filter(coarse_map, 2, seed=12)
    exact = np.pad(coarse_map, 1, constant_values=1)[4:7, 5:8].astype(np.float32)
    taichi_filter.correct(np.stack([exact, exact]))
    before = taichi_filter.particles()
    taichi_filter.reset_to_likelihood(np.array([1]))
    after = taichi_filter.particles()
    for key in ("rows", "cols", "scales", "weights"):
        np.testing.assert_array_equal(after[key][0], before[key][0])  # not chosen
    likelihood = bayes.measurement_likelihood(exact, coarse_map) ** W_OBS
    cells = np.floor(after["rows"][1]).astype(int), np.floor(after["cols"][1]).astype(int)
    # the particles go where the likelihood is: their mean likelihood is above the map's
    assert likelihood[cells].mean() > likelihood[coarse_map == 0].mean()
    assert likelihood[cells].min() > 0


# a corridor one cell wide, closed at both ends, with side rooms at irregular places, so that
# how far the robot has come along it tells where it is only at the right scale
CORRIDOR = np.ones((7, 64), np.uint8)
CORRIDOR[3, 1:63] = 0
for start, width in ((9, 2), (16, 1), (27, 3), (35, 1), (44, 2), (54, 1)):
    CORRIDOR[1:3, start : start + width] = 0
    CORRIDOR[4:6, start + 3 : start + 3 + width] = 0


@pytest.mark.parametrize("mpp", [0.3, 0.45])
def test_mcse_recovers_the_scale_of_the_map_while_driving_a_corridor(taichi_cpu, mpp):
    """The robot drives east along the corridor with steps of 0.15 m on a map of ``mpp`` metres
    per cell, observing the true 3 x 3 crop: the particles' scale converges to ``mpp``."""
    from cmn_taichi.agents.localizer import ParticleLocalizer
    from cmn_taichi.grid import GridSpec
    from cmn_taichi.maps.coarse import OccupancyMap

    localizer = ParticleLocalizer(MCSEConfig(particles=4000), step=0.15)
    spec = GridSpec(0.0, 7 * mpp, mpp, *CORRIDOR.shape)
    localizer.reset(OccupancyMap(CORRIDOR, spec), 1)
    localizer.start(np.array([0]), [np.random.default_rng(0)])
    padded = np.pad(CORRIDOR, 1, constant_values=1).astype(np.float32)
    col = 2.5  # the robot's true column
    steps = int(40 * mpp / 0.15)  # 40 cells
    for step in range(steps):
        if step:
            localizer.predict(np.array([0]), np.array([True]))
            col += 0.15 / mpp
        c = int(col)
        localizer.correct(padded[None, 3:6, c : c + 3])
    state = localizer.filter.particles()
    scale = np.exp(np.sum(state["weights"][0] * np.log(state["scales"][0])))
    assert scale == pytest.approx(mpp, rel=0.15)
    row, estimated_col = localizer.estimate(0)
    assert row == 3 and abs(estimated_col - int(col)) <= 1
