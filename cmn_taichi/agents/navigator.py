"""The navigator of paper IV: an occupancy source, a localizer and the planner. The location
estimate's shortest path to the goal gives the heuristic vector, the lookahead tree the action.
CMN, RMN and MCSE are configurations of it (:func:`cmn_taichi.agents.make_agent`)."""

from __future__ import annotations

import numpy as np

from cmn_taichi.actions import ACTIONS, MOVE_FORWARD
from cmn_taichi.agents.base import AgentState
from cmn_taichi.agents.localizer import Localizer
from cmn_taichi.agents.occupancy import OccupancySource
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.planning.planner import GoalPlanner


class Navigator:
    """Localize, then plan towards the goal from the location estimate, for B episodes."""

    def __init__(self, occupancy: OccupancySource, localizer: Localizer, tree_depth: int = 2):
        self.occupancy, self.localizer, self.tree_depth = occupancy, localizer, tree_depth

    def reset(self, coarse_map: OccupancyMap, goal_cells: np.ndarray, rng: np.random.Generator):
        self.rng, self.batch = rng, len(goal_cells)
        self.localizer.reset(coarse_map, self.batch, rng)
        self.planner = GoalPlanner(
            self.localizer.map.grid, self.localizer.cells(goal_cells), self.tree_depth
        )
        self.last_actions = np.full(self.batch, -1)
        self.estimates = np.full((self.batch, 2), -1, dtype=np.int64)
        self.local_occupancy: np.ndarray | None = None

    def act(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        headings = np.asarray(observations["heading"])
        moved = (self.last_actions == MOVE_FORWARD) & active
        if np.any(moved):
            self.localizer.predict(headings, moved)
        self.local_occupancy = self.occupancy(observations, active)
        self.localizer.correct(self.local_occupancy)

        actions = np.full(self.batch, MOVE_FORWARD)
        lost, planned, next_cells = [], [], []
        for b in np.flatnonzero(active):
            estimate = self.localizer.estimate(b)
            self.estimates[b] = estimate
            next_cell = self.planner.next_cell(b, estimate)
            if next_cell is None:
                # The estimate is at the goal cell, yet the robot is not at the goal: start the
                # belief afresh from the observation and move at random (the authors' code).
                lost.append(b)
                actions[b] = self.rng.choice(ACTIONS)
            else:
                planned.append(b)
                next_cells.append(next_cell)
        if planned:
            actions[planned] = self.planner.actions(
                self.estimates[planned], np.array(next_cells), headings[planned]
            )
        self.localizer.restart(np.array(lost, dtype=np.int64))
        self.last_actions = actions
        return actions

    def state(self) -> AgentState:
        return AgentState(
            belief=self.localizer.belief(),
            belief_spec=self.localizer.map.spec,
            estimates=self.estimates.copy(),
            local_occupancy=self.local_occupancy,
        )
