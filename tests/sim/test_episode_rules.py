"""Two episode rules at their edges: the coarse map must join start and goal by a 4-connected
path (free cells that touch at a corner only are not joined), and an episode that never
arrives ends at the horizon, the paper's 500 steps, exactly."""

import numpy as np
import pytest
from grid_worlds import coarse, episode, grid_world, room
from gymnasium import error
from gymnasium.vector import AutoresetMode
from helpers import TurnsInPlace

from cmn_taichi.actions import EAST, TURN_LEFT
from cmn_taichi.config import EnvConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.runner import run_episodes
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.sim.env import CoarseMapNavEnv
from cmn_taichi.sim.episodes import NOT_JOINED, Episode, EpisodeSampler, Pose
from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv

HORIZON = 500  # [steps] paper V-A

# A hand-drawn coarse map of 0.6 m cells over an open 3.0 x 3.6 m room (navigable everywhere
# but a 0.1 m margin). Its 4-connected free components, listed by hand: {(1, 1)}, {(2, 2)} and
# {(1, 4), (2, 4), (3, 4), (3, 3)}; (1, 1), (2, 2) and (3, 3) touch at corners only.
COARSE = np.array(
    [
        [1, 1, 1, 1, 1, 1],
        [1, 0, 1, 1, 0, 1],
        [1, 1, 0, 1, 0, 1],
        [1, 1, 1, 0, 0, 1],
        [1, 1, 1, 1, 1, 1],
    ],
    dtype=np.uint8,
)


@pytest.fixture(scope="module")
def sampler():
    world = grid_world(room(60, 72))
    coarse_map = OccupancyMap(COARSE, GridSpec(0.0, 3.0, 0.6, *COARSE.shape))
    return EpisodeSampler(world, coarse_map)


def _centre(cell):
    """The world point [m] at the centre of a coarse cell (x = 0.6 (col + 1/2), y = 3 - 0.6
    (row + 1/2)), worked out by hand from the map's placement."""
    row, col = cell
    return 0.6 * (col + 0.5), 3.0 - 0.6 * (row + 0.5)


@pytest.mark.parametrize(("start", "goal"), [((1, 1), (2, 2)), ((3, 3), (2, 2))])
def test_no_episode_between_cells_that_only_a_diagonal_joins(sampler, start, goal):
    """Start and goal lie in free cells that touch at a corner, 0.85 m apart in a room that
    joins them: refused, since the robot's map offers no path between them (4-connected, as the
    authors required; a move on the coarse map never cuts a corner)."""
    assert sampler.episode_between(_centre(start), _centre(goal), EAST) == NOT_JOINED
    with pytest.raises(CmnError, match="no path on the coarse map"):
        sampler.sample(np.random.default_rng(0), Pose(*_centre(start), EAST), _centre(goal))


def test_an_episode_joined_around_a_corner_is_kept(sampler):
    """From (1, 4) two cells south then one west to (3, 3): a 4-connected path with a
    north-south leg and an east-west one, kept."""
    start, goal = _centre((1, 4)), _centre((3, 3))
    kept = sampler.sample(np.random.default_rng(0), Pose(*start, EAST), goal)
    assert (kept.start.x, kept.start.y) == start and kept.goal == goal


def test_an_episode_that_never_arrives_is_truncated_at_step_500():
    """The single env under the default rules: a robot turning in place is neither terminated
    nor truncated for 499 steps, truncated at step 500, and then over."""
    world = grid_world(room())
    env = CoarseMapNavEnv(world, coarse_map=coarse(world))
    env.reset(options={"episode": episode(1.0, 1.0, EAST, goal=(3.0, 2.5))})
    ends = [env.step(TURN_LEFT)[2:4] for _ in range(HORIZON)]
    assert ends[:-1] == [(False, False)] * (HORIZON - 1)
    assert ends[-1] == (False, True)
    with pytest.raises(error.ResetNeeded):
        env.step(TURN_LEFT)


def test_the_evaluation_reports_500_steps_for_an_episode_cut_off_at_the_horizon():
    """Through the evaluation's runner and the vector env, two episodes, one slot: each is
    reported a failure of exactly 500 steps."""
    world = grid_world(room())
    env = CoarseMapNavVectorEnv(
        1, world, coarse_map=coarse(world), autoreset_mode=AutoresetMode.DISABLED
    )
    episodes = [episode(1.0, 1.0, EAST, goal=(3.0, 2.5)), episode(2.0, 2.0, EAST, goal=(1, 1))]
    rngs = [np.random.default_rng(k) for k in range(2)]
    results = run_episodes(env, episodes, TurnsInPlace(), rngs)
    assert [(r.steps, r.success) for r in results] == [(HORIZON, False)] * 2


def test_a_scaled_horizon_grows_with_the_trip_and_never_falls_under_the_fixed_one():
    """With a horizon scale s, an episode of geodesic distance d ends after max(500, ceil(s d /
    0.15)) steps (worked by hand: s = 13, d = 9 m gives 13 x 60 = 780; d = 3 m gives 260, so
    500), while the fixed horizon's episodes end at 500 whatever their trip."""
    world = grid_world(room())
    env = CoarseMapNavVectorEnv(
        2,
        world,
        coarse_map=coarse(world),
        autoreset_mode=AutoresetMode.DISABLED,
        config=EnvConfig(horizon_scale=13.0),
    )
    far = Episode(Pose(1.0, 1.0, EAST), (3.0, 2.5), 9.0, 9.0)  # its d as if around walls
    near = Episode(Pose(2.0, 2.0, EAST), (1.0, 1.0), 3.0, 3.0)
    rngs = [np.random.default_rng(k) for k in range(2)]
    results = run_episodes(env, [far, near], TurnsInPlace(), rngs)
    assert [(r.steps, r.success) for r in results] == [(780, False), (HORIZON, False)]
    assert EnvConfig().episode_horizon(9.0) == HORIZON


def test_episodes_are_drawn_within_the_geodesic_range_only(sampler):
    """In the room of the sampler (3.0 x 3.6 m), every episode drawn with a range of 1.5-2.5 m
    has its start that far from its goal along the floor (an open room: the straight line, up
    to the grid's rounding); a range beyond the room's longest trip finds none and says why."""
    from dataclasses import replace

    banded = EpisodeSampler(
        sampler.world, sampler.coarse_map, replace(sampler.config, geodesic_range=(1.5, 2.5))
    )
    drawn = banded.sample_many(20, np.random.default_rng(0))
    for e in drawn:
        assert 1.5 <= e.geodesic_distance <= 2.5
        straight = np.hypot(e.start.x - e.goal[0], e.start.y - e.goal[1])
        assert straight - 0.1 <= e.geodesic_distance <= straight * 1.09 + 0.1  # cells of 0.05 m
    unbanded = sampler.sample_many(20, np.random.default_rng(0))
    assert any(not 1.5 <= e.geodesic_distance <= 2.5 for e in unbanded)  # the band does select
    beyond = EpisodeSampler(
        sampler.world,
        sampler.coarse_map,
        replace(sampler.config, geodesic_range=(10.0, 20.0), max_sampling_tries=200),
    )
    with pytest.raises(CmnError, match=r"in 200 draws: \d+ outside the geodesic range 10-20 m"):
        beyond.sample(np.random.default_rng(0))
