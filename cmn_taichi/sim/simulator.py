"""The batched simulator: B navigation episodes in one world, stepped in lockstep.

It holds each episode's state (pose, goal, steps, forward actions, outcome), applies the motion
model and the episode rules (paper V-A: success within the goal radius after a step, cut off at
the horizon) to any subset of the episodes at once, and asks its sensors for stacked
observations. Its own sensors are the heading and the bump sensor: ``heading``, the heading
the robot intended (its turns counted; none with ``EnvConfig.heading`` "unknown", the true one's
nearest quarter with a compass), and ``bump``, whether the last action was a forward step that
was blocked (the robot moved less than half of it, as Habitat's collision measure counts a
collision). The Gymnasium environments (:mod:`.vector_env`, :mod:`.env`) are thin layers on it.

With ``EnvConfig.actuation_noise`` each action's true motion is drawn from a LoCoBot noise model
(:mod:`.actuation`): the robot then stands at any heading, the intended one plus the error its
actions accumulated (``yaw_errors``), and its panorama is rendered at that true heading; at
noise scale 0 the episodes are the noiseless ones, step for step.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from cmn_taichi.actions import MOVE_FORWARD, UNIT_VECTOR, quarter_turns
from cmn_taichi.config import EnvConfig, PanoramaCamera
from cmn_taichi.maps.coarse import NearestFreeCell, OccupancyMap
from cmn_taichi.sim.actuation import TURN_ANGLE, ActuationNoise
from cmn_taichi.sim.episodes import Episode, EpisodeSampler
from cmn_taichi.sim.motion import Motion
from cmn_taichi.sim.sensors import GridSensor, PanoramaSensor, Sensor
from cmn_taichi.sim.world import World

OBSERVATIONS = ("grid", "panorama", "both")


def make_sensors(
    world: World,
    coarse_map: OccupancyMap,
    observation: str = "grid",
    config: EnvConfig = EnvConfig(),
    camera: PanoramaCamera = PanoramaCamera(),
    depth: bool = False,
) -> list[Sensor]:
    """The grid crop (Task CG), the panorama (Tasks CI, HD) or both."""
    if observation not in OBSERVATIONS:
        raise ValueError(
            f"observation must be one of {', '.join(OBSERVATIONS)}, not {observation!r}"
        )
    sensors: list[Sensor] = []
    if observation in ("grid", "both"):
        sensors.append(
            GridSensor(coarse_map, config.grid_observation_size, config.crop_at, config.cell_offset)
        )
    if observation in ("panorama", "both"):
        sensors.append(PanoramaSensor(world, camera, depth))
    return sensors


class Simulator:
    """B episodes on ``coarse_map`` of ``world``.

    Attributes (all (B, ...) arrays, row b for the episode in slot b):
        episodes: the episode each slot runs (None before its first).
        xy: positions [m]; headings: the intended ones, 0 east, 1 north, 2 west, 3 south.
        yaw_errors: the true heading's angle from the intended one [rad, counter-clockwise],
            0 without actuation noise.
        goals: goal positions [m]; shortest_path_lengths: l of SPL [m].
        steps: actions taken; forward_actions: move_forward actions issued.
        bumped: the last action was a move_forward that moved the robot less than half a step.
        success: reached the goal; done: the episode is over (success or horizon), or the slot
            has run none yet.
    """

    def __init__(
        self,
        world: World,
        coarse_map: OccupancyMap,
        num_episodes: int,
        sensors: Sequence[Sensor],
        config: EnvConfig = EnvConfig(),
    ):
        if num_episodes < 1:
            raise ValueError(f"need at least one episode, got {num_episodes}")
        self.world, self.coarse_map, self.config = world, coarse_map, config
        self.num_episodes = num_episodes
        self.sensors = list(sensors)
        self.sampler = EpisodeSampler(world, coarse_map, config)
        self.noise: ActuationNoise | None = None
        self.motion = self.sampler.motion  # one motion model for drawing and stepping episodes
        if config.actuation_noise != "none":
            self.noise = ActuationNoise(
                config.actuation_noise,
                config.actuation_noise_scale,
                config.forward_step,
                num_episodes,
            )
            self.motion = Motion(world.space, config, self.noise.reach())
        self._nearest_free = NearestFreeCell(coarse_map, config.cell_offset)
        b = num_episodes
        self.episodes: list[Episode | None] = [None] * b
        self.xy = np.zeros((b, 2))
        self.headings = np.zeros(b, np.int64)
        self.yaw_errors = np.zeros(b)
        self.goals = np.zeros((b, 2))
        self.shortest_path_lengths = np.zeros(b)
        self.steps = np.zeros(b, np.int64)
        self.horizons = np.full(b, config.horizon, np.int64)  # each episode's (its trip's)
        self.forward_actions = np.zeros(b, np.int64)
        self.bumped = np.zeros(b, bool)
        self.success = np.zeros(b, bool)
        self.done = np.ones(b, bool)

    def observation_space(self) -> spaces.Dict:
        """The space of one episode's observation."""
        merged: dict[str, spaces.Space] = {}
        if self.config.heading == "known":
            merged["heading"] = spaces.Discrete(4)
        for sensor in self.sensors:
            merged.update(sensor.spaces())
        return spaces.Dict({**merged, "bump": spaces.Discrete(2)})

    def start(self, indices: np.ndarray, episodes: Sequence[Episode]) -> None:
        """Begin ``episodes[k]`` in slot ``indices[k]``.

        Raises:
            ValueError: an episode starts off navigable space.
        """
        for b, episode in zip(indices, episodes, strict=True):
            if not self.world.space.is_navigable(episode.start.x, episode.start.y):
                raise ValueError(
                    f"episode start ({episode.start.x:.2f}, {episode.start.y:.2f}) is not navigable"
                )
            self.episodes[b] = episode
            self.xy[b] = episode.start.x, episode.start.y
            self.headings[b] = episode.start.heading
            self.goals[b] = episode.goal
            self.shortest_path_lengths[b] = episode.shortest_path_length
            self.horizons[b] = self.config.episode_horizon(episode.geodesic_distance)
        self.steps[indices] = self.forward_actions[indices] = 0
        self.success[indices] = self.done[indices] = self.bumped[indices] = False
        self.yaw_errors[indices] = 0.0
        if self.noise is not None:
            self.noise.start(indices, episodes)

    def step(self, indices: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply ``actions[k]`` to episode ``indices[k]``.

        Returns:
            (terminated, truncated) of those episodes: success, and the horizon reached
            without it.
        """
        before = self.xy[indices]
        forward = actions == MOVE_FORWARD
        if self.noise is None:
            self.xy[indices], self.headings[indices] = self.motion.apply(
                before, self.headings[indices], actions
            )
            intended = np.full(len(indices), self.config.forward_step)
        else:
            intended = self._noisy_step(indices, actions)
        moved = np.hypot(*(self.xy[indices] - before).T)
        # blocked: the obstacle took more than half of the displacement the action drew
        self.bumped[indices] = forward & (moved < 0.5 * intended)
        self.steps[indices] += 1
        self.forward_actions[indices] += actions == MOVE_FORWARD
        success = self.distance_to_goal()[indices] <= self.config.goal_radius
        truncated = ~success & (self.steps[indices] >= self.horizons[indices])
        self.success[indices] = success
        self.done[indices] = success | truncated
        return success, truncated

    def _noisy_step(self, indices: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``actions`` with the actuation noise (habitat-sim's order: the displacement in the
        robot's frame before the action, filtered by the motion model, then the rotation).

        Returns:
            (K,) the length of each displacement drawn [m].
        """
        assert self.noise is not None
        noise = self.noise.draw(indices, actions)
        headings = self.headings[indices]
        # the true heading's unit vector: the intended one's turned by the error (exactly the
        # intended one where the error is 0)
        c, s = np.cos(self.yaw_errors[indices]), np.sin(self.yaw_errors[indices])
        ux, uy = UNIT_VECTOR[headings].T
        ahead = np.column_stack([c * ux - s * uy, s * ux + c * uy])
        right = np.column_stack([ahead[:, 1], -ahead[:, 0]])
        along = np.where(actions == MOVE_FORWARD, self.config.forward_step, 0.0) + noise.along
        before = self.xy[indices]
        target = before + along[:, None] * ahead + noise.right[:, None] * right
        self.xy[indices] = self.motion.move(before, target)
        self.headings[indices] = (headings + quarter_turns(actions)) % 4
        self.yaw_errors[indices] += noise.rotation
        return np.hypot(along, noise.right)

    def true_headings(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The true headings of the episodes ``indices``: (K,) the nearest of the four (0 east
        .. 3 south) and (K,) the angle from it [rad, within a quarter turn's half]."""
        quarters = np.rint(self.yaw_errors[indices] / TURN_ANGLE)
        nearest = (self.headings[indices] + quarters.astype(np.int64)) % 4
        return nearest, self.yaw_errors[indices] - quarters * TURN_ANGLE

    def observe(self, indices: np.ndarray) -> dict[str, np.ndarray]:
        """Observations of the episodes ``indices``, stacked in that order (fresh arrays)."""
        xy = self.xy[indices]
        nearest, offsets = self.true_headings(indices)
        out: dict[str, np.ndarray] = {}
        if self.config.heading == "known":
            observed = nearest if self.config.compass else self.headings[indices]
            out["heading"] = np.array(observed, dtype=np.int64)
        for sensor in self.sensors:
            out.update(sensor.observe(xy, nearest, offsets))
        out["bump"] = self.bumped[indices].astype(np.int64)
        return out

    def distance_to_goal(self) -> np.ndarray:
        """(B,) straight-line distance from each robot to its goal [m]."""
        return np.hypot(*(self.xy - self.goals).T)

    def goal_cells(self) -> np.ndarray:
        """(B, 2) each goal as marked on the robot's map: the free cell nearest to it."""
        return self._nearest_free(self.goals)

    def poses(self) -> np.ndarray:
        """(B, 3) x [m], y [m], intended heading of every robot (a copy)."""
        return np.column_stack([self.xy, self.headings])

    def yaws(self) -> np.ndarray:
        """(B,) every robot's true heading [rad, counter-clockwise from east]."""
        return self.headings * TURN_ANGLE + self.yaw_errors
