"""Run a batch of episodes of one house and MPP with one agent, all episodes in lockstep so that
each filter kernel launch serves the whole batch."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cmn_taichi.agents.base import Agent
from cmn_taichi.env import EnvConfig, Episode, NavigationEnv, Pose
from cmn_taichi.evaluation.metrics import spl
from cmn_taichi.evaluation.worlds import World
from cmn_taichi.maps.coarse import OccupancyMap


@dataclass
class EpisodeResult:
    episode: Episode
    success: bool
    steps: int
    path_length: float  # [m]
    final_distance: float  # [m] to the goal
    trajectory: list[Pose] = field(default_factory=list)
    final_belief: np.ndarray | None = None

    @property
    def spl(self) -> float:
        return spl(self.success, self.episode.shortest_path_length, self.path_length)


def run_batch(
    world: World,
    coarse_map: OccupancyMap,
    episodes: list[Episode],
    agent: Agent,
    rng: np.random.Generator,
    config: EnvConfig = EnvConfig(),
    keep_trajectories: bool = False,
) -> list[EpisodeResult]:
    envs = [NavigationEnv(world.space, coarse_map, config, world.geodesic) for _ in episodes]
    observations = [
        env.reset(options={"episode": e})[0] for env, e in zip(envs, episodes, strict=True)
    ]
    goal_cells = [tuple(int(v) for v in coarse_map.spec.world_to_cell(*e.goal)) for e in episodes]
    agent.reset(coarse_map, goal_cells, rng)
    trajectories = [[e.start] for e in episodes]
    active = np.ones(len(episodes), dtype=bool)
    success = np.zeros(len(episodes), dtype=bool)
    beliefs: list[np.ndarray | None] = [None] * len(episodes)
    while np.any(active):
        actions = agent.act(observations, active)
        for b in np.flatnonzero(active):
            observations[b], _, terminated, truncated, info = envs[b].step(int(actions[b]))
            if keep_trajectories:
                trajectories[b].append(info["pose"])
            if terminated or truncated:
                active[b] = False
                success[b] = terminated
                if keep_trajectories and hasattr(agent, "belief"):
                    beliefs[b] = agent.belief()[b]
    return [
        EpisodeResult(
            episode=e,
            success=bool(success[b]),
            steps=envs[b].steps,
            path_length=envs[b].path_length,
            final_distance=envs[b].distance_to_goal(),
            trajectory=trajectories[b] if keep_trajectories else [],
            final_belief=beliefs[b],
        )
        for b, e in enumerate(episodes)
    ]
