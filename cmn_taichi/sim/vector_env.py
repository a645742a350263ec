"""``CoarseMapNavVectorEnv``: B navigation episodes stepped in lockstep, as a Gymnasium
``VectorEnv``; every sensor serves the whole batch in one call (one ray-caster launch for all
panoramas). The single-episode :class:`~cmn_taichi.sim.env.CoarseMapNavEnv` stands on the same
simulator.

## Description

A robot is dropped at an unknown place in a house it has never seen and given the house's coarse
map (or a drawing) with the goal marked (paper V). It moves in the real house; it knows its
heading, not where it is. Each of the B slots runs one episode at a time.

## Action Space

``MultiDiscrete([3] * B)``: one action per slot, 0 ``move_forward`` (0.15 m), 1 ``turn_left``
(90 degrees), 2 ``turn_right``. A blocked step slides along the obstacle (``EnvConfig.sliding``).

## Observation Space

A ``Dict`` batched over slots: ``heading`` (``Discrete(4)``: 0 east, 1 north, 2 west, 3 south;
the heading intended, or with ``EnvConfig.compass`` the true one's nearest quarter, which differ
under actuation noise; absent with ``EnvConfig.heading`` "unknown"), ``bump``
(``Discrete(2)``: 1 where the last action was a forward step that moved the robot less than
half of it), and as configured ``grid`` (the Task CG crop of the coarse map around the
robot's true cell, egocentric, ``Box(0, 1, (n, n), uint8)``) and / or ``panorama`` (front,
left, back, right views, ``Box(0, 255, (4, H, W, 3), uint8)``, with ``depth`` on request).

``info`` holds the goal as marked on the robot's map (``goal_cell``, row and column of the map),
``episode_started`` (which slots began an episode in this call: all slots reset, and under
``NextStep`` those replaced), and what the robot must not see: its ``pose`` (x [m], y [m],
intended heading) and the measures (``distance_to_goal``, ``success``, ``path_length``, ``spl``).

## Rewards

1 on the step that reaches the goal, 0 otherwise (the paper's measures are SR and SPL, in
``info``).

## Starting State

``reset(seed=s)`` draws the episode of slot i from the seed s + i, as Gymnasium's
``SyncVectorEnv`` seeds its sub-environments (start and goal uniform on navigable space, joined
on the map: :class:`~cmn_taichi.sim.episodes.EpisodeSampler`); ``options={"episodes": [...]}``
starts given episodes instead, and ``options={"reset_mask": mask}`` resets only the slots of a
boolean mask.

## Episode End

Terminated on success: within ``EnvConfig.goal_radius`` (0.4 m) of the goal after a step (there
is no stop action). Truncated at the horizon (500 steps, or the
episode's own with ``EnvConfig.horizon_scale``) without it. With ``autoreset_mode``
``NextStep`` (the default) a slot whose episode ended starts a new one on the next step, whose
action is ignored; with ``Disabled`` it stays over (its actions are ignored, its observation and
measures keep their last values, and it costs nothing) until reset with a mask, which is how an
evaluation runs a fixed set (:func:`cmn_taichi.evaluation.runner.run_episodes`).

## Arguments

``num_envs`` slots; ``house`` (a bundled house name, a mesh file or a
:class:`~cmn_taichi.sim.world.World`); ``mpp`` (the coarse map's metres per cell) or
``coarse_map`` (the map to hand the robot); ``observation`` (``grid``, ``panorama`` or
``both``); ``config`` (:class:`~cmn_taichi.config.EnvConfig`), ``camera``, ``depth``;
``autoreset_mode``.

## Version History

- v0: the paper's protocol (Tasks CG, CI and HD); a real robot's terms as options of
  ``EnvConfig`` (actuation noise, a compass, an unknown heading), off by default.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from gymnasium import error, spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from cmn_taichi.config import EnvConfig, PanoramaCamera
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.sim.measures import measure_all
from cmn_taichi.sim.simulator import Simulator, make_sensors
from cmn_taichi.sim.world import World, load_world


def make_simulator(
    num_envs: int,
    house: str | Path | World | None,
    mpp: float,
    observation: str,
    coarse_map: OccupancyMap | None,
    config: EnvConfig,
    camera: PanoramaCamera,
    depth: bool,
) -> Simulator:
    """The simulator both environments stand on (``house`` a name, a mesh file or a World)."""
    world = house if isinstance(house, World) else load_world(house)
    if coarse_map is None:
        coarse_map = world.coarse_map(mpp)
    sensors = make_sensors(world, coarse_map, observation, config, camera, depth)
    return Simulator(world, coarse_map, num_envs, sensors, config)


def checked_seed(seed: object) -> int:
    """A seed of ``reset``: a whole number in [0, MAX_SEED] (``1.5``, ``"3"`` and ``True``
    are not seeds, as Gymnasium's own check says).

    Raises:
        TypeError: not a whole number; ValueError: out of range.
    """
    from cmn_taichi.config import MAX_SEED

    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise TypeError(f"a seed is a whole number, not {type(seed).__name__} {seed!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise ValueError(f"a seed lies in [0, {MAX_SEED}], got {seed}")
    return int(seed)


def reset_options(options: object) -> dict:
    """A copy of ``reset``'s ``options`` (None: none) for both environments to take keys from.

    Raises:
        TypeError: ``options`` is not a dict.
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(f"reset options must be a dict, not {type(options).__name__}")
    return dict(options)


class CoarseMapNavVectorEnv(VectorEnv[dict[str, np.ndarray], np.ndarray, np.ndarray]):
    """``num_envs`` episodes in one house on one coarse map (see the module's documentation)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        house: str | Path | World | None = None,
        mpp: float = 0.3,
        observation: str = "grid",
        coarse_map: OccupancyMap | None = None,
        config: EnvConfig = EnvConfig(),
        camera: PanoramaCamera = PanoramaCamera(),
        depth: bool = False,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    ):
        self.sim = make_simulator(
            num_envs, house, mpp, observation, coarse_map, config, camera, depth
        )
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            raise ValueError("autoreset_mode SAME_STEP is not supported; use NEXT_STEP or DISABLED")
        self.metadata = {"autoreset_mode": self.autoreset_mode}
        self.num_envs = num_envs
        self.single_observation_space = self.sim.observation_space()
        self.single_action_space = spaces.Discrete(3)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._observations: dict[str, np.ndarray] | None = None
        self._autoreset = np.zeros(num_envs, bool)
        self._started = np.zeros(num_envs, bool)

    @property
    def world(self) -> World:
        return self.sim.world

    @property
    def coarse_map(self) -> OccupancyMap:
        """The coarse map the robots are given; ``info["goal_cell"]`` marks each goal on it."""
        return self.sim.coarse_map

    def reset(
        self,
        *,
        seed: int | np.integer | list[int | None] | None = None,
        options: dict | None = None,
    ):
        """Start episodes: all of them, or those of ``options["reset_mask"]``.

        Returns:
            (observations, info)

        Raises:
            TypeError: ``options`` is not a dict.
            ValueError: an unknown option, or a reset mask or episodes that do not fit.
        """
        options = reset_options(options)
        mask = options.pop("reset_mask", None)
        if mask is not None:
            mask = np.asarray(mask)
            if mask.dtype != bool or mask.shape != (self.num_envs,) or not mask.any():
                raise ValueError(f"reset_mask must be {self.num_envs} booleans, some True")
        indices = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        self._seed(seed, indices)
        episodes = options.pop("episodes", None)
        if options:
            raise ValueError(f"unknown reset options: {', '.join(options)}")
        if episodes is None:
            episodes = [self.sim.sampler.sample(self._rng(b)) for b in indices]
        elif len(episodes) != len(indices):
            raise ValueError(f"{len(episodes)} episodes given for {len(indices)} environments")
        self.sim.start(indices, list(episodes))
        self._autoreset[indices] = False
        self._started[:] = False
        self._started[indices] = True
        fresh = self.sim.observe(indices)
        if self._observations is None:
            self._observations = {
                k: np.zeros((self.num_envs, *v.shape[1:]), v.dtype) for k, v in fresh.items()
            }
        for key, value in fresh.items():
            self._observations[key][indices] = value
        return self._copy_observations(), self._info()

    def step(self, actions):
        """Apply one action per episode.

        Returns:
            (observations, rewards, terminated, truncated, info), each stacked over episodes.

        Raises:
            gymnasium.error.ResetNeeded: before the first reset.
            gymnasium.error.InvalidAction: ``actions`` is not ``num_envs`` actions in {0, 1, 2}.
        """
        if self._observations is None:
            raise error.ResetNeeded("call reset() before step()")
        actions = np.asarray(actions)
        if not (
            actions.shape == (self.num_envs,)
            and np.issubdtype(actions.dtype, np.integer)
            and np.all((actions >= 0) & (actions < 3))
        ):
            raise error.InvalidAction(
                f"actions must be {self.num_envs} integers in {{0, 1, 2}}, got {actions!r}"
            )
        actions = actions.astype(np.int64)
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, bool)
        truncated = np.zeros(self.num_envs, bool)

        stepping = np.flatnonzero(~self.sim.done)  # an episode to replace is over, so not here
        replaced = np.flatnonzero(self._autoreset)
        if replaced.size:
            self.sim.start(replaced, [self.sim.sampler.sample(self._rng(b)) for b in replaced])
            self._autoreset[replaced] = False
        self._started[:] = False
        self._started[replaced] = True
        if stepping.size:
            success, cut_off = self.sim.step(stepping, actions[stepping])
            terminated[stepping], truncated[stepping] = success, cut_off
            rewards[stepping] = success
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._autoreset = terminated | truncated
        observed = np.union1d(replaced, stepping)
        if observed.size:
            for key, value in self.sim.observe(observed).items():
                self._observations[key][observed] = value
        return self._copy_observations(), rewards, terminated, truncated, self._info()

    def _seed(self, seed, indices: np.ndarray) -> None:
        if seed is None:
            return
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds: list = [checked_seed(seed) + i for i in range(self.num_envs)]
        elif isinstance(seed, str | bytes | float | bool):
            raise TypeError(f"a seed is a whole number, not {type(seed).__name__} {seed!r}")
        else:
            seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"give {self.num_envs} seeds, got {len(seeds)}")
        for b in indices:
            if seeds[b] is not None:
                self._rngs[b] = seeding.np_random(checked_seed(seeds[b]))[0]

    def _rng(self, b: int | np.integer) -> np.random.Generator:
        rng = self._rngs[b]
        if rng is None:
            rng = self._rngs[b] = seeding.np_random()[0]
        return rng

    def _copy_observations(self) -> dict[str, np.ndarray]:
        assert self._observations is not None  # set by the first reset; step checks it
        return {key: value.copy() for key, value in self._observations.items()}

    def _info(self) -> dict[str, np.ndarray]:
        return {
            "pose": self.sim.poses(),
            "goal_cell": self.sim.goal_cells(),
            "episode_started": self._started.copy(),
            **measure_all(self.sim),
        }
