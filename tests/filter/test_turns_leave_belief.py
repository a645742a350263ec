"""A turn moves no belief. CMN's belief lies over coarse cells alone, without a heading (the
heading is observed), so eq. 1 applies after a move_forward only: after a turn the belief is
the one before, and only the observation weighs it. Checked where the filter is told which
episodes moved (the localizer) and where that is decided from the last actions (the
navigator), each with episodes that turned beside one that moved."""

import numpy as np
import pytest
from helpers import CORRIDOR, CORRIDOR_MAP, corridor_observations

from cmn_taichi.actions import EAST, MOVE_FORWARD, NORTH, TURN_LEFT
from cmn_taichi.agents.localizer import GridLocalizer
from cmn_taichi.evaluation.methods import make_agent
from cmn_taichi.filter.bayes import corrected_belief, measurement_likelihood


def _by_hand(corridor, south):
    """A belief over CORRIDOR from its four corridor values (west to east) and the south cell's."""
    belief = np.zeros(CORRIDOR.shape)
    belief[1, 1:5], belief[2, 1] = corridor, south
    return belief


@pytest.mark.parametrize("noisy", [True, False], ids=["cmn", "rmn"])
def test_a_turn_leaves_the_belief_where_a_move_beside_it_shifts_it(taichi_cpu, noisy):
    """Three episodes, each from the uniform belief (1/5 on each free cell); episode 0 moves
    east, 1 and 2 turned (to north and to east: which way they face now does not matter).
    Worked by hand: the move keeps 1 - p of each cell's mass and passes p east, the east end
    keeps all of its mass (it faces the wall) and so does the south cell (east of it is
    occupied), with CMN's p the first U[0, 1] draw of episode 0's generator and RMN's p = 1.
    The turned episodes keep 1/5 everywhere."""
    localizer = GridLocalizer(noisy=noisy)
    localizer.reset(CORRIDOR_MAP, 3)
    localizer.start(np.arange(3), [np.random.default_rng(seed) for seed in range(3)])
    localizer.predict(np.array([EAST, NORTH, EAST]), np.array([True, False, False]))
    p = np.random.default_rng(0).uniform(0.0, 1.0) if noisy else 1.0
    fifth = 1 / 5
    moved = _by_hand([fifth * (1 - p), fifth, fifth, fifth * (1 + p)], fifth)
    belief = localizer.belief()
    np.testing.assert_allclose(belief[0], moved, atol=1e-7)
    for turned in (1, 2):
        np.testing.assert_allclose(belief[turned], _by_hand([fifth] * 4, fifth), atol=1e-7)


def test_the_navigator_moves_a_belief_after_a_forward_step_only(taichi_cpu):
    """CMN in Task CG, two episodes: both observe the corridor's west end facing east, then
    episode 0 moves one cell east and episode 1 turns left, and both observe again. The turned
    episode's belief is its earlier belief weighed by the new crop alone (eq. 3 of the NumPy
    reference, w_obs = 2, w_trans = 1, with no eq. 1 between); the moved episode's is not (it
    went through eq. 1, whose p comes from its generator)."""
    agent = make_agent("cmn")
    agent.reset(CORRIDOR_MAP, 2)
    goals = np.array([(1, 4), (1, 4)])  # the corridor's east end
    agent.start(np.arange(2), goals, [np.random.default_rng(b) for b in (0, 1)])
    active = np.array([True, True])
    first, _ = corridor_observations([(1, 1), (1, 1)], [EAST, EAST])
    agent.act(first, active)
    before = agent.state().belief.astype(np.float64)
    agent.last_actions[:] = (MOVE_FORWARD, TURN_LEFT)  # what the robots did, as in the env
    second, crops = corridor_observations([(1, 2), (1, 1)], [EAST, NORTH])
    agent.act(second, active)
    after = agent.state().belief
    weighed_alone = [
        corrected_belief(before[b], measurement_likelihood(crops[b], CORRIDOR), 2.0, 1.0)
        for b in range(2)
    ]
    np.testing.assert_allclose(after[1], weighed_alone[1], atol=1e-6)
    assert np.abs(after[0] - weighed_alone[0]).max() > 1e-3
