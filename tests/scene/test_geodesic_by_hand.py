"""Geodesic distances worked out by hand on grids of a few cells, where the 16-neighbourhood
(king and knight moves), the 8 king moves alone and the 4 rook moves give different answers,
and where a knight move would cut a corner."""

import numpy as np

from cmn_taichi.grid import GridSpec
from cmn_taichi.scene.geodesic import GeodesicDistance

CELL = 0.05  # [m]
R2, R5 = np.sqrt(2.0), np.sqrt(5.0)


def _field_from(navigable, row, col):
    spec = GridSpec(0.0, navigable.shape[0] * CELL, CELL, *navigable.shape)
    geodesic = GeodesicDistance(navigable, spec)
    return geodesic.distance_field(*spec.cell_to_world(row, col)) / CELL  # in cells


def test_every_cell_of_an_open_5_x_5_grid_is_one_or_two_equal_moves_from_its_centre():
    """From the centre every cell is one move (rook, king or knight), or two equal ones in a
    line (2 and 2 sqrt 2): the distance is the straight line. The eight knight cells tell the
    neighbourhoods apart: sqrt 5 = 2.236 cells with knight moves, 1 + sqrt 2 = 2.414 with king
    moves alone, 3 with rook moves; the diagonal cells: sqrt 2 with king moves, 2 without. Each
    of the sixteen moves (the eight listed and their reverses) is needed for some cell."""
    expected = np.array(
        [
            [2 * R2, R5, 2, R5, 2 * R2],
            [R5, R2, 1, R2, R5],
            [2, 1, 0, 1, 2],
            [R5, R2, 1, R2, R5],
            [2 * R2, R5, 2, R5, 2 * R2],
        ]
    )
    field = _field_from(np.ones((5, 5), bool), 2, 2)
    np.testing.assert_allclose(field, expected, rtol=0, atol=1e-9)


def test_no_knight_move_passes_a_blocked_cell_it_crosses():
    """A 3 x 3 grid whose centre is blocked: every king and knight move from a ring cell to
    another crosses the centre (a knight move (1, 2) crosses the cells (0, 1) and (1, 1) of its
    way), so the only way is around the ring, one rook move at a time: from the north-west
    corner, 3 cells to the knight cells (1, 2) and (2, 1), where a corner-cutting knight move
    would take sqrt 5."""
    navigable = np.ones((3, 3), bool)
    navigable[1, 1] = False
    expected = np.array([[0, 1, 2], [1, np.inf, 3], [2, 3, 4]])
    np.testing.assert_allclose(_field_from(navigable, 0, 0), expected, rtol=0, atol=1e-9)
