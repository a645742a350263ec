"""Property-based tests (Hypothesis): map files of any content and option values of any text
either load as what they hold or are refused with a CmnError, never another exception."""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from cmn_taichi.cli.common import integer, mpp_list, number, parse_xy
from cmn_taichi.errors import CmnError
from cmn_taichi.maps.io import load_map

SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _folder(tmp_path: Path) -> Path:
    """A fresh folder for one example, inside the test's own `tmp_path` (which pytest prunes):
    Hypothesis runs many examples in one call of the test, so `tmp_path` alone is shared."""
    return Path(tempfile.mkdtemp(dir=tmp_path))


@SETTINGS
@given(
    hnp.arrays(
        np.uint8, hnp.array_shapes(min_dims=2, max_dims=2, max_side=12), elements=st.integers(0, 1)
    )
)
def test_a_0_1_grid_comes_back_as_it_was_or_is_refused_for_having_no_free_cell(tmp_path, grid):
    path = _folder(tmp_path) / "grid.npy"
    for stored in (grid, grid.astype(bool), grid.astype(np.float32)):
        np.save(path, stored)
        if not (grid == 0).any():
            with pytest.raises(CmnError, match="no free cell"):
                load_map(path, meters_per_cell=0.3)
            continue
        occupancy = load_map(path, meters_per_cell=0.3)
        np.testing.assert_array_equal(occupancy.grid, grid)
        assert occupancy.spec.shape == grid.shape and occupancy.spec.cell_size == 0.3


@SETTINGS
@given(
    hnp.arrays(
        st.sampled_from([np.float64, np.float16, np.int16, np.uint8, np.int64, np.bool_]),
        hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=5),
    )
)
def test_any_numeric_array_loads_or_is_refused(tmp_path, array):
    path = _folder(tmp_path) / "any.npy"
    try:
        np.save(path, array)
    except (ValueError, OverflowError):
        return
    try:
        occupancy = load_map(path, meters_per_cell=0.25)
    except CmnError:
        return
    assert occupancy.grid.ndim == 2 and set(np.unique(occupancy.grid)) <= {0, 1}
    assert (occupancy.grid == 0).any()


@SETTINGS
@given(st.binary(max_size=200), st.sampled_from([".npy", ".png", ".yaml"]))
def test_any_bytes_in_a_map_file_are_refused_in_our_words(tmp_path, data, suffix):
    path = _folder(tmp_path) / f"map{suffix}"
    path.write_bytes(data)
    try:
        load_map(path, meters_per_cell=0.3)
    except CmnError:
        pass


@SETTINGS
@given(
    st.dictionaries(
        st.sampled_from(["origin_x", "origin_y", "cell_size", "rows", "cols", "other"]),
        st.one_of(st.floats(allow_nan=True), st.integers(-5, 20), st.text(max_size=3), st.none()),
    )
)
def test_any_sidecar_places_the_grid_it_describes_or_is_refused(tmp_path, grid_fields):
    folder = _folder(tmp_path)
    grid = np.zeros((4, 5), np.uint8)
    np.save(folder / "m.npy", grid)
    (folder / "m.json").write_text(json.dumps({"grid": grid_fields}))
    try:
        occupancy = load_map(folder / "m.npy")
    except CmnError:
        return
    spec = occupancy.spec
    assert spec.shape == (4, 5) and spec.cell_size > 0 and math.isfinite(spec.cell_size)
    assert math.isfinite(spec.origin_x) and math.isfinite(spec.origin_y)


@SETTINGS
@given(
    st.floats(allow_nan=True),
    st.floats(1e-3, 1.0),
    st.integers(1, 400),
    st.integers(1, 400),
    st.sampled_from([0, 1]),
)
def test_any_ros_yaml_reads_as_map_server_would_or_is_refused(
    tmp_path, resolution, thresh, h, w, negate
):
    from PIL import Image

    folder = _folder(tmp_path)
    pixels = np.full((min(h, 6), min(w, 6)), 254, np.uint8)
    Image.fromarray(pixels, mode="L").save(folder / "m.pgm")
    (folder / "m.yaml").write_text(
        f"image: m.pgm\nresolution: {resolution}\norigin: [1.0, 2.0, 0.0]\nnegate: {negate}\n"
        f"occupied_thresh: {thresh}\nfree_thresh: {thresh / 2}\n"
    )
    try:
        occupancy = load_map(folder / "m.yaml")
    except CmnError:
        return
    assert math.isfinite(resolution) and resolution > 0
    assert occupancy.spec.cell_size == pytest.approx(resolution)


@SETTINGS
@given(st.text(max_size=12), st.one_of(st.none(), st.floats(-10, 10)), st.booleans())
def test_a_number_option_is_a_finite_value_in_its_range_or_a_usage_error(text, low, low_open):
    parse = number(low, None if low is None else low + 5.0, low_open=low_open)
    try:
        value = parse(text)
    except argparse.ArgumentTypeError:
        return
    assert math.isfinite(value) and value == float(text)
    if low is not None:
        assert (value > low if low_open else value >= low) and value <= low + 5.0


@SETTINGS
@given(st.text(max_size=10), st.integers(-5, 5))
def test_an_integer_option_is_a_whole_number_in_its_range_or_a_usage_error(text, low):
    try:
        value = integer(low, low + 10)(text)
    except argparse.ArgumentTypeError:
        return
    assert value == int(text) and low <= value <= low + 10


@SETTINGS
@given(st.lists(st.one_of(st.floats(allow_nan=True), st.text(max_size=4)), max_size=4))
def test_an_mpp_list_is_positive_finite_and_without_repeats_or_a_usage_error(items):
    text = ",".join(str(v) for v in items)
    try:
        values = mpp_list(text)
    except argparse.ArgumentTypeError:
        return
    assert values and all(math.isfinite(v) and v > 0 for v in values)
    assert len(set(values)) == len(values)


@SETTINGS
@given(st.text(max_size=16))
def test_a_point_option_is_two_finite_numbers_or_a_cmn_error(text):
    try:
        point = parse_xy(text, "--anchor")
    except CmnError:
        return
    assert len(point) == 2 and all(math.isfinite(v) for v in point)
