"""The robot's three actions and four headings (paper V-A), and how a local grid turns between
the robot's frame and the map's: the base that the simulator, the filters and the planner share.

Headings count counter-clockwise from east: 0 = east, 1 = north, 2 = west, 3 = south. On a grid
(row 0 north, column 0 west) a step along heading h moves by ``STEP[h] = (d_row, d_col)``.
An egocentric local grid has the robot's forward direction at its top row.
"""

from __future__ import annotations

import numpy as np

MOVE_FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2
ACTIONS = (MOVE_FORWARD, TURN_LEFT, TURN_RIGHT)
ACTION_NAMES = ("move_forward", "turn_left", "turn_right")

EAST, NORTH, WEST, SOUTH = 0, 1, 2, 3
STEP = np.array([(0, 1), (-1, 0), (0, -1), (1, 0)], dtype=np.int64)  # (d_row, d_col) per heading
UNIT_VECTOR = np.array([(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)])  # world (x, y)


def heading_index(degrees: float, what: str = "--pose") -> int:
    """The heading (0 east, 1 north, 2 west, 3 south) of ``degrees`` counter-clockwise from
    east (a multiple of 90 in [-360, 360]), as options and records give it; ``what`` names it
    in the error.

    Raises:
        CmnError: not one of the four headings.
    """
    from cmn_taichi.errors import CmnError

    quarter = degrees / 90.0
    if not (np.isfinite(quarter) and abs(quarter) <= 4 and abs(quarter - round(quarter)) <= 1e-6):
        raise CmnError(
            f"the robot faces one of four headings (0, 90, 180 or 270 degrees); {what} gives "
            f"{degrees:g}"
        )
    return int(round(quarter)) % 4


def quarter_turns(actions) -> np.ndarray:
    """(B,) int64 quarter turns counter-clockwise of (B,) ``actions``: +1 turn_left, -1
    turn_right, 0 anything else (a step, or no action)."""
    actions = np.asarray(actions)
    return (actions == TURN_LEFT).astype(np.int64) - (actions == TURN_RIGHT)


def egocentric_to_map(local: np.ndarray, heading) -> np.ndarray:
    """Rotate an egocentric grid (forward at the top) into the map frame (north at the top).

    ``local`` is (..., n, n) with one ``heading``, or (B, n, n) with (B,) headings.
    """
    return _rotate(local, heading, lambda h: h - NORTH)


def map_to_egocentric(local: np.ndarray, heading) -> np.ndarray:
    """Rotate a map-frame grid (north at the top) so the robot's forward is at the top.

    ``local`` is (..., n, n) with one ``heading``, or (B, n, n) with (B,) headings.
    """
    return _rotate(local, heading, lambda h: NORTH - h)


def _rotate(local: np.ndarray, heading, quarter_turns) -> np.ndarray:
    heading = np.asarray(heading)
    if heading.ndim == 0:
        return np.rot90(local, k=quarter_turns(int(heading)), axes=(-2, -1))
    out = np.empty_like(local)
    for h in range(4):
        chosen = heading == h
        out[chosen] = np.rot90(local[chosen], k=quarter_turns(h), axes=(-2, -1))
    return out
