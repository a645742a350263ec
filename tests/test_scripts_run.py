"""The benchmark and profile scripts of scripts/, each run end to end at its smallest options in a
fresh interpreter (``python scripts/NAME.py ... --json``), as a reader would run them: it exits
0, its output is one JSON object, and that object holds the fields the script's docstring
promises, with sane values (finite, positive rates and times, shares in [0, 1], counts that add
up). Timings are never compared with each other or with a bound: only that they exist and are
sane. A script that breaks when the code it drives changes (as profile_ci.py did when the
sensors' ``observe`` gained an argument) fails here.

Not run: compare_predictors.py (trains two predictors on a generated dataset) and
trivial_predictors.py (needs generated datasets)."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import script_module

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
MPPS = ("0.3", "0.4", "0.5")


def run_json(name: str, *options: str) -> dict:
    """``python scripts/NAME.py OPTIONS --json`` from the repository's root: its JSON object,
    after checking that it exited 0."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_")}
    env["TI_SKIP_VERSION_CHECK"] = "ON"
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / f"{name}.py"), *options, "--json"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, f"{name}.py exited {result.returncode}:\n{result.stderr}"
    return json.loads(result.stdout)


def _number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def assert_positive(value, what: str) -> None:
    assert _number(value) and value > 0, f"{what}: {value!r}"


def assert_share(value, what: str) -> None:
    assert _number(value) and 0.0 <= value <= 1.0, f"{what}: {value!r}"


def test_bench_env_steps_both_ways_and_sees_the_same_observations():
    """Two episodes of three steps, one timed run: both steps-per-second figures and their ratio
    positive, the options echoed, and the vector and single environments' last panoramas equal
    (the script's own check that both ran the same episodes)."""
    report = run_json("bench_env", "--batch", "2", "--steps", "3", "--repeats", "1")
    assert report["house"] == "test_00"
    assert (report["batch"], report["steps"], report["threads"]) == (2, 3, 2)
    assert isinstance(report["triangles"], int) and report["triangles"] > 0
    for key in ("vector_steps_per_s", "single_steps_per_s", "speedup_vs_single"):
        assert_positive(report[key], key)
    assert report["identical_observations"] is True


def test_bench_filter_times_every_contender_on_both_maps():
    """One timed run, a 32 x 32 random map: for both maps and batches 1 and 64, every kernel's
    four contenders have a positive time; the loop's time at batch 64 is 64 times its time at
    batch 1 (extrapolated, as the docstring says); the speed-ups are positive."""
    report = run_json("bench_filter", "--repeats", "1", "--size", "32")
    assert report["threads"] == 2
    house, random_map = report["maps"]
    assert house["map"].endswith("MPP 0.3") and all(n > 0 for n in house["shape"])
    assert random_map["map"] == "random 32 x 32" and random_map["shape"] == [32, 32]
    for entry in (house, random_map):
        for batch in ("batch_1", "batch_64"):
            assert set(entry[batch]) == {"likelihood", "transition"}
            for kernel, times in entry[batch].items():
                assert set(times) == {"loop", "numpy", "torch", "taichi"}
                for contender, seconds in times.items():
                    assert_positive(seconds, f"{entry['map']} {batch} {kernel} {contender}")
        for kernel in ("likelihood", "transition"):
            one, many = entry["batch_1"][kernel]["loop"], entry["batch_64"][kernel]["loop"]
            assert many == pytest.approx(64 * one)
    for key in ("speedup_vs_loop", "speedup_vs_numpy_b64", "speedup_vs_torch_b64"):
        assert_positive(report[key], key)


def test_bench_particles_times_each_contender_at_each_batch():
    """One timed run (bench_particles.py's smallest option): the map's shape, and a positive
    time for NumPy, Taichi and CMN's grid filter at each of batches 1, 16 and 64."""
    report = run_json("bench_particles", "--repeats", "1")
    assert len(report["map"]) == 2 and all(n > 0 for n in report["map"])
    assert report["threads"] == 2
    assert set(report["batches"]) == {"1", "16", "64"}
    for batch, times in report["batches"].items():
        assert set(times) == {"numpy", "taichi", "cmn_grid_filter"}
        for contender, seconds in times.items():
            assert_positive(seconds, f"batch {batch} {contender}")


def test_bench_predictor_reports_every_way_it_ran_and_why_the_others_did_not():
    """Batches 1 and 2, one round, the compiled and ONNX Runtime ways skipped: the four eager
    ways each have a positive time and speed-up per batch, eager's speed-up on itself is 1,
    every way's probabilities lie within 1e-3 of eager's (all compute the same network) and the
    skipped ways are reported as skipped."""
    report = run_json(
        "bench_predictor", "--batches", "1,2", "--rounds", "1", "--skip", "compiled,onnxruntime"
    )
    ways = {"eager", "bn-folded", "channels-last", "prepared"}
    assert Path(report["model"]).is_file()
    assert set(report["ms_per_panorama"]) == set(report["speedup"]) == ways
    assert set(report["max_abs_diff"]) == ways
    for way in ways:
        assert set(report["ms_per_panorama"][way]) == set(report["speedup"][way]) == {"1", "2"}
        for batch in ("1", "2"):
            assert_positive(report["ms_per_panorama"][way][batch], f"{way} ms at {batch}")
            assert_positive(report["speedup"][way][batch], f"{way} speed-up at {batch}")
        assert_share(report["max_abs_diff"][way], f"{way} max |p - eager|")
        assert report["max_abs_diff"][way] <= 1e-3, way
    assert report["speedup"]["eager"] == {"1": pytest.approx(1.0), "2": pytest.approx(1.0)}
    assert report["max_abs_diff"]["eager"] == 0.0
    assert report["setup_s"] == {}
    assert set(report["missing"]) == {"compiled", "onnxruntime"}
    assert all("skipped" in why for why in report["missing"].values())


def test_bench_raycast_counts_its_rays_and_agrees_with_open3d():
    """Two 16 x 16 panoramas, one timed run: the ray counts are those of the batch and of one
    panorama, every rate and time is positive, trimesh's rate is given exactly where it ran,
    and the agreements with Open3D are shares, the triangle-or-tie one at least the same-
    triangle one, both it and the depths' at least 99 % (the same rays against the same
    triangles)."""
    report = run_json("bench_raycast", "--batch", "2", "--size", "16", "--repeats", "1")
    assert (report["batch"], report["repeats"], report["threads"]) == (2, 1, 2)
    assert report["rays_single"] == 4 * 16 * 16
    assert report["rays_batch"] == 2 * report["rays_single"]
    assert isinstance(report["triangles"], int) and report["triangles"] > 0
    for key in (
        "bvh_build_s",
        "first_render_s",
        "ours_mrays_per_s",
        "ours_cast_mrays_per_s",
        "open3d_mrays_per_s",
        "ours_single_mrays_per_s",
        "open3d_single_mrays_per_s",
        "time_ratio_vs_open3d",
        "time_ratio_vs_open3d_best",
        "time_ratio_single_vs_open3d",
    ):
        assert_positive(report[key], key)
    assert report["trimesh_backend"] in {"embreex", "numpy", "unavailable"}
    if report["trimesh_backend"] == "unavailable":
        assert report["trimesh_mrays_per_s"] is None
    else:
        assert_positive(report["trimesh_mrays_per_s"], "trimesh_mrays_per_s")
    for key in ("agreement", "id_agreement", "depth_agreement"):
        assert_share(report[key], key)
    assert report["agreement"] >= report["id_agreement"]
    assert report["agreement"] >= 0.99 and report["depth_agreement"] >= 0.99
    assert _number(report["max_rel_t_error"]) and 0.0 <= report["max_rel_t_error"] < 1e-3


def test_bench_startup_times_each_case_its_docstring_names():
    """One run of each case: a refused input, a command's --help and the imports of NumPy,
    PyTorch and Taichi alone, each a positive number of seconds."""
    report = run_json("bench_startup", "--repeats", "1")
    assert len(report) == 5
    for fragment in ("maps missing.npy", "--help", "import numpy", "import torch", "import taichi"):
        assert sum(fragment in case for case in report) == 1, fragment
    for case, seconds in report.items():
        assert_positive(seconds, case)


def test_profile_ci_reports_rates_and_stage_shares_per_batch():
    """Batches 1 and 2, three steps each, two rounds (the sensor's ``observe`` is wrapped, so a
    change of its signature fails here): per batch, positive agent-steps and render-only rates,
    their ratio and each round's, a positive predictor time, and every stage's share of a step
    in [0, 1], the docstring's five stages among them, adding up to the whole step."""
    report = run_json("profile_ci", "--batches", "1,2", "--steps", "3", "--rounds", "2")
    assert (report["house"], report["mpp"], report["arch"]) == ("test_00", 0.3, "cpu")
    assert Path(report["model"]).is_file()
    for key in (
        "steps_per_s",
        "render_only_panoramas_per_s",
        "ratio",
        "predict_ms_per_panorama",
        "stage_share",
        "ratio_per_round",
    ):
        assert set(report[key]) == {"1", "2"}, key
    for batch in ("1", "2"):
        steps, rendered = report["steps_per_s"][batch], report["render_only_panoramas_per_s"][batch]
        assert_positive(steps, f"steps_per_s {batch}")
        assert_positive(rendered, f"render_only_panoramas_per_s {batch}")
        assert report["ratio"][batch] == pytest.approx(steps / rendered)
        rounds = report["ratio_per_round"][batch]
        assert len(rounds) == 2 and all(_number(r) and r > 0 for r in rounds)
        assert_positive(report["predict_ms_per_panorama"][batch], f"predict ms {batch}")
        shares = report["stage_share"][batch]
        assert {"render", "predict", "filter", "plan", "env"} <= set(shares)
        for stage, share in shares.items():
            assert_share(share, f"batch {batch} {stage}")
        assert sum(shares.values()) == pytest.approx(1.0)


def test_bump_statistics_counts_every_pose_once():
    """200 poses per validation house at MPP 0.3 and 0.5: the blocked rates are shares, their
    ratio is their quotient, every pose is counted once (free ahead or occupied ahead), and a
    wall ahead blocks a step more often than a free cell ahead does."""
    from cmn_taichi.scene.houses import house_names

    report = run_json("bump_statistics", "--split", "val", "--poses", "200", "--mpp", "0.3,0.5")
    assert set(report) == {"0.3", "0.5"}
    for mpp, row in report.items():
        free, occupied = row["blocked_if_free_ahead"], row["blocked_if_occupied_ahead"]
        assert_share(free, f"{mpp} free ahead")
        assert_share(occupied, f"{mpp} occupied ahead")
        assert row["ratio"] == pytest.approx(free / occupied)
        assert row["steps_free_ahead"] > 0 and row["steps_occupied_ahead"] > 0
        counted = row["steps_free_ahead"] + row["steps_occupied_ahead"]
        assert counted == 200 * len(house_names("val"))
        assert occupied > free, mpp


def test_map_stats_gives_every_house_s_maps_and_facts():
    """The validation houses: for each, at every MPP, the lost, largest-piece and free shares,
    and its facts (floor area, rooms, door widths, wall thicknesses, navigable share of the
    floor), each positive or a share."""
    from cmn_taichi.scene.houses import house_names

    report = run_json("map_stats", "--split", "val")
    houses = set(house_names("val"))
    assert set(report["maps"]) == set(report["houses"]) == houses
    for name, by_mpp in report["maps"].items():
        assert set(by_mpp) == set(MPPS)
        for mpp, stats in by_mpp.items():
            assert set(stats) == {"lost", "largest_piece", "free"}
            for key, value in stats.items():
                assert_share(value, f"{name} {mpp} {key}")
            assert stats["free"] > 0 and stats["largest_piece"] > 0
    for name, facts in report["houses"].items():
        assert_positive(facts["floor_area"], f"{name} floor area")
        assert isinstance(facts["rooms"], int) and facts["rooms"] >= 1
        assert facts["door_widths"], name
        for width in facts["door_widths"]:
            assert_positive(width, f"{name} door width")
        assert_positive(facts["inner_wall"], f"{name} inner wall")
        assert_positive(facts["outer_wall"], f"{name} outer wall")
        assert_share(facts["navigable_fraction"], f"{name} navigable fraction")
        assert facts["navigable_fraction"] > 0


def test_sensitivity_gives_each_variant_s_area_and_success_rates(tmp_path):
    """One episode per MPP on the first test house, the first two variants (the fixed set and
    one changed factor): each has that house's navigable area and the success of CMN and RMN at
    each MPP, each 0 or 1 (one episode); the results page's table is written from it."""
    from cmn_taichi.scene.houses import house_names

    shown = run_json("sensitivity", "--episodes", "1", "--houses", "1", "--variants", "2")
    assert (shown["episodes"], shown["seed"]) == (1, 0) and shown["seconds"] > 0
    assert shown["made_by"]["version"]
    report = shown["variants"]
    assert len(report) == 2
    for label, by_house in report.items():
        assert set(by_house) == {house_names("test")[0]}, label
        for name, row in by_house.items():
            assert_positive(row["area"], f"{label} {name} area")
            for method in ("cmn", "rmn"):
                for mpp in MPPS:
                    assert row[f"{method} {mpp}"] in (0.0, 1.0), (label, method, mpp)
    # the page's table: a row per variant, each SR the one house's, in percent
    (tmp_path / "sensitivity.json").write_text(json.dumps(shown))
    page = tmp_path / "results.md"
    page.write_text("intro\n<!-- sensitivity -->\nold\n<!-- /sensitivity -->\nafter\n")
    run_json("results_page", "--sensitivity", str(tmp_path / "sensitivity.json"), str(page))
    text = page.read_text()
    assert "old" not in text and text.endswith("<!-- /sensitivity -->\nafter\n")
    assert "| Houses built with | CMN 0.3 SR |" in text
    for label, by_house in report.items():
        (row,) = by_house.values()
        cells = [f"{100 * row[f'{m} {mpp}']:.1f}%" for m in ("cmn", "rmn") for mpp in MPPS]
        assert f"| {label} | " + " | ".join(cells) + " |" in text, label
    assert "sensitivity.py --episodes 1 --seed 0 --json` (1 house, " in text


def test_sweep_mcse_gives_the_one_setting_asked_for():
    """One episode per validation house and MPP, one setting (500 particles, a scale walk of
    0.02): one row, that setting's, with its success rate per MPP (a mean of per-house rates
    of one episode, so a multiple of one over the number of houses) and a positive time."""
    from cmn_taichi.scene.houses import house_names

    report = run_json(
        "sweep_mcse", "--episodes", "1", "--particles", "500", "--scale-walks", "0.02"
    )
    assert (report["task"], report["episodes"]) == ("CG", 1)
    (row,) = report["rows"]
    assert (row["particles"], row["scale_walk"]) == (500, 0.02)
    houses = len(house_names("val"))
    assert set(row["sr"]) == set(MPPS)
    for mpp, rate in row["sr"].items():
        assert_share(rate, f"MPP {mpp}")
        assert rate * houses == pytest.approx(round(rate * houses))
    assert_positive(row["seconds"], "seconds")


def test_error_persistence_summarises_the_errors_of_one_episode():
    """One CMN episode on one validation house at MPP 0.5: nine cell-steps per step (the 3 x 3
    cells a prediction covers), the error rate and the conditional probabilities are shares,
    the pairs of all kinds add up to those of "all", and the success rate is that of the
    episodes listed."""
    report = run_json(
        "error_persistence", "--mpp", "0.5", "--split", "val", "--episodes", "1", "--houses", "1"
    )
    assert set(report) == {"0.5"}
    row = report["0.5"]
    assert row["cell_steps"] > 0 and row["cell_steps"] % 9 == 0
    assert_share(row["error_rate"], "error_rate")
    kinds = [k for k in ("same cell", "turned", "new cell") if k in row]
    assert kinds and "all" in row
    for kind in ["all", *kinds]:
        assert_share(row[kind]["p_wrong_after_wrong"], f"{kind} after wrong")
        assert_share(row[kind]["p_wrong_after_right"], f"{kind} after right")
        assert row[kind]["pairs"] > 0
    assert row["all"]["pairs"] == sum(row[k]["pairs"] for k in kinds)
    assert row["all"]["pairs"] < row["cell_steps"]
    if row["error_rate"] > 0:
        assert row["mean_error_run"] >= 1
    else:
        assert row["mean_error_run"] == 0
    assert_share(row["errors_lasting_3_or_more"], "errors_lasting_3_or_more")
    assert row["episodes"] == len(row["successes"]) == 1
    assert all(isinstance(s, bool) for s in row["successes"])
    assert row["sr"] == pytest.approx(sum(row["successes"]) / row["episodes"])


def test_mutation_kills_one_chosen_mutant_with_its_own_tests():
    """One mutant, chosen by --only: it is killed, not survived or stale, in the file it names,
    by a test of the files the mutant table gives it."""
    mutation = script_module("mutation")
    report = run_json("mutation", "--only", "far-off houses not recentred")
    assert (report["killed"], report["survived"], report["stale"]) == (1, 0, 0)
    (record,) = report["mutants"]
    mutant = next(m for m in mutation.MUTANTS if m.name == record["name"])
    assert record["status"] == "killed"
    assert record["file"] == mutant.file and (ROOT / mutant.file).is_file()
    caught_in = record["caught_by"].split("::")[0]
    assert any(caught_in == t or caught_in.startswith(t + "/") for t in mutant.tests), caught_in


def _records(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / "episodes.jsonl").read_text().splitlines()]


def test_ablation_pairs_each_choice_with_ours(tmp_path):
    """Task CG, one episode on one test house at MPP 0.5: one run folder per variant, each of
    that one episode; each row's success rate is its folder's, and its difference is that
    rate less ours (the pairing the script reports)."""
    ablation = script_module("ablation")
    out = tmp_path / "ablation"
    options = ["--out", str(out), "--task", "CG", "--mpp", "0.5", "--episodes", "1"]
    report = run_json("ablation", *options, "--houses", "1", "--workers", "1")
    assert (report["task"], report["method"]) == ("CG", "cmn")
    rows = report["rows"]
    assert set(rows) == set(ablation.VARIANTS)
    assert len([p for p in out.iterdir() if p.is_dir()]) == len(ablation.VARIANTS)
    ours = rows["ours"]["0.5"]["sr"]
    for name, row in rows.items():
        cell = row["0.5"]
        assert cell["episodes"] == 1 and cell["sr"] in (0.0, 1.0), name
        assert cell["difference"] == pytest.approx(cell["sr"] - ours), name
        assert _number(cell["se"]) and cell["se"] >= 0, name
    folders = {p.name: _records(p) for p in out.iterdir() if p.is_dir()}
    assert all(len(records) == 1 for records in folders.values())
    assert float(folders["ours"][0]["success"]) == ours


def test_robustness_runs_every_variant_and_scale_zero_is_cmn(tmp_path):
    """Task CG, one episode on one test house at MPP 0.5: every variant has its run folder of
    that one episode and a row with its success rate and SPL (mean and standard error); noise
    at scale 0 gives CMN's row exactly (the script's own check, reported as
    ``zero_is_noiseless``), and the table and figure are written."""
    robustness = script_module("robustness")
    out = tmp_path / "robustness"
    options = ["--out", str(out), "--tasks", "CG", "--mpp", "0.5", "--episodes", "1"]
    report = run_json("robustness", *options, "--houses", "1", "--workers", "1")
    assert (report["houses"], report["episodes"]) == (1, 1)
    rows = report["tasks"]["CG"]
    assert set(rows) == set(robustness.VARIANTS)
    for name, row in rows.items():
        mean, error = row["0.5"]["sr"]
        assert row["0.5"]["episodes"] == 1 and mean in (0.0, 1.0), name
        assert_share(row["0.5"]["spl"][0], f"{name} SPL")
        assert _number(error) and error >= 0, name
    assert report["zero_is_noiseless"] == {"CG": True}
    assert rows[robustness.ZERO] == rows[robustness.BASE]
    folders = [p for p in (out / "CG").iterdir() if p.is_dir()]
    assert len(folders) == len(robustness.VARIANTS)
    assert all(len(_records(folder)) == 1 for folder in folders)
    for name in ("robustness.json", "robustness.md", "robustness.png"):
        assert (out / name).is_file(), name


def test_results_page_is_written_from_a_reproductions_folders(tmp_path, capsys, taichi_cpu):
    """A reproduction folder of one table (Table III's methods and MPPs, one house, two
    episodes, as evaluate writes it): the page shows its rows beside the paper's, with the
    run's stamp and the page's own."""
    from cmn_taichi.cli import main

    folder = tmp_path / "paper"
    argv = ["evaluate", "--task", "CG", "--method", "rmn,cmn", "--houses", "1", "--episodes", "2"]
    assert main([*argv, "--out", str(folder / "table_III")]) == 0
    capsys.readouterr()
    out, readme = tmp_path / "page.md", tmp_path / "README.md"
    readme.write_text("# A README\n\n<!-- paper-tables -->\nold\n<!-- /paper-tables -->\n\nend\n")
    shown = run_json("results_page", str(folder), "--out", str(out), "--readme", str(readme))
    rows = shown["tables"]["III"]
    assert [(r["method"], r["mpp"]) for r in rows] == [
        (m, mpp) for m in ("rmn", "cmn") for mpp in MPPS
    ]
    assert all(r["episodes"] == 2 and r["houses"] == 1 for r in rows)
    text = out.read_text()
    for row in rows:
        assert f"| {row['mpp']} | {row['sr']:.1f} | {row['paper_sr']:.1f} |" in text
    assert shown["run_made_by"]["III"]["version"] == shown["made_by"]["version"]
    assert "written from the run's folders" in text and shown["made_by"]["date"] in text
    headline = readme.read_text()
    assert "old" not in headline and headline.endswith("<!-- /paper-tables -->\n\nend\n")
    for row in rows:
        low, high = row["sr_interval"]
        assert f"| {row['mpp']} | {row['sr']:.1f} [{low:.1f}-{high:.1f}] |" in headline
    # the Task CG tables of a results page, from the same run as point maps and as area maps
    page = tmp_path / "results.md"
    page.write_text("intro\n<!-- cg-variants -->\npasted\n<!-- /cg-variants -->\nafter\n")
    point = folder / "table_III"
    run_json("results_page", str(folder), "--out", str(out), "--cg-variants", str(point),
             str(point), str(page))  # fmt: skip
    written = page.read_text()
    assert "pasted" not in written and written.startswith("intro\n<!-- cg-variants -->")
    assert written.endswith("<!-- /cg-variants -->\nafter\n")
    cmn = next(r for r in rows if r["method"] == "cmn" and r["mpp"] == "0.3")
    assert f"| CMN | {cmn['sr']:.1f}% [" in written  # ours, as Table III's row gives it
    assert "| CMN, paper (Gibson) | 94.7% | 58.0% |" in written
    assert "| CMN, area maps | " in written and "| RND | - | - |" in written  # RND not run


def test_bench_scale_times_every_stage_on_tiled_houses():
    """Two sizes, both tasks, batches 1 and 2: the tiled world holds k x k copies of test_00
    (its map about the side asked for, 1 x 1 and 3 x 3 houses at MPP 0.3), every stage of every
    run is timed, and the growth ratios divide by the cells' growth."""
    report = run_json(
        "bench_scale", "--sizes", "30,100", "--batches", "1,2", "--steps", "3", "--rounds", "1"
    )
    worlds = report["worlds"]
    assert [w["tiles"] for w in worlds.values()] == ["1 x 1", "3 x 3"]
    small, large = (int(c) for c in worlds)
    assert large == pytest.approx(9 * small, rel=0.05)  # three houses each way
    one, nine = worlds.values()
    assert nine["triangles"] == 9 * one["triangles"] and nine["fine_cells"] == 9 * one["fine_cells"]
    stages = ("transition", "likelihood", "estimate", "plan", "observe", "env", "step", "setup")
    for task in ("CG", "CI"):
        for cells in worlds:
            for batch in ("1", "2"):
                row = report["ms_per_agent_step"][task][cells][batch]
                for stage in stages:  # a stage that never ran (no forward step) took 0
                    assert _number(row[stage]) and row[stage] >= 0, (stage, row[stage])
                for stage in ("likelihood", "estimate", "plan", "observe", "step", "setup"):
                    assert_positive(row[stage], stage)
        ratio = report["growth"][task][str(large)]["1"]["step"]
        steps = [report["ms_per_agent_step"][task][c]["1"]["step"] for c in worlds]
        assert ratio == pytest.approx(steps[1] / steps[0] / (large / small))


def test_the_office_tables_are_written_from_a_buildings_folder(tmp_path):
    """A folder as ``reproduce --tables buildings`` leaves it (its buildings.md and
    buildings.json, here of two made-up cells): the page gets the tables between its markers,
    under sub-headings, with the run's stamp; the rest of the page stays."""
    from cmn_taichi.evaluation.buildings import markdown

    entry = {"sr": 0.5, "spl": 0.25, "episodes": 4, "houses": 2}
    results = {"CG": {"near": {"cmn": {"0.3": {**entry, "sr_interval": [0.2, 0.8]}}}}}
    folder = tmp_path / "buildings"
    folder.mkdir()
    (folder / "buildings.md").write_text(markdown(results, 61.0, quick=True))
    stamp = {"version": "9.9.9", "commit": "abc", "date": "2026-01-01T00:00:00+00:00"}
    (folder / "buildings.json").write_text(json.dumps({"made_by": stamp}))
    page = tmp_path / "results.md"
    page.write_text("# Results\n\n<!-- buildings -->\nold\n<!-- /buildings -->\n\nafter\n")
    shown = run_json("results_page", "--buildings", str(folder), str(page))
    assert shown["rewritten"] == [str(page)]
    text = page.read_text()
    assert text.startswith("# Results\n\n<!-- buildings -->\n") and "old" not in text
    assert text.endswith("<!-- /buildings -->\n\nafter\n")
    assert "### Task CG" in text and "# CMN in office buildings" not in text
    assert "| CMN | near | 50.0% [20.0, 80.0] | 25.0% | 4 (2) | - | - | 0 |" in text
    assert "| MCSE | far | - | - | 0 |" in text
    assert "cmn_taichi 9.9.9, commit abc, 2026-01-01T00:00:00+00:00" in text
    assert "Wall-clock time of the run: 1 min 1 s." in text


def test_sketch_agreement_compares_a_drawing_with_its_known_grid():
    """One house, one seed, the pad style: the drawing read, its shares of agreeing cells and
    of occupied cells inside its walls in [0, 1], and the summary counting it."""
    report = run_json("sketch_agreement", "--styles", "pad", "--seeds", "1", "--houses", "1")
    (style,) = report["styles"]
    (row,) = style["drawings"]
    assert style["style"] == "pad" and row["house"] == "test_00" and "error" not in row
    for key in ("photo_known_any_shape", "inside_occupied"):
        assert_share(row[key], key)
    assert style["summary"]["drawings"] == 1 and style["summary"]["failed"] == 0
    assert_positive(report["seconds"], "seconds")


def _hd_folder(folder: Path, style: str, outcomes: dict) -> Path:
    """A Task HD run folder: ``outcomes[method][house]`` its episodes' successes (SPL 0.5 each
    success), run.json naming the style as evaluate does (the thin style not at all)."""
    folder.mkdir(parents=True)
    with (folder / "episodes.jsonl").open("w") as out:
        for method, by_house in outcomes.items():
            for house, successes in by_house.items():
                for k, success in enumerate(successes):
                    record = {"task": "HD", "method": method, "mpp": "0.3", "house": house}
                    record.update(episode=k, success=success, spl=0.5 * success)
                    record.update(geodesic_distance=4.0, path_length=8.0)
                    out.write(json.dumps(record) + "\n")
    settings = {} if style == "thin" else {"sketch_style": style}
    (folder / "run.json").write_text(json.dumps(settings))
    return folder


def test_results_page_writes_the_task_hd_table_from_its_runs(tmp_path):
    """Made-up runs of known outcomes (a worked example): CMN succeeds in 2 of 2 episodes of
    test_00 and 1 of 2 of test_01 (SR 75 %, house-averaged), RND in none; CMN on the pad style in
    1 of 2 of each (50 %). The page shows each row, the paper's, and the SR per house."""
    every = _hd_folder(tmp_path / "every", "thin", {
        "rnd": {"test_00": [False, False], "test_01": [False, False]},
        "cmn": {"test_00": [True, True], "test_01": [True, False]},
    })  # fmt: skip
    halves = {"cmn": {"test_00": [True, False], "test_01": [False, True]}}
    pad = _hd_folder(tmp_path / "pad", "pad", halves)
    page = tmp_path / "results.md"
    page.write_text("intro\n<!-- hd-variants -->\npasted\n<!-- /hd-variants -->\nafter\n")
    run_json("results_page", "--hd-variants", str(every), f"pad={pad}", str(page))
    text = page.read_text()
    assert "pasted" not in text and text.endswith("<!-- /hd-variants -->\nafter\n")
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert rows[1].startswith("| RND | 0.0% [") and rows[2].startswith("| CMN | 75.0% [")
    assert rows[3].startswith("| CMN, the pad style (ours) | 50.0% [")
    assert "| 4 (2) |" in rows[2]
    assert "| CMN, paper (Gibson) | 75.6% | 36.5% | - |" in text
    assert "CMN 100 / 50; " in text and "CMN, the pad style (ours) 50 / 50." in text
    wrong = _hd_folder(tmp_path / "wrong", "filled", {"cmn": {"test_00": [True]}})
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_")}
    refused = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "results_page.py"), "--hd-variants", str(every),
         f"pad={wrong}", str(page)], capture_output=True, text=True, env=env, cwd=ROOT,
    )  # fmt: skip
    assert refused.returncode != 0 and "another style than pad" in refused.stderr
