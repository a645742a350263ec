"""The lockstep runner and its recorders on a bundled house: what they keep matches what the
environment and the agent went through."""

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from cmn_taichi.config import EnvConfig
from cmn_taichi.evaluation.methods import make_agent
from cmn_taichi.evaluation.recorders import (
    BeliefRecorder,
    FrameRecorder,
    StepRecorder,
    TrajectoryRecorder,
)
from cmn_taichi.evaluation.runner import run_autoreset, run_episodes
from cmn_taichi.sim.episodes import EpisodeSampler
from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv
from cmn_taichi.sim.world import load_world


def _streams(seed, count=4):
    return [np.random.default_rng([seed, i]) for i in range(count)]


@pytest.fixture(scope="module")
def setting():
    world = load_world("test_01")
    config = EnvConfig(horizon=30)  # short, so that some episodes end early and some do not
    sampler = EpisodeSampler(world, world.coarse_map(0.5), config)
    episodes = sampler.sample_many(4, np.random.default_rng(11))
    env = CoarseMapNavVectorEnv(
        4, world, mpp=0.5, observation="both", config=config, autoreset_mode="Disabled"
    )
    return env, episodes


def test_recorders_keep_every_step_of_every_episode(setting, taichi_cpu):
    env, episodes = setting
    trajectory, beliefs, steps, frames = (
        TrajectoryRecorder(),
        BeliefRecorder(),
        StepRecorder(arrays=True),
        FrameRecorder(),
    )
    agent = make_agent("cmn")
    results = run_episodes(env, episodes, agent, _streams(0), (trajectory, beliefs, steps, frames))
    motion = env.sim.motion
    goal_cells = [tuple(int(v) for v in cell) for cell in env.sim.goal_cells()]
    for b, (result, episode) in enumerate(zip(results, episodes, strict=True)):
        poses = trajectory.trajectories[b]
        assert len(poses) == result.steps + 1 == len(frames.frames[b]["panorama"])
        assert len(steps.steps[b]) == result.steps
        np.testing.assert_array_equal(
            poses[0], [episode.start.x, episode.start.y, episode.start.heading]
        )
        np.testing.assert_array_equal(poses[-1], env.sim.poses()[b])
        moves = np.hypot(*np.diff(poses[:, :2], axis=0).T)
        assert moves.max() <= EnvConfig().forward_step + 1e-9
        assert result.final_distance == pytest.approx(np.hypot(*(poses[-1, :2] - episode.goal)))
        np.testing.assert_array_equal(beliefs.final[b], steps.steps[b][-1].belief)
        assert beliefs.final[b].sum() == pytest.approx(1.0, abs=1e-4)
        for k, step in enumerate(steps.steps[b]):
            # the pose it acted from, the action that took it to the next pose, and what it
            # believed: the estimate is a cell where the belief peaks
            np.testing.assert_array_equal(step.pose, poses[k])
            xy, heading = motion.apply(
                poses[k : k + 1, :2], poses[k : k + 1, 2].astype(int), np.array([step.action])
            )
            np.testing.assert_allclose(xy[0], poses[k + 1, :2])
            assert heading[0] == poses[k + 1, 2]
            assert step.distance == pytest.approx(np.hypot(*(poses[k + 1, :2] - episode.goal)))
            assert step.belief_peak == step.belief.max()
            if step.estimate != goal_cells[b]:  # at the goal cell, lost: the belief restarts
                assert step.belief[step.estimate] == step.belief_peak
            assert step.local_occupancy.shape == (3, 3)
    assert beliefs.spec == steps.spec == env.coarse_map.spec


def test_the_runner_needs_autoreset_disabled(setting):
    env, episodes = setting
    other = CoarseMapNavVectorEnv(4, env.world, mpp=0.5, autoreset_mode=AutoresetMode.NEXT_STEP)
    with pytest.raises(ValueError, match="DISABLED"):
        run_episodes(other, episodes, make_agent("rnd"), _streams(0))


def test_image_episodes_repeat_from_their_seed_and_follow_the_predictions(setting, taichi_cpu):
    """Task CI: the same seed, the same episodes step by step; the filter is corrected with the
    model's predictions of the panoramas the robots saw."""
    import torch

    from cmn_taichi.agents.occupancy import PredictedLocalOccupancy
    from cmn_taichi.perception.model import SmallCNN, predict

    env, episodes = setting
    torch.manual_seed(0)
    model = SmallCNN(width=8, hidden=32, channels=8).eval()

    def run(seed):
        trajectory, frames = TrajectoryRecorder(), FrameRecorder()
        agent = make_agent("cmn", occupancy=PredictedLocalOccupancy(model))
        results = run_episodes(env, episodes, agent, _streams(seed), (trajectory, frames))
        return results, trajectory, frames, agent

    first, trajectory, frames, agent = run(3)
    again, trajectory_again, *_ = run(3)
    assert [r.to_dict() for r in first] == [r.to_dict() for r in again]
    for b in range(len(episodes)):
        np.testing.assert_array_equal(trajectory.trajectories[b], trajectory_again.trajectories[b])
    # the last correction used the prediction of the last panorama of a robot still running
    b = int(np.argmax([r.steps for r in first]))
    panorama = frames.frames[b]["panorama"][-2]  # seen before the last action
    heading = int(trajectory.trajectories[b][-2, 2])
    from cmn_taichi.actions import egocentric_to_map

    expected = egocentric_to_map(predict(model, panorama[None])[0], heading)
    np.testing.assert_allclose(agent.state().local_occupancy[b], expected, atol=1e-6)


def test_the_runner_refuses_more_slots_than_episodes_and_a_generator_short(setting):
    env, episodes = setting
    with pytest.raises(ValueError, match="slots for 3 episodes"):
        run_episodes(env, episodes[:3], make_agent("rnd"), _streams(0, 3))
    with pytest.raises(ValueError, match="3 generators for 4 episodes"):
        run_episodes(env, episodes, make_agent("rnd"), _streams(0, 3))


def test_an_autoreset_episode_starts_the_agent_afresh(setting, taichi_cpu):
    """Under NextStep the env replaces ended episodes itself: each new episode must run as it
    would alone from its start, with a fresh belief and planner (the oracle: the same episode
    and generator run on its own in a Disabled env)."""
    env, _ = setting
    config = EnvConfig(horizon=30)
    autoreset = CoarseMapNavVectorEnv(2, env.world, mpp=0.5, config=config)
    results = run_autoreset(autoreset, make_agent("cmn"), 5, seed=4)
    assert len(results) == 5
    alone = CoarseMapNavVectorEnv(1, env.world, mpp=0.5, config=config, autoreset_mode="Disabled")
    for k, result in enumerate(results):
        again = run_episodes(
            alone, [result.episode], make_agent("cmn"), [np.random.default_rng([4, k])]
        )[0]
        assert again.to_dict() == result.to_dict()
