"""``python -m cmn_taichi maps``: files written, numbers reported, bad input refused cleanly."""

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import drawing_sheet, flatten, room_scene, two_room_drawing

from cmn_taichi.cli import main


@pytest.fixture()
def room_file(tmp_path):
    path = tmp_path / "room.ply"
    flatten(room_scene(4.0, 3.0)).export(path)
    return path


def test_maps_writes_npy_png_json_and_reports_them(tmp_path, room_file, capsys):
    out = tmp_path / "maps"
    status = main(["maps", str(room_file), "--mpp", "0.3,0.5", "--out", str(out), "--json"])
    assert status == 0
    report = json.loads(capsys.readouterr().out)
    assert report["up_axis"] == "z"
    assert set(report["coarse"]) == {"0.3", "0.5"}
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        f"{stem}{suffix}"
        for stem in ("metric", "coarse_0.3", "coarse_0.5")
        for suffix in (".npy", ".png", ".json", ".yaml", ".pgm")
    )
    coarse = np.load(out / "coarse_0.3.npy")
    assert list(coarse.shape) == report["coarse"]["0.3"]["shape"]
    assert report["coarse"]["0.3"]["free_fraction"] == pytest.approx(np.mean(coarse == 0))
    assert coarse[0].all() and coarse[:, 0].all()  # the occupied border

    # the map reads back through the same command, with its placement from the sidecar
    assert main(["maps", str(out / "coarse_0.3.png"), "--json"]) == 0
    inspected = json.loads(capsys.readouterr().out)
    assert inspected["grid"] == report["coarse"]["0.3"]["grid"]


def test_maps_refuses_to_overwrite_without_force(tmp_path, room_file, capsys):
    out = tmp_path / "maps"
    assert main(["maps", str(room_file), "--mpp", "0.4", "--out", str(out)]) == 0
    before = (out / "metric.npy").read_bytes()
    assert main(["maps", str(room_file), "--mpp", "0.4", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "metric.npy").read_bytes() == before
    assert main(["maps", str(room_file), "--mpp", "0.4", "--out", str(out), "--force"]) == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["maps", "missing.glb", "--out", "x"], "not found"),
        (["maps", "no_such_house", "--out", "x"], "no house named"),
        (["maps", "{room}", "--out", "{tmp}/o", "--threshold", "1.5"], "threshold"),
        (["maps", "{bad}", "--out", "{tmp}/o"], "cannot read mesh"),
        (["maps", "{theirs}"], "--mpp"),
    ],
)
def test_bad_input_is_one_error_line(tmp_path, room_file, capsys, args, message):
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"\x00\xff garbage")
    theirs = tmp_path / "theirs.npy"  # a map made elsewhere: no sidecar
    np.save(theirs, np.zeros((4, 4)))
    args = [a.format(room=room_file, tmp=tmp_path, bad=bad, theirs=theirs) for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and message in err[0]


def test_entry_point_help_and_no_traceback(tmp_path):
    run = [sys.executable, "-m", "cmn_taichi"]
    helped = subprocess.run([*run, "--help"], capture_output=True, text=True, check=True)
    for command in ("houses", "maps"):
        assert command in helped.stdout
    subprocess.run([*run, "maps", "--help"], capture_output=True, text=True, check=True)
    failed = subprocess.run(
        [*run, "maps", str(tmp_path / "none.ply"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert failed.returncode == 2
    assert "Traceback" not in failed.stderr and failed.stderr.startswith("error:")


def test_maps_point_sampling_anchor_and_area_options(tmp_path, room_file, capsys):
    from cmn_taichi.maps.io import load_map

    args = ["maps", str(room_file), "--mpp", "0.3", "--json"]
    assert main([*args, "--out", str(tmp_path / "point")]) == 0
    point = json.loads(capsys.readouterr().out)
    assert main([*args, "--anchor=-0.2,3.3", "--out", str(tmp_path / "anchored")]) == 0
    capsys.readouterr()
    anchored = load_map(tmp_path / "anchored" / "coarse_0.3.npy")
    # the first sample point, the centre of the first cell inside the border, is the anchor
    assert anchored.spec.cell_to_world(1, 1) == pytest.approx((-0.2, 3.3))
    area = [*args, "--coarse-method", "area", "--threshold", "0.5"]
    assert main([*area, "--out", str(tmp_path / "area")]) == 0
    assert json.loads(capsys.readouterr().out)["coarse"] != point["coarse"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--threshold", "0.3"], "--coarse-method area"),
        (["--coarse-method", "area", "--anchor", "0,0"], "--coarse-method point"),
        (["--anchor", "1,x"], "--anchor must be X,Y"),
        (["--anchor", "2.0,1.0"], "north-west"),  # inside the room
        (["--coarse-method", "area", "--threshold", "1.5"], "threshold"),
    ],
)
def test_bad_coarse_map_options_are_one_error_line(tmp_path, room_file, capsys, extra, message):
    out = tmp_path / "maps"
    assert main(["maps", str(room_file), "--mpp", "0.3", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_maps_from_a_metric_ros_map_and_evaluate_on_it(tmp_path, room_file, capsys, taichi_cpu):
    # the room's own metric map, written as a ROS map, is the metric map of a 2-D world
    assert main(["maps", str(room_file), "--mpp", "0.3", "--out", str(tmp_path / "a")]) == 0
    capsys.readouterr()
    ros = tmp_path / "a" / "metric.yaml"
    out = tmp_path / "b"
    args = ["maps", str(ros), "--metric", "--inflate", "0", "--mpp", "0.3", "--out", str(out)]
    assert main([*args, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    # taken as it is (no inflation), the metric map is navigable space: the same coarse map
    np.testing.assert_array_equal(
        np.load(out / "coarse_0.3.npy"), np.load(tmp_path / "a" / "coarse_0.3.npy")
    )
    assert report["up_axis"] is None
    run = ["evaluate", "--metric-map", str(ros), "--inflate", "0", "--episodes", "2"]
    run += ["--mpp", "0.3", "--method", "cmn", "--out", str(tmp_path / "e"), "--json"]
    assert main(run) == 0
    assert json.loads(capsys.readouterr().out)["results"]["CG"]["cmn"]["0.3"]["episodes"] == 2
    assert main(["maps", str(room_file), "--metric", "--out", str(tmp_path / "c")]) == 2
    assert "--metric takes a map file" in capsys.readouterr().err


def test_a_house_at_surveyed_coordinates_keeps_the_file_s_frame_outside(
    tmp_path, capsys, taichi_cpu
):
    """Recentred inside (float32 would lose it), but every position given and written is in
    the file's frame: map sidecars, --pose, episode records."""
    from PIL import Image

    shift = np.array([512_345.5, 4_101_234.0, 0.0])
    room = flatten(room_scene(6.0, 4.0))
    far = room.copy()
    far.vertices = room.vertices + shift
    room.export(tmp_path / "near.obj")
    far.export(tmp_path / "far.obj")
    for name in ("near", "far"):
        assert main(["maps", str(tmp_path / f"{name}.obj"), "--mpp", "0.5", "--out",
                     str(tmp_path / name), "--json"]) == 0  # fmt: skip
    capsys.readouterr()
    near = json.loads((tmp_path / "near" / "coarse_0.5.json").read_text())["grid"]
    far_grid = json.loads((tmp_path / "far" / "coarse_0.5.json").read_text())["grid"]
    assert far_grid["origin_x"] == pytest.approx(near["origin_x"] + shift[0], abs=1e-3)
    assert far_grid["origin_y"] == pytest.approx(near["origin_y"] + shift[1], abs=1e-3)
    np.testing.assert_array_equal(
        np.load(tmp_path / "far" / "coarse_0.5.npy"), np.load(tmp_path / "near" / "coarse_0.5.npy")
    )
    images = []
    for name, (x, y) in (("near", (2.0, 1.5)), ("far", (2.0 + shift[0], 1.5 + shift[1]))):
        out = tmp_path / f"{name}.png"
        assert main(["render", str(tmp_path / f"{name}.obj"), "--pose", f"{x},{y},0",
                     "--size", "16", "--out", str(out)]) == 0  # fmt: skip
        images.append(np.asarray(Image.open(out), dtype=np.float64))
    assert np.abs(images[0] - images[1]).mean() < 2.0  # the same view, to float32 rounding
    run = tmp_path / "run"
    assert main(["evaluate", str(tmp_path / "far.obj"), "--episodes", "2", "--mpp",
                 "0.5", "--method", "rnd", "--out", str(run)]) == 0  # fmt: skip
    for line in (run / "episodes.jsonl").read_text().splitlines():
        record = json.loads(line)
        for x, y in (record["start"][:2], record["goal"]):
            assert 0.0 < x - shift[0] < 6.0 and 0.0 < y - shift[1] < 4.0


def test_maps_import_takes_corrections_and_reports_its_reading(tmp_path, capsys):
    """A scan of a two-room house (cells of 30 px, 4 cells of paper around) with a red dot:
    --no-marks and a goal given in the photo's pixels put the goal where it was given; the
    strokes' width given is the one used; the JSON says the reading (free share, crop, ink
    threshold, inside occupied, marks refused) and the corrections; the preview is written."""
    import cv2

    cells = two_room_drawing()
    sheet = drawing_sheet(cells, ink=(80, 45, 70), paper=(240, 240, 240))
    cv2.circle(sheet, (120 + 3 * 30 + 15, 120 + 4 * 30 + 15), 10, (210, 30, 30), -1)
    image = tmp_path / "drawing.png"
    cv2.imwrite(str(image), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    grid, preview = tmp_path / "g.npy", tmp_path / "p.png"
    args = ["maps", "import", str(image), "--out", str(grid), "--preview", str(preview)]
    args += ["--cells", "16", "--no-marks", "--goal", "555,195", "--stroke-width", "30", "--json"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["marks"] == {"goal": [2, 14]}
    assert report["stroke_width_px"] == 30
    assert report["corrections"] == {"stroke_width": 30.0, "marks": False, "goal": [555.0, 195.0]}
    assert report["crop"] == [120, 120, 600, 480] and report["refused_marks"] == 0
    assert 0.3 <= report["inside_occupied"] <= 0.5 and report["warnings"] == []
    np.testing.assert_array_equal(np.load(grid), cells)
    assert preview.stat().st_size > 10_000
