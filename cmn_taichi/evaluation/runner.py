"""Run a set of episodes of one house and MPP with one agent, all in lockstep through the
vector environment, so that every sensor call and filter launch serves the whole batch."""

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
    rng: np.random.Generator,
    recorders: Sequence[Recorder] = (),
) -> list[EpisodeResult]:
    """Run ``episodes`` (one per environment of ``env``, whose autoreset must be disabled) to
    their ends with ``agent``, whose own draws come from ``rng``."""
    if env.autoreset_mode != AutoresetMode.DISABLED:
        raise ValueError("run_episodes needs a vector env with autoreset_mode DISABLED")
    observations, info = env.reset(options={"episodes": list(episodes)})
    agent.reset(env.coarse_map, info["goal_cell"], rng)
    for recorder in recorders:
        recorder.reset(observations, info, agent)
    active = np.ones(len(episodes), dtype=bool)
    while np.any(active):
        actions = agent.act(observations, active)
        stepped = np.flatnonzero(active)
        observations, _, terminated, truncated, info = env.step(actions)
        ended = np.flatnonzero((terminated | truncated) & active)
        active[ended] = False
        for recorder in recorders:
            recorder.record(observations, info, agent, actions, stepped, ended)
    return [
        EpisodeResult(
            episode=e,
            success=bool(info["success"][b]),
            spl=float(info["spl"][b]),
            steps=int(env.sim.steps[b]),
            path_length=float(info["path_length"][b]),
            final_distance=float(info["distance_to_goal"][b]),
        )
        for b, e in enumerate(episodes)
    ]
