"""The bump sensor and ``cmn-bump``: the simulator says when a forward step was blocked, and a
blocked step moves no belief but weighs it towards cells whose next cell ahead is occupied;
CMN itself ignores the sensor. Checked on a five-cell map worked by hand."""

import numpy as np
import pytest
from helpers import CORRIDOR, CORRIDOR_MAP, corridor_observations

from cmn_taichi.actions import EAST, MOVE_FORWARD
from cmn_taichi.config import BumpConfig
from cmn_taichi.evaluation.methods import make_agent
from cmn_taichi.filter.bayes import corrected_belief, measurement_likelihood


def _observations(cells, headings, bumps):
    observations, crops = corridor_observations(cells, headings)
    return {**observations, "bump": np.array(bumps)}, crops


def test_a_blocked_step_moves_no_belief_and_weighs_it_by_the_bump(taichi_cpu):
    """Two cmn-bump episodes observe the corridor's west end facing east, then both take a
    move_forward: episode 0's was blocked, episode 1's was not. Worked by hand for episode 0:
    no eq. 1; the cells whose east neighbour is free (the corridor's first three) weighed by
    the ratio at MPP 0.3, the east end and the south cell (occupied east of them) by 1, then
    the new crop as eq. 3 weighs it. Episode 1 moved through eq. 1 instead."""
    agent = make_agent("cmn-bump")
    agent.reset(CORRIDOR_MAP, 2)
    goals = np.array([(1, 3), (1, 3)])  # not where the estimate goes: no restart
    agent.start(np.arange(2), goals, [np.random.default_rng(b) for b in (0, 1)])
    active = np.array([True, True])
    first, _ = _observations([(1, 1), (1, 1)], [EAST, EAST], [0, 0])
    agent.act(first, active)
    before = agent.state().belief.astype(np.float64)
    agent.last_actions[:] = MOVE_FORWARD
    second, crops = _observations([(1, 1), (1, 2)], [EAST, EAST], [1, 0])
    agent.act(second, active)
    after = agent.state().belief
    ratio = BumpConfig().free_ahead_at(0.3)
    weights = np.ones(CORRIDOR.shape)
    weights[1, 1:4] = ratio  # east of them is free
    bumped = before[0] * weights / (before[0] * weights).sum()
    expected = corrected_belief(bumped, measurement_likelihood(crops[0], CORRIDOR), 2.0, 1.0)
    np.testing.assert_allclose(after[0], expected, atol=1e-6)
    unmoved = corrected_belief(before[1], measurement_likelihood(crops[1], CORRIDOR), 2.0, 1.0)
    assert np.abs(after[1] - unmoved).max() > 1e-3  # it went through eq. 1


def test_cmn_ignores_the_bump_sensor(taichi_cpu):
    """CMN's beliefs are the same whether its observations say bump or not."""
    beliefs = []
    for bump in (0, 1):
        agent = make_agent("cmn")
        agent.reset(CORRIDOR_MAP, 1)
        agent.start(np.arange(1), np.array([(1, 4)]), [np.random.default_rng(3)])
        agent.act(_observations([(1, 1)], [EAST], [0])[0], np.array([True]))
        agent.last_actions[:] = MOVE_FORWARD
        agent.act(_observations([(1, 2)], [EAST], [bump])[0], np.array([True]))
        beliefs.append(agent.state().belief)
    np.testing.assert_array_equal(*beliefs)


def test_the_ratio_is_interpolated_between_its_mpps_and_held_beyond():
    config = BumpConfig(free_ahead=((0.3, 0.01), (0.5, 0.05)))
    assert config.free_ahead_at(0.4) == pytest.approx(0.03)
    assert config.free_ahead_at(0.1) == 0.01 and config.free_ahead_at(0.9) == 0.05
