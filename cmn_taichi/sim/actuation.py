"""Noisy actuation: the LoCoBot's motion noise that habitat-sim ships for its PyRobot noisy
controls (``habitat_sim/agent/controls/pyrobot_noisy_controls.py``, parameters contributed
from PyRobot: Murali et al., "PyRobot: An Open-source Robotics Framework for Research and
Benchmarking", 2019), drawn for a batch of robots, each episode from its own stream.

An action's true motion, in the robot's frame, is the intended one plus noise, as habitat-sim
applies it:

- ``move_forward``: the step plus the *linear* model's translation noise (along the heading
  and to the robot's right [m]), and its rotation noise [rad, counter-clockwise];
- ``turn_left`` / ``turn_right``: the *rotational* model's translation noise, and the turn of
  90 degrees plus its rotation noise, with the turn's sign (both turns overshoot on average).

Each component is a truncated Gaussian of the published mean and *variance* (habitat-sim's
``_TruncatedMultivariateGaussian`` takes its second list as a diagonal covariance and samples
with its square root), cut at three standard deviations, and for the intended motion's own
axis at -95 % of the intended amount (a step always moves, a turn always turns, forwards);
the sample is then multiplied by the scale (habitat-sim's ``noise_multiplier``). The models
are the ILQR controller's, habitat-sim's default. They were measured for habitat's own action
sizes; like habitat-sim, we add them as they are to any amount (0.15 m and 90 degrees here).

Each step of an episode draws three uniform numbers from the episode's own generator, seeded
by the episode itself (its start pose and goal), whatever the action, and turns them into the
action's noise by the inverse CDF: an episode's noise at step t is the same in any batch, at
any slot, and for any method that took the same actions until then.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from cmn_taichi.actions import MOVE_FORWARD, TURN_RIGHT
from cmn_taichi.sim.episodes import Episode

TURN_ANGLE = np.pi / 2  # a turn_left's intended rotation [rad]
TRUNCATION = 3.0  # every component is cut at this many standard deviations
INTENDED_FLOOR = 0.95  # the intended axis' noise is cut at -95 % of the intended amount


@dataclass(frozen=True)
class MotionNoise:
    """The noise of one kind of motion: its translation (along the heading, to the right) [m]
    and its rotation (counter-clockwise) [rad], each a mean and a variance."""

    translation_mean: tuple[float, float]
    translation_variance: tuple[float, float]
    rotation_mean: float
    rotation_variance: float


@dataclass(frozen=True)
class RobotNoise:
    """A robot's noise: ``linear`` for a forward step, ``rotational`` for a turn."""

    linear: MotionNoise
    rotational: MotionNoise


NOISE_MODELS = {
    # habitat-sim's pyrobot_noise_models["LoCoBot"].ILQR
    "locobot": RobotNoise(
        linear=MotionNoise((0.014, 0.009), (0.006, 0.005), 0.008, 0.004),
        rotational=MotionNoise((0.003, 0.003), (0.002, 0.003), 0.023, 0.012),
    ),
    # pyrobot_noise_models["LoCoBot-Lite"].ILQR
    "locobot-lite": RobotNoise(
        linear=MotionNoise((0.142, 0.023), (0.008, 0.008), 0.031, 0.028),
        rotational=MotionNoise((0.002, 0.002), (0.001, 0.002), 0.122, 0.03),
    ),
}


def truncated_normal(
    u: np.ndarray, mean: np.ndarray, std: np.ndarray, low: np.ndarray | None = None
) -> np.ndarray:
    """Truncated Gaussian samples of ``mean`` and ``std`` from uniform ``u`` in [0, 1) by the
    inverse CDF: cut at :data:`TRUNCATION` standard deviations and, where given, below at
    ``low`` (as scipy's ``truncnorm`` with those bounds draws them)."""
    u, mean, std = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (u, mean, std)))
    a = np.full(u.shape, -TRUNCATION)
    if low is not None:
        a = np.maximum(a, (low - mean) / np.where(std > 0, std, 1.0))
    lower, upper = ndtr(a), ndtr(TRUNCATION)
    return np.where(std > 0, mean + std * ndtri(lower + u * (upper - lower)), mean)


@dataclass(frozen=True)
class ActionNoise:
    """(B,) noise of B actions in the robot's frame: ``along`` the heading and to the
    ``right`` [m], and the ``rotation`` added to the intended one [rad, counter-clockwise]."""

    along: np.ndarray
    right: np.ndarray
    rotation: np.ndarray


class ActuationNoise:
    """The noise model ``model`` at ``scale`` for B slots, each drawing from its episode's own
    stream (:meth:`start`)."""

    def __init__(self, model: str, scale: float, forward_step: float, slots: int):
        if model not in NOISE_MODELS:
            raise ValueError(f"unknown noise model {model!r}; use {', '.join(NOISE_MODELS)}")
        if not (np.isfinite(scale) and scale >= 0):
            raise ValueError(f"the noise scale must be finite and >= 0, got {scale}")
        self.model, self.scale, self.forward_step = NOISE_MODELS[model], float(scale), forward_step
        self._rngs: list[np.random.Generator | None] = [None] * slots

    def reach(self) -> float:
        """The longest displacement an action can take [m]: one step and the largest forward
        noise, where a turn's is smaller."""
        out = self.forward_step
        for noise, intended in ((self.model.linear, self.forward_step), (self.model.rotational, 0)):
            std = np.sqrt(noise.translation_variance)
            far = self.scale * (np.abs(noise.translation_mean) + TRUNCATION * std)
            out = max(out, float(np.hypot(intended + far[0], far[1])))
        return out

    def start(self, slots: Sequence[int] | np.ndarray, episodes: Sequence[Episode]) -> None:
        """Each of ``slots`` draws from the stream of its new episode."""
        for slot, episode in zip(slots, episodes, strict=True):
            self._rngs[int(slot)] = episode_noise_stream(episode)

    def draw(self, slots: np.ndarray, actions: np.ndarray) -> ActionNoise:
        """The noise of ``actions[k]`` taken in slot ``slots[k]``."""
        u = np.empty((len(slots), 3))
        for k, slot in enumerate(slots):
            rng = self._rngs[int(slot)]
            assert rng is not None, f"slot {slot} runs no episode"
            u[k] = rng.random(3)
        forward = np.asarray(actions) == MOVE_FORWARD
        linear, rotational = self.model.linear, self.model.rotational
        t_mean = np.where(forward[:, None], linear.translation_mean, rotational.translation_mean)
        t_std = np.sqrt(
            np.where(forward[:, None], linear.translation_variance, rotational.translation_variance)
        )
        r_mean = np.where(forward, linear.rotation_mean, rotational.rotation_mean)
        r_std = np.sqrt(np.where(forward, linear.rotation_variance, rotational.rotation_variance))
        step_floor = np.where(forward, -INTENDED_FLOOR * self.forward_step, -np.inf)
        turn_floor = np.where(forward, -np.inf, -INTENDED_FLOOR * TURN_ANGLE)
        along = truncated_normal(u[:, 0], t_mean[:, 0], t_std[:, 0], step_floor)
        right = truncated_normal(u[:, 1], t_mean[:, 1], t_std[:, 1])
        rotation = truncated_normal(u[:, 2], r_mean, r_std, turn_floor)
        # habitat-sim multiplies a turn's rotation noise by the turn's sign: both overshoot
        sign = np.where(np.asarray(actions) == TURN_RIGHT, -1.0, 1.0)
        return ActionNoise(self.scale * along, self.scale * right, sign * self.scale * rotation)


def episode_noise_stream(episode: Episode) -> np.random.Generator:
    """The generator of ``episode``'s actuation noise, seeded by its start pose and goal."""
    key = np.array(
        [episode.start.x, episode.start.y, episode.start.heading, *episode.goal], dtype=np.float64
    )
    return np.random.default_rng([NOISE_STREAM, *key.view(np.uint32).tolist()])


NOISE_STREAM = 0x4E4F4953  # "NOIS": keeps these streams apart from any other keyed by a pose
