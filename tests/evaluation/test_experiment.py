"""The library under the command line: an :class:`Experiment` run from Python writes the same
bytes as ``evaluate`` with the same settings; a method defined here, outside the package, is
registered and evaluated by name; a spec refuses what the command line refuses, in the same
words; it round-trips through JSON; a finished folder reads back; and ``import cmn_taichi``
stays light."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import TurnsInPlace

import cmn_taichi as cmn
from cmn_taichi.cli import main
from cmn_taichi.config import AgentConfig, EnvConfig, RunConfig
from cmn_taichi.errors import CmnError

SMALL = {"task": "CG", "methods": ("cmn", "rmn"), "mpps": (0.4, 0.5), "houses": 2, "episodes": 2}
ARGV = ["evaluate", "--task", "CG", "--method", "cmn,rmn", "--mpp", "0.4,0.5", "--houses", "2"]
ARGV += ["--episodes", "2", "--json"]


def test_an_experiment_writes_the_bytes_evaluate_writes(tmp_path, taichi_cpu, capsys):
    """2 houses, 2 methods, 2 MPPs: results.json, episodes.jsonl and table.md are the same
    bytes from Python as from the command line, and run.json but for its date."""
    results = cmn.Experiment(cmn.EvaluationSpec(**SMALL), tmp_path / "api").run(progress=False)
    assert main([*ARGV, "--out", str(tmp_path / "cli")]) == 0
    capsys.readouterr()
    for name in ("results.json", "episodes.jsonl", "table.md"):
        assert (tmp_path / "api" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    # run.json: the same but for when each run was made
    runs = [json.loads((tmp_path / f / "run.json").read_text()) for f in ("api", "cli")]
    made = [run.pop("made_by") for run in runs]
    assert runs[0] == runs[1] and made[0]["version"] == made[1]["version"] == cmn.__version__
    assert all(m["date"].endswith("+00:00") for m in made)
    assert len(results.records) == 2 * 2 * 2 * 2
    # the table's cells, against the records by hand: the mean over houses of each's mean
    for method in ("cmn", "rmn"):
        for mpp in ("0.4", "0.5"):
            by_house = {}
            for r in results.records:
                if (r["method"], r["mpp"]) == (method, mpp):
                    by_house.setdefault(r["house"], []).append(float(r["success"]))
            expected = np.mean([np.mean(v) for v in by_house.values()])
            assert results.cell(method, mpp)["sr"] == pytest.approx(expected)
            houses = results.per_house()
            assert np.mean([houses[h][method][mpp]["sr"] for h in by_house]) == pytest.approx(
                expected
            )
    loaded = cmn.load_results(tmp_path / "cli")
    assert loaded.summary == results.summary and loaded.records == results.records
    assert loaded.to_markdown() == results.to_markdown()


def _turner(configs, occupancy):
    return TurnsInPlace()


def test_a_method_of_ones_own_is_registered_and_evaluated(tmp_path, taichi_cpu):
    method = cmn.MethodSpec("turner", "Turner", "turns left forever", _turner, sees_images=False)
    cmn.register_method(method)
    try:
        spec = cmn.EvaluationSpec(methods=("turner", "cmn"), mpps=(0.5,), houses=1, episodes=3)
        results = cmn.Experiment(spec, tmp_path).run(progress=False)
        turner = [r for r in results.records if r["method"] == "turner"]
        assert len(turner) == 3 and not any(r["success"] for r in turner)
        assert all(r["path_length"] == 0.0 for r in turner)  # it never moved
        assert results.cell("turner", 0.5)["sr"] == 0.0
        assert "| Turner |" in results.to_markdown()
        with pytest.raises(CmnError, match="a method named 'turner' exists"):
            cmn.register_method(cmn.MethodSpec("turner", "T2", "", _turner))
    finally:
        cmn.METHODS.pop("turner")


@pytest.mark.parametrize(
    ("spec", "argv", "words"),
    [
        (
            {"task": "HD", "mpps": (0.3,)},
            ["--task", "HD", "--mpp", "0.3"],
            "Task HD imports each drawing at cells of 0.3 m on average; drop --mpp",
        ),
        (
            {"methods": ("mcse",), "run": RunConfig(agent=AgentConfig(lagged_update=True))},
            ["--method", "mcse", "--lagged-update"],
            "the lagged update is the authors' CMN code's; drop it or MCSE",
        ),
        (
            {"task": "CI", "run": RunConfig(agent=AgentConfig(likelihood="exact"))},
            ["--task", "CI", "--likelihood", "exact"],
            "--likelihood scores grid observations",
        ),
        (
            {"methods": ("rmn",), "run": RunConfig(env=EnvConfig(heading="unknown"))},
            ["--method", "rmn", "--heading", "unknown"],
            "rmn needs the robot's heading",
        ),
        (
            {"mpps": (0.5, 0.50000000001)},
            ["--mpp", "0.5,0.50000000001"],
            "two MPPs are both 0.5 as results name them",
        ),
    ],
)
def test_a_spec_refuses_what_the_command_line_refuses_in_the_same_words(
    tmp_path, capsys, spec, argv, words
):
    with pytest.raises(CmnError) as refused:
        cmn.EvaluationSpec(**spec)
    assert words in str(refused.value)
    assert main(["evaluate", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in " ".join(str(refused.value).split())
    assert " ".join(str(refused.value).split()) in err
    assert not (tmp_path / "o").exists()


def test_a_compass_without_actuation_noise_is_refused_by_the_config():
    with pytest.raises(CmnError, match="a compass corrects a heading that actuation noise"):
        EnvConfig(compass=True)
    EnvConfig(compass=True, actuation_noise="locobot")


def test_the_authors_code_protocol_is_a_preset_of_the_config():
    authors = RunConfig().with_protocol("authors-code")
    assert (authors.env.crop_at, authors.env.cell_offset) == ("nearest-free", "authors")
    assert (authors.agent.path_connectivity, authors.agent.lagged_update) == (4, True)
    assert RunConfig().with_protocol("ours") == RunConfig()
    with pytest.raises(CmnError, match="unknown protocol"):
        RunConfig().with_protocol("theirs")


def test_a_spec_round_trips_through_json(tmp_path):
    spec = cmn.EvaluationSpec(
        task="CG",
        methods=("cmn", "mcse"),
        mpps=(0.3, 0.5),
        meshes=("test_01",),
        episodes=7,
        seed=3,
        run=RunConfig(env=EnvConfig(actuation_noise="locobot", compass=True)).with_protocol("ours"),
        coarse=cmn.CoarseMapConfig(method="area", occupancy_threshold=0.3),
        map_origin=None,
    )
    text = json.dumps(spec.to_json())
    assert cmn.EvaluationSpec.from_json(json.loads(text)) == spec
    with pytest.raises(CmnError, match="unknown evaluation spec field 'colour'"):
        cmn.EvaluationSpec.from_json({"colour": "red"})


def test_a_resumed_run_with_a_changed_tree_depth_is_refused_naming_both_values(
    tmp_path, taichi_cpu
):
    """A folder never mixes two tree depths: the second run is refused, the setting named with
    the folder's value and the new one."""
    spec = cmn.EvaluationSpec(methods=("cmn",), mpps=(0.5,), houses=1, episodes=1)
    first = cmn.Experiment(spec, tmp_path).run(progress=False)
    deeper = cmn.EvaluationSpec(
        methods=("cmn",),
        mpps=(0.5,),
        houses=1,
        episodes=1,
        run=RunConfig(agent=AgentConfig(tree_depth=3)),
    )
    with pytest.raises(CmnError, match=r"tree_depth: 2 there, 3 now"):
        cmn.Experiment(deeper, tmp_path).run(progress=False)
    again = cmn.Experiment(spec, tmp_path)
    assert again.run(progress=False).records == first.records and again.resumed


def test_a_folder_of_records_with_heading_indices_is_not_resumed(tmp_path, taichi_cpu):
    """Records before 0.2 gave the start heading as an index (2 for west, now 180): a folder
    of them (its run.json without ``record_headings``) is refused, not filled with records of
    the other unit."""
    import json

    spec = cmn.EvaluationSpec(methods=("rnd",), mpps=(0.5,), houses=1, episodes=1)
    cmn.Experiment(spec, tmp_path).run(progress=False)
    record = json.loads((tmp_path / "episodes.jsonl").read_text())
    assert record["start"][2] in (0, 90, 180, 270)
    run = json.loads((tmp_path / "run.json").read_text())
    del run["record_headings"]
    (tmp_path / "run.json").write_text(json.dumps(run))
    with pytest.raises(CmnError, match=r'record_headings: null there, "degrees" now'):
        cmn.Experiment(spec, tmp_path).run(progress=False)


def test_importing_the_package_loads_neither_torch_nor_taichi():
    code = (
        "import sys, cmn_taichi as c; c.EvaluationSpec; c.Experiment; c.WorldSpec; "
        "print(int('torch' in sys.modules), int('taichi' in sys.modules), len(c.__all__))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    torch, taichi, names = map(int, out.stdout.split())
    assert (torch, taichi) == (0, 0) and names > 20
    for name in cmn.__all__:
        assert getattr(cmn, name) is not None
