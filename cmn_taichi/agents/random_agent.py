"""RND: uniformly random actions, to show that the tasks are not trivial."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cmn_taichi.actions import ACTIONS, MOVE_FORWARD
from cmn_taichi.agents.base import AgentState
from cmn_taichi.maps.coarse import OccupancyMap


class RandomAgent:
    def reset(self, coarse_map: OccupancyMap, batch: int) -> None:
        self.batch = batch
        self.rngs: list[np.random.Generator | None] = [None] * batch

    def start(
        self, slots: np.ndarray, goal_cells: np.ndarray, rngs: Sequence[np.random.Generator]
    ) -> None:
        for slot, rng in zip(slots, rngs, strict=True):
            self.rngs[slot] = rng

    def act(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        actions = np.full(self.batch, MOVE_FORWARD)
        for b in np.flatnonzero(active):  # one draw per step of each running episode
            rng = self.rngs[b]
            assert rng is not None  # a running slot was started
            actions[b] = rng.choice(ACTIONS)
        return actions

    def state(self) -> AgentState:
        return AgentState()
