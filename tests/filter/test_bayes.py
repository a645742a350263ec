"""The filter's NumPy reference against hand-worked examples, and the Taichi kernels against
the reference."""

import numpy as np
import pytest

from cmn_taichi.filter import bayes
from cmn_taichi.filter.headings import (
    EAST,
    NORTH,
    SOUTH,
    WEST,
    egocentric_to_map,
    map_to_egocentric,
)

CORRIDOR = np.array(
    [
        [1, 1, 1, 1, 1],
        [1, 0, 0, 0, 1],
        [1, 1, 1, 1, 1],
    ],
    dtype=np.uint8,
)


def test_uniform_belief_covers_free_cells_only():
    belief = bayes.uniform_belief(CORRIDOR)
    np.testing.assert_allclose(belief[1, 1:4], 1 / 3)
    assert belief.sum() == pytest.approx(1.0) and belief[CORRIDOR == 1].sum() == 0


def test_noisy_transition_worked_example():
    belief = np.zeros(CORRIDOR.shape)
    belief[1, 1], belief[1, 3] = 0.75, 0.25
    out = bayes.predictive_belief(belief, CORRIDOR, EAST, p=0.4)
    # (1,1): 0.6 * 0.75 stays, 0.4 * 0.75 moves to (1,2); (1,3) faces the wall: all stays
    np.testing.assert_allclose(out[1, 1:4], [0.45, 0.30, 0.25])
    assert out.sum() == pytest.approx(1.0)
    west = bayes.predictive_belief(belief, CORRIDOR, WEST, p=1.0)
    np.testing.assert_allclose(west[1, 1:4], [0.75, 0.25, 0.0])
    assert np.allclose(bayes.predictive_belief(belief, CORRIDOR, NORTH, p=0.7), belief)


def test_measurement_likelihood_worked_example():
    # at (1,2) the 3x3 crop is the whole map: an exact observation scores 1
    local = CORRIDOR[0:3, 1:4].astype(float)
    lik = bayes.measurement_likelihood(local, CORRIDOR)
    assert lik[1, 2] == pytest.approx(1.0)
    # at (1,1) the crop is [[1,1,1],[1,0,0],[1,1,1]]: differs from `local` in one cell
    assert lik[1, 1] == pytest.approx(1 - 1 / 9)
    assert lik[0, 0] == 0.0  # occupied cells are not states
    # outside the map counts as occupied: a 5x5 crop at (1,2) reaches past the map's edges
    big = np.ones((5, 5))
    big[2, 1:4] = 0
    lik5 = bayes.measurement_likelihood(big, CORRIDOR)
    assert lik5[1, 2] == pytest.approx(1.0)


def test_correction_weights_and_normalises():
    predictive = np.zeros(CORRIDOR.shape)
    predictive[1, 1:4] = [0.5, 0.3, 0.2]
    likelihood = np.zeros(CORRIDOR.shape)
    likelihood[1, 1:4] = [0.5, 1.0, 0.5]
    out = bayes.corrected_belief(predictive, likelihood, w_obs=2.0, w_trans=1.0)
    expected = np.array([0.5 * 0.25, 0.3 * 1.0, 0.2 * 0.25])
    np.testing.assert_allclose(out[1, 1:4], expected / expected.sum())


def test_rotations_between_egocentric_and_map_frames():
    ego = np.zeros((3, 3))
    ego[0, 1] = 1  # something straight ahead
    assert egocentric_to_map(ego, NORTH)[0, 1] == 1
    assert egocentric_to_map(ego, EAST)[1, 2] == 1
    assert egocentric_to_map(ego, WEST)[1, 0] == 1
    assert egocentric_to_map(ego, SOUTH)[2, 1] == 1
    for heading in range(4):
        np.testing.assert_array_equal(
            map_to_egocentric(egocentric_to_map(ego, heading), heading), ego
        )


def _random_map(rng, shape):
    grid = (rng.random(shape) < 0.3).astype(np.uint8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 1
    return grid


@pytest.mark.parametrize("n", [3, 5])
def test_taichi_kernels_match_the_numpy_reference(taichi_cpu, n):
    from cmn_taichi.filter.kernels import BatchBayesFilter

    rng = np.random.default_rng(7)
    coarse_map = _random_map(rng, (23, 31))
    batch = 6
    taichi_filter = BatchBayesFilter(coarse_map, batch)
    reference = [bayes.uniform_belief(coarse_map) for _ in range(batch)]
    np.testing.assert_allclose(taichi_filter.belief(), np.stack(reference), atol=1e-7)
    for _ in range(8):
        headings = rng.integers(0, 4, size=batch)
        p = rng.uniform(0, 1, size=batch) * (rng.random(batch) < 0.7)  # some turns (p = 0)
        local = (rng.random((batch, n, n)) < 0.4).astype(np.float32)
        taichi_filter.predict(headings, p)
        taichi_filter.correct(local)
        for b in range(batch):
            predicted = bayes.predictive_belief(reference[b], coarse_map, headings[b], p[b])
            lik = bayes.measurement_likelihood(local[b], coarse_map)
            np.testing.assert_allclose(taichi_filter.likelihood()[b], lik, atol=1e-6)
            reference[b] = bayes.corrected_belief(predicted, lik)
        np.testing.assert_allclose(taichi_filter.belief(), np.stack(reference), atol=2e-6)
    assert np.allclose(taichi_filter.belief().sum(axis=(1, 2)), 1.0, atol=1e-5)
