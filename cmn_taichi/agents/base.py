"""The agent interface: a batch of episodes on one coarse map, stepped in lockstep."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cmn_taichi.maps.coarse import OccupancyMap

METHODS = ("cmn", "rmn", "rnd")


@dataclass(frozen=True)
class AgentConfig:
    """Defaults from the paper and the authors' code (DESIGN.md)."""

    w_obs: float = 2.0  # weight of the measurement log-likelihood in eq. 3
    w_trans: float = 1.0  # weight of the predictive log-belief in eq. 3
    tree_depth: int = 2  # k of the lookahead tree (3^k leaves)
    forward_step: float = 0.15  # [m] RMN rescales the map to cells of one step


class Agent(Protocol):
    def reset(
        self, coarse_map: OccupancyMap, goal_cells: list[tuple[int, int]], rng: np.random.Generator
    ) -> None:
        """Start a batch of episodes on ``coarse_map``, one goal cell (marked on the map) each."""

    def act(self, observations: list[dict], active: np.ndarray) -> np.ndarray:
        """Actions (B,) for the batch; ``active`` marks the episodes still running. Each
        observation holds ``heading`` and ``grid`` (egocentric local occupancy)."""


def make_agent(method: str, config: AgentConfig = AgentConfig()) -> Agent:
    """The agent for ``method``: ``cmn``, ``rmn`` or ``rnd``."""
    from cmn_taichi.agents.bayes_navigator import BayesNavigator
    from cmn_taichi.agents.random_agent import RandomAgent

    if method == "cmn":
        return BayesNavigator(config, rescale=False)
    if method == "rmn":
        return BayesNavigator(config, rescale=True)
    if method == "rnd":
        return RandomAgent()
    raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
