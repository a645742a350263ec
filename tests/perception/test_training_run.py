"""The training engine from Python: a :class:`TrainingSpec` refuses what ``train`` refuses, with
the command's line; it reads back from its JSON; a :class:`TrainingRun` trains the weights the
command trains with the same settings, and keeps a checkpoint it finished."""

import json
from pathlib import Path

import pytest
import torch
from helpers import write_tiny_datasets

import cmn_taichi as cmn
from cmn_taichi.cli import main
from cmn_taichi.errors import CmnError
from cmn_taichi.perception import checkpoint
from cmn_taichi.perception.training_run import TrainingRun, TrainingSpec

TINY = {"mpp": 0.5, "samples": 40, "val_samples": 9, "test_samples": 9, "epochs": 1}
TIMINGS = ("train_seconds", "wall_seconds", "seconds")


@pytest.fixture(scope="module")
def data(tmp_path_factory, taichi_cpu):
    """The datasets a tiny run looks for, rendered in a small room (none is rendered there)."""
    return write_tiny_datasets(tmp_path_factory.mktemp("data"))


def test_the_spec_refuses_what_the_command_refuses_with_its_line(tmp_path, capsys):
    out = tmp_path / "m.txt"
    with pytest.raises(CmnError) as refused:
        TrainingSpec(out=out)
    assert main(["train", "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"error: {refused.value}\n"
    assert str(refused.value) == f"--out must name a .pt file, got {out}"
    assert not out.exists()


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"seeds": (1, 1)}, "a seed is named twice in --seeds 1,1"),
        ({"seeds": ()}, "--seeds needs one seed or more"),
        ({"seed": -1}, "--seed must be 0 to 4294967295"),
        ({"seeds": (0, 2**32)}, "--seeds must be 0 to 4294967295"),
        ({"epochs": 0}, "--epochs must be 1 to 1000"),
        ({"samples": 0}, "--samples must be 1 to 1000000"),
        ({"test_samples": 2.5}, "--test-samples must be a whole number"),
        ({"threads": 0}, "--threads must be 1 to 1024"),
        ({"mpp": float("nan")}, "meters per cell must be positive"),
        ({"lr": 0.0}, "--lr must be a positive number"),
        ({"label_at": "corner"}, "unknown --label-at 'corner'"),
        ({"architecture": "resnet"}, "unknown architecture 'resnet'"),
    ],
)
def test_the_spec_refuses_a_field_out_of_range_in_one_line(values, message):
    with pytest.raises(CmnError, match=message.replace("(", r"\(")) as refused:
        TrainingSpec(out=Path("m.pt"), **values)
    assert "\n" not in str(refused.value)


def test_the_spec_reads_back_from_its_json_and_names_each_seed_s_checkpoint():
    spec = TrainingSpec(
        out="models/m.pt",
        mpp=0.4,
        seeds=[0, 2],
        data="somewhere",
        epochs=3,
        lr=0.002,
        flip=False,
        threads=2,
        label_at="nearest-free",
    )
    assert spec.out == Path("models/m.pt") and spec.seeds == (0, 2)
    assert TrainingSpec.from_json(json.loads(json.dumps(spec.to_json()))) == spec
    assert spec.checkpoints == [Path("models/m_seed0.pt"), Path("models/m_seed2.pt")]
    assert spec.data_folder("val") == Path("somewhere/val_0.4")
    assert TrainingSpec(out="m.pt", seed=5).checkpoints == [Path("m.pt")]
    with pytest.raises(CmnError, match="unknown training spec field 'epoch'"):
        TrainingSpec.from_json({"out": "m.pt", "epoch": 2})
    assert cmn.TrainingSpec is TrainingSpec and cmn.TrainingRun is TrainingRun


def _without_timings(value):
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if k not in TIMINGS}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


@pytest.mark.slow  # 3-4 s: trains two tiny models
def test_a_run_from_python_trains_the_weights_the_command_trains(tmp_path, data, capsys):
    spec = TrainingSpec(out=tmp_path / "api.pt", data=data, **TINY)
    results = TrainingRun(spec).run(progress=False)
    assert results.paths == [spec.out] and capsys.readouterr().err == ""
    options = ["--mpp", "0.5", "--samples", "40", "--val-samples", "9", "--test-samples", "9"]
    cli = tmp_path / "cli.pt"
    argv = ["train", *options, "--epochs", "1", "--data", str(data), "--out", str(cli), "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report.pop("made_by")["version"] == cmn.__version__  # the command says who made it
    api_weights = checkpoint.load(spec.out).model.state_dict()
    cli_weights = checkpoint.load(cli).model.state_dict()
    assert api_weights.keys() == cli_weights.keys()
    assert all(torch.equal(api_weights[k], cli_weights[k]) for k in api_weights)
    summary = json.loads(json.dumps(results.summary))
    for listed in (summary, report):
        (model,) = listed["models"]
        assert model.pop("out") in (str(spec.out), str(cli))
    assert _without_timings(summary) == _without_timings(report)

    trained = spec.out.read_bytes()
    again = TrainingRun(spec).run(progress=False)  # finished: kept, nothing trained
    assert again.records[0]["wall_seconds"] == 0.0 and spec.out.read_bytes() == trained
    with pytest.raises(CmnError, match="pass --force"):  # another run's checkpoint
        TrainingRun(TrainingSpec(out=spec.out, data=data, **{**TINY, "epochs": 2})).run(False)
    assert spec.out.read_bytes() == trained
