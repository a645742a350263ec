"""scripts/error_persistence.py's bookkeeping on worked examples: which cells a prediction
marks, and how errors pair up from step to step."""

import numpy as np
import pytest
from helpers import script_module


@pytest.fixture(scope="module")
def persistence():
    return script_module("error_persistence")


def test_a_cell_is_occupied_where_most_of_its_pixels_are(persistence):
    # pixel p lies in cell floor((p + 0.5) * 3 / 32): rows 0-10, 11-20 and 21-31
    prediction = np.zeros((32, 32), np.float32)
    prediction[0:6, 0:11] = 0.9  # 6 of cell (0, 0)'s 11 rows: 66 of 121 pixels
    prediction[11:16, 11:21] = 0.9  # 5 of cell (1, 1)'s 10 rows: half, not most
    prediction[21:32, 21:32] = 0.4  # rounds to free
    expected = np.zeros((3, 3), bool)
    expected[0, 0] = True
    np.testing.assert_array_equal(persistence.predicted_cells(prediction), expected)


def test_errors_pair_up_by_world_cell_and_by_what_the_step_did(persistence):
    a, b = ((5, 5), 0), ((5, 6), 0)
    episode = [
        ({(0, 0): True, (0, 1): False}, a),
        ({(0, 0): True, (0, 1): True}, a),  # a forward step within the cell
        ({(0, 0): False, (0, 1): True, (9, 9): True}, b),  # into the next cell
    ]
    result = persistence.summarise([episode])
    assert result["cell_steps"] == 7 and result["error_rate"] == pytest.approx(5 / 7)
    # wrong before: (0,0) W->W, (0,0) W->R, (0,1) W->W; right before: (0,1) R->W
    assert result["all"]["pairs"] == 4
    assert result["all"]["p_wrong_after_wrong"] == pytest.approx(2 / 3)
    assert result["all"]["p_wrong_after_right"] == 1.0
    assert result["same cell"]["pairs"] == 2 and result["new cell"]["pairs"] == 2
    assert result["new cell"]["p_wrong_after_wrong"] == 0.5
    # runs: (0,0) two steps, (0,1) two steps (to the end), (9,9) one
    assert result["mean_error_run"] == pytest.approx(5 / 3)
    assert result["errors_lasting_3_or_more"] == 0.0
