"""habitat-lab PointNav episodes through ``evaluate``: a file written by hand from the format runs
on the scenes it names, with the episodes the house or the coarse map cannot hold dropped and
counted; our episodes exported and imported again are the same episodes, step for step."""

import gzip
import json
import math
import shutil

import numpy as np
import pytest
from helpers import room_scene
from navmesh_files import Tile, square, write_navmesh

from cmn_taichi.cli import main
from cmn_taichi.scene.catalog import resolve_house

QUICK = ["--task", "CG", "--method", "cmn,rnd", "--mpp", "0.5", "--json"]


def _records(folder) -> list[dict]:
    return [json.loads(line) for line in (folder / "episodes.jsonl").read_text().splitlines()]


def _quaternion_about_y(theta: float) -> list[float]:
    return [0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)]


@pytest.fixture()
def scenes(tmp_path):
    """A Habitat-style scene folder: gibson/room.glb (z up) and its navmesh, whose floor is
    [0.1, 3.9] x [0.1, 2.9] in our frame (Habitat z = -our y)."""
    folder = tmp_path / "scene_datasets" / "gibson"
    folder.mkdir(parents=True)
    room_scene(4.0, 3.0).export(folder / "room.glb")
    tile = Tile(
        [square(0.1, -2.9, 3.9, -0.1, y=0.05)], bounds=((-0.1, -0.02, -3.1), (4.1, 2.5, 0.1))
    )
    write_navmesh(folder / "room.navmesh", [tile])
    return tmp_path / "scene_datasets"


def test_a_habitat_episodes_file_runs_on_its_scenes(tmp_path, scenes, capsys):
    scene_id = "data/scene_datasets/gibson/room.glb"  # as habitat-lab's files name scenes
    episodes = [
        # from (0.5, 0.5) facing Habitat's -x (west: our heading 2) to (3.5, 2.5)
        ([0.5, 0.05, -0.5], _quaternion_about_y(math.pi / 2), [3.5, 0.05, -2.5], 4.47),
        # facing 30 degrees off -z (north: heading 1), to the room's far corner
        ([3.0, 0.05, -0.4], _quaternion_about_y(math.radians(30)), [0.4, 0.05, -2.6], 3.4),
        # the goal in the wall: off navigable space
        ([1.0, 0.05, -1.0], _quaternion_about_y(0.0), [1.0, 0.05, 0.05], 1.1),
        # the start within the goal radius (0.4 m)
        ([2.0, 0.05, -1.5], _quaternion_about_y(0.0), [2.2, 0.05, -1.5], 0.2),
    ]
    data = {
        "episodes": [
            {
                "episode_id": f"ep{i}",
                "scene_id": scene_id,
                "start_position": start,
                "start_rotation": rotation,
                "info": {"geodesic_distance": distance},
                "goals": [{"position": goal, "radius": None}],
            }
            for i, (start, rotation, goal, distance) in enumerate(episodes)
        ]
    }
    path = tmp_path / "val.json.gz"
    path.write_bytes(gzip.compress(json.dumps(data).encode()))
    out = tmp_path / "run"
    args = ["evaluate", "--episodes-file", str(path), "--scenes-dir", str(scenes), *QUICK]
    exported = tmp_path / "again.json.gz"
    assert main([*args, "--export-episodes", str(exported), "--out", str(out)]) == 0
    report = json.loads(capsys.readouterr().out)
    written = json.loads(gzip.decompress(exported.read_bytes()))["episodes"]
    assert [e["episode_id"] for e in written] == ["ep0", "ep1"]  # the kept ones, by their ids
    assert written[0]["scene_id"] == "gibson/room.glb"  # under --scenes-dir
    np.testing.assert_allclose(written[0]["start_position"], [0.5, 0.05, -0.5], atol=1e-6)
    np.testing.assert_allclose(written[0]["goals"][0]["position"], [3.5, 0.05, -2.5], atol=1e-6)
    assert report["houses"] == ["room"]
    cell = report["results"]["CG"]["cmn"]["0.5"]
    assert cell["episodes"] == 2 and cell["dropped"] == 2
    records = [r for r in _records(out) if r["method"] == "cmn"]
    assert [r["episode_id"] for r in records] == ["ep0", "ep1", "ep2", "ep3"]
    assert "off navigable space" in records[2]["dropped"]
    assert "within the goal radius" in records[3]["dropped"]
    np.testing.assert_allclose(records[0]["start"], [0.5, 0.5, 180])
    np.testing.assert_allclose(records[0]["goal"], [3.5, 2.5])
    np.testing.assert_allclose(records[1]["start"], [3.0, 0.4, 90])
    assert records[0]["geodesic_distance"] == pytest.approx(4.47)  # the file's, kept
    assert "Dropped from the episodes file" in (out / "table.md").read_text()


def test_our_episodes_survive_export_and_import(tmp_path, capsys):
    """Export a run's episodes, import them on the same scene: the same starts, goals (1 cm)
    and geodesic distances, and the same outcomes step for step."""
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    shutil.copy(resolve_house("test_00"), scenes / "test_00.glb")
    exported = tmp_path / "episodes.json.gz"
    first, second = tmp_path / "a", tmp_path / "b"
    base = ["evaluate", *QUICK]
    args = [*base, str(scenes / "test_00.glb"), "--episodes", "4"]
    assert main([*args, "--export-episodes", str(exported), "--out", str(first)]) == 0
    assert json.loads(capsys.readouterr().out)["exported"]["episodes"] == 4
    written = json.loads(gzip.decompress(exported.read_bytes()))["episodes"]
    assert {e["scene_id"] for e in written} == {"test_00.glb"}
    assert all(len(e["start_rotation"]) == 4 for e in written)
    again = ["--episodes-file", str(exported), "--scenes-dir", str(scenes)]
    assert main([*base, *again, "--out", str(second)]) == 0
    capsys.readouterr()
    a, b = _records(first), _records(second)
    assert len(a) == len(b) == 8
    for ra, rb in zip(a, b, strict=True):
        assert rb["episode_id"] == f"test_00_mpp0.5_{ra['episode']:03d}"
        np.testing.assert_allclose(rb["start"][:2], ra["start"][:2], atol=0.01)
        np.testing.assert_allclose(rb["goal"], ra["goal"], atol=0.01)
        assert rb["start"][2] == ra["start"][2]
        assert rb["geodesic_distance"] == pytest.approx(ra["geodesic_distance"], abs=0.01)
        for key in ("success", "spl", "steps", "path_length"):
            assert rb[key] == ra[key]
