"""Run episodes of one house and map with one agent, in lockstep through the vector environment,
so that every sensor call and filter launch serves the whole batch.

The batch stays full: when an episode ends, the next one waiting takes its slot at once. Each
episode draws from its own generator, so how the batch is filled changes nothing: an episode
gives the same steps alone, in any batch, at any slot.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium.vector import AutoresetMode

from cmn_taichi.agents.base import Agent
from cmn_taichi.evaluation.recorders import Recorder
from cmn_taichi.sim.episodes import Episode
from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv


@dataclass
class EpisodeResult:
    episode: Episode
    success: bool
    spl: float
    steps: int
    path_length: float  # p of SPL [m]
    final_distance: float  # [m] to the goal

    def to_dict(self) -> dict:
        return {
            **self.episode.to_dict(),
            "success": self.success,
            "spl": self.spl,
            "steps": self.steps,
            "path_length": self.path_length,
            "final_distance": self.final_distance,
        }


def run_episodes(
    env: CoarseMapNavVectorEnv,
    episodes: Sequence[Episode],
    agent: Agent,
    rngs: Sequence[np.random.Generator],
    recorders: Sequence[Recorder] = (),
) -> list[EpisodeResult]:
    """Run ``episodes`` to their ends with ``agent``, episode i drawing from ``rngs[i]``.

    The env's ``num_envs`` slots (autoreset disabled; at most one per episode) take the episodes
    in order, and a slot whose episode ends takes the next one waiting.

    Returns:
        The result of every episode, in the order of ``episodes``.
    """
    if env.autoreset_mode != AutoresetMode.DISABLED:
        raise ValueError("run_episodes needs a vector env with autoreset_mode DISABLED")
    count, batch = len(episodes), env.num_envs
    if len(rngs) != count:
        raise ValueError(f"{len(rngs)} generators for {count} episodes")
    if batch > count:
        raise ValueError(f"{batch} slots for {count} episodes; make the env no larger")
    agent.reset(env.coarse_map, batch)
    for recorder in recorders:
        recorder.reset(count)
    running = np.full(batch, -1)  # the episode in each slot, -1 for none
    waiting = iter(range(count))
    results: list[EpisodeResult | None] = [None] * count

    def begin(slots: np.ndarray) -> dict[str, np.ndarray] | None:
        """The next episodes waiting into ``slots`` (as many as wait); their observations."""
        chosen = list(zip(slots, waiting, strict=False))  # fewer may wait than slots are free
        if not chosen:
            return None
        slots, ids = (np.array(v, dtype=np.int64) for v in zip(*chosen, strict=True))
        mask = np.zeros(batch, dtype=bool)
        mask[slots] = True
        episodes_now = [episodes[e] for e in ids]
        observations, info = env.reset(options={"episodes": episodes_now, "reset_mask": mask})
        agent.start(slots, info["goal_cell"][slots], [rngs[e] for e in ids])
        running[slots] = ids
        for recorder in recorders:
            recorder.begin(ids, slots, observations, info, agent)
        return observations

    observations = begin(np.arange(batch))
    while np.any(running >= 0):
        stepped = np.flatnonzero(running >= 0)
        assert observations is not None  # episodes run, so the first begin started some
        actions = agent.act(observations, running >= 0)
        observations, _, terminated, truncated, info = env.step(actions)
        ended = (terminated | truncated)[stepped]
        for recorder in recorders:
            recorder.record(running[stepped], stepped, observations, info, agent, actions, ended)
        for slot in stepped[ended]:
            results[running[slot]] = _result(episodes[running[slot]], env, info, slot)
        running[stepped[ended]] = -1
        fresh = begin(stepped[ended]) if np.any(ended) else None
        if fresh is not None:
            observations = fresh
    return [r for r in results if r is not None]


def run_autoreset(
    env: CoarseMapNavVectorEnv, agent: Agent, count: int, seed: int
) -> list[EpisodeResult]:
    """Step an env that replaces its own episodes (autoreset ``NEXT_STEP``), reset with
    ``seed``, until the first ``count`` episodes to begin have ended. The agent starts afresh
    in every slot that the env marks ``info["episode_started"]``; the k-th episode to begin
    (counting from 0, in slot order within a step) draws from
    ``numpy.random.default_rng([seed, k])``.

    Returns:
        The results of those episodes, the k-th to begin at k.
    """
    if env.autoreset_mode != AutoresetMode.NEXT_STEP:
        raise ValueError("run_autoreset needs a vector env with autoreset_mode NEXT_STEP")
    observations, info = env.reset(seed=seed)
    agent.reset(env.coarse_map, env.num_envs)
    begun = 0
    running = np.full(env.num_envs, -1)  # the k of each slot's episode
    results: list[EpisodeResult | None] = [None] * count
    while any(r is None for r in results):
        started = np.flatnonzero(info["episode_started"])
        if started.size:
            ks = np.arange(begun, begun + started.size)
            agent.start(
                started,
                info["goal_cell"][started],
                [np.random.default_rng([seed, int(k)]) for k in ks],
            )
            running[started] = ks
            begun += started.size
        actions = agent.act(observations, np.ones(env.num_envs, dtype=bool))
        observations, _, terminated, truncated, info = env.step(actions)
        for slot in np.flatnonzero(terminated | truncated):
            episode = env.sim.episodes[slot]
            if running[slot] < count and episode is not None:
                results[running[slot]] = _result(episode, env, info, int(slot))
    return [r for r in results if r is not None]


def _result(episode: Episode, env: CoarseMapNavVectorEnv, info: dict, slot: int) -> EpisodeResult:
    """The result of ``episode``, which just ended in ``slot``."""
    return EpisodeResult(
        episode=episode,
        success=bool(info["success"][slot]),
        spl=float(info["spl"][slot]),
        steps=int(env.sim.steps[slot]),
        path_length=float(info["path_length"][slot]),
        final_distance=float(info["distance_to_goal"][slot]),
    )
