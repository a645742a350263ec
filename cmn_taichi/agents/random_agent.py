"""RND: uniformly random actions, to show that the tasks are not trivial."""

from __future__ import annotations

import numpy as np

from cmn_taichi.actions import ACTIONS
from cmn_taichi.agents.base import AgentState
from cmn_taichi.maps.coarse import OccupancyMap


class RandomAgent:
    def reset(self, coarse_map: OccupancyMap, goal_cells: np.ndarray, rng: np.random.Generator):
        self.batch, self.rng = len(goal_cells), rng

    def act(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        return self.rng.choice(ACTIONS, size=self.batch)

    def state(self) -> AgentState:
        return AgentState()
