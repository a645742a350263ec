"""Maps whose walls do not run along their axes: the walls' direction found on generated houses'
maps turned by known angles (turned by OpenCV, not by the code under test), the map turned back
with poses mapping between the frames, a ROS map's yaw read and written as map_server defines
it, and a robot on a deskewed SLAM map stepping along its walls."""

import json
import math

import cv2
import numpy as np
import pytest

from cmn_taichi.cli import main
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.maps.deskew import FrameTurn, deskew, wall_direction
from cmn_taichi.maps.io import load_map, save_map
from cmn_taichi.maps.ros import read_ros_map, write_ros_map
from cmn_taichi.sim.world import load_world

ANGLES = (0.0, 1.0, 3.0, 7.5, 12.0, 20.0, 33.0, 44.0, -17.0, -30.0)


def _turned_by_opencv(grid: np.ndarray, degrees: float) -> np.ndarray:
    """``grid`` on a canvas wide enough for any turn, turned counter-clockwise (as seen with
    row 0 at the top, so counter-clockwise with y up too) about the canvas centre; outside is
    occupied."""
    pad = max(grid.shape) // 2
    canvas = cv2.copyMakeBorder(grid, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=1)
    centre = (canvas.shape[1] / 2, canvas.shape[0] / 2)
    matrix = cv2.getRotationMatrix2D(centre, degrees, 1.0)
    size = (canvas.shape[1], canvas.shape[0])
    return cv2.warpAffine(canvas, matrix, size, flags=cv2.INTER_NEAREST, borderValue=1)


def _signed_gap(a: float, b: float) -> float:
    """a - b on the circle of directions modulo 90 degrees."""
    return (a - b + 45.0) % 90.0 - 45.0


@pytest.fixture(scope="module")
def houses():
    return {name: load_world(name).metric.grid for name in ("test_00", "test_03", "test_07")}


@pytest.mark.parametrize("degrees", ANGLES)
def test_the_walls_direction_of_a_turned_house_is_found_within_half_a_degree(houses, degrees):
    """The target is 2 degrees; on these maps (0.05 m cells) it comes within 0.5."""
    for grid in houses.values():
        found = wall_direction(_turned_by_opencv(grid, degrees))
        assert abs(_signed_gap(found, degrees)) < 0.5, (degrees, found)


def test_the_direction_holds_on_a_noisy_map_as_slam_makes_them(houses):
    """SLAM maps have speckle in free space and gaps in their walls: 2 % of the free cells
    flipped occupied and 15 % of the occupied cells flipped free, then turned by 23 degrees."""
    rng = np.random.default_rng(0)
    for grid in houses.values():
        noisy = grid.copy()
        noisy[(grid == 0) & (rng.random(grid.shape) < 0.02)] = 1
        noisy[(grid == 1) & (rng.random(grid.shape) < 0.15)] = 0
        found = wall_direction(_turned_by_opencv(noisy, 23.0))
        assert abs(_signed_gap(found, 23.0)) < 2.0, found


def test_a_map_without_walls_has_direction_zero():
    assert wall_direction(np.zeros((5, 5), np.uint8)) == 0.0


def test_turns_compose_and_invert():
    a = FrameTurn(30.0, (1.0, -2.0))
    b = FrameTurn(-12.5, (0.3, 4.0))
    x, y = np.array([0.0, 1.5, -3.0]), np.array([2.0, -1.0, 0.25])
    np.testing.assert_allclose(a.from_original(*a.to_original(x, y)), (x, y), atol=1e-12)
    both = a.then(b)
    np.testing.assert_allclose(both.to_original(x, y), b.to_original(*a.to_original(x, y)))
    assert FrameTurn.from_dict(json.loads(json.dumps(both.to_dict()))) == both
    # a quarter turn by hand: (1, 0) goes to (0, 1), then shifted
    assert np.allclose(FrameTurn(90.0, (5.0, 0.0)).to_original(1.0, 0.0), (5.0, 1.0))


def test_a_deskewed_map_holds_the_house_where_its_turn_says(houses):
    """The house's map tilted by 20 degrees, then deskewed: at random points of the house,
    the deskewed map (read at the point moved through both turns) agrees with the house's own
    map, but for cells along the walls that the two nearest-neighbour turns shift."""
    house = load_world("test_00").metric
    tilted = deskew(house, -20.0)
    assert abs(wall_direction(tilted.grid) - 20.0) < 0.5
    straight = deskew(OccupancyMap(tilted.grid, tilted.spec))
    assert abs(straight.turn.angle_deg - 20.0) < 0.5
    spec = house.spec
    rng = np.random.default_rng(1)
    x = rng.uniform(spec.origin_x, spec.origin_x + spec.cols * spec.cell_size, 4000)
    y = rng.uniform(spec.origin_y - spec.rows * spec.cell_size, spec.origin_y, 4000)
    tx, ty = straight.turn.from_original(*tilted.turn.from_original(x, y))

    def value(occupancy, x, y):
        s = occupancy.spec
        col = np.floor((x - s.origin_x) / s.cell_size).astype(int)
        row = np.floor((s.origin_y - y) / s.cell_size).astype(int)
        return occupancy.grid[row, col]

    assert np.mean(value(house, x, y) == value(straight, tx, ty)) > 0.97


def test_a_ros_yaw_is_the_lower_left_corners_heading(tmp_path):
    """A 1 x 2 map of 1 m cells, its lower-left corner at (10, 20), yaw a quarter turn: its
    grid runs north from the corner, so the centre of its second column lies at (9.5, 21.5)
    (worked by hand); written back, the yaml says the same origin."""
    from PIL import Image

    Image.fromarray(np.array([[254, 0]], np.uint8), mode="L").save(tmp_path / "m.pgm")
    yaw = math.pi / 2
    (tmp_path / "m.yaml").write_text(
        f"image: m.pgm\nresolution: 1.0\norigin: [10.0, 20.0, {yaw!r}]\n"
    )
    occupancy = read_ros_map(tmp_path / "m.yaml")
    assert occupancy.spec == GridSpec(10.0, 21.0, 1.0, 1, 2)
    np.testing.assert_allclose(occupancy.turn.to_original(11.5, 20.5), (9.5, 21.5))
    written = write_ros_map(occupancy, tmp_path / "again")[0].read_text()
    origin = [float(v) for v in written.split("origin: [")[1].split("]")[0].split(",")]
    np.testing.assert_allclose(origin, [10.0, 20.0, yaw], atol=1e-12)
    save_map(occupancy, tmp_path / "ours")  # the .npy's sidecar keeps the turn as well
    assert load_map(tmp_path / "ours.npy").turn == occupancy.turn


@pytest.fixture(scope="module")
def tilted_map(tmp_path_factory):
    """test_00's metric map turned by 20 degrees, as a ROS map of a SLAM run would lie."""
    folder = tmp_path_factory.mktemp("tilted")
    tilted = deskew(load_world("test_00").metric, -20.0)
    write_ros_map(OccupancyMap(tilted.grid, tilted.spec), folder / "slam")
    return folder / "slam.yaml"


def _moves(record) -> np.ndarray:
    """The directions [deg] of the forward steps that moved the robot their whole 0.15 m (not
    slid), in the map's frame."""
    poses = np.array([step["pose"][:2] for step in record["trajectory"]])
    steps = np.diff(poses, axis=0)
    whole = np.isclose(np.hypot(*steps.T), 0.15, atol=1e-6)
    return np.degrees(np.arctan2(steps[whole, 1], steps[whole, 0]))


def test_a_robot_on_a_deskewed_slam_map_steps_along_its_walls(tilted_map, tmp_path, capsys):
    """On the map whose walls run at 20 degrees: with --deskew every whole forward step runs
    along the walls (20 degrees modulo 90, in the map's frame, where its record puts it);
    without, along the map's axes."""
    argv = ["navigate", "--metric-map", str(tilted_map), "--task", "CG", "--mpp", "0.5"]
    argv += ["--no-figures", "--json"]
    for deskewed, along in ((True, 20.0), (False, 0.0)):
        out = tmp_path / str(deskewed)
        assert main([*argv, *(["--deskew"] if deskewed else []), "--out", str(out)]) == 0
        (record,) = json.loads(capsys.readouterr().out)["episodes"]
        moves = _moves(record)
        assert len(moves) > 5
        assert np.all(np.abs([_signed_gap(m, along) for m in moves]) < 0.5), moves


def test_deskew_is_refused_without_a_metric_map(tmp_path, capsys):
    assert main(["navigate", "test_00", "--deskew", "--out", str(tmp_path)]) == 2
    assert "--deskew turns a metric map" in capsys.readouterr().err
    with pytest.raises(CmnError, match="--deskew turns a metric map"):
        from cmn_taichi.sim.world_spec import WorldSpec

        WorldSpec("test_00", deskew=True)


def test_a_coarse_map_goes_only_with_a_world_on_its_axes(tilted_map, tmp_path, capsys):
    """maps --metric --deskew writes coarse maps on the turned axes, carrying the turn: handed
    to a deskewed world of the same map they run; to the map as it was read, refused (the
    robot's four headings would not be the map's)."""
    out = tmp_path / "maps"
    assert (
        main(["maps", str(tilted_map), "--metric", "--deskew", "--mpp", "0.5", "--out", str(out)])
        == 0
    )
    coarse = str(out / "coarse_0.5.npy")
    argv = ["navigate", "--metric-map", str(tilted_map), "--coarse-map", coarse, "--task", "CG"]
    argv += ["--no-figures", "--out", str(tmp_path / "nav")]
    assert main([*argv, "--deskew"]) == 0
    capsys.readouterr()
    assert main([*argv, "--force"]) == 2
    assert "is turned by +20" in capsys.readouterr().err
