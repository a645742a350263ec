"""The Gymnasium environments: registration, Gymnasium's own checker, the vector env against
single envs step for step, autoreset, fresh observations and refused actions."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import error
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import cmn_taichi
from cmn_taichi.config import EnvConfig
from cmn_taichi.sim.env import CoarseMapNavEnv
from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv
from cmn_taichi.sim.world import load_world


@pytest.fixture(scope="module")
def world():
    return load_world("test_01")


def test_gymnasium_checker_passes_on_grid_and_panorama(world, taichi_cpu):
    check_env(CoarseMapNavEnv(world, mpp=0.5, observation="grid"), skip_render_check=True)
    env = CoarseMapNavEnv(world, mpp=0.5, observation="both", render_mode="rgb_array")
    check_env(env)
    assert env.render().shape == (80, 4 * 80, 3)


def test_made_by_name_through_the_registry(taichi_cpu):
    env = gym.make(cmn_taichi.ENV_ID, house="test_01", mpp=0.4, observation="grid")
    observation, info = env.reset(seed=3)
    assert set(observation) == {"heading", "bump", "grid"} and observation["grid"].shape == (3, 3)
    assert env.observation_space.contains(observation)
    envs = gym.make_vec(
        cmn_taichi.ENV_ID,
        num_envs=3,
        vectorization_mode="vector_entry_point",
        house="test_01",
        mpp=0.4,
        observation="panorama",
    )
    observations, infos = envs.reset(seed=3)
    assert observations["panorama"].shape == (3, 4, 80, 80, 3)
    assert envs.observation_space.contains(observations)
    assert infos["pose"].shape == (3, 3)
    # episode 0 of the vector env is drawn from the same seed as the single env's
    np.testing.assert_array_equal(infos["pose"][0], info["pose"])


def test_vector_env_equals_single_envs_step_for_step(world, taichi_cpu):
    config = EnvConfig(horizon=25)  # short episodes, so that autoreset happens several times
    vector = CoarseMapNavVectorEnv(4, world, mpp=0.4, observation="both", config=config)
    singles = [CoarseMapNavEnv(world, mpp=0.4, observation="both", config=config) for _ in range(4)]
    observations, infos = vector.reset(seed=20)
    first = [env.reset(seed=20 + i) for i, env in enumerate(singles)]
    _assert_same(observations, infos, [f[0] for f in first], [f[1] for f in first])
    rng = np.random.default_rng(0)
    ended = np.zeros(4, bool)
    resets = 0
    for _ in range(80):
        actions = rng.integers(3, size=4)
        observations, rewards, terminated, truncated, infos = vector.step(actions)
        steps = []
        for i, env in enumerate(singles):
            if ended[i]:  # the vector env starts the next episode and ignores the action
                steps.append((*env.reset(), 0.0, False, False))
                resets += 1
            else:
                obs, reward, term, trunc, info = env.step(int(actions[i]))
                steps.append((obs, info, reward, term, trunc))
        _assert_same(observations, infos, [s[0] for s in steps], [s[1] for s in steps])
        np.testing.assert_array_equal(rewards, [s[2] for s in steps])
        np.testing.assert_array_equal(terminated, [s[3] for s in steps])
        np.testing.assert_array_equal(truncated, [s[4] for s in steps])
        ended = terminated | truncated
    assert resets >= 4


def _assert_same(observations, infos, single_observations, single_infos):
    for key, batch in observations.items():
        np.testing.assert_array_equal(batch, np.stack([o[key] for o in single_observations]))
    for key in ("pose", "goal_cell", "distance_to_goal", "success", "spl", "path_length"):
        np.testing.assert_array_equal(infos[key], np.stack([i[key] for i in single_infos]))


def test_panoramas_are_the_renderers_from_one_launch(world, taichi_cpu):
    vector = CoarseMapNavVectorEnv(3, world, mpp=0.3, observation="panorama", depth=True)
    observations, infos = vector.reset(seed=1)
    poses = infos["pose"].copy()
    poses[:, 2] *= np.pi / 2  # heading index to radians
    rendered = world.renderer().render(poses)
    np.testing.assert_array_equal(observations["panorama"], rendered.rgb)
    np.testing.assert_array_equal(observations["depth"], rendered.depth)


def test_a_robot_that_turned_sees_what_the_renderer_draws_without_a_new_render(world, taichi_cpu):
    """Over turns, forward steps and blocked steps the panoramas are the renderer's own, bit for
    bit, yet only the robots that moved are rendered again."""
    vector = CoarseMapNavVectorEnv(4, world, mpp=0.3, observation="panorama", depth=True)
    sensor = vector.sim.sensors[-1]
    vector.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(12):
        before, rendered = vector.sim.xy.copy(), sensor.rendered
        actions = rng.integers(0, 3, 4)
        observations, *_, infos = vector.step(actions)
        moved = np.any(vector.sim.xy != before, axis=1)
        assert sensor.rendered - rendered == moved.sum()
        assert not moved[actions != 0].any()  # turns stay put
        poses = infos["pose"].astype(float)
        poses[:, 2] *= np.pi / 2
        fresh = world.renderer().render(poses)
        np.testing.assert_array_equal(observations["panorama"], fresh.rgb)
        np.testing.assert_array_equal(observations["depth"], fresh.depth)


def test_observations_are_not_views_of_the_simulator(world):
    vector = CoarseMapNavVectorEnv(2, world, mpp=0.3)
    observations, _ = vector.reset(seed=5)
    kept = {k: v.copy() for k, v in observations.items()}
    observations["grid"][:] = 9
    observations["heading"][:] = 3
    again, *_ = vector.step(np.array([1, 1]))
    turned = (kept["heading"] + 1) % 4
    np.testing.assert_array_equal(again["heading"], turned)
    assert again["grid"].max() <= 1
    single = CoarseMapNavEnv(world, mpp=0.3)
    observation, _ = single.reset(seed=5)
    observation["grid"][:] = 9
    assert single.sim.coarse_map.grid.max() == 1
    assert single.step(1)[0]["grid"].max() <= 1


def test_disabled_autoreset_keeps_ended_episodes_over(world):
    config = EnvConfig(horizon=3)
    vector = CoarseMapNavVectorEnv(
        3, world, mpp=0.3, config=config, autoreset_mode=AutoresetMode.DISABLED
    )
    vector.reset(seed=2)
    for _ in range(3):
        *_, truncated, infos = vector.step(np.array([1, 1, 1]))
    assert truncated.all()
    frozen = infos["pose"].copy()
    _, rewards, terminated, truncated, infos = vector.step(np.array([0, 0, 0]))
    np.testing.assert_array_equal(infos["pose"], frozen)  # actions of ended episodes are ignored
    assert not terminated.any() and not truncated.any() and not rewards.any()
    _, infos = vector.reset(options={"reset_mask": np.array([False, True, False])})
    *_, infos = vector.step(np.array([1, 1, 1]))
    assert vector.sim.steps.tolist() == [3, 1, 3]


@pytest.mark.parametrize("actions", [[0, 3], [0, -1], [0.0, 1.0], [0], [[0, 1]]])
def test_invalid_vector_actions_are_refused(world, actions):
    vector = CoarseMapNavVectorEnv(2, world, mpp=0.3)
    with pytest.raises(error.ResetNeeded):
        vector.step(np.array([0, 0]))
    vector.reset(seed=0)
    with pytest.raises(error.InvalidAction):
        vector.step(np.array(actions))


@pytest.mark.parametrize("action", [3, -1, 1.5, "0", True, None])
def test_invalid_single_actions_are_refused(world, action):
    env = CoarseMapNavEnv(world, mpp=0.3, config=EnvConfig(horizon=1))
    with pytest.raises(error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(error.InvalidAction):
        env.step(action)
    env.step(np.int64(1))  # the horizon: the episode is over
    with pytest.raises(error.ResetNeeded, match="over"):
        env.step(1)


def test_unknown_options_are_refused(world):
    with pytest.raises(ValueError, match="observation"):
        CoarseMapNavEnv(world, observation="lidar")
    with pytest.raises(ValueError, match="reset options"):
        CoarseMapNavVectorEnv(1, world).reset(options={"episode": None})


def test_the_single_env_refuses_unknown_reset_options_as_the_vector_env(world):
    with pytest.raises(ValueError, match="reset options: episodes"):
        CoarseMapNavEnv(world).reset(options={"episodes": []})


@pytest.mark.parametrize("mask", [[1, 0, 1], [True, False], [[True, False, True]], [0.0, 1.0, 0.0]])
def test_a_reset_mask_is_one_boolean_per_slot(world, mask):
    vector = CoarseMapNavVectorEnv(3, world, mpp=0.3)
    vector.reset(seed=0)
    with pytest.raises(ValueError, match="3 booleans"):
        vector.reset(options={"reset_mask": np.array(mask)})


def test_numpy_integer_seeds_seed_as_python_integers(world):
    vector = CoarseMapNavVectorEnv(2, world, mpp=0.3)
    single = CoarseMapNavEnv(world, mpp=0.3)
    _, by_python = vector.reset(seed=5)
    _, by_numpy = vector.reset(seed=np.int64(5))
    np.testing.assert_array_equal(by_numpy["pose"], by_python["pose"])
    _, listed = vector.reset(seed=[np.int32(5), 6])
    np.testing.assert_array_equal(listed["pose"], by_python["pose"])
    np.testing.assert_array_equal(single.reset(seed=np.int64(6))[1]["pose"], by_python["pose"][1])


@pytest.mark.parametrize(
    ("seed", "error"),
    [(1.5, TypeError), ("3", TypeError), (True, TypeError), (2**64, ValueError), (-1, ValueError)],
)
def test_a_seed_that_is_no_whole_number_in_range_is_refused(world, seed, error):
    """As Gymnasium's own check does, and within the project's seeds (at most 2^32 - 1)."""
    with pytest.raises(error, match="seed"):
        CoarseMapNavEnv(world, mpp=0.3).reset(seed=seed)
    vector = CoarseMapNavVectorEnv(2, world, mpp=0.3)
    with pytest.raises(error, match="seed"):
        vector.reset(seed=seed)
    with pytest.raises(error, match="seed"):
        vector.reset(seed=[0, seed])


def test_info_marks_the_slots_that_began_an_episode(world):
    vector = CoarseMapNavVectorEnv(2, world, mpp=0.3, config=EnvConfig(horizon=2))
    _, info = vector.reset(seed=0)
    assert info["episode_started"].tolist() == [True, True]
    _, info = vector.reset(options={"reset_mask": np.array([False, True])})
    assert info["episode_started"].tolist() == [False, True]
    for expected in ([False, False], [False, False], [True, True]):
        *_, info = vector.step(np.array([1, 1]))  # ends at the horizon, replaced the step after
        assert info["episode_started"].tolist() == expected
