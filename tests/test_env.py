"""The navigation environment on hand-made navigable grids."""

import numpy as np
import pytest

from cmn_taichi.env import EnvConfig, Episode, NavigationEnv, Pose
from cmn_taichi.filter.headings import EAST, NORTH, SOUTH, WEST, map_to_egocentric
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap, coarse_grid_map
from cmn_taichi.planning.tree_planner import MOVE_FORWARD, TURN_LEFT, TURN_RIGHT
from cmn_taichi.scene.navigable import NavigableSpace

CELL = 0.05


def _space(navigable: np.ndarray) -> NavigableSpace:
    spec = GridSpec(0.0, navigable.shape[0] * CELL, CELL, *navigable.shape)
    return NavigableSpace(spec, 0.0, navigable, ~navigable, navigable, navigable)


def _env(navigable: np.ndarray, **config) -> NavigationEnv:
    space = _space(navigable)
    metric = OccupancyMap(space.metric_map, space.spec)
    coarse = coarse_grid_map(metric, 0.3, space.navigable_bounds())
    return NavigationEnv(space, coarse, EnvConfig(**config))


def _room(rows=60, cols=80) -> np.ndarray:
    navigable = np.zeros((rows, cols), bool)
    navigable[2:-2, 2:-2] = True
    return navigable


def _start(env, x, y, heading, goal=(100.0, 100.0)):
    return env.reset(options={"episode": Episode(Pose(x, y, heading), goal, 1.0)})


def test_forward_and_turns():
    env = _env(_room())
    _start(env, 1.0, 1.0, EAST)
    _, _, _, _, info = env.step(MOVE_FORWARD)
    assert (info["pose"].x, info["pose"].y) == pytest.approx((1.15, 1.0))
    obs, *_ = env.step(TURN_LEFT)
    assert obs["heading"] == NORTH
    _, _, _, _, info = env.step(MOVE_FORWARD)
    assert (info["pose"].x, info["pose"].y) == pytest.approx((1.15, 1.15))
    env.step(TURN_RIGHT)
    env.step(TURN_RIGHT)
    assert env.pose.heading == SOUTH
    assert env.path_length == pytest.approx(0.3)


def test_blocked_step_stops_at_the_wall_or_stays_without_sliding():
    # navigable x in [0.1, 3.9]; the robot 0.08 m from the east edge faces it
    for sliding, expected_x in ((True, (3.85, 3.9)), (False, (3.82, 3.82))):
        env = _env(_room(), sliding=sliding)
        _start(env, 3.82, 1.5, EAST)
        env.step(MOVE_FORWARD)
        assert expected_x[0] - 1e-9 <= env.pose.x <= expected_x[1]
        assert env.pose.y == pytest.approx(1.5, abs=0.03)
        assert env.space.is_navigable(env.pose.x, env.pose.y)
        assert env.path_length == pytest.approx(0.15)  # a blocked step still counts


def test_sliding_along_an_oblique_wall():
    navigable = _room(80, 80)
    rows, cols = np.indices(navigable.shape)
    navigable &= cols < 40 + (80 - rows) // 2  # a wall at 63 degrees, rising to the north-east
    env = _env(navigable)
    y = 2.0
    row = int((navigable.shape[0] * CELL - y) / CELL)
    x_edge = (np.flatnonzero(navigable[row])[-1] + 1) * CELL
    _start(env, x_edge - 0.05, y, EAST)
    env.step(MOVE_FORWARD)
    assert env.pose.y > y + 0.02, "the robot should slide north along the wall"
    assert env.space.is_navigable(env.pose.x, env.pose.y)


def test_success_within_the_goal_radius_and_truncation_at_the_horizon():
    env = _env(_room(), horizon=3)
    _start(env, 1.0, 1.0, EAST, goal=(1.5, 1.0))
    _, reward, terminated, truncated, _ = env.step(MOVE_FORWARD)  # 0.35 m away now
    assert terminated and reward == 1.0 and not truncated
    _start(env, 1.0, 1.0, EAST, goal=(3.0, 2.5))
    results = [env.step(TURN_LEFT) for _ in range(3)]
    assert [r[3] for r in results] == [False, False, True]
    assert not any(r[2] for r in results)


def test_grid_observation_is_the_egocentric_coarse_crop():
    env = _env(_room())
    obs, info = _start(env, 1.0, 1.0, WEST)
    row, col = env.coarse_map.spec.world_to_cell(1.0, 1.0)
    padded = np.pad(env.coarse_map.grid, 1, constant_values=1)
    crop = padded[row : row + 3, col : col + 3]
    np.testing.assert_array_equal(obs["grid"], map_to_egocentric(crop, WEST))
    # at the map's corner the crop reaches off the map, which counts as occupied
    corner = _env(_room())
    x0, x1, y0, y1 = corner.space.navigable_bounds()
    obs, _ = _start(corner, x0 + 0.01, y1 - 0.01, NORTH)
    assert obs["grid"][0].all() and obs["grid"][:, 0].all()


def test_sampled_episodes_follow_the_authors_rules_and_repeat_with_the_seed():
    navigable = _room(80, 120)
    navigable[:50, 60] = False  # a partition with a gap in the south
    env = _env(navigable)
    first = [env.reset(seed=s)[1]["pose"] for s in range(5)]
    again = [env.reset(seed=s)[1]["pose"] for s in range(5)]
    assert first == again
    rng = np.random.default_rng(0)
    spec = env.coarse_map.spec
    for _ in range(20):
        episode = env.sample_episode(rng)
        start_cell = spec.world_to_cell(episode.start.x, episode.start.y)
        goal_cell = spec.world_to_cell(*episode.goal)
        assert start_cell != goal_cell
        assert env.coarse_map.grid[start_cell] == 0 and env.coarse_map.grid[goal_cell] == 0
        assert env.space.is_navigable(episode.start.x, episode.start.y)
        assert env.space.is_navigable(*episode.goal)
        assert episode.shortest_path_length > env.config.goal_radius
        direct = np.hypot(episode.start.x - episode.goal[0], episode.start.y - episode.goal[1])
        assert episode.shortest_path_length >= direct - 2 * CELL
