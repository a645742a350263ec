"""An episode gives the same steps however it is batched: alone, at position 3 of a batch of 7,
and in a batch of 3 slots that other episodes join and leave as they end, for every method in
Tasks CG and CI (each episode draws from its own stream, keyed by its index in its set)."""

import numpy as np
import pytest

from cmn_taichi.config import EnvConfig, RunConfig
from cmn_taichi.evaluation.recorders import StepRecorder, TrajectoryRecorder
from cmn_taichi.evaluation.runs import build_run, episode_set
from cmn_taichi.sim.world import load_world

TARGET = 3  # the episode followed, by its index in the set
# a short horizon keeps Task CI cheap (its panoramas are rendered and predicted at every step);
# in Task CG some episodes succeed and others run on, so slots change hands at different steps
HORIZONS = {"CG": 120, "CI": 12}


@pytest.fixture(scope="module")
def world():
    return load_world("test_01")


def _steps(world, task, method, episodes, indices, batch=None):
    """The target episode's poses and actions when ``episodes`` (with their set ``indices``)
    run in ``batch`` slots."""
    configs = RunConfig(env=EnvConfig(horizon=HORIZONS[task]))
    run = build_run(
        world, task, method, 0.5, configs, episodes=episodes, seed=0, indices=indices, batch=batch
    )
    steps, trajectories = StepRecorder(), TrajectoryRecorder()
    results = run.run((steps, trajectories))
    at = list(indices).index(TARGET)
    actions = [step.action for step in steps.steps[at]]
    return trajectories.trajectories[at], actions, results[at].to_dict(), results


@pytest.mark.parametrize("task", ["CG", pytest.param("CI", marks=pytest.mark.slow)])
@pytest.mark.parametrize("method", ["cmn", "rmn", "mcse", "rnd"])
def test_an_episode_is_the_same_alone_in_a_batch_and_among_others_joining(
    world, taichi_cpu, task, method
):
    configs = RunConfig(env=EnvConfig(horizon=HORIZONS[task]))
    episodes = episode_set(world, task, 0.5, 7, 0, configs)
    poses, actions, result, _ = _steps(world, task, method, [episodes[TARGET]], [TARGET])
    assert len(actions) == result["steps"] > 0

    in_batch = _steps(world, task, method, episodes, range(7))
    np.testing.assert_array_equal(in_batch[0], poses)
    assert in_batch[1] == actions and in_batch[2] == result

    # 3 slots, the set in another order: the target waits until a slot frees, and runs beside
    # episodes that began before it and after it
    order = [5, 0, 6, 3, 1, 4, 2]
    joined = _steps(world, task, method, [episodes[i] for i in order], order, batch=3)
    np.testing.assert_array_equal(joined[0], poses)
    assert joined[1] == actions and joined[2] == result
    # every other episode too: the same results in 3 slots as in 7
    by_index = {i: r.to_dict() for i, r in zip(order, joined[3], strict=True)}
    assert [by_index[i] for i in range(7)] == [r.to_dict() for r in in_batch[3]]
    if task == "CG" and method != "rnd":  # some reach the goal (RND none in 120 steps)
        assert len({r.steps for r in in_batch[3]}) > 1  # so slots change hands apart
