"""Episodes watched one by one through the library (``NavigationSpec``, ``Navigation``): the
records ``navigate`` writes, and the refusals it gives, in the same words."""

import json
from pathlib import Path

import pytest

import cmn_taichi as cmn
from cmn_taichi.cli import main


def test_the_library_runs_what_navigate_runs(tmp_path, capsys, taichi_cpu):
    argv = ["navigate", "test_01", "--task", "CG", "--mpp", "0.4", "--episodes", "2"]
    assert main([*argv, "--seed", "3", "--no-figures", "--json", "--out", str(tmp_path)]) == 0
    by_command = json.loads(capsys.readouterr().out)["episodes"]
    spec = cmn.NavigationSpec(cmn.WorldSpec("test_01"), task="CG", mpp=0.4, episodes=2, seed=3)
    navigation = cmn.Navigation(spec)
    navigation.prepare()
    records = navigation.records(navigation.run(pictures=False))
    # the command's JSON is the records' JSON
    assert json.loads(json.dumps(records)) == by_command


@pytest.mark.parametrize(
    ("fields", "cli", "words"),
    [
        ({"task": "CG", "model": Path("m.pt")}, ["--task", "CG", "--model", "m.pt"], "--model"),
        ({"goal": (1.0, 1.0), "goal_cell": (2, 2)}, ["--goal=1,1", "--goal-cell=2,2"], "both"),
        (
            {"task": "CG", "method": "rmn-step-model"},
            ["--task", "CG", "--method", "rmn-step-model"],
            "Task CG form",
        ),
    ],
)
def test_the_library_refuses_what_navigate_refuses(tmp_path, capsys, fields, cli, words):
    with pytest.raises(cmn.CmnError, match=words) as refused:
        cmn.NavigationSpec(**fields)
    assert main(["navigate", *cli, "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == f"error: {refused.value}"


@pytest.mark.parametrize("degrees", [45.0, 1e308, -450.0, float("nan")])
def test_a_start_heading_that_is_not_one_of_the_four_is_refused(degrees):
    with pytest.raises(cmn.CmnError, match="one of four headings"):
        cmn.NavigationSpec(start=(1.0, 1.0, degrees))
    cmn.NavigationSpec(start=(1.0, 1.0, -90.0))  # south, as 270


def test_what_a_killed_run_left_half_written_is_swept_and_nothing_else(tmp_path):
    """A navigate killed while it encoded its MP4 leaves the hidden partial file: the next run
    into the folder removes it before it starts, and leaves every other file alone."""
    from cmn_taichi.evaluation.navigation import Navigation, NavigationSpec
    from cmn_taichi.files import partial_path
    from cmn_taichi.sim.world_spec import WorldSpec

    navigation = Navigation(NavigationSpec(WorldSpec("test_00"), task="CG", episodes=2))
    left = partial_path(tmp_path / "animation_001.mp4")
    left.write_bytes(b"half an mp4")
    others = [tmp_path / ".animation_001.mp4.keep", tmp_path / "notes.txt"]
    for other in others:
        other.write_text("the user's")
    files = navigation.output_files(tmp_path, pictures=True)
    assert [paths["mp4"].name for paths in files] == ["animation_000.mp4", "animation_001.mp4"]
    assert not left.exists() and all(p.read_text() == "the user's" for p in others)
