"""Shortest paths to the goal on a coarse map, for the global heuristic (paper IV-D).

The paper runs A* from the location estimate to the goal at every step. The goal is fixed for an
episode, so one Dijkstra search outward from the goal (SciPy's) gives the cost-to-go of every
cell at once; following it downhill from any cell is a shortest (A*-optimal) path. Moves are
8-connected (diagonals cost sqrt 2) and never cut the corner of an occupied cell, or
4-connected, as the authors' code searches.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

# (d_row, d_col) of the 8 moves; straight moves first so that ties prefer them
MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1), (-1, 1), (1, 1), (1, -1), (-1, -1))
_COSTS = tuple(float(np.hypot(dr, dc)) for dr, dc in MOVES)


class ShortestPaths:
    """Cost-to-go from every free cell of ``coarse_map`` to ``goal`` (inf where cut off), over
    ``connectivity`` (4 or 8) moves."""

    def __init__(self, coarse_map: np.ndarray, goal: tuple[int, int], connectivity: int = 8):
        if connectivity not in (4, 8):
            raise ValueError(f"connectivity is 4 or 8, not {connectivity}")
        self.moves = MOVES[:connectivity]
        self.free = coarse_map == 0
        self.goal = (int(goal[0]), int(goal[1]))
        if not self._is_free(*self.goal):
            raise ValueError(f"goal cell {self.goal} is not free on the map")
        self.cost_to_go = self._dijkstra()

    def reachable(self, cell: tuple[int, int]) -> bool:
        return bool(np.isfinite(self.cost_to_go[cell]))

    def next_cell(self, cell: tuple[int, int]) -> tuple[int, int] | None:
        """The cell after ``cell`` on a shortest path to the goal (None at the goal or when cut
        off)."""
        cell = (int(cell[0]), int(cell[1]))
        if cell == self.goal or not self.reachable(cell):
            return None
        best, best_cost = None, self.cost_to_go[cell]
        for (dr, dc), step in zip(self.moves, _COSTS, strict=False):
            nr, nc = cell[0] + dr, cell[1] + dc
            if self._can_move(cell[0], cell[1], dr, dc):
                cost = step + self.cost_to_go[nr, nc]
                if cost < best_cost - 1e-9 or best is None and cost <= best_cost + 1e-9:
                    best, best_cost = (nr, nc), cost
        return best

    def path(self, cell: tuple[int, int]) -> list[tuple[int, int]]:
        """The whole shortest path from ``cell`` to the goal (empty when cut off)."""
        if not self.reachable(cell):
            return []
        path = [(int(cell[0]), int(cell[1]))]
        while path[-1] != self.goal:
            step = self.next_cell(path[-1])
            assert step is not None  # every reachable cell but the goal has one downhill
            path.append(step)
        return path

    def _is_free(self, r: int, c: int) -> bool:
        rows, cols = self.free.shape
        return 0 <= r < rows and 0 <= c < cols and bool(self.free[r, c])

    def _can_move(self, r: int, c: int, dr: int, dc: int) -> bool:
        if not self._is_free(r + dr, c + dc):
            return False
        return dr == 0 or dc == 0 or (self._is_free(r + dr, c) and self._is_free(r, c + dc))

    def _dijkstra(self) -> np.ndarray:
        """Cost-to-go of every cell: moves are symmetric, so it is the distance from the goal,
        which one run of SciPy's Dijkstra over the graph of allowed moves gives."""
        rows, cols = self.free.shape
        padded = np.pad(self.free, 1, constant_values=False)

        def free_at(dr: int, dc: int) -> np.ndarray:
            return padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]

        index = np.arange(rows * cols).reshape(rows, cols)
        sources, targets, lengths = [], [], []
        for (dr, dc), step in zip(self.moves, _COSTS, strict=False):
            allowed = self.free & free_at(dr, dc)
            if dr != 0 and dc != 0:  # a diagonal move never cuts an occupied corner
                allowed &= free_at(dr, 0) & free_at(0, dc)
            r, c = np.nonzero(allowed)
            sources.append(index[r, c])
            targets.append(index[r + dr, c + dc])
            lengths.append(np.full(len(r), step))
        graph = csr_matrix(
            (np.concatenate(lengths), (np.concatenate(sources), np.concatenate(targets))),
            shape=(rows * cols, rows * cols),
        )
        cost = dijkstra(graph, directed=True, indices=index[self.goal])
        return cost.reshape(rows, cols)
