"""Episode sampling follows the authors' rules and repeats with the seed; one loader finds every
kind of house; a world keeps what it computed."""

import numpy as np
import pytest
from grid_worlds import CELL, coarse, grid_world, room
from scipy import ndimage

from cmn_taichi.config import EnvConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.maps.coarse import NearestFreeCell
from cmn_taichi.scene.catalog import resolve_house
from cmn_taichi.sim.episodes import EpisodeSampler, greedy_forward_actions
from cmn_taichi.sim.motion import Motion
from cmn_taichi.sim.world import load_world


def test_sampled_episodes_follow_the_authors_rules_and_repeat_with_the_seed():
    navigable = room(80, 120)
    navigable[:50, 60] = False  # a partition with a gap in the south
    world = grid_world(navigable)
    coarse_map = coarse(world)
    sampler = EpisodeSampler(world, coarse_map)
    first = sampler.sample_many(5, np.random.default_rng(7))
    assert first == sampler.sample_many(5, np.random.default_rng(7))
    radius, step = EnvConfig().goal_radius, EnvConfig().forward_step
    nearest = NearestFreeCell(coarse_map)
    labels = ndimage.label(coarse_map.grid == 0)[0]
    for episode in sampler.sample_many(20, np.random.default_rng(0)):
        start, goal = (episode.start.x, episode.start.y), episode.goal
        assert world.space.is_navigable(*start) and world.space.is_navigable(*goal)
        cells = nearest(np.array([start, goal]))
        assert coarse_map.grid[tuple(cells[0])] == 0 and coarse_map.grid[tuple(cells[1])] == 0
        assert labels[tuple(cells[0])] == labels[tuple(cells[1])]
        direct = np.hypot(*np.subtract(start, goal))
        assert direct > radius
        assert episode.geodesic_distance >= direct - 2 * CELL
        # l: whole forward steps, at least enough to cover the straight line into the radius
        actions = episode.shortest_path_length / step
        assert actions == pytest.approx(round(actions))
        assert episode.shortest_path_length >= direct - radius - 1e-9


@pytest.mark.parametrize(
    ("goal", "actions"),
    [
        ((2.5, 1.0), 8),  # along x: 1 + 0.15 k >= 2.5 - 0.4 from k = 8
        ((2.2, 2.2), 13),  # 6 + 6 steps leave 0.42 m, 13 the fewest to come within 0.4 m
    ],
)
def test_the_authors_l_counts_a_greedy_followers_forward_actions(goal, actions):
    world = grid_world(room())
    config = EnvConfig()
    field = world.geodesic.distance_field(*goal)
    motion = Motion(world.space, config)
    count = greedy_forward_actions(motion, field, (1.0, 1.0), goal, config)
    assert count == actions


def test_no_episode_across_a_wall_the_coarse_map_closes():
    # two rooms joined by a 0.15 m gap: navigable in the house, closed on the (area) coarse map
    navigable = room(60, 120)
    navigable[:, 58:62] = False
    navigable[28:31, 58:62] = True
    world = grid_world(navigable)
    coarse_map = coarse(world, method="area")
    assert np.isfinite(world.geodesic.distance((1.0, 1.5), (5.0, 1.5)))  # joined in the house
    episodes = EpisodeSampler(world, coarse_map).sample_many(30, np.random.default_rng(1))
    west = [e.start.x < 3.0 for e in episodes]
    assert 0 < sum(west) < len(west)  # both rooms get episodes ...
    assert all((e.goal[0] < 3.0) == w for e, w in zip(episodes, west, strict=True))  # ... apart
    one_room = np.zeros_like(navigable)
    one_room[2:20, 2:20] = True  # 0.9 m across: every pair within a goal radius of 1.5 m
    tiny = grid_world(one_room)
    rules = EnvConfig(max_sampling_tries=50, goal_radius=1.5)
    with pytest.raises(CmnError, match="no start/goal pair"):
        EpisodeSampler(tiny, coarse(tiny), rules).sample(np.random.default_rng(0))


def test_load_world_finds_bundled_generated_and_user_houses(tmp_path):
    bundled = load_world("test_01")
    assert bundled.name == "test_01" and bundled.mesh.source == str(resolve_house("test_01"))
    generated = load_world("val_02")  # not bundled: built in memory from its seed
    assert generated.name == "val_02" and generated.mesh.source == "val_02"
    by_path = load_world(resolve_house("test_01"))
    assert by_path.name == "test_01"
    with pytest.raises(CmnError, match="no house named"):
        load_world("kitchen_99")
    with pytest.raises(CmnError, match="not found"):
        load_world(tmp_path / "missing.glb")


def test_a_world_computes_once_and_a_grid_world_has_no_renderer():
    world = load_world("test_01")
    assert world.coarse_map(0.4) is world.coarse_map(0.4)
    assert world.space is world.space
    assert world.floor_height == pytest.approx(world.space.floor_height)
    grid = grid_world(room())
    with pytest.raises(CmnError, match="no mesh"):
        grid.renderer()
