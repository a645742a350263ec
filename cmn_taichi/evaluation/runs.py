"""The one place a run is assembled: the map a method is handed in a task, the episodes of a
house, and :func:`build_run`, which joins them to the method's env, agent and random streams for
``navigate``, ``evaluate`` and the scripts alike."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cmn_taichi.config import IMAGE_TASKS, RunConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import MethodSpec, method
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.sim.episodes import Episode, Pose
from cmn_taichi.sim.world import World

if TYPE_CHECKING:  # the env and the agents load Gymnasium and Taichi's kernels: only when run
    from cmn_taichi.agents.base import Agent
    from cmn_taichi.evaluation.recorders import Recorder
    from cmn_taichi.evaluation.runner import EpisodeResult
    from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv


def task_map(world: World, task: str, mpp: float) -> OccupancyMap:
    """The map of ``task``: the world's coarse map at ``mpp``, or in Task HD its drawing."""
    return world.drawing if task == "HD" else world.coarse_map(mpp)


def handed_map(
    world: World, task: str, mpp: float, spec: MethodSpec, configs: RunConfig = RunConfig()
) -> OccupancyMap:
    """The map ``spec``'s method is handed in ``task``: the task's map, or for the authors' RMN
    that map resized to cells of one forward step with the privileged MPP, in the shape of the
    house's top-down map at that size (for maps made here; a user's own map keeps its own
    extent). In Task HD, RMN resizes the drawing laid over the house's navigable bounds."""
    from cmn_taichi.maps.rescale import rescale_bilinear, topdown_shape
    from cmn_taichi.sim.drawings import resized_for_rmn

    given = task_map(world, task, mpp)
    if not spec.rescaled:
        return given
    step = configs.env.forward_step
    if task == "HD":
        given = resized_for_rmn(world, given)
    own = task != "HD" and world.has_own_coarse_map(mpp)
    shape = None if own else topdown_shape(world.space.navigable_bounds(), step)
    return rescale_bilinear(given, step, shape)


def episode_set(
    world: World,
    task: str,
    mpp: float,
    count: int,
    seed: int,
    configs: RunConfig = RunConfig(),
    progress: Callable[[int], None] | None = None,
    start: Pose | None = None,
    goal: tuple[float, float] | None = None,
) -> list[Episode]:
    """The ``count`` episodes of one (house, task map) drawn from their own seed: the same for
    every method, so that all methods face the same episodes (``progress(k)``: k drawn); a
    given ``start`` or ``goal`` (world frame) is kept in each, as ``navigate`` gives them."""
    from cmn_taichi.evaluation.seeds import episode_seed
    from cmn_taichi.sim.episodes import EpisodeSampler

    rng = np.random.default_rng(episode_seed(seed, world.name, mpp))
    sampler = EpisodeSampler(world, task_map(world, task, mpp), configs.env)
    return sampler.sample_many(count, rng, progress, start, goal)


@dataclass
class Run:
    """One method on episodes of one house and map, ready to run: the env, the agent, and
    episode i's generator ``rngs[i]``."""

    method: MethodSpec
    env: CoarseMapNavVectorEnv
    agent: Agent
    episodes: list[Episode]
    rngs: list[np.random.Generator]

    def run(self, recorders: Sequence[Recorder] = ()) -> list[EpisodeResult]:
        """The episodes to their ends (:func:`cmn_taichi.evaluation.runner.run_episodes`)."""
        from cmn_taichi.evaluation.runner import run_episodes

        return run_episodes(self.env, self.episodes, self.agent, self.rngs, recorders)


def build_run(
    world: World,
    task: str,
    name: str,
    mpp: float,
    configs: RunConfig = RunConfig(),
    *,
    episodes: Sequence[Episode],
    seed: int,
    indices: Sequence[int] | None = None,
    models: str | Path | None = None,
    batch: int | None = None,
    panoramas: bool = False,
) -> Run:
    """Method ``name`` on ``episodes`` of ``world`` in ``task``, on the map of ``mpp``.

    Args:
        episodes: what to run, e.g. :func:`episode_set`'s.
        seed: the run's seed; episode i draws from its own stream of the method's draws,
            keyed by ``indices[i]`` (default i), its index in its episode set.
        models: where the local-occupancy model of an image task is read from: a checkpoint
            file, a folder of them (``local_occupancy_mpp<M>.pt``), or None for the bundled.
        batch: slots stepped in lockstep (default one per episode); a slot takes the next
            episode when one ends, which changes no episode's steps.
        panoramas: render panoramas even where the method does not see them (for pictures).

    Raises:
        CmnError: the method has no form for the task, or no model for the map.
    """
    from gymnasium.vector import AutoresetMode

    from cmn_taichi.agents.occupancy import (
        OccupancySource,
        PredictedLocalOccupancy,
        TrueLocalOccupancy,
    )
    from cmn_taichi.evaluation.seeds import agent_streams
    from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv

    spec = method(name)
    if task not in spec.tasks:
        raise CmnError(f"{name} has no Task {task} form; it runs Task {', '.join(spec.tasks)}")
    sees = task in IMAGE_TASKS and spec.sees_images
    occupancy: OccupancySource = TrueLocalOccupancy()
    if sees:
        from cmn_taichi.perception.checkpoint import for_map

        model = for_map(spec.model_mpp(mpp, configs), models).model
        occupancy = PredictedLocalOccupancy(model)
    renders = panoramas and world.mesh is not None
    observation = "panorama" if sees else ("both" if renders else "grid")
    episodes = list(episodes)
    env = CoarseMapNavVectorEnv(
        min(batch or len(episodes), len(episodes)),
        world,
        coarse_map=handed_map(world, task, mpp, spec, configs),
        observation=observation,
        config=configs.env,
        autoreset_mode=AutoresetMode.DISABLED,
    )
    indices = range(len(episodes)) if indices is None else indices
    rngs = agent_streams(seed, world.name, mpp, name, indices)
    return Run(spec, env, spec.agent(configs, occupancy), episodes, rngs)
