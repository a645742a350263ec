"""``CoarseMapNavEnv``: one navigation episode as a Gymnasium ``Env``, on the same simulator as
the vector environment (:mod:`.vector_env`).

## Description

A robot is dropped at an unknown place in a house it has never seen and given the house's coarse
map with the goal marked (paper V); it knows its heading, not where it is.

The env pickles (its renderer's Taichi ndarrays are made again where it is next used) and runs
in Gymnasium's async vector env (``gym.make_vec(..., vectorization_mode="async")``) under any
start method: a child forked from a process that ran Taichi replaces the runtime it inherited
(:mod:`cmn_taichi.runtime`).

## Action Space

``Discrete(3)``: 0 ``move_forward`` (0.15 m), 1 ``turn_left`` (90 degrees), 2 ``turn_right``.

## Observation Space

A ``Dict``: ``heading`` (an int, 0 east, 1 north, 2 west, 3 south; absent with an unknown
heading), ``bump`` (1 where the last forward step was blocked) and as configured ``grid``
(the Task CG crop, egocentric) and / or ``panorama`` (front, left, back, right views), as in
the vector environment. ``info`` holds ``goal_cell``, the ``pose`` and the measures.

## Rewards

1 on the step that reaches the goal, 0 otherwise.

## Starting State

``reset(seed=...)`` draws an episode (start and goal uniform on navigable space, joined on the
map) from the environment's generator, or starts ``options["episode"]``.

## Episode End

Terminated on success, within 0.4 m of the goal after a step; truncated at the horizon (500
steps, or the episode's own with ``EnvConfig.horizon_scale``). Stepping an ended episode raises
``ResetNeeded``.

## Arguments

``house``, ``mpp`` or ``coarse_map``, ``observation``, ``config``, ``camera``, ``depth`` as in
the vector environment, and ``render_mode`` (``rgb_array``: the panorama's four views side by
side).

## Version History

- v0: the paper's protocol (Tasks CG, CI and HD).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import error, spaces

from cmn_taichi.config import EnvConfig, PanoramaCamera
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.sim.measures import measure_all
from cmn_taichi.sim.vector_env import checked_seed, make_simulator, reset_options
from cmn_taichi.sim.world import World

_ONLY = np.zeros(1, np.int64)  # the simulator's one slot


class CoarseMapNavEnv(gym.Env[dict[str, np.ndarray | int], np.int64]):
    """A robot dropped at an unknown place in ``house``, given its coarse map at ``mpp`` (see
    the module's documentation)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        house: str | Path | World | None = None,
        mpp: float = 0.3,
        observation: str = "grid",
        coarse_map: OccupancyMap | None = None,
        config: EnvConfig = EnvConfig(),
        camera: PanoramaCamera = PanoramaCamera(),
        depth: bool = False,
        render_mode: str | None = None,
    ):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        self.sim = make_simulator(1, house, mpp, observation, coarse_map, config, camera, depth)
        self.camera, self.render_mode = camera, render_mode
        # gymnasium types a Dict space as one of dicts of spaces, not of their samples
        self.observation_space = self.sim.observation_space()  # type: ignore[assignment]
        self.action_space = spaces.Discrete(3)
        self._started = False

    def reset(self, *, seed: int | np.integer | None = None, options: dict | None = None):
        """Start an episode.

        Returns:
            (observation, info)

        Raises:
            TypeError: ``options`` is not a dict.
            ValueError: an unknown option.
        """
        options = reset_options(options)
        super().reset(seed=None if seed is None else checked_seed(seed))
        episode = options.pop("episode", None)
        if options:
            raise ValueError(f"unknown reset options: {', '.join(options)}")
        if episode is None:
            episode = self.sim.sampler.sample(self.np_random)
        self.sim.start(_ONLY, [episode])
        self._started = True
        return self._observation(), self._info()

    def step(self, action):
        """Apply ``action`` (0 move_forward, 1 turn_left, 2 turn_right).

        Returns:
            (observation, reward, terminated, truncated, info); terminated means success.

        Raises:
            gymnasium.error.ResetNeeded: before the first reset or after the episode ended.
            gymnasium.error.InvalidAction: ``action`` is not one of the three.
        """
        if not self._started:
            raise error.ResetNeeded("call reset() before step()")
        if self.sim.done[0]:
            raise error.ResetNeeded("the episode is over; call reset() to start another")
        if isinstance(action, bool) or not self.action_space.contains(action):
            raise error.InvalidAction(f"action must be 0, 1 or 2, got {action!r}")
        success, truncated = self.sim.step(_ONLY, np.array([int(action)]))
        info = self._info()
        return self._observation(), float(success[0]), bool(success[0]), bool(truncated[0]), info

    def render(self) -> np.ndarray | None:
        """(H, 4 W, 3) uint8: front, left, back and right views from the robot's pose."""
        if self.render_mode is None:
            return None
        xy = self.sim.xy[0]
        pose = np.array([[xy[0], xy[1], self.sim.yaws()[0]]])
        rgb = self.sim.world.renderer(self.camera).render(pose).rgb[0]
        return np.concatenate(list(rgb), axis=1)

    def _observation(self) -> dict:
        observed = self.sim.observe(_ONLY)
        return {
            key: (int(value[0]) if key in ("heading", "bump") else value[0])
            for key, value in observed.items()
        }

    def _info(self) -> dict:
        measures = {name: float(value[0]) for name, value in measure_all(self.sim).items()}
        return {"pose": self.sim.poses()[0], "goal_cell": self.sim.goal_cells()[0], **measures}
