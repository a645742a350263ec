"""``python -m cmn_taichi evaluate``: outputs, resuming, the same numbers from the same seed,
a user's own coarse map, and bad options."""

import json

import pytest

from cmn_taichi.cli import main
from cmn_taichi.scene.catalog import resolve_house

SMALL = ["--episodes", "3", "--mpp", "0.5", "--method", "cmn,rnd", "--seed", "4"]


@pytest.fixture()
def house():
    return str(resolve_house("test_01"))


def test_evaluate_writes_records_results_and_table(tmp_path, house, capsys, taichi_cpu):
    out = tmp_path / "run"
    assert main(["evaluate", house, *SMALL, "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    entry = report["results"]["CG"]["cmn"]["0.5"]
    assert entry["episodes"] == 3 and entry["houses"] == 1 and 0.0 <= entry["sr"] <= 1.0
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 6
    cmn = [r for r in records if r["method"] == "cmn"]
    assert entry["sr"] == pytest.approx(sum(r["success"] for r in cmn) / 3)
    # both methods faced the same episodes
    rnd = [r for r in records if r["method"] == "rnd"]
    assert [r["start"] for r in cmn] == [r["start"] for r in rnd]
    assert "| CMN |" in (out / "table.md").read_text()
    assert json.loads((out / "results.json").read_text())["results"] == report["results"]

    # interrupted in the middle of a batch: the cut batch is run again, to the same numbers
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text("\n".join(lines[:4]) + "\n" + lines[4][:20])
    assert main(["evaluate", house, *SMALL, "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"] == report["results"]
    again = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert sorted(map(json.dumps, again)) == sorted(map(json.dumps, records))

    # another seed in the same folder is refused unless --force
    other = [*SMALL[:-1], "5"]
    assert main(["evaluate", house, *other, "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err


@pytest.mark.slow  # 5-6 s: maps and two runs of evaluate
def test_a_users_coarse_map_without_metadata(tmp_path, house, capsys, taichi_cpu):
    import numpy as np

    assert main(["maps", house, "--mpp", "0.5", "--out", str(tmp_path / "maps")]) == 0
    capsys.readouterr()
    theirs = tmp_path / "theirs.npy"  # a bare 0/1 float array, as maps made elsewhere come
    np.save(theirs, np.load(tmp_path / "maps" / "coarse_0.5.npy").astype(float))
    sidecar = json.loads((tmp_path / "maps" / "coarse_0.5.json").read_text())["grid"]
    origin = f"{sidecar['origin_x']},{sidecar['origin_y']}"
    args = ["evaluate", house, *SMALL, "--coarse-map", str(theirs), "--json"]
    assert main([*args, f"--map-origin={origin}", "--out", str(tmp_path / "a")]) == 0
    placed = json.loads(capsys.readouterr().out)["results"]
    assert main(["evaluate", house, *SMALL, "--out", str(tmp_path / "b"), "--json"]) == 0
    ours = json.loads(capsys.readouterr().out)["results"]
    assert placed == ours  # the same map at the same place: the same episodes and numbers


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--method", "cmn,slam"], "unknown method"),
        (["--episodes", "0"], "at least 1"),
        (["--map-origin", "1,2"], "give the map too"),
        (["--coarse-map", "x.npy"], "exactly one HOUSE"),
        (["missing.glb"], "not found"),
        (["--metric-map", "missing.yaml"], "map file not found"),
        (["a.glb", "--metric-map", "b.yaml"], "not both"),
        (["--inflate", "-1", "--metric-map", "missing.yaml"], "--inflate"),
    ],
)
def test_bad_options_are_one_error_line(tmp_path, capsys, extra, message):
    assert main(["evaluate", "--out", str(tmp_path / "o"), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "o").exists(), "bad input must not leave an output folder behind"


@pytest.mark.slow  # 9-10 s: four methods, then CMN's exact likelihood
def test_every_method_and_the_protocol_options(tmp_path, house, capsys, taichi_cpu):
    base = ["evaluate", house, "--episodes", "3", "--mpp", "0.5", "--seed", "2"]
    methods = ["--method", "cmn,rmn,rmn-matched,rnd"]
    assert main([*base, *methods, "--out", str(tmp_path / "a"), "--json"]) == 0
    results = json.loads(capsys.readouterr().out)["results"]["CG"]
    assert set(results) == {"cmn", "rmn", "rmn-matched", "rnd"}
    records = [json.loads(line) for line in (tmp_path / "a" / "episodes.jsonl").open()]
    for r in records:  # the authors' l: whole forward steps; the geodesic kept beside it
        assert r["shortest_path_length"] / 0.15 == pytest.approx(
            round(r["shortest_path_length"] / 0.15)
        )
        assert r["geodesic_distance"] > 0.4
    geodesic = ["--spl-reference", "geodesic", "--likelihood", "exact", "--method", "cmn"]
    assert main([*base, *geodesic, "--out", str(tmp_path / "b"), "--json"]) == 0
    capsys.readouterr()
    for line in (tmp_path / "b" / "episodes.jsonl").open():
        r = json.loads(line)
        assert r["shortest_path_length"] == r["geodesic_distance"]
    assert "| RMN, matched (ours) |" in (tmp_path / "a" / "table.md").read_text()


def test_a_changed_mesh_of_the_same_name_is_another_run(tmp_path, house, capsys, taichi_cpu):
    import shutil

    mesh = tmp_path / "home.glb"
    shutil.copy(house, mesh)
    out = tmp_path / "run"
    assert main(["evaluate", str(mesh), *SMALL, "--out", str(out)]) == 0
    run = json.loads((out / "run.json").read_text())
    assert set(run["inputs"]) == {"home", "code"} and len(run["inputs"]["home"]) == 64
    records = (out / "episodes.jsonl").read_text()
    shutil.copy(resolve_house("train_00"), mesh)  # another house under the same name
    capsys.readouterr()
    assert main(["evaluate", str(mesh), *SMALL, "--out", str(out)]) == 2
    assert "other inputs" in capsys.readouterr().err
    assert (out / "episodes.jsonl").read_text() == records  # refused, nothing touched


def test_repeated_methods_and_mpps_run_once(tmp_path, house, capsys, taichi_cpu):
    out = tmp_path / "run"
    args = ["--episodes", "2", "--mpp", "0.5,0.5", "--method", "rnd,RND, rnd", "--seed", "1"]
    assert main(["evaluate", house, *args, "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert list(report["results"]["CG"]) == ["rnd"]
    assert report["results"]["CG"]["rnd"]["0.5"]["episodes"] == 2
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 2


def test_a_failed_start_leaves_nothing_and_force_keeps_old_results_until_new_ones(
    tmp_path, house, capsys, taichi_cpu
):
    broken = tmp_path / "broken.glb"
    broken.write_bytes(b"glTF not really")
    out = tmp_path / "run"
    assert main(["evaluate", str(broken), *SMALL, "--out", str(out)]) == 2
    assert not out.exists() or not any(out.iterdir())
    # the corrected command is not refused
    assert main(["evaluate", house, *SMALL, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    # --force with an input that fails: the old run stays whole
    other = tmp_path / "test_01.glb"
    other.write_bytes(b"")
    capsys.readouterr()
    assert main(["evaluate", str(other), *SMALL, "--out", str(out), "--force"]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


@pytest.mark.slow  # 4-5 s: two runs of evaluate
def test_a_bundled_house_is_named_as_every_command_names_it(tmp_path, house, capsys, taichi_cpu):
    by_name, by_path = tmp_path / "name", tmp_path / "path"
    assert main(["evaluate", "test_01", *SMALL, "--out", str(by_name), "--json"]) == 0
    named = json.loads(capsys.readouterr().out)["results"]
    assert main(["evaluate", house, *SMALL, "--out", str(by_path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"] == named


def test_task_hd_writes_its_results_table_and_figures(tmp_path, capsys, taichi_cpu):
    """Task HD on one house, one episode of RND (blind, and quick): the quick form of
    test_task_hd_hands_cmn_the_drawing_and_rmn_its_resized_map, whose methods see."""
    args = ["evaluate", "--task", "HD", "test_01", "--episodes", "1"]
    args += ["--method", "rnd", "--out", str(tmp_path / "hd"), "--json"]
    assert main([*args, "--figures"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["results"]["HD"]) == {"rnd"}
    assert report["results"]["HD"]["rnd"]["0.3"]["episodes"] == 1
    assert len(list((tmp_path / "hd" / "figures").glob("test_01_0.3_rnd_*.png"))) == 1
    assert "| Method | SR | SPL |" in (tmp_path / "hd" / "table.md").read_text()
    (record,) = [json.loads(line) for line in (tmp_path / "hd" / "episodes.jsonl").open()]
    assert record["method"] == "rnd"


def test_task_hd_maps_the_drawing_for_cmn_and_resized_for_rmn():
    """Task HD: the drawing imported from the house's photo is the map CMN (and MCSE) are
    handed, and RMN's is it resized to the house's 0.15 m top-down shape over the navigable
    bounds (the authors' RMN)."""
    from cmn_taichi.config import HD_MPP
    from cmn_taichi.evaluation.methods import METHODS
    from cmn_taichi.evaluation.runs import handed_map
    from cmn_taichi.grid import WarpedGridSpec
    from cmn_taichi.maps.rescale import topdown_shape
    from cmn_taichi.sim.drawings import use_sketch
    from cmn_taichi.sim.world import load_world

    world = use_sketch(load_world("test_01"), seed=0)
    assert isinstance(world.drawing.spec, WarpedGridSpec)
    assert world.coarse_map(HD_MPP) is not world.drawing  # the drawing is kept apart
    assert handed_map(world, "HD", HD_MPP, METHODS["cmn"]) is world.drawing
    bounds = world.space.navigable_bounds()
    rmn = handed_map(world, "HD", HD_MPP, METHODS["rmn"])
    rows, cols = topdown_shape(bounds, 0.15)
    assert rmn.grid.shape == (rows + 2, cols + 2)
    assert rmn.spec.cell_size == 0.15
    assert rmn.spec.origin_x == pytest.approx(bounds[0] - 0.15)
    assert rmn.spec.origin_y == pytest.approx(bounds[3] + 0.15)


@pytest.mark.slow  # 6-9 s: CMN, RMN and MCSE on panoramas, an episode each
def test_task_hd_hands_cmn_the_drawing_and_rmn_its_resized_map(tmp_path, capsys, taichi_cpu):
    """Task HD on one house, its episodes run: CMN, RMN and MCSE, each handed its map (the test
    above), face the same episode, whose goal the drawing marks."""
    args = ["evaluate", "--task", "HD", "test_01", "--episodes", "1"]
    args += ["--method", "cmn,rmn,mcse", "--out", str(tmp_path / "hd"), "--json"]
    assert main([*args, "--figures"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["results"]["HD"]) == {"cmn", "rmn", "mcse"}
    assert len(list((tmp_path / "hd" / "figures").glob("test_01_0.3_*.png"))) == 3
    assert "| Method | SR | SPL |" in (tmp_path / "hd" / "table.md").read_text()
    records = [
        json.loads(line) for line in (tmp_path / "hd" / "episodes.jsonl").read_text().splitlines()
    ]
    starts = {m: [r["start"] for r in records if r["method"] == m] for m in ("cmn", "rmn", "mcse")}
    assert starts["cmn"] == starts["rmn"] == starts["mcse"]


@pytest.mark.slow  # 5-7 s: four runs of evaluate
def test_mcse_joins_an_earlier_run_with_its_own_parameters(tmp_path, house, capsys, taichi_cpu):
    out = tmp_path / "run"
    assert main(["evaluate", house, *SMALL, "--out", str(out)]) == 0
    records = (out / "episodes.jsonl").read_text()
    assert "methods" not in json.loads((out / "run.json").read_text())
    capsys.readouterr()
    joined = [*SMALL[:4], "--method", "cmn,mcse,rnd", *SMALL[6:]]
    assert main(["evaluate", house, *joined, "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["results"]["CG"]) == {"cmn", "mcse", "rnd"}
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert set(records.splitlines()) <= set(lines)  # kept as they were, MCSE's put among them
    assert [json.loads(line)["method"] for line in lines] == ["cmn"] * 3 + ["mcse"] * 3 + [
        "rnd"
    ] * 3
    run = json.loads((out / "run.json").read_text())
    assert run["methods"]["mcse"]["particles"] == 4000
    assert "| MCSE |" in (out / "table.md").read_text()
    # rerun as it is, it resumes: its parameters compare equal as they read back from run.json
    # (a tuple, MCSE's scale range, reads back as a list)
    finished = (out / "episodes.jsonl").read_text()
    assert main(["evaluate", house, *joined, "--out", str(out)]) == 0
    assert (out / "episodes.jsonl").read_text() == finished
    # the same folder with MCSE's parameters changed (here, by editing what it recorded)
    run["methods"]["mcse"]["particles"] = 10
    (out / "run.json").write_text(json.dumps(run))
    assert main(["evaluate", house, *joined, "--out", str(out)]) == 2
    assert "mcse episodes run with other parameters" in capsys.readouterr().err
    assert main(["evaluate", house, *SMALL, "--out", str(out)]) == 0  # without MCSE


@pytest.mark.slow  # 20-30 s: one run here, one in two processes, one on a Ray of two workers
@pytest.mark.xdist_group("ray")
def test_processes_and_ray_give_the_same_files_as_a_run_here(
    tmp_path, house, capsys, taichi_cpu, ray_here
):
    args = ["evaluate", house, "--episodes", "3", "--mpp", "0.5"]  # four jobs, one per method
    args += ["--method", "cmn,rmn,mcse,rnd", "--seed", "2"]
    assert main([*args, "--out", str(tmp_path / "here")]) == 0
    assert main([*args, "--workers", "2", "--out", str(tmp_path / "processes")]) == 0
    assert main([*args, "--ray", "--out", str(tmp_path / "ray")]) == 0
    capsys.readouterr()
    for name in ("processes", "ray"):
        for file in ("episodes.jsonl", "results.json", "table.md"):
            assert (tmp_path / name / file).read_bytes() == (tmp_path / "here" / file).read_bytes()
    records = (tmp_path / "here" / "episodes.jsonl").read_text().splitlines()
    assert len(records) == 3 * 4


def test_the_authors_code_choices_are_recorded_only_where_taken(
    tmp_path, house, capsys, taichi_cpu
):
    """--protocol authors-code takes all four of the authors' code's choices, and run.json says
    so; a run without them records none (so that a run made before the options resumes); one
    given alone is recorded alone."""
    base = ["evaluate", house, *SMALL, "--json"]
    runs = {
        "ours": [],
        "authors": ["--protocol", "authors-code"],
        "path": ["--path-connectivity", "4"],
    }
    settings = {}
    for name, flags in runs.items():
        assert main([*base, *flags, "--out", str(tmp_path / name)]) == 0
        settings[name] = json.loads(capsys.readouterr().out)["settings"]
    fields = ("crop_at", "cell_offset", "path_connectivity", "lagged_update")
    assert not any(f in settings["ours"] for f in fields)
    assert {f: settings["authors"][f] for f in fields} == {
        "crop_at": "nearest-free",
        "cell_offset": "authors",
        "path_connectivity": 4,
        "lagged_update": True,
    }
    assert [f for f in fields if f in settings["path"]] == ["path_connectivity"]
    assert settings["ours"]["inputs"]["code"] == settings["authors"]["inputs"]["code"]


def test_rmn_reads_the_coarse_maps_model_and_the_step_model_variant_its_own(
    tmp_path, house, capsys, taichi_cpu
):
    """The authors' RMN runners load CMN's checkpoint on the rescaled map: with only the MPP
    0.5 model in --models, RMN runs Task CI and the run records that model alone, while
    rmn-step-model, which reads panoramas with the 0.15 m model, is refused before any work."""
    from cmn_taichi.perception.checkpoint import BUNDLED, bundled_name

    models = tmp_path / "models"
    models.mkdir()
    (models / bundled_name(0.5)).write_bytes((BUNDLED / bundled_name(0.5)).read_bytes())
    common = ["evaluate", "--task", "CI", house, "--mpp", "0.5", "--episodes", "1"]
    out = tmp_path / "rmn"
    args = [*common, "--method", "rmn", "--model", str(models), "--out", str(out)]
    assert main(args) == 0
    inputs = json.loads((out / "run.json").read_text())["inputs"]
    assert [k for k in inputs if k.startswith("model_")] == ["model_0.5"]
    capsys.readouterr()
    step = [*common, "--method", "rmn-step-model", "--model", str(models)]
    assert main([*step, "--out", str(tmp_path / "step")]) == 2
    assert "no local-occupancy model for MPP 0.15" in capsys.readouterr().err
    assert not (tmp_path / "step").exists()


@pytest.mark.slow  # 10-20 s: three Task CI runs of one episode
def test_a_method_with_a_model_of_its_own_joins_a_finished_run(tmp_path, house, capsys, taichi_cpu):
    """rmn-step-model reads the 0.15 m model, which a finished rmn run had no use for: added to
    --methods, it joins that run (its records beside the earlier ones, untouched, and run.json
    naming its model too); the same run with a shared input changed (the MPP 0.5 model, saved
    again with another seed) is still a run of other inputs, refused with nothing touched."""
    import torch

    from cmn_taichi.perception.checkpoint import BUNDLED, bundled_name

    models = tmp_path / "models"
    models.mkdir()
    for mpp in (0.5, 0.15):
        (models / bundled_name(mpp)).write_bytes((BUNDLED / bundled_name(mpp)).read_bytes())
    out = tmp_path / "run"
    common = ["evaluate", "--task", "CI", house, "--mpp", "0.5", "--episodes", "1"]
    common += ["--model", str(models), "--out", str(out)]
    assert main([*common, "--method", "rmn"]) == 0
    first = (out / "episodes.jsonl").read_text()
    assert main([*common, "--method", "rmn,rmn-step-model"]) == 0
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert first.splitlines() == [line for line in lines if '"method": "rmn"' in line]
    assert [json.loads(line)["method"] for line in lines] == ["rmn", "rmn-step-model"]
    inputs = json.loads((out / "run.json").read_text())["inputs"]
    assert {"model_0.5", "model_0.15"} <= set(inputs)
    joined = (out / "episodes.jsonl").read_bytes()
    checkpoint = torch.load(models / bundled_name(0.5), weights_only=False)
    torch.save({**checkpoint, "seed": checkpoint["seed"] + 1}, models / bundled_name(0.5))
    capsys.readouterr()
    assert main([*common, "--method", "rmn,rmn-step-model"]) == 2
    assert "other inputs" in capsys.readouterr().err
    assert (out / "episodes.jsonl").read_bytes() == joined
