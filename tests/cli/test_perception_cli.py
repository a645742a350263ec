"""``train``, ``models`` and ``predict``: a tiny training run end to end, the bundled models and
their scores, and predictions from a rendered pose and from a photo panorama."""

import json

import numpy as np
import pytest
import torch
from helpers import write_tiny_datasets

from cmn_taichi.cli import main
from cmn_taichi.perception import checkpoint


@pytest.fixture(scope="module")
def data(tmp_path_factory, taichi_cpu):
    """The train, val and test datasets the train command looks for, rendered in a small room
    (so that the command finds them finished and renders nothing)."""
    return write_tiny_datasets(tmp_path_factory.mktemp("data"))


TINY = ["--mpp", "0.5", "--samples", "40", "--val-samples", "9", "--test-samples", "9"]


@pytest.mark.slow  # 4-5 s: renders data, trains and scores a model
def test_train_writes_a_scored_checkpoint_that_models_lists(tmp_path, data, capsys):
    out = tmp_path / "m.pt"
    args = ["train", *TINY, "--data", str(data), "--epochs", "2", "--out", str(out), "--json"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    (model,) = report["models"]
    assert model["epochs"] == 2 and model["best_epoch"] in (1, 2) and model["seed"] == 0
    assert set(model["test"]["trivial"]) == {"all free", "training mean"}
    assert model["data"]["train"]["samples"] == 40 and model["data"]["test"]["samples"] == 9
    assert {split["label_at"] for split in model["data"].values()} == {"sample"}
    loaded = checkpoint.load(out)
    assert loaded.mpp == 0.5 and loaded.record["test"]["accuracy"] == model["test"]["accuracy"]

    assert main(["models", str(out), "--json"]) == 0
    (listed,) = json.loads(capsys.readouterr().out)["models"]
    assert listed["mpp"] == 0.5 and listed["test_accuracy"] == model["test"]["accuracy"]
    assert listed["test_iou"] == model["test"]["iou"] and listed["bundled"] is False

    trained = out.read_bytes()
    assert main(args) == 0  # this run, finished: kept as it is, and reported again
    assert json.loads(capsys.readouterr().out)["models"][0]["test"] == model["test"]
    assert out.read_bytes() == trained
    other = ["train", *TINY, "--data", str(data), "--epochs", "3", "--out", str(out)]
    assert main(other) == 2  # another run's checkpoint: not overwritten without --force
    assert "--force" in capsys.readouterr().err

    seeds = ["train", *TINY, "--data", str(data), "--epochs", "1", "--seeds", "0,1"]
    assert main([*seeds, "--out", str(tmp_path / "s.pt"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [m["seed"] for m in report["models"]] == [0, 1]
    assert (tmp_path / "s_seed0.pt").is_file() and (tmp_path / "s_seed1.pt").is_file()
    assert "test_accuracy_stdev" in report
    # stopped while it trained seed 1: the rerun keeps seed 0's and trains seed 1 alike
    first, second = ((tmp_path / f"s_seed{k}.pt").read_bytes() for k in (0, 1))
    (tmp_path / "s_seed1.pt").unlink()
    assert main([*seeds, "--out", str(tmp_path / "s.pt"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert [m["wall_seconds"] == 0.0 for m in again["models"]] == [True, False]
    assert (tmp_path / "s_seed0.pt").read_bytes() == first
    retrained, stored = checkpoint.load(tmp_path / "s_seed1.pt"), load_bytes(second)
    assert all(torch.equal(retrained.model.state_dict()[k], v) for k, v in stored.items())


def load_bytes(data: bytes) -> dict:
    """The weights of a checkpoint's bytes, as float32 (as checkpoint.load gives them)."""
    import io

    payload = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    return {k: v.float() for k, v in payload["state_dict"].items()}


def test_train_on_other_labels_refuses_the_datasets_there(tmp_path, data, capsys):
    """--label-at nearest-free wants datasets labelled so: those in --data are labelled at the
    sample cell, and are neither trained on nor replaced."""
    before = sorted(p.name for p in (data / "train_0.5").iterdir())
    args = ["train", *TINY, "--data", str(data), "--label-at", "nearest-free"]
    assert main([*args, "--out", str(tmp_path / "m.pt")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "choose another --data" in err
    assert "labels at the sample cell" in err and "labels at the nearest-free cell" in err
    assert sorted(p.name for p in (data / "train_0.5").iterdir()) == before
    assert not (tmp_path / "m.pt").exists()


def test_the_bundled_models_are_listed_with_their_test_scores(capsys):
    assert main(["models", "--json"]) == 0
    models = json.loads(capsys.readouterr().out)["models"]
    assert {m["mpp"] for m in models} >= {0.3}
    for m in models:
        assert m["bundled"] and 0.0 < m["test_accuracy"] <= 1.0 and 0.0 <= m["test_iou"] <= 1.0
        assert m["test_accuracy"] > max(t["accuracy"] for t in m["test_trivial"].values())


def test_predict_at_a_pose_draws_the_prediction_and_its_label(tmp_path, capsys, taichi_cpu):
    out = tmp_path / "fig.png"
    assert main(["predict", "test_00", "--pose", "5,3,90", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert out.stat().st_size > 10_000
    assert np.shape(report["predicted_cells"]) == (3, 3) and np.shape(report["label"]) == (3, 3)
    assert 0.0 <= report["accuracy"] <= 1.0


def test_predict_reads_a_photo_panorama_in_any_order_and_size(tmp_path, capsys, taichi_cpu):
    """A photo of four views side by side, of another size and order, predicts as the same
    views rendered and given in the model's order."""
    import cv2

    from cmn_taichi.config import PanoramaCamera
    from cmn_taichi.perception.inputs import read_panorama
    from cmn_taichi.sim.world import load_world

    world = load_world("test_00")
    views = world.renderer(PanoramaCamera(160, 160)).render(np.array([[5.0, 3.0, 0.0]])).rgb[0]
    order = [2, 0, 3, 1]  # back, front, right, left from the left
    photo = np.concatenate([views[k] for k in order], axis=1)
    path = tmp_path / "photo.png"
    cv2.imwrite(str(path), cv2.cvtColor(photo, cv2.COLOR_RGB2BGR))
    read = read_panorama(path, [order.index(k) for k in range(4)])
    for k in range(4):
        expected = cv2.resize(views[k], (80, 80), interpolation=cv2.INTER_AREA)
        np.testing.assert_array_equal(read[k], expected)
    out = tmp_path / "fig.png"
    given = ["--panorama", str(path), "--order", "back,front,right,left", "--out", str(out)]
    assert main(["predict", *given, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["label"] is None and out.is_file()


@pytest.mark.slow  # 10-20 s: one dataset here, in two processes and on a Ray of two workers
@pytest.mark.xdist_group("ray")
def test_a_dataset_rendered_in_processes_or_on_ray_is_the_one_rendered_here(
    tmp_path, capsys, ray_here
):
    """Shards are jobs: the same manifest, content hash by content hash, and the same arrays."""
    args = ["dataset", "--split", "val", "--mpp", "0.5", "--samples", "12", "--shard-size", "4"]
    assert main([*args, "--out", str(tmp_path / "here")]) == 0
    assert main([*args, "--workers", "2", "--out", str(tmp_path / "processes")]) == 0
    assert main([*args, "--ray", "--out", str(tmp_path / "ray")]) == 0
    capsys.readouterr()
    here = json.loads((tmp_path / "here" / "manifest.json").read_text())
    assert len(here["shards"]) == 3 and all(s["sha256"] for s in here["shards"])
    for name in ("processes", "ray"):
        assert json.loads((tmp_path / name / "manifest.json").read_text()) == here
        for shard in here["shards"]:
            with np.load(tmp_path / name / shard["file"]) as got:
                with np.load(tmp_path / "here" / shard["file"]) as expected:
                    for key in expected.files:
                        np.testing.assert_array_equal(got[key], expected[key])
