"""One spelling per concept across the commands: the old spellings of version 0.1 still work,
each with a warning line naming its new spelling; the horizon (``--max-steps``) wherever
episodes run, kept in run.json where it is not the paper's."""

import json

import pytest

from cmn_taichi.cli import main
from cmn_taichi.config import EnvConfig
from cmn_taichi.errors import CmnError

CG = ["--task", "CG", "--mpp", "0.5", "--no-figures", "--json"]


def _json(capsys, argv) -> tuple[dict, str]:
    assert main(argv) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out), captured.err


def test_old_spellings_work_with_a_warning(tmp_path, capsys, taichi_cpu):
    """``navigate --mesh H --overwrite`` runs the episode that ``navigate H --force`` runs."""
    new, err = _json(capsys, ["navigate", "test_00", *CG, "--out", str(tmp_path / "n")])
    assert "warning" not in err
    old = ["navigate", "--mesh", "test_00", *CG, "--out", str(tmp_path / "n"), "--overwrite"]
    again, err = _json(capsys, old)
    assert "--mesh is now spelt HOUSE" in err and "--overwrite is now spelt --force" in err
    keys = ("start", "goal", "steps", "success", "spl")
    assert [{k: r[k] for k in keys} for r in again["episodes"]] == [
        {k: r[k] for k in keys} for r in new["episodes"]
    ]


def test_a_house_given_twice_is_refused(tmp_path, capsys):
    assert main(["navigate", "test_00", "--mesh", "test_01", "--out", str(tmp_path)]) == 2
    assert "give the house once" in capsys.readouterr().err


def test_evaluate_takes_the_old_method_and_model_spellings(tmp_path, capsys, taichi_cpu):
    argv = ["evaluate", "--task", "CG", "--mesh", "test_00", "--mpp", "0.5", "--episodes", "1"]
    summary, err = _json(capsys, [*argv, "--methods", "rnd", "--json", "--out", str(tmp_path)])
    assert "--methods is now spelt --method" in err
    assert list(summary["results"]["CG"]) == ["rnd"]
    assert summary["houses"] == ["test_00"]


def test_max_steps_ends_an_episode_and_is_recorded(tmp_path, capsys, taichi_cpu):
    """test_00's first episode at MPP 0.5 takes 106 steps; with --max-steps 90 it is the same
    episode (its greedy follower's 79 forward steps fit the horizon, so it is still drawn),
    cut after step 90; run.json keeps a horizon that is not the paper's."""
    summary, _ = _json(capsys, ["navigate", "test_00", *CG, "--out", str(tmp_path / "a")])
    (full,) = summary["episodes"]
    assert full["shortest_path_length"] / 0.15 < 90 < full["steps"]
    short = ["navigate", "test_00", *CG, "--max-steps", "90", "--out", str(tmp_path / "b")]
    (cut,) = _json(capsys, short)[0]["episodes"]
    assert cut["steps"] == 90 and not cut["success"]
    assert cut["trajectory"] == full["trajectory"][:90]
    run = ["evaluate", "--task", "CG", "test_00", "--mpp", "0.5", "--episodes", "1"]
    _json(
        capsys,
        [*run, "--method", "rnd", "--max-steps", "7", "--json", "--out", str(tmp_path / "e")],
    )
    assert json.loads((tmp_path / "e" / "run.json").read_text())["max_steps"] == 7


def test_the_horizon_is_refused_where_it_means_nothing():
    for horizon in (0, -1, 10**6, 2.5):
        with pytest.raises(CmnError, match="horizon"):
            EnvConfig(horizon=horizon)


def test_a_scaled_horizon_and_a_band_of_trips_are_run_and_recorded(tmp_path, capsys, taichi_cpu):
    """``--max-steps scaled --geodesic-range 7,12``: every episode's trip lies in the band, each
    one RND does not finish ends after max(500, ceil(13 d / 0.15)) steps (607 or more for d >=
    7 m), and run.json records the scale and the band, so that a run of another band is
    refused rather than resumed."""
    import math

    argv = ["evaluate", "--task", "CG", "test_00", "--mpp", "0.5", "--episodes", "3"]
    argv += ["--method", "rnd", "--max-steps", "scaled", "--geodesic-range", "7,12"]
    _json(capsys, [*argv, "--json", "--out", str(tmp_path / "s")])
    records = [json.loads(line) for line in (tmp_path / "s" / "episodes.jsonl").open()]
    assert all(7 <= r["geodesic_distance"] <= 12 for r in records)
    failed = [r for r in records if not r["success"]]
    assert failed
    for r in failed:
        assert r["steps"] == max(500, math.ceil(13 * r["geodesic_distance"] / 0.15)) >= 607
    run = json.loads((tmp_path / "s" / "run.json").read_text())
    assert run["horizon_scale"] == 13 and run["geodesic_range"] == [7, 12]
    other = [*argv[:-1], "7,13", "--out", str(tmp_path / "s")]
    assert main(other) == 2
    assert "geodesic_range: [7.0, 12.0] there, [7.0, 13.0] now" in capsys.readouterr().err


def test_a_band_of_trips_is_refused_with_an_episodes_file(tmp_path, capsys):
    episodes = tmp_path / "e.json"
    episodes.write_text('{"episodes": []}')
    argv = ["evaluate", "--episodes-file", str(episodes), "--geodesic-range", "1,5"]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    assert "--episodes-file gives its own" in capsys.readouterr().err


EVALUATE = ["evaluate", "--out", "o"]  # parsed, not run

# Each option of the method and the robot, with a value other than its default, and the
# RunConfig it should give, written out by hand: the oracle of the options made from the
# configs' fields (cmn_taichi.config.option).
FIELD_OPTIONS = [
    (["--tree-depth", "3"], "agent", {"tree_depth": 3}),
    (["--likelihood", "exact"], "agent", {"likelihood": "exact"}),
    (["--transition-p", "step"], "agent", {"transition_p": "step"}),
    (["--path-connectivity", "4"], "agent", {"path_connectivity": 4}),
    (["--lagged-update"], "agent", {"lagged_update": True}),
    (["--no-sliding"], "env", {"sliding": False}),
    (["--spl-reference", "geodesic"], "env", {"spl_reference": "geodesic"}),
    (["--crop-at", "nearest-free"], "env", {"crop_at": "nearest-free"}),
    (["--cell-offset", "authors"], "env", {"cell_offset": "authors"}),
    (["--heading", "unknown"], "env", {"heading": "unknown"}),
    (
        ["--actuation-noise", "locobot", "--actuation-noise-scale", "0.5", "--compass"],
        "env",
        {"actuation_noise": "locobot", "actuation_noise_scale": 0.5, "compass": True},
    ),
]


@pytest.mark.parametrize("command", ["evaluate", "navigate"])
@pytest.mark.parametrize(("options", "part", "changed"), FIELD_OPTIONS)
def test_each_method_option_changes_its_field_and_no_other(command, options, part, changed):
    from dataclasses import replace

    from cmn_taichi.cli import build_parser
    from cmn_taichi.cli.common import run_config
    from cmn_taichi.config import RunConfig

    out = ["--out", "o"] if command == "evaluate" else []
    got = run_config(build_parser().parse_args([command, *out, *options]))
    expected = replace(RunConfig(), **{part: replace(getattr(RunConfig(), part), **changed)})
    assert got == expected
    assert run_config(build_parser().parse_args([command, *out])) == RunConfig()


def test_every_option_field_has_its_option_in_both_commands():
    """A field declared with an option (its help beside it) is an option of evaluate and of
    navigate, under its name: none is declared and left out."""
    from dataclasses import fields

    from cmn_taichi.cli import build_parser
    from cmn_taichi.config import AgentConfig

    declared = [f for c in (AgentConfig, EnvConfig) for f in fields(c) if "help" in f.metadata]
    assert len(declared) == 13
    tested = {name for options, _, changed in FIELD_OPTIONS for name in changed}
    assert tested == {f.name for f in declared}
    for command in ("evaluate", "navigate"):
        out = ["--out", "o"] if command == "evaluate" else []
        parsed = build_parser().parse_args([command, *out])  # None: not given, the protocol's holds
        assert all(getattr(parsed, f.name) is None for f in declared)


def test_the_authors_code_protocol_is_its_four_choices_and_an_option_given_overrides_one():
    from cmn_taichi.cli import build_parser
    from cmn_taichi.cli.common import run_config

    authors = run_config(build_parser().parse_args([*EVALUATE, "--protocol", "authors-code"]))
    assert (authors.env.crop_at, authors.env.cell_offset) == ("nearest-free", "authors")
    assert (authors.agent.path_connectivity, authors.agent.lagged_update) == (4, True)
    argv = [*EVALUATE, "--protocol", "authors-code", "--path-connectivity", "8"]
    mixed = run_config(build_parser().parse_args(argv))
    assert mixed.agent.path_connectivity == 8 and mixed.agent.lagged_update
    assert mixed.env == authors.env


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--tree-depth", "9"], "must be at most 8"),
        (["--path-connectivity", "6"], "invalid choice"),
        (["--actuation-noise-scale", "nan"], "finite"),
    ],
)
def test_a_method_option_out_of_its_range_is_a_usage_error(capsys, options, message):
    from cmn_taichi.cli import build_parser

    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args([*EVALUATE, *options])
    assert exit_.value.code == 2 and message in capsys.readouterr().err
