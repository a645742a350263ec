"""A house with its Habitat navmesh: ``maps`` and ``evaluate`` take navigable space and the coarse
maps from the navmesh (found beside the mesh, given, or alone), the coarse maps sampled as
``get_topdown_view`` samples, checked against plain geometry of the navmesh's known polygon."""

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import room_scene
from navmesh_files import Tile, square, write_navmesh

from cmn_taichi.cli import main

# The room's floor, 0.1 m in from its walls, in our frame; Habitat's z is our -y.
FLOOR = (0.1, 0.1, 3.9, 2.9)  # x0, y0, x1, y1
BOUNDS = ((-0.1, -0.02, -3.1), (4.1, 2.5, 0.1))  # the room's, in Habitat's frame


def _navmesh(path, shift=0.0):
    x0, y0, x1, y1 = FLOOR
    polygon = square(x0 + shift, -y1, x1 + shift, -y0, y=0.05)
    low, high = BOUNDS
    tile = Tile([polygon], bounds=((low[0] + shift, *low[1:]), (high[0] + shift, *high[1:])))
    return write_navmesh(path, [tile])


@pytest.fixture()
def room(tmp_path):
    """room.glb (z up, as Gibson's scans) with room.navmesh beside it."""
    mesh = tmp_path / "room.glb"
    room_scene(4.0, 3.0).export(mesh)
    _navmesh(tmp_path / "room.navmesh")
    return mesh


def _topdown(mpp: float) -> np.ndarray:
    """The free samples of get_topdown_view over the room's bounds: float32 steps from the
    bounds' minimum corner; free within 1 cm of the floor (the sampling height, the bounds'
    lowest, is 0.07 m under the floor)."""
    axes = []
    for lo, hi in ((BOUNDS[0][0], BOUNDS[1][0]), (BOUNDS[0][2], BOUNDS[1][2])):
        step, value, values = np.float32(mpp), np.float32(lo), []
        for _ in range(int((np.float32(hi) - np.float32(lo)) / step)):
            values.append(float(value))
            value = np.float32(value + step)
        axes.append(np.array(values))
    x, z = np.meshgrid(*axes)
    x0, y0, x1, y1 = FLOOR
    dx = np.maximum(0, np.maximum(x0 - x, x - x1))
    dz = np.maximum(0, np.maximum(-y1 - z, z + y0))
    return np.hypot(dx, dz) <= 0.01


def _maps(args, capsys) -> dict:
    assert main(["maps", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_maps_take_the_navmesh_beside_the_mesh(tmp_path, room, capsys):
    report = _maps([str(room), "--mpp", "0.3,0.5", "--out", str(tmp_path / "m")], capsys)
    assert "found beside room.glb" in report["navmesh"]
    assert "its only floor" in report["navmesh"]
    for mpp in (0.3, 0.5):
        coarse = np.load(tmp_path / "m" / f"coarse_{mpp:g}.npy")
        np.testing.assert_array_equal(coarse[1:-1, 1:-1], (~_topdown(mpp)).astype(np.uint8))
        assert coarse[0].all() and coarse[-1].all() and coarse[:, 0].all() and coarse[:, -1].all()
        placed = json.loads((tmp_path / "m" / f"coarse_{mpp:g}.json").read_text())["grid"]
        # the first sample, Habitat's bounds' minimum corner, is the first inner cell's centre
        assert placed["origin_x"] == pytest.approx(-0.1 - 1.5 * mpp, abs=1e-6)
        assert placed["origin_y"] == pytest.approx(3.1 + 1.5 * mpp, abs=1e-6)
    metric = np.load(tmp_path / "m" / "metric.npy")
    placed = json.loads((tmp_path / "m" / "metric.json").read_text())["grid"]
    rows, cols = np.nonzero(metric == 0)
    x = placed["origin_x"] + (cols + 0.5) * placed["cell_size"]
    y = placed["origin_y"] - (rows + 0.5) * placed["cell_size"]
    assert x.min() > 0.08 and x.max() < 3.92 and y.min() > 0.08 and y.max() < 2.92
    assert len(x) * placed["cell_size"] ** 2 == pytest.approx(3.8 * 2.8, rel=0.03)


def test_a_navmesh_alone_gives_the_same_coarse_maps(tmp_path, room, capsys):
    _maps([str(room), "--mpp", "0.4", "--out", str(tmp_path / "a")], capsys)
    navmesh = tmp_path / "room.navmesh"
    report = _maps([str(navmesh), "--mpp", "0.4", "--out", str(tmp_path / "b")], capsys)
    assert report["up_axis"] is None and "room.navmesh (given)" in report["navmesh"]
    np.testing.assert_array_equal(
        np.load(tmp_path / "a" / "coarse_0.4.npy"), np.load(tmp_path / "b" / "coarse_0.4.npy")
    )


def test_no_navmesh_cuts_navigable_space_out_of_the_mesh(tmp_path, room, capsys):
    report = _maps(
        [str(room), "--no-navmesh", "--mpp", "0.4", "--out", str(tmp_path / "m")], capsys
    )
    assert report["navmesh"] is None
    # the mesh's table is an obstacle; the navmesh's floor runs under it
    assert (
        report["metric"]["free_fraction"]
        < 0.9
        * _maps([str(room), "--mpp", "0.4", "--out", str(tmp_path / "n")], capsys)["metric"][
            "free_fraction"
        ]
    )


def test_a_navmesh_off_the_mesh_is_refused_in_one_line(tmp_path, room):
    far = _navmesh(tmp_path / "far.navmesh", shift=50.0)
    out = subprocess.run(
        [sys.executable, "-m", "cmn_taichi", "maps", str(room), "--navmesh", str(far)]
        + ["--out", str(tmp_path / "m")],
        capture_output=True,
        text=True,
    )
    assert out.returncode != 0
    errors = [line for line in out.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "does not lie on mesh" in errors[0]
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "m").exists()


@pytest.mark.slow
def test_evaluate_runs_on_the_navmesh(tmp_path, room, capsys):
    out = tmp_path / "run"
    args = ["evaluate", str(room), "--task", "CG", "--method", "cmn,rnd"]
    args += ["--mpp", "0.3", "--episodes", "3", "--out", str(out), "--json"]
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "navigable space from the navmesh" in captured.err
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 6
    x0, y0, x1, y1 = FLOOR
    for record in records:
        for x, y in (record["start"][:2], record["goal"]):
            assert x0 - 0.01 <= x <= x1 + 0.01 and y0 - 0.01 <= y <= y1 + 0.01


def test_navigate_runs_on_the_navmesh(tmp_path, room, capsys):
    args = ["navigate", str(room), "--task", "CG", "--mpp", "0.5", "--no-figures"]
    assert main([*args, "--json", "--out", str(tmp_path / "nav")]) == 0
    captured = capsys.readouterr()
    assert "room.navmesh (found beside room.glb)" in captured.err
    record = json.loads(captured.out)["episodes"][0]
    x0, y0, x1, y1 = FLOOR
    for x, y in (record["start"][:2], record["goal"]):
        assert x0 - 0.01 <= x <= x1 + 0.01 and y0 - 0.01 <= y <= y1 + 0.01
