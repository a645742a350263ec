"""The rules that refuse a ROS map, tried on real maps made by others where they are at hand:
the maps of ros-navigation/navigation2 (``nav2_bringup/maps``, ``nav2_system_tests/maps``,
``tools/smoother_benchmarking/maps``, ``nav2_costmap_2d/test/map``) in the folder that
``CMN_REAL_MAPS`` names. They are not ours to ship, so without that folder these tests skip;
``test_ros.py`` and ``test_wrong_input.py`` hold the same rules on hand-written maps."""

import os
from pathlib import Path

import pytest

from cmn_taichi.errors import CmnError
from cmn_taichi.maps.io import load_map

FOLDER = Path(os.environ.get("CMN_REAL_MAPS", "/nonexistent"))
MAPS = sorted(FOLDER.rglob("*.yaml")) if FOLDER.is_dir() else []


@pytest.mark.skipif(not MAPS, reason="no real ROS maps at hand (set CMN_REAL_MAPS)")
@pytest.mark.parametrize("path", MAPS, ids=[p.name for p in MAPS])
def test_a_real_ros_map_reads_or_is_refused_for_what_it_is(path):
    """Every map of a real occupancy grid reads; the speed masks of nav2 (``mode: scale`` with
    ``free_thresh: 0``: no pixel can be free) are refused as maps with no free cell, which they
    are for a robot, and a yaml whose image is not beside it as not found."""
    try:
        occupancy = load_map(path)
    except CmnError as exc:
        assert "has no free cell" in str(exc) or "not found" in str(exc), exc
        return
    assert occupancy.grid.size > 0 and occupancy.free_fraction > 0
