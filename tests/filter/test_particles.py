"""MCSE's particle filter: the batched Taichi kernels against the NumPy reference
(:mod:`cmn_taichi.filter.particles`), and worked corridors whose true scale is known."""

import subprocess
import sys
from pathlib import Path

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


def _keys(seed, batch):
    """Each episode's key: the one draw the filter takes from its generator."""
    return [rng.integers(2**64, dtype=np.uint64) for rng in _streams(seed, batch)]


def _filter(coarse_map, batch, seed, config=CONFIG):
    from cmn_taichi.filter.particle_kernels import BatchParticleFilter

    taichi_filter = BatchParticleFilter(coarse_map, batch, config)
    taichi_filter.reset(np.arange(batch), _streams(seed, batch))
    return taichi_filter


def _placed(key, event, mass, coarse_map, count=CONFIG.particles):
    """The reference's placement, event ``event`` of the episode of ``key``, in proportion to
    ``mass`` over the flat cells."""
    pick, uniforms = particles.placement_draws(key, event, count)
    cells = particles.draw_cells(np.cumsum(mass, dtype=np.float64), pick)
    return particles.place(cells, uniforms, coarse_map.shape[1], CONFIG.scale_range)


def test_placing_matches_numpy_and_fills_only_free_cells(taichi_cpu):
    coarse_map = _random_map(np.random.default_rng(0))
    taichi_filter = _filter(coarse_map, 3, seed=1)
    got = taichi_filter.particles()
    free = (coarse_map.ravel() == 0).astype(np.float64)
    for b, key in enumerate(_keys(1, 3)):  # event 0: the placement
        rows, cols, scales = _placed(key, 0, free, coarse_map)
        np.testing.assert_allclose(got["rows"][b], rows, atol=1e-5)
        np.testing.assert_allclose(got["cols"][b], cols, atol=1e-5)
        np.testing.assert_allclose(got["scales"][b], scales, rtol=1e-5)
    assert not np.array_equal(got["rows"][0], got["rows"][1])  # each episode its own draws
    assert particles.is_free(coarse_map, got["rows"], got["cols"]).all()
    low, high = CONFIG.scale_range
    assert got["scales"].min() >= low - 1e-6 and got["scales"].max() <= high + 1e-6
    np.testing.assert_allclose(got["weights"], 1.0 / CONFIG.particles)
    # log-uniform: half the particles below the geometric mean of the range
    assert np.mean(got["scales"] < np.sqrt(low * high)) == pytest.approx(0.5, abs=0.05)
    # uniform over the free cells: each gets about N / free cells of the 3 x N particles
    cells = np.floor(got["rows"]).astype(int) * coarse_map.shape[1] + np.floor(got["cols"])
    counts = np.bincount(cells.astype(int).ravel(), minlength=coarse_map.size)[free > 0]
    expected = 3 * CONFIG.particles / free.sum()
    assert counts.min() > 0 and np.abs(counts - expected).max() < 5 * np.sqrt(expected)


def test_drawing_cells_by_their_cumulative_mass():
    # masses 0, 1, 0, 2: pointers u x 3 = 0, 0.9, 1.02, 2.7 fall under cells 1, 1, 3, 3
    cumulative = np.cumsum([0.0, 1.0, 0.0, 2.0])
    cells = particles.draw_cells(cumulative, np.array([0.0, 0.3, 0.34, 0.9], np.float32))
    np.testing.assert_array_equal(cells, [1, 1, 3, 3])


def test_motion_matches_numpy_per_episode_heading_and_leaves_still_episodes(taichi_cpu):
    rng = np.random.default_rng(3)
    coarse_map = _random_map(rng)
    taichi_filter = _filter(coarse_map, 4, seed=4)
    headings, moved = np.array([0, 1, 2, 3]), np.array([True, True, True, False])
    before = taichi_filter.particles()
    taichi_filter.predict(headings, moved, step=0.15)
    after = taichi_filter.particles()
    c = CONFIG
    blocked = 0
    for b, key in enumerate(_keys(4, 3)):  # event 1: the move
        noise = particles.motion_noise(key, 1, CONFIG.particles)
        rows, cols, scales = particles.move(
            before["rows"][b], before["cols"][b], before["scales"][b], coarse_map, headings[b],
            0.15, noise, c.scale_walk, c.along_noise, c.lateral_noise, c.scale_range,
        )  # fmt: skip
        np.testing.assert_allclose(after["rows"][b], rows, atol=1e-4)
        np.testing.assert_allclose(after["cols"][b], cols, atol=1e-4)
        np.testing.assert_allclose(after["scales"][b], scales, rtol=1e-5)
        blocked += np.sum((rows == before["rows"][b]) & (cols == before["cols"][b]))
    assert 0 < blocked < 3 * CONFIG.particles  # some particles faced a wall and stayed
    for key in ("rows", "cols", "scales"):  # the episode that turned keeps its particles
        np.testing.assert_array_equal(after[key][3], before[key][3])
    assert particles.is_free(coarse_map, after["rows"], after["cols"]).all()


def test_motion_noise_is_standard_normal_and_new_at_every_move():
    first, second = (particles.motion_noise(7, event, 20_000) for event in (1, 2))
    for noise in (first, second):
        np.testing.assert_allclose(noise.mean(0), 0.0, atol=0.03)
        np.testing.assert_allclose(noise.std(0), 1.0, atol=0.03)
        correlations = np.corrcoef(noise.T)[np.triu_indices(3, 1)]
        np.testing.assert_allclose(correlations, 0.0, atol=0.03)
    assert abs(np.corrcoef(first[:, 0], second[:, 0])[0, 1]) < 0.03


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
            np.testing.assert_allclose(after["weights"][b], weights[b], rtol=1e-5, atol=1e-12)
            assert taichi_filter.effective_sample_size()[b] == pytest.approx(
                particles.effective_sample_size(weights[b]), rel=1e-5
            )
            for key in ("rows", "cols", "scales"):  # not resampled: the particles stay
                np.testing.assert_array_equal(after[key][b], before[key][b])
    assert (taichi_filter.effective_sample_size() < CONFIG.particles).all()
    assert not taichi_filter.resampled().any()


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


def test_resampling_matches_numpy(taichi_cpu):
    rng = np.random.default_rng(7)
    coarse_map = _random_map(rng)
    always = MCSEConfig(particles=CONFIG.particles, resample_below=1.0)
    taichi_filter = _filter(coarse_map, 3, seed=8, config=always)
    local = (rng.random((3, 3, 3)) < 0.4).astype(np.float32)
    before = taichi_filter.particles()
    taichi_filter.correct(local)
    after, belief = taichi_filter.particles(), taichi_filter.belief()
    assert taichi_filter.resampled().all()
    np.testing.assert_allclose(after["weights"], 1.0 / CONFIG.particles)
    for b, key in enumerate(_keys(8, 3)):  # event 1: the resampling
        likelihood = bayes.measurement_likelihood(local[b], coarse_map)
        weights = particles.weigh(
            before["weights"][b], before["rows"][b], before["cols"][b], likelihood, W_OBS
        )
        chosen = particles.low_variance_resample(weights, particles.resampling_pointer(key, 1))
        for name in ("rows", "cols", "scales"):
            np.testing.assert_array_equal(after[name][b], before[name][b][chosen])
        assert np.all(weights[chosen] > 0)  # a particle of no weight is never drawn
        assert 1 < np.unique(chosen).size < CONFIG.particles
        # the belief made on the way: that of the resampled particles
        drawn = (after[name][b] for name in ("weights", "rows", "cols"))
        expected = particles.belief(*drawn, coarse_map.shape)
        np.testing.assert_allclose(belief[b], expected, rtol=1e-6, atol=1e-9)
    # the resampling was an event: the next move draws the next one's noise
    taichi_filter.predict(np.zeros(3, np.int64), np.ones(3, bool), 0.15)
    moved = taichi_filter.particles()
    for b, key in enumerate(_keys(8, 3)):
        noise = particles.motion_noise(key, 2, CONFIG.particles)
        c = CONFIG
        _, _, scales = particles.move(
            after["rows"][b], after["cols"][b], after["scales"][b], coarse_map, 0, 0.15, noise,
            c.scale_walk, c.along_noise, c.lateral_noise, c.scale_range,
        )  # fmt: skip
        np.testing.assert_allclose(moved["scales"][b], scales, rtol=1e-5)


def test_resampling_only_where_the_effective_sample_size_fell(taichi_cpu):
    rng = np.random.default_rng(13)
    coarse_map = _random_map(rng)
    config = MCSEConfig(particles=CONFIG.particles, resample_below=0.9)
    taichi_filter = _filter(coarse_map, 2, seed=14, config=config)
    # episode 0 sees nothing that tells cells apart (every free cell scores alike), episode
    # 1 a crop of the map
    exact = np.pad(coarse_map, 1, constant_values=1)[4:7, 5:8].astype(np.float32)
    before = taichi_filter.particles()
    taichi_filter.correct(np.stack([np.full((3, 3), 0.5, np.float32), exact]))
    ess = taichi_filter.effective_sample_size()
    assert ess[0] == pytest.approx(CONFIG.particles) and ess[1] < 0.9 * CONFIG.particles
    np.testing.assert_array_equal(taichi_filter.resampled(), [False, True])
    after = taichi_filter.particles()
    np.testing.assert_array_equal(after["rows"][0], before["rows"][0])
    assert not np.array_equal(after["rows"][1], before["rows"][1])


def test_belief_is_the_weight_per_cell(taichi_cpu):
    rng = np.random.default_rng(9)
    coarse_map = _random_map(rng)
    no_resampling = MCSEConfig(particles=300, resample_below=0.0)
    taichi_filter = _filter(coarse_map, 2, seed=10, config=no_resampling)
    local = (rng.random((2, 3, 3)) < 0.4).astype(np.float32)
    for step in range(3):  # after a correction, a move (and a correction of unequal weights)
        if step == 1:
            taichi_filter.predict(np.array([0, 2]), np.array([True, True]), 0.15)
        else:
            taichi_filter.correct(local)
        got, state = taichi_filter.belief(), taichi_filter.particles()
        for b in range(2):
            expected = particles.belief(
                state["weights"][b], state["rows"][b], state["cols"][b], coarse_map.shape
            )
            # fixed point of 2^-40 per particle, then float32
            np.testing.assert_allclose(got[b], expected, rtol=1e-6, atol=1e-9)
            assert got[b].sum() == pytest.approx(1.0, abs=1e-5)
            assert got[b][coarse_map == 1].sum() == 0
        assert len(np.unique(state["weights"])) > 2  # the weights differ: a real test


def test_restarting_matches_numpy_where_the_last_observation_fits(taichi_cpu):
    rng = np.random.default_rng(11)
    coarse_map = _random_map(rng)
    no_resampling = MCSEConfig(particles=CONFIG.particles, resample_below=0.0)
    taichi_filter = _filter(coarse_map, 2, seed=12, config=no_resampling)
    exact = np.pad(coarse_map, 1, constant_values=1)[4:7, 5:8].astype(np.float32)
    taichi_filter.correct(np.stack([exact, exact]))
    before = taichi_filter.particles()
    taichi_filter.reset_to_likelihood(np.array([1]))
    after = taichi_filter.particles()
    for key in ("rows", "cols", "scales", "weights"):
        np.testing.assert_array_equal(after[key][0], before[key][0])  # not chosen
    likelihood = bayes.measurement_likelihood(exact, coarse_map)
    mass = particles.tempered(likelihood, W_OBS).ravel()
    # event 1: the restart (the correction drew nothing)
    rows, cols, scales = _placed(_keys(12, 2)[1], 1, mass, coarse_map)
    np.testing.assert_allclose(after["rows"][1], rows, atol=1e-5)
    np.testing.assert_allclose(after["cols"][1], cols, atol=1e-5)
    np.testing.assert_allclose(after["scales"][1], scales, rtol=1e-5)
    np.testing.assert_allclose(after["weights"][1], 1.0 / CONFIG.particles)
    tempered = likelihood**W_OBS
    cells = np.floor(after["rows"][1]).astype(int), np.floor(after["cols"][1]).astype(int)
    # the particles go where the likelihood is: their mean likelihood is above the map's
    assert tempered[cells].mean() > tempered[coarse_map == 0].mean()
    assert tempered[cells].min() > 0


def _drive(taichi_filter, slot, local, steps=6):
    """``steps`` moves and corrections of the episode in ``slot`` (the others move along other
    headings, or turn), then a restart of it and a move: its particles, and how many times it
    was resampled."""
    batch, resampled = taichi_filter.batch, 0
    for step in range(steps):
        headings = (np.arange(batch) + step) % 4
        headings[slot] = step % 2  # east, north, east, ...
        moved = np.arange(batch) % 3 != step % 3
        moved[slot] = True
        taichi_filter.predict(headings, moved, 0.15)
        taichi_filter.correct(local)
        resampled += taichi_filter.resampled()[slot]
    taichi_filter.reset_to_likelihood(np.array([slot]))
    taichi_filter.predict(headings, moved, 0.15)
    return {key: value[slot] for key, value in taichi_filter.particles().items()}, resampled


def test_an_episode_is_the_same_alone_and_in_any_slot_of_a_batch(taichi_cpu):
    from cmn_taichi.filter.particle_kernels import BatchParticleFilter

    rng = np.random.default_rng(15)
    coarse_map = _random_map(rng)
    local = (rng.random((8, 3, 3)) < 0.4).astype(np.float32)
    alone = BatchParticleFilter(coarse_map, 1, CONFIG)
    alone.reset(np.array([0]), [np.random.default_rng(99)])
    expected, resampled = _drive(alone, 0, local[5:6])
    assert 0 < resampled < 6

    batch = BatchParticleFilter(coarse_map, 8, CONFIG)
    batch.reset(np.arange(8), _streams(16, 8))
    _drive(batch, 5, local, steps=2)  # the others go ahead; slot 5 runs another episode first
    batch.reset(np.array([5]), [np.random.default_rng(99)])
    got, _ = _drive(batch, 5, local)
    for key in expected:
        np.testing.assert_array_equal(got[key], expected[key])


def _run(seed):
    """The particles of 20 episodes of 2,048 after a few steps with resampling, from one seed:
    20 x 32 chunks of particles, more than the 512 parallel iterations below which Taichi's
    CPU backend runs a loop on one thread."""
    rng = np.random.default_rng(17)
    coarse_map = _random_map(rng)
    taichi_filter = _filter(coarse_map, 20, seed, MCSEConfig(particles=2048))
    local = (rng.random((20, 3, 3)) < 0.4).astype(np.float32)
    resampled = 0
    for step in range(5):
        taichi_filter.predict(np.arange(20) % 4, np.arange(20) % 5 != step, 0.15)
        taichi_filter.correct(local)
        resampled += taichi_filter.resampled().sum()
    assert 0 < resampled < 100
    return {**taichi_filter.particles(), "belief": taichi_filter.belief()}


def test_the_same_seed_gives_the_same_particles(taichi_cpu):
    first, again, other = _run(18), _run(18), _run(19)
    for key in first:
        np.testing.assert_array_equal(first[key], again[key])
    assert not np.array_equal(first["rows"], other["rows"])


def test_the_same_particles_on_one_thread_as_on_several(taichi_cpu, tmp_path):
    import os

    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: Taichi runs on one thread here anyway")
    out = tmp_path / "one_thread.npz"
    script = (
        "import sys; import numpy as np\n"
        "from cmn_taichi.runtime import init_taichi\n"
        "init_taichi('cpu', num_threads=1)\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from test_particles import _run\n"
        f"np.savez({str(out)!r}, **_run(18))\n"
    )
    subprocess.run([sys.executable, "-c", script], check=True, capture_output=True, timeout=300)
    one_thread, several = np.load(out), _run(18)  # this session: one thread per core
    for key in several:
        np.testing.assert_array_equal(one_thread[key], several[key])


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
