"""The filter's NumPy reference against hand-worked examples (the Taichi kernels against the
reference: ``test_kernels.py``)."""

import numpy as np
import pytest

from cmn_taichi.actions import EAST, NORTH, SOUTH, WEST, egocentric_to_map, map_to_egocentric
from cmn_taichi.filter import bayes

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


def test_north_and_south_moves_worked_by_hand():
    # a 3 x 3 room inside its walls; all mass in the middle column
    room = np.ones((5, 5), np.uint8)
    room[1:4, 1:4] = 0
    belief = np.zeros(room.shape)
    belief[1, 2], belief[2, 2], belief[3, 2] = 0.2, 0.3, 0.5
    north = bayes.predictive_belief(belief, room, NORTH, p=0.5)
    # row 1 faces the north wall and keeps its mass; half of rows 2 and 3 move one row up
    np.testing.assert_allclose(north[1:4, 2], [0.2 + 0.15, 0.15 + 0.25, 0.25])
    south = bayes.predictive_belief(belief, room, SOUTH, p=0.5)
    np.testing.assert_allclose(south[1:4, 2], [0.1, 0.1 + 0.15, 0.5 + 0.15])
    assert north.sum() == pytest.approx(1.0) and south.sum() == pytest.approx(1.0)


def test_exact_match_scores_worked_by_hand():
    # the authors' grid score: 1.01 where the crop equals the observation, 0.01 elsewhere
    local = CORRIDOR[0:3, 1:4].astype(float)  # the crop at (1, 2)
    lik = bayes.measurement_likelihood(local, CORRIDOR, exact=True)
    np.testing.assert_allclose(lik[1, 1:4], [0.01, 1.01, 0.01])
    assert lik[CORRIDOR == 1].sum() == 0.0
    # with w_obs = 1 and a uniform prior the belief is 1.01 : 0.01 : 0.01
    belief = bayes.corrected_belief(bayes.uniform_belief(CORRIDOR), lik, w_obs=1.0, w_trans=1.0)
    np.testing.assert_allclose(belief[1, 1:4], np.array([0.01, 1.01, 0.01]) / 1.03)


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
