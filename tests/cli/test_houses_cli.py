"""``python -m cmn_taichi houses``: generate (and resume), list, show."""

import json

import pytest

from cmn_taichi.cli import main
from cmn_taichi.scene.catalog import bundled_houses


def test_generate_writes_a_split_and_resumes(tmp_path, capsys):
    out = tmp_path / "houses"
    assert main(["houses", "generate", "--split", "val", "--out", str(out), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["written"] == ["val_00", "val_01", "val_02"]
    sidecar = json.loads((out / "val_01.json").read_text())
    assert sidecar["seed"] == 2001 and sidecar["name"] == "val_01"
    before = (out / "val_01.glb").read_bytes()

    # an interrupted run: one house missing, one left by an older run with another seed
    (out / "val_00.glb").unlink()
    sidecar["seed"] = 99
    (out / "val_02.json").write_text(json.dumps(sidecar))
    assert main(["houses", "generate", "--split", "val", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err  # the foreign val_02 is not overwritten
    assert json.loads((out / "val_02.json").read_text())["seed"] == 99

    (out / "val_02.json").unlink()
    (out / "val_02.glb").unlink()
    assert main(["houses", "generate", "--split", "val", "--out", str(out), "--json"]) == 0
    second = json.loads(capsys.readouterr().out)
    assert second["written"] == ["val_00", "val_02"] and second["kept"] == ["val_01"]
    assert (out / "val_01.glb").read_bytes() == before


def test_list_names_the_fixed_splits(capsys):
    assert main(["houses", "list", "--json"]) == 0
    houses = json.loads(capsys.readouterr().out)["houses"]
    counts = {s: sum(h["split"] == s for h in houses) for s in ("train", "val", "test")}
    assert counts == {"train": 33, "val": 3, "test": 9}
    assert len({h["seed"] for h in houses}) == 45
    assert {h["name"] for h in houses if h["bundled"]} == set(bundled_houses())


def test_list_names_the_office_set_with_its_rooms_and_floor_areas(capsys):
    """The offices' rows, from their floor plans alone, say what the built offices hold."""
    from cmn_taichi.scene.houses import generate_named

    assert main(["houses", "list", "--split", "office_test", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["houses"]
    assert [r["name"] for r in rows] == [f"office_test_{i:02d}" for i in range(9)]
    assert [r["seed"] for r in rows] == list(range(5000, 5009))
    for row in rows[:2]:
        rooms = generate_named(row["name"]).info["rooms"]
        floor = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in (r["bounds"] for r in rooms))
        assert row["kind"] == "office" and row["rooms"] == len(rooms)
        assert row["floor_area"] == pytest.approx(floor, abs=0.01)


def test_offices_are_a_split_not_a_kind(capsys):
    assert main(["houses", "generate", "--kind", "office", "--split", "test", "--out", "x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--split office_train or office_test" in err[0]


@pytest.mark.skipif(not bundled_houses(), reason="no bundled houses")
def test_show_writes_a_figure_of_the_default_house(tmp_path, capsys):
    figure = tmp_path / "house.png"
    assert main(["houses", "show", "--out", str(figure), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert figure.stat().st_size > 10_000
    assert report["house"].endswith("test_00.glb") and report["up_axis"] == "y"
    assert set(report["coarse_shapes"]) == {"0.3", "0.4", "0.5"}
    assert main(["houses", "show", "--out", str(figure)]) == 2  # exists: needs --force
    assert "--force" in capsys.readouterr().err
    assert main(["houses", "show", "nowhere_42", "--out", str(tmp_path / "x.png")]) == 2
    assert "no house named" in capsys.readouterr().err


def test_show_builds_a_generated_house_that_is_not_bundled(tmp_path, capsys):
    """test_05 is listed by ``houses list`` and built on demand by ``navigate`` and ``maps``;
    ``houses show`` builds it too: its maps are those of the house generated from its seed."""
    from cmn_taichi.scene.houses import generate_house, house_seed
    from cmn_taichi.scene.loading import mesh_from_scene
    from cmn_taichi.scene.navigable import compute_navigable_space

    assert "test_05" not in bundled_houses()
    figure = tmp_path / "t05.png"
    assert main(["houses", "show", "test_05", "--out", str(figure), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    house = generate_house(house_seed("test_05"), "test_05")
    space = compute_navigable_space(mesh_from_scene(house.scene, up="z"))
    assert report["metric_shape"] == list(space.navigable.shape)
    assert report["floor_height"] == pytest.approx(space.floor_height)
    assert figure.stat().st_size > 10_000


def test_wrong_split_is_refused(capsys):
    assert main(["houses", "generate", "--split", "everything", "--out", "x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "invalid choice" in err[0]


def test_generate_resumes_from_a_glb_left_without_its_sidecar(tmp_path, capsys):
    out = tmp_path / "houses"
    assert main(["houses", "generate", "--split", "val", "--out", str(out)]) == 0
    # interrupted between the two files of val_01: its .glb is whole, its sidecar not there
    (out / "val_01.json").unlink()
    # and someone else's val_02.glb, alone
    (out / "val_02.json").unlink()
    (out / "val_02.glb").write_bytes(b"someone else's house")
    capsys.readouterr()
    assert main(["houses", "generate", "--split", "val", "--out", str(out)]) == 2
    assert "val_02" in capsys.readouterr().err and (out / "val_02.glb").read_bytes() == (
        b"someone else's house"
    )
    (out / "val_02.glb").unlink()
    assert main(["houses", "generate", "--split", "val", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["written"] == ["val_01", "val_02"] and report["kept"] == ["val_00"]
    assert json.loads((out / "val_01.json").read_text())["seed"] == 2001
