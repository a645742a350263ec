"""``python -m cmn_taichi navigate``: the default episode with its record, figure and animation;
the same episodes as ``evaluate``; a user's own meshes written by other tools in either up axis,
and ROS maps; a given start and goal; outputs replaced only when asked. (The bad inputs are in
test_bad_input.py.)"""

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import apartment_scene, flatten, rotate_to_up

from cmn_taichi.cli import main
from cmn_taichi.config import TYPICAL_EPISODE
from cmn_taichi.open3d_loader import import_open3d
from cmn_taichi.scene.catalog import resolve_house
from cmn_taichi.sim.world import load_world
from cmn_taichi.sim.world_spec import WorldSpec

o3d = import_open3d()
QUICK = ["--task", "CG", "--no-figures", "--json"]


def _navigate(capsys, *args) -> dict:
    assert main(["navigate", *args]) == 0
    return json.loads(capsys.readouterr().out)


def _replayed(record: dict, world) -> None:
    """The record is an episode the motion model could have produced: it starts at its start,
    every step moves from one recorded pose to the next by its action, every pose is on
    navigable space, and the outcome follows from where it ended."""
    from cmn_taichi.actions import ACTION_NAMES
    from cmn_taichi.sim.motion import Motion

    motion = Motion(world.space)
    poses = [step["pose"] for step in record["trajectory"]] + [record["final_pose"]]
    assert poses[0] == record["start"]
    assert len(record["trajectory"]) == record["steps"]
    for step, after in zip(record["trajectory"], poses[1:], strict=True):
        xy, heading = motion.apply(
            np.array([step["pose"][:2]]),
            np.array([step["pose"][2] // 90]),  # records give headings in degrees
            np.array([ACTION_NAMES.index(step["action"])]),
        )
        np.testing.assert_allclose(xy[0], after[:2], atol=1e-9)
        assert 90 * heading[0] == after[2]
        assert step["distance_to_goal"] == pytest.approx(
            np.hypot(*np.subtract(after[:2], record["goal"]))
        )
    assert world.space.is_navigable(*np.array(poses)[:, :2].T).all()
    ended = np.hypot(*np.subtract(poses[-1][:2], record["goal"]))
    assert record["final_distance"] == pytest.approx(ended)
    assert record["success"] == (ended <= 0.4)
    assert record["success"] or record["steps"] == 500


def _check_the_default_outputs(summary: dict, out: Path) -> dict:
    """A default-settings episode (test_00, Task CI, CMN, MPP 0.3, seed 0): its record, figure
    and animation (a frame per step and one of the end), and nothing else in ``out``."""
    import cv2
    from PIL import Image

    (record,) = summary["episodes"]
    assert (record["house"], record["task"], record["method"], record["mpp"], record["seed"]) == (
        "test_00",
        "CI",
        "cmn",
        0.3,
        0,
    )
    k = record["episode"]
    assert json.loads((out / f"episode_{k:03d}.json").read_text()) == record
    _replayed(record, load_world("test_00"))
    for step in record["trajectory"]:
        assert 0 < step["belief_peak"] <= 1
        assert len(step["estimate"]) == 2
    frames = record["steps"] + 1  # one per step and one of the end
    with Image.open(out / f"animation_{k:03d}.gif") as gif:
        assert gif.n_frames == frames
        assert gif.size == (800, 450)
    with Image.open(out / f"trajectory_{k:03d}.png") as figure:
        assert figure.size[0] > 800
    if (out / f"animation_{k:03d}.mp4").exists():  # where OpenCV can encode MP4
        video = cv2.VideoCapture(str(out / f"animation_{k:03d}.mp4"))
        assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == frames
        video.release()
    assert sorted(p.name for p in out.iterdir()) == sorted(Path(f).name for f in summary["files"])
    return record


def test_a_short_episode_at_the_defaults_with_its_figure_and_animation(
    tmp_path, capsys, taichi_cpu
):
    """The default episode's outputs, from a given start 0.45 m south of a given goal (a turn
    and a step or so): the quick form of the test below."""
    out = tmp_path / "cmn_output"
    start, goal = "9.5385,4.8315,0", "9.5385,5.2815"
    summary = _navigate(capsys, "--start", start, "--goal", goal, "--out", str(out), "--json")
    record = _check_the_default_outputs(summary, out)
    assert record["start"] == [9.5385, 4.8315, 0] and record["goal"] == [9.5385, 5.2815]


@pytest.mark.slow  # 15-20 s: 138 steps, each frame of them animated
def test_the_default_episode_with_its_figure_and_animation(tmp_path, capsys, taichi_cpu):
    """With no options, the typical episode (TYPICAL_EPISODE); given anything of the episode,
    episode 0 as evaluate numbers them."""
    out = tmp_path / "cmn_output"
    record = _check_the_default_outputs(_navigate(capsys, "--out", str(out), "--json"), out)
    assert record["episode"] == TYPICAL_EPISODE == 1 and record["steps"] == 138


@pytest.mark.slow  # 10-11 s: three runs of navigate and three of evaluate
def test_episodes_are_those_of_evaluate_with_the_same_seed(tmp_path, capsys, taichi_cpu):
    house = str(resolve_house("test_01"))
    common = [house, "--mpp", "0.5", "--episodes", "3", "--seed", "2"]
    navigated = _navigate(capsys, *common, *QUICK, "--out", str(tmp_path / "n"))["episodes"]
    assert main(["evaluate", *common, "--method", "cmn", "--out", str(tmp_path / "e")]) == 0
    capsys.readouterr()
    evaluated = [
        json.loads(line) for line in (tmp_path / "e" / "episodes.jsonl").read_text().splitlines()
    ]
    keys = ("start", "goal", "success", "steps", "spl", "path_length", "shortest_path_length")
    assert [{k: r[k] for k in keys} for r in navigated] == [
        {k: r[k] for k in keys} for r in evaluated
    ]
    again = _navigate(capsys, *common, *QUICK, "--out", str(tmp_path / "n2"))["episodes"]
    assert again == navigated  # the same episodes, step by step, from the same seed

    # Task HD: the same drawing and the same episodes as evaluate's (RND: blind, and quick)
    hd = ["--task", "HD", "test_01", "--episodes", "2", "--seed", "2"]
    quick = ["--method", "rnd", "--no-figures", "--json", "--out", str(tmp_path / "hd_n")]
    navigated = _navigate(capsys, *hd, *quick)["episodes"]
    assert main(["evaluate", *hd, "--method", "rnd", "--out", str(tmp_path / "hd_e")]) == 0
    capsys.readouterr()
    evaluated = [json.loads(line) for line in (tmp_path / "hd_e" / "episodes.jsonl").open()]
    assert [{k: r[k] for k in keys} for r in navigated] == [
        {k: r[k] for k in keys} for r in evaluated
    ]


def test_navigate_replays_an_evaluate_episode_of_other_settings(tmp_path, capsys, taichi_cpu):
    """``evaluate --likelihood exact`` on test_01 at MPP 0.4, replayed by ``navigate`` with the
    same options: the same episodes, step for step. Under the soft likelihood they go
    otherwise (test_01's first two take 52 and 86 steps, not 44 and 75), so the option is
    read, not ignored."""
    common = ["--task", "CG", "test_01", "--mpp", "0.4", "--episodes", "2"]
    exact = [*common, "--likelihood", "exact"]
    assert main(["evaluate", *exact, "--method", "cmn", "--out", str(tmp_path / "e")]) == 0
    capsys.readouterr()
    evaluated = [json.loads(line) for line in (tmp_path / "e" / "episodes.jsonl").open()]
    keys = ("start", "goal", "success", "steps", "spl", "path_length", "final_distance")
    replayed = _navigate(capsys, *exact, *QUICK, "--out", str(tmp_path / "n"))["episodes"]
    assert [{k: r[k] for k in keys} for r in replayed] == [
        {k: r[k] for k in keys} for r in evaluated
    ]
    # evaluate's episode 1 alone, by its index
    one = ["--task", "CG", "test_01", "--mpp", "0.4", "--likelihood", "exact", "--episode", "1"]
    (second,) = _navigate(capsys, *one, *QUICK, "--out", str(tmp_path / "k"))["episodes"]
    assert {k: second[k] for k in keys} == {k: evaluated[1][k] for k in keys}
    assert second["episode"] == 1 and (tmp_path / "k" / "episode_001.json").is_file()
    soft = _navigate(capsys, *common, *QUICK, "--out", str(tmp_path / "s"))["episodes"]
    assert [r["steps"] for r in soft] != [r["steps"] for r in evaluated]
    # a record's start and goal paste back as --start and --goal (headings in degrees in both)
    last = evaluated[-1]
    pasted = [f"--{k}={','.join(map(str, last[k]))}" for k in ("start", "goal")]
    args = ["--task", "CG", "test_01", "--mpp", "0.4", *pasted, *QUICK, "--out", str(tmp_path)]
    (given,) = _navigate(capsys, *args)["episodes"]
    for key in ("start", "goal", "shortest_path_length", "geodesic_distance"):
        assert given[key] == last[key]


def _write_flat(folder, suffix: str, up: str):
    """The two-room flat written as another tool would: trimesh for .glb and .obj, Open3D for
    .ply; in ``up`` as its up axis."""
    folder.mkdir()
    path = folder / f"flat{suffix}"
    mesh = rotate_to_up(flatten(apartment_scene()), up)
    if suffix == ".ply":
        o3d_mesh = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(mesh.vertices), o3d.utility.Vector3iVector(mesh.faces)
        )
        assert o3d.io.write_triangle_mesh(str(path), o3d_mesh)
    else:
        mesh.export(path)
    return path


@pytest.mark.slow  # 5 s: six meshes written and navigated
def test_own_meshes_from_other_tools_in_either_up_axis(tmp_path, capsys, taichi_cpu):
    """The same flat as .glb, .obj, .ply, y-up and z-up: each read the right way up, and all
    give the same episode, step for step (a 3-episode run, so that the records hold several
    starts and goals)."""
    records = {}
    for suffix in (".glb", ".obj", ".ply"):
        for up in ("y", "z"):
            path = _write_flat(tmp_path / f"{suffix[1:]}_{up}", suffix, up)
            args = [str(path), "--episodes", "2", *QUICK]
            summary = _navigate(capsys, *args, "--out", str(path.parent / "out"))
            assert summary["mesh"]["up_axis"] == up, summary["mesh"]
            records[suffix, up] = summary["episodes"]
    first = records[".glb", "z"]
    world = load_world(tmp_path / "glb_z" / "flat.glb")
    for record in first:
        _replayed(record, world)
    for key, other in records.items():
        assert other == first, key


@pytest.mark.slow  # 7-8 s: Task CI on panoramas, every step animated
def test_task_ci_with_pictures_on_an_own_mesh(tmp_path, capsys, taichi_cpu):
    from PIL import Image

    path = _write_flat(tmp_path / "flat", ".glb", "y")
    out = tmp_path / "out"
    summary = _navigate(capsys, str(path), "--task", "CI", "--json", "--out", str(out))
    (record,) = summary["episodes"]
    _replayed(record, load_world(path))
    with Image.open(out / "animation_000.gif") as gif:
        assert gif.n_frames == record["steps"] + 1


def _two_rooms_grid() -> np.ndarray:
    """A metric 0/1 grid (0.05 m cells) of two rooms joined by a door, as a SLAM map shows a
    flat: 5.5 x 3.5 m inside."""
    grid = np.ones((80, 120), np.uint8)
    grid[5:75, 5:115] = 0
    grid[5:75, 58:62] = 1
    grid[30:48, 58:62] = 0
    grid[10:25, 15:35] = 1  # a wardrobe: the rooms are not alike
    return grid


@pytest.mark.slow  # 10 s: four runs of navigate, with figures
def test_a_ros_metric_map_and_a_ros_coarse_map(tmp_path, capsys, taichi_cpu):
    from cmn_taichi.grid import GridSpec
    from cmn_taichi.maps.coarse import OccupancyMap
    from cmn_taichi.maps.ros import write_ros_map

    # a metric ROS map alone: a 2-D world, Task CG, the pictures without panoramas
    grid = _two_rooms_grid()
    write_ros_map(OccupancyMap(grid, GridSpec(1.0, 5.0, 0.05, *grid.shape)), tmp_path / "flat")
    out = tmp_path / "ros"
    summary = _navigate(capsys, "--metric-map", str(tmp_path / "flat.yaml"), "--json", "--out",
                        str(out))  # fmt: skip
    (record,) = summary["episodes"]
    assert record["task"] == "CG" and record["house"] == "flat"
    world = WorldSpec(metric_map=tmp_path / "flat.yaml", inflate=0.1).build()
    _replayed(record, world)
    assert (out / "trajectory_000.png").is_file() and (out / "animation_000.gif").is_file()

    # a coarse map exported as a ROS map by `maps`, handed back: the same episodes as the map
    # made in memory, its MPP read from the yaml
    house = str(resolve_house("test_01"))
    assert main(["maps", house, "--mpp", "0.4", "--out", str(tmp_path / "maps")]) == 0
    capsys.readouterr()
    ros = tmp_path / "maps" / "coarse_0.4.yaml"
    args = [house, "--episodes", "2", *QUICK]
    given = _navigate(capsys, *args, "--coarse-map", str(ros), "--out", str(tmp_path / "a"))
    made = _navigate(capsys, *args, "--mpp", "0.4", "--out", str(tmp_path / "b"))
    assert given["episodes"][0]["mpp"] == 0.4
    assert given["episodes"] == made["episodes"]


@pytest.mark.slow  # 4-5 s: five runs of navigate
def test_a_given_start_and_goal_cell_and_outputs_replaced_only_when_asked(
    tmp_path, capsys, taichi_cpu
):
    house = str(resolve_house("test_01"))
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    args = [house, "--mpp", "0.5", "--start", "4.2675,7.5725,90", "--goal-cell", "10,5"]
    (record,) = _navigate(capsys, *args, *QUICK, "--out", str(out))["episodes"]
    assert record["start"] == [4.2675, 7.5725, 90]  # facing north, as --start gave it
    assert record["goal_cell"] == [10, 5]
    world = load_world(house)
    spec = world.coarse_map(0.5).spec
    assert tuple(int(v) for v in spec.world_to_cell(*record["goal"])) == (10, 5)
    _replayed(record, world)

    # the goal as a world point: the same episode
    goal = ",".join(str(v) for v in record["goal"])
    (same,) = _navigate(capsys, *args[:-2], "--goal", goal, *QUICK, "--out", str(tmp_path / "g"))[
        "episodes"
    ]
    assert same == record

    # run again into the same folder: refused, then replaced with --force
    before = (out / "episode_000.json").read_text()
    assert main(["navigate", *args, *QUICK, "--seed", "1", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "episode_000.json").read_text() == before
    _navigate(capsys, *args, *QUICK, "--seed", "1", "--force", "--out", str(out))
    assert json.loads((out / "episode_000.json").read_text())["seed"] == 1
    assert (out / "notes.txt").read_text() == "mine\n"  # what is not ours stays


def test_a_hand_drawn_map_with_its_goal_marked(tmp_path, capsys, taichi_cpu):
    """Task HD with a user's drawing: the house's coarse map drawn on paper with a red goal
    mark in one cell. The mark is the goal cell, and the goal lies in the house where that
    cell is. (RND, which is blind, runs the episode quickly.)"""
    import cv2

    from cmn_taichi.maps.paper import sheet_image

    world = load_world("test_01")
    coarse = world.coarse_map(0.3)
    free = coarse.grid == 0
    inner = free[1:-1, 1:-1] & free[:-2, 1:-1] & free[2:, 1:-1] & free[1:-1, :-2] & free[1:-1, 2:]
    row, col = (int(v) + 1 for v in np.argwhere(inner)[len(np.argwhere(inner)) // 2])
    px, margin = 20, 3
    ink = np.pad(np.kron(coarse.grid, np.ones((px, px), np.uint8)).astype(bool), margin * px)
    mark = {"goal": ((margin + col + 0.5) * px, (margin + row + 0.5) * px)}
    sheet = sheet_image(ink, np.random.default_rng(0), mark)
    drawing = tmp_path / "drawing.png"
    cv2.imwrite(str(drawing), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    x, y = coarse.spec.cell_to_world(row, col)  # free at its centre: a point-sampled map
    cells = str(max(coarse.grid.shape))
    args = ["test_01", "--hand-drawn", str(drawing), "--cells", cells]
    args += ["--method", "rnd", "--no-figures", "--json", "--out", str(tmp_path)]
    (record,) = _navigate(capsys, *args)["episodes"]
    assert record["task"] == "HD" and record["hand_drawn"] == str(drawing)
    assert record["goal_cell"] == [row, col]
    assert np.hypot(record["goal"][0] - x, record["goal"][1] - y) <= 0.3
    _replayed(record, world)
    # the grid maps import wrote of it, the goal given: the same episode
    grid = tmp_path / "drawing.npy"
    assert main(["maps", "import", str(drawing), "--out", str(grid), "--cells", cells]) == 0
    capsys.readouterr()
    args = ["test_01", "--hand-drawn", str(grid), "--goal-cell", f"{row},{col}", "--method", "rnd"]
    args += [
        "--no-figures",
        "--json",
        "--out",
        str(tmp_path / "grid"),
        "--seed",
        str(record["seed"]),
    ]
    (again,) = _navigate(capsys, *args)["episodes"]
    assert again["goal_cell"] == [row, col] and again["goal"] == record["goal"]
    assert again["start"] == record["start"] and again["steps"] == record["steps"]
