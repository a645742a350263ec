"""RND: uniformly random actions, to show that the tasks are not trivial."""

from __future__ import annotations

import numpy as np

from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.planning.tree_planner import ACTIONS


class RandomAgent:
    def reset(
        self, coarse_map: OccupancyMap, goal_cells: list[tuple[int, int]], rng: np.random.Generator
    ) -> None:
        self.batch, self.rng = len(goal_cells), rng

    def act(self, observations: list[dict], active: np.ndarray) -> np.ndarray:
        return self.rng.choice(ACTIONS, size=self.batch)
