"""The global heuristic vector and the k-step lookahead tree planner (paper IV-D)."""

from __future__ import annotations

import itertools

import numpy as np

from cmn_taichi.filter.headings import UNIT_VECTOR

MOVE_FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2
ACTIONS = (MOVE_FORWARD, TURN_LEFT, TURN_RIGHT)
ACTION_NAMES = ("move_forward", "turn_left", "turn_right")


def heuristic_vector(cell: tuple[int, int], next_cell: tuple[int, int]) -> np.ndarray:
    """h = s_1 - s as a unit vector in the world frame (x east, y north)."""
    d_row, d_col = next_cell[0] - cell[0], next_cell[1] - cell[1]
    h = np.array([d_col, -d_row], dtype=np.float64)  # row grows southwards
    return h / np.linalg.norm(h)


def leaf_displacement(heading: int, actions: tuple[int, ...]) -> np.ndarray:
    """Where a sequence of actions takes the robot, relative to where it stands (in steps)."""
    position = np.zeros(2)
    for action in actions:
        if action == MOVE_FORWARD:
            position = position + UNIT_VECTOR[heading]
        else:
            heading = (heading + (1 if action == TURN_LEFT else -1)) % 4
    return position


def plan_action(heading: int, heuristic: np.ndarray, depth: int = 2) -> int:
    """The first action of the leaf, among the |A|^depth of the lookahead tree, whose
    displacement is most aligned (cosine) with ``heuristic``. Ties go to the earlier sequence in
    (forward, left, right) order, so they favour moving forward. Leaves that do not move
    (turns only) are never chosen."""
    best_action, best_score = MOVE_FORWARD, -np.inf
    for actions in itertools.product(ACTIONS, repeat=depth):
        displacement = leaf_displacement(heading, actions)
        norm = np.linalg.norm(displacement)
        if norm == 0:
            continue
        score = float(displacement @ heuristic) / norm
        if score > best_score + 1e-9:
            best_action, best_score = actions[0], score
    return best_action
