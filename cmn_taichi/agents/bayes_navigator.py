"""CMN and RMN: a belief on a map, its argmax as the location estimate, the shortest path from
there to the goal as the heuristic, the tree planner for the action (paper IV-C, IV-D, V-C).

CMN keeps its belief directly on the coarse map with the "noisy" transition (eq. 1, p ~ U[0, 1]
drawn at every forward step). RMN rescales the coarse map to the true size with the privileged
MPP (cells of one forward step), moves the belief deterministically (p = 1) and compares the
observation, upsampled to the same scale, with the rescaled map.
"""

from __future__ import annotations

import cv2
import numpy as np

from cmn_taichi.agents.base import AgentConfig
from cmn_taichi.filter.headings import egocentric_to_map
from cmn_taichi.filter.kernels import BatchBayesFilter
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.planning.shortest_path import ShortestPaths
from cmn_taichi.planning.tree_planner import ACTIONS, MOVE_FORWARD, heuristic_vector, plan_action


class BayesNavigator:
    """The CMN agent (``rescale=False``) or the RMN baseline (``rescale=True``)."""

    def __init__(self, config: AgentConfig = AgentConfig(), rescale: bool = False):
        self.config = config
        self.rescale = rescale

    def reset(
        self, coarse_map: OccupancyMap, goal_cells: list[tuple[int, int]], rng: np.random.Generator
    ) -> None:
        self.rng = rng
        self.batch = len(goal_cells)
        self.coarse_cell_size = coarse_map.spec.cell_size
        if self.rescale:
            self.map, self.goal_cells = rescale_map(
                coarse_map, goal_cells, self.config.forward_step
            )
        else:
            self.map, self.goal_cells = coarse_map, [tuple(g) for g in goal_cells]
        self.filter = BatchBayesFilter(
            self.map.grid, self.batch, w_obs=self.config.w_obs, w_trans=self.config.w_trans
        )
        paths: dict[tuple[int, int], ShortestPaths] = {}
        for goal in self.goal_cells:
            if goal not in paths:
                paths[goal] = ShortestPaths(self.map.grid, goal)
        self.paths = [paths[g] for g in self.goal_cells]
        self.last_actions = np.full(self.batch, -1)
        self.estimates: list[tuple[int, int]] = [(-1, -1)] * self.batch

    def act(self, observations: list[dict], active: np.ndarray) -> np.ndarray:
        headings = np.array([o["heading"] for o in observations])
        moved = (self.last_actions == MOVE_FORWARD) & active
        if np.any(moved):
            p = np.ones(self.batch) if self.rescale else self.rng.uniform(0.0, 1.0, self.batch)
            self.filter.predict(headings, np.where(moved, p, 0.0))
        self.filter.correct(self._local_occupancy(observations))
        belief = self.filter.belief()

        actions = np.full(self.batch, MOVE_FORWARD)
        lost = []
        for b in np.flatnonzero(active):
            estimate = self._argmax(belief[b])
            self.estimates[b] = estimate
            next_cell = self.paths[b].next_cell(estimate)
            if next_cell is None:  # at the goal cell (or cut off from it), yet not at the goal
                lost.append(b)
                actions[b] = self.rng.choice(ACTIONS)
                continue
            h = heuristic_vector(estimate, next_cell)
            actions[b] = plan_action(int(headings[b]), h, self.config.tree_depth)
        self.filter.reset_to_likelihood(np.array(lost, dtype=np.int64))
        self.last_actions = actions
        return actions

    def belief(self) -> np.ndarray:
        """(B, H, W) current beliefs (on the rescaled map for RMN)."""
        return self.filter.belief()

    def _local_occupancy(self, observations: list[dict]) -> np.ndarray:
        """The observations turned into the map frame (and, for RMN, to the map's scale)."""
        local = np.stack(
            [egocentric_to_map(o["grid"], o["heading"]).astype(np.float32) for o in observations]
        )
        if not self.rescale:
            return local
        size = self._rescaled_observation_size(local.shape[-1])
        return np.stack(
            [cv2.resize(crop, (size, size), interpolation=cv2.INTER_NEAREST) for crop in local]
        )

    def _rescaled_observation_size(self, n: int) -> int:
        """n coarse cells span n * MPP metres: that many rescaled cells, made odd."""
        factor = self.coarse_cell_size / self.map.spec.cell_size
        return 2 * int(round(n * factor / 2)) + 1

    def _argmax(self, belief: np.ndarray) -> tuple[int, int]:
        """The most probable cell, ties broken at random (paper IV-D)."""
        flat = belief.ravel()
        best = np.flatnonzero(flat == flat.max())
        index = best[0] if best.size == 1 else self.rng.choice(best)
        return tuple(int(v) for v in np.unravel_index(index, belief.shape))


def rescale_map(
    coarse_map: OccupancyMap, goal_cells: list[tuple[int, int]], cell_size: float
) -> tuple[OccupancyMap, list[tuple[int, int]]]:
    """The coarse map resized (nearest neighbour) to cells of about ``cell_size`` metres, and
    each goal cell's centre on it."""
    factor = coarse_map.spec.cell_size / cell_size
    rows = max(1, int(round(coarse_map.grid.shape[0] * factor)))
    cols = max(1, int(round(coarse_map.grid.shape[1] * factor)))
    grid = cv2.resize(coarse_map.grid, (cols, rows), interpolation=cv2.INTER_NEAREST)
    spec = GridSpec(
        coarse_map.spec.origin_x,
        coarse_map.spec.origin_y,
        coarse_map.spec.cell_size * coarse_map.grid.shape[0] / rows,
        rows,
        cols,
    )
    goals = []
    for row, col in goal_cells:
        x, y = coarse_map.spec.cell_to_world(row, col)
        goals.append(tuple(int(v) for v in spec.world_to_cell(x, y)))
    return OccupancyMap(grid, spec), goals
