"""The global heuristic vector and the k-step lookahead tree planner (paper IV-D)."""

from __future__ import annotations

import functools
import itertools

import numpy as np

from cmn_taichi.actions import ACTIONS, MOVE_FORWARD, TURN_LEFT, UNIT_VECTOR


def heuristic_vector(cell, next_cell) -> np.ndarray:
    """h = s_1 - s as a unit vector in the world frame (x east, y north).

    ``cell`` and ``next_cell`` are (row, col), or (B, 2) arrays of them; h is (2,) or (B, 2).
    """
    step = np.asarray(next_cell, dtype=np.float64) - np.asarray(cell, dtype=np.float64)
    h = np.stack([step[..., 1], -step[..., 0]], axis=-1)  # row grows southwards
    return h / np.linalg.norm(h, axis=-1, keepdims=True)


def leaf_displacement(heading: int, actions: tuple[int, ...]) -> np.ndarray:
    """Where a sequence of actions takes the robot, relative to where it stands (in steps)."""
    position = np.zeros(2)
    for action in actions:
        if action == MOVE_FORWARD:
            position = position + UNIT_VECTOR[heading]
        else:
            heading = (heading + (1 if action == TURN_LEFT else -1)) % 4
    return position


@functools.cache
def tree_leaves(depth: int) -> tuple[np.ndarray, np.ndarray]:
    """The |A|^depth leaves of the lookahead tree in (forward, left, right) order: their first
    actions (L,) and their displacements from the root for each heading (4, L, 2), in steps
    (x east, y north)."""
    sequences = list(itertools.product(ACTIONS, repeat=depth))
    displacements = np.array(
        [[leaf_displacement(heading, actions) for actions in sequences] for heading in range(4)]
    )
    return np.array([actions[0] for actions in sequences]), displacements


@functools.cache
def _tree(depth: int) -> tuple[np.ndarray, np.ndarray]:
    """The leaves' first actions (L,) and the unit directions of their displacements from each
    heading (4, L, 2), NaN for leaves that do not move."""
    first_actions, displacements = tree_leaves(depth)
    norms = np.linalg.norm(displacements, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        directions = np.where(norms > 0, displacements / norms, np.nan)
    return first_actions, directions


def plan_actions(headings: np.ndarray, heuristics: np.ndarray, depth: int = 2) -> np.ndarray:
    """For each robot, the first action of the leaf of the lookahead tree (|A|^depth leaves)
    whose displacement is most aligned (cosine) with its heuristic vector.

    Args:
        headings: (B,) the robots' headings.
        heuristics: (B, 2) unit heuristic vectors.

    Ties go to the earlier leaf in (forward, left, right) order, so they favour moving forward;
    leaves that do not move (turns only) are never chosen.
    """
    first_actions, directions = _tree(depth)
    headings = np.asarray(headings, dtype=np.int64)
    best = np.full(len(headings), -np.inf)
    chosen = np.full(len(headings), MOVE_FORWARD)
    for leaf in range(len(first_actions)):
        direction = directions[headings, leaf]
        score = direction[:, 0] * heuristics[:, 0] + direction[:, 1] * heuristics[:, 1]
        better = score > best + 1e-9  # False for leaves that do not move (NaN)
        best = np.where(better, score, best)
        chosen = np.where(better, first_actions[leaf], chosen)
    return chosen


def plan_action(heading: int, heuristic: np.ndarray, depth: int = 2) -> int:
    """:func:`plan_actions` for one robot."""
    return int(plan_actions(np.array([heading]), np.asarray(heuristic)[None], depth)[0])
