"""ROS map_server maps: a hand-written map read as map_server reads it, ours written and read
back identical, a metric map as a 2-D world."""

import numpy as np
import pytest
from PIL import Image

from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.maps.io import load_map, save_map
from cmn_taichi.maps.ros import read_ros_map, write_ros_map
from cmn_taichi.sim.world import World


def _write(folder, pixels, **meta):
    Image.fromarray(np.asarray(pixels, np.uint8), mode="L").save(folder / "map.pgm")
    fields = {"image": "map.pgm", "resolution": 0.05, "origin": "[-1.0, 2.0, 0.0]", **meta}
    text = "".join(f"{key}: {value}\n" for key, value in fields.items())
    (folder / "map.yaml").write_text(text)
    return folder / "map.yaml"


def test_a_hand_written_map_reads_as_map_server_reads_it(tmp_path):
    # white free, black occupied, mid grey unknown (counts as occupied); 2 rows x 3 columns
    path = _write(
        tmp_path, [[254, 0, 205], [254, 254, 100]], occupied_thresh=0.65, free_thresh=0.196
    )
    occupancy = read_ros_map(path)
    np.testing.assert_array_equal(occupancy.grid, [[0, 1, 1], [0, 0, 1]])
    # the origin is the lower-left pixel's corner: the top-left corner lies two rows above it
    assert occupancy.spec == GridSpec(-1.0, 2.1, 0.05, 2, 3)
    negated = _write(tmp_path, [[0, 254, 50], [0, 0, 155]], negate=1)
    np.testing.assert_array_equal(read_ros_map(negated).grid, [[0, 1, 1], [0, 0, 1]])


def test_ours_round_trip_through_yaml_and_pgm(tmp_path):
    rng = np.random.default_rng(0)
    grid = (rng.random((23, 31)) < 0.3).astype(np.uint8)
    occupancy = OccupancyMap(grid, GridSpec(-3.25, 7.5, 0.3, 23, 31))
    write_ros_map(occupancy, tmp_path / "coarse_0.3")
    back = load_map(tmp_path / "coarse_0.3.yaml")
    np.testing.assert_array_equal(back.grid, grid)
    assert back.spec.origin_x == occupancy.spec.origin_x
    assert back.spec.origin_y == pytest.approx(occupancy.spec.origin_y, abs=1e-12)
    assert (back.spec.cell_size, back.spec.shape) == (0.3, (23, 31))
    assert {p.suffix for p in save_map(occupancy, tmp_path / "all")} == {
        ".npy", ".png", ".json", ".yaml", ".pgm"
    }  # fmt: skip


@pytest.mark.parametrize(
    ("meta", "message"),
    [({"origin": "[0.0, 0.0, .inf]"}, "origin must be finite"), ({"resolution": -1}, "positive")],
)
def test_bad_ros_maps_are_refused(tmp_path, meta, message):
    path = _write(tmp_path, [[254, 0]], **meta)
    with pytest.raises(CmnError, match=message):
        read_ros_map(path)
    (tmp_path / "map.pgm").write_bytes(b"not an image")
    with pytest.raises(CmnError, match="cannot read"):
        read_ros_map(_write_yaml_only(tmp_path))


def _write_yaml_only(folder):
    (folder / "map.yaml").write_text("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    return folder / "map.yaml"


def test_a_metric_map_is_a_world_whose_obstacles_grow_by_the_robot_radius():
    grid = np.zeros((40, 60), np.uint8)
    grid[:, 30] = 1  # a one-cell wall ...
    grid[18:22, 30] = 0  # ... with a 0.2 m gap
    metric = OccupancyMap(grid, GridSpec(0.0, 2.0, 0.05, 40, 60))
    grown = World.from_metric_map("m", metric, inflate=0.1)
    # grown by 0.1 m on both sides, the 0.2 m gap closes; the larger side is navigable
    navigable = grown.space.navigable
    assert navigable[:, :29].any() != navigable[:, 32:].any()
    bare = World.from_metric_map("m", metric, inflate=0.0)
    assert bare.space.navigable.sum() == (grid == 0).sum()  # one piece through the gap
    assert bare.mesh is None and bare.coarse_map(0.3).grid.shape[0] > 2
    with pytest.raises(CmnError, match="no free cell"):
        World.from_metric_map("full", OccupancyMap(np.ones_like(grid), metric.spec), 0.1)
