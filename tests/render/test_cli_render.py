"""``python -m cmn_taichi render``: the PNG, the timings, and one-line errors."""

import argparse
import json

import numpy as np
import pytest
from PIL import Image
from render_scenes import room_scene

from cmn_taichi.cli import render
from cmn_taichi.errors import CmnError


@pytest.fixture()
def run_render(taichi_cpu, monkeypatch):
    """Run the subcommand in this process, on the Taichi the session fixture initialised."""
    monkeypatch.setattr("cmn_taichi.runtime.init_taichi", lambda *args, **kwargs: None)
    parser = argparse.ArgumentParser()
    render.register(parser.add_subparsers(dest="command"))

    def run(*argv: str) -> int:
        args = parser.parse_args(["render", *argv])
        return args.func(args)

    return run


@pytest.fixture(scope="module")
def room_file(tmp_path_factory):
    import trimesh

    triangles = room_scene(seed=1)
    mesh = trimesh.Trimesh(triangles.reshape(-1, 3), np.arange(3 * len(triangles)).reshape(-1, 3))
    mesh.visual.vertex_colors = np.tile([200, 150, 100, 255], (len(mesh.vertices), 1))
    path = tmp_path_factory.mktemp("mesh") / "room.ply"
    mesh.export(path)
    return path


def test_writes_views_and_depth_and_reports_timings(run_render, room_file, tmp_path, capsys):
    out = tmp_path / "pano.png"
    assert run_render(str(room_file), "--pose", "3,2.5,90", "--out", str(out), "--json") == 0
    report = json.loads(capsys.readouterr().out)
    image = np.asarray(Image.open(out))
    assert image.shape == (160, 320, 3)
    assert report["triangles"] == len(room_scene(seed=1))
    assert report["pose"] == {"x": 3.0, "y": 2.5, "heading_deg": 90.0}
    assert report["rays"] == 4 * 80 * 80 and 0.5 < report["hit_fraction"] <= 1.0
    for key in ("load_s", "bvh_build_s", "first_render_s", "render_s"):
        assert report[key] > 0
    assert (
        run_render(str(room_file), "--pose", "1,1,0", "--out", str(out), "--size", "32", "--force")
        == 0
    )
    assert "wrote" in capsys.readouterr().out
    assert np.asarray(Image.open(out)).shape == (64, 128, 3)


def test_refuses_to_overwrite_without_force(run_render, room_file, tmp_path):
    out = tmp_path / "pano.png"
    out.write_bytes(b"keep me")
    with pytest.raises(CmnError, match="--force"):
        run_render(str(room_file), "--pose", "1,1,0", "--out", str(out))
    assert out.read_bytes() == b"keep me"


@pytest.mark.parametrize("pose", ["1,2", "1,2,east", "1,2,3,4", "nan,1,0"])
def test_bad_pose_is_one_clear_error(run_render, room_file, tmp_path, pose):
    with pytest.raises(CmnError, match="--pose"):
        run_render(str(room_file), "--pose", pose, "--out", str(tmp_path / "p.png"))


def test_unreadable_mesh_is_one_clear_error(run_render, tmp_path):
    broken = tmp_path / "broken.glb"
    broken.write_bytes(b"not a mesh")
    with pytest.raises(CmnError) as error:
        run_render(str(broken), "--pose", "1,1,0", "--out", str(tmp_path / "p.png"))
    assert "\n" not in str(error.value)
    with pytest.raises(CmnError):
        run_render(
            str(tmp_path / "missing.obj"), "--pose", "1,1,0", "--out", str(tmp_path / "p.png")
        )
