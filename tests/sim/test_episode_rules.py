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
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.runner import run_episodes
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.sim.env import CoarseMapNavEnv
from cmn_taichi.sim.episodes import NOT_JOINED, EpisodeSampler, Pose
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
