"""Moving on hand-made navigable grids: steps, turns, collisions and sliding, success and the
horizon."""

import numpy as np
import pytest
from grid_worlds import CELL, episode, room, simulator

from cmn_taichi.actions import EAST, MOVE_FORWARD, NORTH, SOUTH, TURN_LEFT, TURN_RIGHT

ONE = np.array([0])


def _step(sim, action):
    return sim.step(ONE, np.array([action]))


def test_forward_and_turns():
    sim = simulator(room())
    sim.start(ONE, [episode(1.0, 1.0, EAST)])
    _step(sim, MOVE_FORWARD)
    assert sim.xy[0] == pytest.approx((1.15, 1.0))
    _step(sim, TURN_LEFT)
    assert sim.headings[0] == NORTH
    _step(sim, MOVE_FORWARD)
    assert sim.xy[0] == pytest.approx((1.15, 1.15))
    _step(sim, TURN_RIGHT)
    _step(sim, TURN_RIGHT)
    assert sim.headings[0] == SOUTH
    assert sim.forward_actions[0] == 2 and sim.steps[0] == 5


def test_blocked_step_stops_at_the_wall_or_stays_without_sliding():
    # navigable x in [0.1, 3.9]; the robot 0.08 m from the east edge faces it
    for sliding, expected_x in ((True, (3.85, 3.9)), (False, (3.82, 3.82))):
        sim = simulator(room(), sliding=sliding)
        sim.start(ONE, [episode(3.82, 1.5, EAST)])
        _step(sim, MOVE_FORWARD)
        x, y = sim.xy[0]
        assert expected_x[0] - 1e-9 <= x <= expected_x[1]
        assert y == pytest.approx(1.5, abs=0.03)
        assert sim.world.space.is_navigable(x, y)
        assert sim.forward_actions[0] == 1  # a blocked step still counts


def test_sliding_along_an_oblique_wall():
    navigable = room(80, 80)
    rows, cols = np.indices(navigable.shape)
    navigable &= cols < 40 + (80 - rows) // 2  # a wall at 63 degrees, rising to the north-east
    sim = simulator(navigable)
    y = 2.0
    row = int((navigable.shape[0] * CELL - y) / CELL)
    x_edge = (np.flatnonzero(navigable[row])[-1] + 1) * CELL
    sim.start(ONE, [episode(x_edge - 0.05, y, EAST)])
    _step(sim, MOVE_FORWARD)
    assert sim.xy[0, 1] > y + 0.02, "the robot should slide north along the wall"
    assert sim.world.space.is_navigable(*sim.xy[0])


def test_a_batch_moves_as_its_robots_would_one_by_one():
    navigable = room(80, 80)
    navigable[30:50, 40] = False  # a thin partition to slide along
    rng = np.random.default_rng(3)
    cells = np.argwhere(navigable)[rng.choice(int(navigable.sum()), 40)]
    xy = np.column_stack([(cells[:, 1] + 0.5) * CELL, (80 - cells[:, 0] - 0.5) * CELL])
    headings, actions = rng.integers(4, size=40), rng.integers(3, size=40)
    batch = simulator(navigable, batch=40).motion
    together = batch.apply(xy, headings, actions)
    alone = [batch.apply(xy[i : i + 1], headings[i : i + 1], actions[i : i + 1]) for i in range(40)]
    np.testing.assert_array_equal(together[0], np.concatenate([a[0] for a in alone]))
    np.testing.assert_array_equal(together[1], np.concatenate([a[1] for a in alone]))
    assert (together[0] != xy).any(axis=1).sum() > 5  # most forward steps went somewhere


def test_success_within_the_goal_radius_and_truncation_at_the_horizon():
    sim = simulator(room(), horizon=3)
    sim.start(ONE, [episode(1.0, 1.0, EAST, goal=(1.5, 1.0))])
    terminated, truncated = _step(sim, MOVE_FORWARD)  # 0.35 m away now
    assert terminated[0] and not truncated[0] and sim.done[0]
    sim.start(ONE, [episode(1.0, 1.0, EAST, goal=(3.0, 2.5))])
    results = [_step(sim, TURN_LEFT) for _ in range(3)]
    assert [bool(r[1][0]) for r in results] == [False, False, True]
    assert not any(r[0][0] for r in results)


def test_a_start_off_navigable_space_is_refused():
    sim = simulator(room())
    with pytest.raises(ValueError, match="not navigable"):
        sim.start(ONE, [episode(0.01, 0.01, EAST)])


def test_segment_checks_agree_with_sampling_every_segment():
    # the shortcut for starts clear of every obstacle must not change a single answer
    navigable = room(80, 80)
    navigable[20:60, 40] = False
    navigable[55:58, 10:30] = False
    sim = simulator(navigable)
    rng = np.random.default_rng(4)
    starts = rng.uniform(0.0, 4.0, size=(3000, 2))
    angles = rng.uniform(0, 2 * np.pi, size=3000)
    ends = starts + 0.15 * rng.uniform(0.2, 1.0, (3000, 1)) * np.column_stack(
        [np.cos(angles), np.sin(angles)]
    )
    t = np.linspace(0.0, 1.0, 14)[None, :, None]  # a quarter cell apart over one step
    points = starts[:, None, :] + t * (ends - starts)[:, None, :]
    brute = sim.world.space.is_navigable(points[..., 0], points[..., 1]).all(axis=1)
    np.testing.assert_array_equal(sim.motion.segment_free(starts, ends), brute)
    assert 0 < brute.sum() < len(brute)


def test_the_bump_sensor_reports_a_blocked_forward_step_only():
    """Facing the east edge of navigable space 0.05 m from it, a forward step moves at most
    0.05 m (sliding finds no way along a wall met head on): blocked, under half of 0.15 m. A
    turn is no bump, nor a step along the room; a new episode starts without one."""
    sim = simulator(room())
    sim.start(ONE, [episode(3.85, 1.5, EAST)])
    assert sim.observe(ONE)["bump"].tolist() == [0]
    _step(sim, MOVE_FORWARD)
    assert sim.observe(ONE)["bump"].tolist() == [1]
    _step(sim, TURN_LEFT)
    assert sim.observe(ONE)["bump"].tolist() == [0]
    _step(sim, MOVE_FORWARD)  # north, along the wall: a whole step
    assert sim.observe(ONE)["bump"].tolist() == [0] and sim.xy[0, 1] == pytest.approx(1.65)
    sim.start(ONE, [episode(3.85, 1.5, EAST)])
    _step(sim, MOVE_FORWARD)
    sim.start(ONE, [episode(1.0, 1.0, EAST)])
    assert sim.observe(ONE)["bump"].tolist() == [0]
