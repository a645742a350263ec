"""Shortest paths against brute force, and the tree planner on worked examples."""

import itertools

import numpy as np
import pytest
from scipy.sparse import lil_matrix
from scipy.sparse.csgraph import dijkstra

from cmn_taichi.actions import EAST, MOVE_FORWARD, NORTH, SOUTH, TURN_LEFT, TURN_RIGHT, WEST
from cmn_taichi.planning.shortest_path import ShortestPaths
from cmn_taichi.planning.tree_planner import heuristic_vector, leaf_displacement, plan_action


def _scipy_cost_to_go(free: np.ndarray, goal) -> np.ndarray:
    """Oracle: the same 8-connected, no-corner-cutting graph solved by SciPy's Dijkstra."""
    rows, cols = free.shape
    graph = lil_matrix((rows * cols, rows * cols))
    for r, c in itertools.product(range(rows), range(cols)):
        for dr, dc in itertools.product((-1, 0, 1), repeat=2):
            nr, nc = r + dr, c + dc
            if (dr, dc) == (0, 0) or not (0 <= nr < rows and 0 <= nc < cols):
                continue
            if not (free[r, c] and free[nr, nc] and free[r, nc] and free[nr, c]):
                continue
            graph[r * cols + c, nr * cols + nc] = np.hypot(dr, dc)
    return dijkstra(graph.tocsr(), indices=goal[0] * cols + goal[1]).reshape(rows, cols)


def test_cost_to_go_matches_scipy_on_random_maps():
    rng = np.random.default_rng(5)
    for _ in range(3):
        grid = (rng.random((14, 17)) < 0.3).astype(np.uint8)
        grid[3, 4] = 0
        paths = ShortestPaths(grid, (3, 4))
        np.testing.assert_allclose(paths.cost_to_go, _scipy_cost_to_go(grid == 0, (3, 4)))
        for cell in zip(*np.nonzero(np.isfinite(paths.cost_to_go)), strict=True):
            path = paths.path(cell)
            assert path[0] == tuple(cell) and path[-1] == (3, 4)
            length = sum(np.hypot(a[0] - b[0], a[1] - b[1]) for a, b in itertools.pairwise(path))
            assert length == pytest.approx(paths.cost_to_go[cell])


def test_unreachable_and_blocked_goal():
    grid = np.zeros((3, 5), np.uint8)
    grid[:, 2] = 1
    paths = ShortestPaths(grid, (1, 0))
    assert not paths.reachable((1, 4)) and paths.next_cell((1, 4)) is None
    assert paths.path((1, 4)) == []
    with pytest.raises(ValueError, match="not free"):
        ShortestPaths(grid, (0, 2))


def test_heuristic_vector_is_a_unit_vector_in_world_axes():
    np.testing.assert_allclose(heuristic_vector((5, 5), (4, 5)), [0, 1])  # north
    np.testing.assert_allclose(heuristic_vector((5, 5), (5, 6)), [1, 0])  # east
    np.testing.assert_allclose(heuristic_vector((5, 5), (6, 4)), [-(0.5**0.5), -(0.5**0.5)])


def test_leaf_displacement():
    np.testing.assert_allclose(leaf_displacement(EAST, (MOVE_FORWARD, MOVE_FORWARD)), [2, 0])
    np.testing.assert_allclose(leaf_displacement(EAST, (TURN_LEFT, MOVE_FORWARD)), [0, 1])
    np.testing.assert_allclose(leaf_displacement(NORTH, (TURN_RIGHT, MOVE_FORWARD)), [1, 0])
    np.testing.assert_allclose(leaf_displacement(SOUTH, (TURN_LEFT, TURN_LEFT)), [0, 0])


@pytest.mark.parametrize(
    ("heading", "h", "expected"),
    [
        (EAST, (1, 0), MOVE_FORWARD),
        (EAST, (0, 1), TURN_LEFT),
        (EAST, (0, -1), TURN_RIGHT),
        (EAST, (-1, 0), TURN_LEFT),  # behind: turn (left wins the tie), then go
        (NORTH, (-1, 0), TURN_LEFT),
        (WEST, (0, 1), TURN_RIGHT),
        (EAST, (2**-0.5, 2**-0.5), MOVE_FORWARD),  # diagonal: the tie favours forward
    ],
)
def test_tree_planner_turns_towards_the_heuristic(heading, h, expected):
    assert plan_action(heading, np.array(h, dtype=float), depth=2) == expected


def test_deeper_trees_still_choose_forward_when_aligned():
    assert plan_action(NORTH, np.array([0.0, 1.0]), depth=3) == MOVE_FORWARD
    # with one step only forward moves the robot, so a depth-1 tree cannot turn
    assert plan_action(NORTH, np.array([1.0, 0.0]), depth=1) == MOVE_FORWARD
    assert plan_action(NORTH, np.array([1.0, 0.0]), depth=3) == TURN_RIGHT


def test_four_connected_paths_move_along_the_axes_only():
    """An open 4 x 4 room: from one corner to the other costs 6 straight moves when 4-connected
    (the authors' Dijkstra), 3 diagonals (3 sqrt 2) when 8-connected; every step of a
    4-connected path changes one coordinate by one."""
    from cmn_taichi.planning.shortest_path import ShortestPaths

    room = np.ones((6, 6), np.uint8)
    room[1:5, 1:5] = 0
    four = ShortestPaths(room, (4, 4), connectivity=4)
    eight = ShortestPaths(room, (4, 4))
    assert four.cost_to_go[1, 1] == pytest.approx(6.0)
    assert eight.cost_to_go[1, 1] == pytest.approx(3 * np.sqrt(2))
    path = four.path((1, 1))
    assert len(path) == 7
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in itertools.pairwise(path))
    with pytest.raises(ValueError, match="4 or 8"):
        ShortestPaths(room, (4, 4), connectivity=6)


def _oracle_action(heading: int, h: np.ndarray, depth: int) -> int:
    """The lookahead tree by brute force, on complex numbers: a heading is i^k, a forward step
    adds it, a left turn multiplies it by i; the first action of the earliest sequence in
    (forward, left, right) order whose displacement has the largest cosine with h (turns alone,
    which go nowhere, never win)."""
    target = complex(h[0], h[1])
    best, chosen = -np.inf, MOVE_FORWARD
    for actions in itertools.product((MOVE_FORWARD, TURN_LEFT, TURN_RIGHT), repeat=depth):
        facing, where = 1j**heading, 0j
        for action in actions:
            if action == MOVE_FORWARD:
                where += facing
            else:
                facing *= 1j if action == TURN_LEFT else -1j
        if abs(where) < 1e-12:
            continue
        cosine = (where.conjugate() * target).real / abs(where) / abs(target)
        if cosine > best + 1e-9:
            best, chosen = cosine, actions[0]
    return chosen


@pytest.mark.parametrize("depth", [1, 2, 3, 4])
def test_the_tree_planner_plans_at_its_depth(depth):
    """At every heading and 72 heuristic directions 5 degrees apart, the action is the brute
    force's at the same depth; and the depth matters: depths 2 and 3 choose differently for
    some directions at every heading (so --tree-depth 3 cannot silently plan at depth 2)."""
    angles = np.radians(np.arange(0, 360, 5) + 2.5)  # off the ties of exact diagonals
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    for heading in (EAST, NORTH, WEST, SOUTH):
        for h in directions:
            assert plan_action(heading, h, depth) == _oracle_action(heading, h, depth)
    if depth == 3:
        for heading in (EAST, NORTH, WEST, SOUTH):
            differ = sum(
                plan_action(heading, h, 2) != plan_action(heading, h, 3) for h in directions
            )
            assert differ >= 8, (heading, differ)


def test_ties_between_equally_short_next_cells_go_to_the_straight_move_then_north_first():
    """Worked by hand on an open 3 x 3 map. Goal (0, 2) from (1, 0): east to (1, 1) then
    north-east, or north-east to (0, 1) then east, both 1 + sqrt 2: the straight move wins.
    With 4 moves, goal (0, 1) from (1, 0): north then east, or east then north, both 2: the
    moves are tried north, east, south, west, so north wins."""
    free = np.zeros((3, 3), np.uint8)
    assert ShortestPaths(free, (0, 2)).next_cell((1, 0)) == (1, 1)
    assert ShortestPaths(free, (0, 1), connectivity=4).next_cell((1, 0)) == (0, 0)
    assert ShortestPaths(free, (0, 1), connectivity=4).next_cell((2, 2)) == (1, 2)  # N over W
