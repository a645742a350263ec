"""The planner of paper IV-D for a batch of slots on one map: the shortest path from the
location estimate to the goal gives the heuristic vector, the lookahead tree the action."""

from __future__ import annotations

import numpy as np

from cmn_taichi.planning.shortest_path import ShortestPaths
from cmn_taichi.planning.tree_planner import heuristic_vector, plan_actions


class GoalPlanner:
    """Actions towards one goal cell per slot on ``grid`` (1 = occupied), for ``batch`` slots
    whose goals are set as their episodes begin (:meth:`set_goals`); the heuristic path over
    ``connectivity`` moves."""

    def __init__(self, grid: np.ndarray, batch: int, tree_depth: int = 2, connectivity: int = 8):
        self.grid, self.tree_depth, self.connectivity = grid, tree_depth, connectivity
        self._by_goal: dict[tuple[int, int], ShortestPaths] = {}  # episodes often share a goal
        self.paths: list[ShortestPaths | None] = [None] * batch

    def set_goals(self, slots: np.ndarray, goal_cells: np.ndarray) -> None:
        """The episodes beginning in ``slots`` (K,) head for ``goal_cells`` (K, 2)."""
        for slot, cell in zip(slots, goal_cells, strict=True):
            goal = (int(cell[0]), int(cell[1]))
            if goal not in self._by_goal:
                self._by_goal[goal] = ShortestPaths(self.grid, goal, self.connectivity)
            self.paths[slot] = self._by_goal[goal]

    def next_cell(self, slot: int, estimate: tuple[int, int]) -> tuple[int, int] | None:
        """The next cell on a shortest path from ``estimate`` to ``slot``'s goal; None at the
        goal cell, or where no path leads to it."""
        paths = self.paths[slot]
        if paths is None:
            raise ValueError(f"slot {slot} has no goal; set it first")
        return paths.next_cell(estimate)

    def actions(self, estimates: np.ndarray, next_cells: np.ndarray, headings: np.ndarray):
        """(B,) the tree planner's actions of robots believed at (B, 2) ``estimates``, facing
        ``headings``, whose shortest paths continue to ``next_cells``."""
        return plan_actions(headings, heuristic_vector(estimates, next_cells), self.tree_depth)
