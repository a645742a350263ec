"""Geodesic (shortest-path) distance on the navigable grid, for episode sampling and SPL.

Dijkstra on a 16-neighbourhood (the 8 king moves and the 8 knight moves), which keeps the error
against the true any-angle shortest path under 3 % in open space (8 neighbours alone: up to 8 %).
A move is allowed only where every cell its straight segment crosses is navigable.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from cmn_taichi.grid import GridSpec

# (d_row, d_col, cells the segment crosses besides its ends); the reverse moves are implied.
_MOVES = (
    (0, 1, ()),
    (1, 0, ()),
    (1, 1, ((0, 1), (1, 0))),
    (1, -1, ((0, -1), (1, 0))),
    (1, 2, ((0, 1), (1, 1))),
    (2, 1, ((1, 0), (1, 1))),
    (1, -2, ((0, -1), (1, -1))),
    (2, -1, ((1, 0), (1, -1))),
)


class GeodesicDistance:
    """Shortest-path distances [m] over the navigable cells of one grid."""

    def __init__(self, navigable: np.ndarray, spec: GridSpec):
        self.spec = spec
        self.navigable = navigable.astype(bool)
        rows, cols = navigable.shape
        index = np.full(navigable.shape, -1, dtype=np.int64)
        index[self.navigable] = np.arange(int(self.navigable.sum()))
        self._index = index
        sources, targets, lengths = [], [], []
        padded = np.pad(self.navigable, 2, constant_values=False)

        def shifted(dr: int, dc: int) -> np.ndarray:
            return padded[2 + dr : 2 + dr + rows, 2 + dc : 2 + dc + cols]

        for dr, dc, crossed in _MOVES:
            ok = self.navigable & shifted(dr, dc)
            for cr, cc in crossed:
                ok &= shifted(cr, cc)
            r, c = np.nonzero(ok)
            sources.append(index[r, c])
            targets.append(index[r + dr, c + dc])
            lengths.append(np.full(len(r), np.hypot(dr, dc) * spec.cell_size))
        n = int(self.navigable.sum())
        s, t, w = np.concatenate(sources), np.concatenate(targets), np.concatenate(lengths)
        self._graph = csr_matrix((w, (s, t)), shape=(n, n))

    def distance_field(self, x: float, y: float) -> np.ndarray:
        """Distance [m] from world point (x, y) to every cell; inf where unreachable.

        Raises:
            ValueError: (x, y) is not on a navigable cell.
        """
        node = self._node(x, y)
        dist = dijkstra(self._graph, directed=False, indices=node)
        field = np.full(self.navigable.shape, np.inf)
        field[self.navigable] = dist
        return field

    def distance(self, start: tuple[float, float], goal: tuple[float, float]) -> float:
        """Geodesic distance [m] between two world points (inf if no path)."""
        field = self.distance_field(*goal)
        row, col = self.spec.world_to_cell(*start)
        if not (self.spec.contains(row, col) and self.navigable[row, col]):
            raise ValueError(f"start {start} is not navigable")
        return float(field[row, col])

    def _node(self, x: float, y: float) -> int:
        row, col = self.spec.world_to_cell(x, y)
        if not self.spec.contains(row, col) or self._index[row, col] < 0:
            raise ValueError(f"point ({x:.2f}, {y:.2f}) is not navigable")
        return int(self._index[row, col])
