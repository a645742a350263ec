"""The four discrete headings and how egocentric grids turn into the map frame.

Headings count counter-clockwise from east: 0 = east, 1 = north, 2 = west, 3 = south. On a grid
(row 0 north, column 0 west) a step along heading h moves by ``STEP[h] = (d_row, d_col)``.
An egocentric local grid has the robot's forward direction at its top row.
"""

from __future__ import annotations

import numpy as np

EAST, NORTH, WEST, SOUTH = 0, 1, 2, 3
STEP = np.array([(0, 1), (-1, 0), (0, -1), (1, 0)], dtype=np.int64)  # (d_row, d_col) per heading
UNIT_VECTOR = np.array([(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)])  # world (x, y)


def egocentric_to_map(local: np.ndarray, heading: int) -> np.ndarray:
    """Rotate an egocentric grid (forward at the top) into the map frame (north at the top)."""
    return np.rot90(local, k=heading - NORTH, axes=(-2, -1))


def map_to_egocentric(local: np.ndarray, heading: int) -> np.ndarray:
    """Rotate a map-frame grid (north at the top) so the robot's forward is at the top."""
    return np.rot90(local, k=NORTH - heading, axes=(-2, -1))
