"""Noisy actuation (habitat-sim's PyRobot LoCoBot noise): the published parameters, the draws'
mean and spread against scipy's truncated normal, the motion they make, per-episode streams,
the heading the robot observes, and scale 0 giving the noiseless episodes step for step."""

import json

import numpy as np
import pytest
import scipy.stats
from grid_worlds import episode, room, simulator

from cmn_taichi.actions import EAST, MOVE_FORWARD, NORTH, TURN_LEFT, TURN_RIGHT
from cmn_taichi.config import ACTUATION_NOISES, EnvConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.sim.actuation import NOISE_MODELS, ActuationNoise

# habitat_sim/agent/controls/pyrobot_noisy_controls.py, pyrobot_noise_models[robot].ILQR:
# (linear_motion: translation mean, variance, rotation mean, variance), (rotational_motion: ...)
PUBLISHED = {
    "locobot": (
        ((0.014, 0.009), (0.006, 0.005), 0.008, 0.004),
        ((0.003, 0.003), (0.002, 0.003), 0.023, 0.012),
    ),
    "locobot-lite": (
        ((0.142, 0.023), (0.008, 0.008), 0.031, 0.028),
        ((0.002, 0.002), (0.001, 0.002), 0.122, 0.03),
    ),
}
STEP = EnvConfig.forward_step


def test_the_models_are_habitat_sims_published_parameters():
    assert set(NOISE_MODELS) == set(PUBLISHED) == set(ACTUATION_NOISES) - {"none"}
    for name, (linear, rotational) in PUBLISHED.items():
        model = NOISE_MODELS[name]
        for ours, theirs in ((model.linear, linear), (model.rotational, rotational)):
            assert (
                ours.translation_mean,
                ours.translation_variance,
                ours.rotation_mean,
                ours.rotation_variance,
            ) == theirs


def _noise(model: str = "locobot", scale: float = 1.0, count: int = 40_000) -> ActuationNoise:
    """The noise of ``count`` episodes, each with its stream started."""
    noise = ActuationNoise(model, scale, STEP, count)
    episodes = [episode(0.01 * k, 0.0, EAST) for k in range(count)]
    noise.start(np.arange(count), episodes)
    return noise


def _draws(action: int, model: str = "locobot", scale: float = 1.0, count: int = 40_000):
    """``count`` draws of ``action``'s noise, one per episode stream."""
    return _noise(model, scale, count).draw(np.arange(count), np.full(count, action))


def _truncnorm(mean, variance, low=None):
    """scipy's truncated normal as habitat-sim builds it: 3 standard deviations, and the
    intended axis cut at ``low``."""
    std = np.sqrt(variance)
    a = -3.0 if low is None else max((low - mean) / std, -3.0)
    return scipy.stats.truncnorm(a, 3.0, loc=mean, scale=std)


@pytest.mark.parametrize("model", sorted(NOISE_MODELS))
def test_draws_have_the_truncated_gaussians_mean_and_spread(model):
    """Over 40,000 draws (an action's from each of 40,000 episodes' streams, the three
    actions' one after another) the mean and standard deviation of each component agree with
    scipy's truncated normal of the published parameters (to 4 standard errors), and no draw
    leaves its truncation."""
    linear, rotational = NOISE_MODELS[model].linear, NOISE_MODELS[model].rotational
    cases = {
        MOVE_FORWARD: (
            _truncnorm(linear.translation_mean[0], linear.translation_variance[0], -0.95 * STEP),
            _truncnorm(linear.translation_mean[1], linear.translation_variance[1]),
            _truncnorm(linear.rotation_mean, linear.rotation_variance),
            1.0,
        ),
        TURN_LEFT: (
            _truncnorm(rotational.translation_mean[0], rotational.translation_variance[0]),
            _truncnorm(rotational.translation_mean[1], rotational.translation_variance[1]),
            _truncnorm(rotational.rotation_mean, rotational.rotation_variance, -0.95 * np.pi / 2),
            1.0,
        ),
        TURN_RIGHT: (  # habitat-sim turns the rotation noise with the turn: both overshoot
            _truncnorm(rotational.translation_mean[0], rotational.translation_variance[0]),
            _truncnorm(rotational.translation_mean[1], rotational.translation_variance[1]),
            _truncnorm(rotational.rotation_mean, rotational.rotation_variance, -0.95 * np.pi / 2),
            -1.0,
        ),
    }
    noise, slots = _noise(model), np.arange(40_000)
    for action, (along, right, rotation, sign) in cases.items():
        drawn = noise.draw(slots, np.full(len(slots), action))
        for values, law in (
            (drawn.along, along),
            (drawn.right, right),
            (sign * drawn.rotation, rotation),
        ):
            error = 4 * law.std() / np.sqrt(len(values))
            assert abs(values.mean() - law.mean()) < error, (action, law.mean())
            assert abs(values.std() - law.std()) < 0.02 * law.std(), (action, law.std())
            low, high = law.support()
            assert values.min() >= low - 1e-12 and values.max() <= high + 1e-12


def test_the_scale_multiplies_the_same_draws():
    one, two, zero = (_draws(MOVE_FORWARD, scale=s, count=50) for s in (1.0, 2.0, 0.0))
    np.testing.assert_allclose(two.along, 2 * one.along, rtol=1e-12)
    np.testing.assert_allclose(two.rotation, 2 * one.rotation, rtol=1e-12)
    assert not np.any(zero.along) and not np.any(zero.right) and not np.any(zero.rotation)


def test_an_episode_draws_the_same_noise_in_any_slot_and_batch():
    """The noise of an episode's steps comes from its own stream: alone in slot 0 or beside
    others in slot 2, it gets the same noise at every step."""
    mine = episode(1.0, 1.0, NORTH)
    alone = ActuationNoise("locobot", 1.0, STEP, 1)
    alone.start([0], [mine])
    crowd = ActuationNoise("locobot", 1.0, STEP, 3)
    crowd.start([0, 1, 2], [episode(0.5, 0.5, EAST), episode(0.7, 0.5, EAST), mine])
    actions = [MOVE_FORWARD, TURN_LEFT, MOVE_FORWARD, TURN_RIGHT]
    for action in actions:
        a = alone.draw(np.array([0]), np.array([action]))
        b = crowd.draw(np.array([2, 0]), np.array([action, MOVE_FORWARD]))
        assert (a.along[0], a.right[0], a.rotation[0]) == (b.along[0], b.right[0], b.rotation[0])


def _noisy(batch=1, **config):
    return simulator(room(), batch, actuation_noise="locobot", **config)


def test_a_forward_step_moves_by_the_drawn_noise_along_the_true_heading():
    """Worked by hand: a robot in the open facing north, turned 0.2 rad counter-clockwise by
    earlier errors, steps 0.15 m plus the drawn along-noise at 0.2 rad west of north and the
    right-noise at right angles to it; its heading error grows by the drawn rotation."""
    sim = _noisy()
    sim.start(np.array([0]), [episode(2.0, 1.5, NORTH)])
    sim.yaw_errors[0] = 0.2
    expected = ActuationNoise("locobot", 1.0, STEP, 1)
    expected.start([0], [episode(2.0, 1.5, NORTH)])
    drawn = expected.draw(np.array([0]), np.array([MOVE_FORWARD]))
    sim.step(np.array([0]), np.array([MOVE_FORWARD]))
    yaw = np.pi / 2 + 0.2
    ahead, right = np.array([np.cos(yaw), np.sin(yaw)]), np.array([np.sin(yaw), -np.cos(yaw)])
    moved = (STEP + drawn.along[0]) * ahead + drawn.right[0] * right
    np.testing.assert_allclose(sim.xy[0], [2.0 + moved[0], 1.5 + moved[1]], atol=1e-12)
    assert sim.headings[0] == NORTH
    assert sim.yaw_errors[0] == pytest.approx(0.2 + drawn.rotation[0])
    assert sim.bumped[0] == 0


def test_a_step_into_a_wall_bumps_under_noise():
    """Facing the room's east wall 5 cm away, a forward step (at least 7.5 mm even at its
    shortest) is blocked: the robot moves less than half of what it drew."""
    sim = _noisy(sliding=False)
    east_wall = (room().shape[1] - 2) * 0.05
    sim.start(np.array([0]), [episode(east_wall - 0.16, 1.5, EAST)])
    sim.step(np.array([0]), np.array([MOVE_FORWARD]))
    assert sim.bumped[0] == 1


def test_the_robot_observes_its_intended_heading_or_with_a_compass_the_true_one():
    """After its error grew past half a quarter turn, the robot without a compass still says
    north (its turns counted), with one the true heading's nearest quarter (west); an unknown
    heading is not observed at all."""
    for compass, expected in ((False, NORTH), (True, 2)):
        sim = _noisy(compass=compass)
        sim.start(np.array([0]), [episode(2.0, 1.5, NORTH)])
        sim.yaw_errors[0] = 0.8 + np.pi / 4
        assert sim.observe(np.array([0]))["heading"][0] == expected
    blind = simulator(room(), 1, heading="unknown")
    blind.start(np.array([0]), [episode(2.0, 1.5, NORTH)])
    assert "heading" not in blind.observe(np.array([0]))
    assert "heading" not in blind.observation_space().spaces


def test_scale_zero_is_the_noiseless_simulator_step_for_step():
    """The same random actions in a furnished grid world: positions, headings, bumps and
    observations bit for bit the same as without noise."""
    rng = np.random.default_rng(3)
    navigable = room(80, 80)
    navigable[30:50, 30:34] = False  # a pillar to bump and slide along
    starts = [episode(0.8, 0.8, EAST), episode(2.5, 2.5, NORTH), episode(1.4, 3.0, 2)]
    plain = simulator(navigable, 3)
    zero = simulator(navigable, 3, actuation_noise="locobot", actuation_noise_scale=0.0)
    for sim in (plain, zero):
        sim.start(np.arange(3), starts)
    bumps = 0
    for _ in range(200):
        actions = rng.choice([MOVE_FORWARD, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT], size=3)
        plain.step(np.arange(3), actions)
        zero.step(np.arange(3), actions)
        assert plain.xy.tobytes() == zero.xy.tobytes()
        np.testing.assert_array_equal(plain.headings, zero.headings)
        a, b = plain.observe(np.arange(3)), zero.observe(np.arange(3))
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
        bumps += int(plain.bumped.sum())
    assert bumps > 0  # the walls and the pillar were run into


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"actuation_noise": "roomba"}, "unknown actuation noise"),
        ({"actuation_noise": "locobot", "actuation_noise_scale": -1.0}, "finite and >= 0"),
        ({"heading": "north"}, "unknown heading"),
        ({"compass": True, "heading": "unknown"}, "compass"),
    ],
)
def test_wrong_robot_options_are_refused(options, message):
    with pytest.raises(CmnError, match=message):
        EnvConfig(**options)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--compass"], "a compass corrects a heading"),
        (["--actuation-noise-scale", "2"], "noise scale scales a noise model"),
        (["--actuation-noise", "locobot", "--compass", "--heading", "unknown"], "compass"),
    ],
)
def test_evaluate_refuses_robot_options_that_do_not_go_together(tmp_path, capsys, flags, message):
    from cmn_taichi.cli import main

    out = tmp_path / "run"
    argv = ["evaluate", "--task", "CG", "--houses", "1", "--episodes", "1", *flags]
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("error:") == 1 and message in err and "Traceback" not in err
    assert not out.exists()


def test_a_noise_run_records_its_model_and_scale_and_scale_zero_is_the_noiseless_run(tmp_path):
    """evaluate: scale 0 gives the noiseless run's records, episode for episode, in a folder
    whose run.json says it was a noise run (so neither resumes the other)."""
    from cmn_taichi.cli import main

    base = ["evaluate", "--task", "CG", "--houses", "1", "--mpp", "0.4", "--episodes", "6"]
    plain, zero = tmp_path / "plain", tmp_path / "zero"
    assert main([*base, "--out", str(plain), "--json"]) == 0
    noise = ["--actuation-noise", "locobot", "--actuation-noise-scale", "0"]
    assert main([*base, *noise, "--out", str(zero), "--json"]) == 0
    run = json.loads((zero / "run.json").read_text())
    assert (run["actuation_noise"], run["actuation_noise_scale"]) == ("locobot", 0.0)
    assert "actuation_noise" not in json.loads((plain / "run.json").read_text())
    assert (plain / "episodes.jsonl").read_bytes() == (zero / "episodes.jsonl").read_bytes()


def _panorama_env(**config):
    from cmn_taichi.config import PanoramaCamera
    from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv

    camera = PanoramaCamera(width=12, height=12)
    return CoarseMapNavVectorEnv(
        2, None, 0.3, "panorama", config=EnvConfig(**config), camera=camera
    )


def test_panoramas_are_rendered_at_the_true_heading_and_at_scale_zero_as_without_noise(
    taichi_cpu,
):
    """The bundled house, random actions: at scale 0 every panorama is the noiseless one, bit
    for bit; at scale 1 each is what the ray caster draws at the robot's true pose, its
    heading off the four."""
    rng = np.random.default_rng(5)
    plain, zero, noisy = (
        _panorama_env(),
        _panorama_env(actuation_noise="locobot", actuation_noise_scale=0.0),
        _panorama_env(actuation_noise="locobot"),
    )
    observed = [env.reset(seed=7)[0] for env in (plain, zero, noisy)]
    for _ in range(12):
        actions = rng.choice([MOVE_FORWARD, TURN_LEFT, TURN_RIGHT], size=2)
        observed = [env.step(actions)[0] for env in (plain, zero, noisy)]
        np.testing.assert_array_equal(observed[0]["panorama"], observed[1]["panorama"])
    sim = noisy.sim
    assert np.all(np.abs(sim.yaw_errors) > 0)
    poses = np.column_stack([sim.xy, sim.yaws()])
    expected = sim.world.renderer(noisy.sim.sensors[0].camera).render(poses).rgb
    np.testing.assert_array_equal(observed[2]["panorama"], expected)
