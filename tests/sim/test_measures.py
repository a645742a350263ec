"""The measures on a worked batch (paper V-B)."""

import numpy as np
import pytest
from grid_worlds import episode, room, simulator

from cmn_taichi.actions import EAST
from cmn_taichi.sim.episodes import Episode, Pose
from cmn_taichi.sim.measures import measure_all


def test_measures_of_a_worked_batch():
    sim = simulator(room(), batch=3)
    start = Pose(1.0, 1.0, EAST)
    sim.start(np.arange(3), [Episode(start, (2.0, 1.0), 3.0, 3.0)] * 3)
    sim.xy[:] = [(1.7, 1.0), (2.0, 1.3), (3.0, 1.0)]
    sim.forward_actions[:] = [40, 10, 20]  # p = 6, 1.5 and 3 m
    sim.success[:] = [True, True, False]
    measures = measure_all(sim)
    np.testing.assert_allclose(measures["distance_to_goal"], [0.3, 0.3, 1.0])
    np.testing.assert_allclose(measures["path_length"], [6.0, 1.5, 3.0])
    np.testing.assert_array_equal(measures["success"], [1.0, 1.0, 0.0])
    # S l / max(l, p): half for a path twice as long; capped at 1 when shorter (sliding)
    np.testing.assert_allclose(measures["spl"], [0.5, 1.0, 0.0])


def test_success_is_decided_after_each_step():
    sim = simulator(room())
    sim.start(np.array([0]), [episode(1.0, 1.0, EAST, goal=(1.54, 1.0))])
    sim.step(np.array([0]), np.array([1]))  # a turn: 0.54 m away
    assert measure_all(sim)["success"][0] == 0.0
    sim.step(np.array([0]), np.array([2]))
    terminated, _ = sim.step(np.array([0]), np.array([0]))  # 0.39 m away: within the radius
    assert terminated[0] and measure_all(sim)["success"][0] == 1.0
    assert measure_all(sim)["distance_to_goal"][0] == pytest.approx(0.39)
