"""Damaged checkpoints are refused in one line: weights that are not finite (a training run that
diverged, a file damaged, a weight beyond float16's range when saved), entries missing or of
another type, a file that holds no dictionary; the CLI says so without a traceback."""

import numpy as np
import pytest
import torch

from cmn_taichi.errors import CmnError
from cmn_taichi.perception import checkpoint
from cmn_taichi.perception.model import SmallCNN, predict


@pytest.fixture()
def saved(tmp_path):
    """A small network's checkpoint, as saved, and the payload it holds."""
    torch.manual_seed(0)
    path = tmp_path / "m.pt"
    checkpoint.save(path, SmallCNN(width=8, hidden=32, channels=8).eval(), {"mpp": 0.3})
    return path, torch.load(path, weights_only=True)


def _damaged(path, payload) -> None:
    torch.save(payload, path)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_weights_that_are_not_finite_are_refused_naming_them(saved, value):
    path, payload = saved
    name = next(k for k, v in payload["state_dict"].items() if v.is_floating_point())
    weights = payload["state_dict"][name].clone()
    weights.view(-1)[3] = value
    _damaged(path, {**payload, "state_dict": {**payload["state_dict"], name: weights}})
    with pytest.raises(CmnError) as refused:
        checkpoint.load(path)
    message = str(refused.value)
    assert f"holds weights that are not finite (NaN or inf) in {name}:" in message
    assert "\n" not in message


def test_a_weight_beyond_float16_becomes_inf_when_saved_and_is_refused(saved):
    """Checkpoints store float16: a weight of 1e5 (float16 tops at 65,504) is saved as inf."""
    path, _ = saved
    model = SmallCNN(width=8, hidden=32, channels=8)
    with torch.no_grad():
        next(model.parameters()).view(-1)[0] = 1e5
    checkpoint.save(path, model, {"mpp": 0.3})
    with pytest.raises(CmnError, match="not finite"):
        checkpoint.load(path)


@pytest.mark.parametrize("key", sorted(checkpoint.ENTRIES))
def test_a_checkpoint_missing_an_entry_is_refused_naming_it(saved, key):
    path, payload = saved
    _damaged(path, {k: v for k, v in payload.items() if k != key})
    with pytest.raises(CmnError, match=f"is damaged: it has no '{key}'"):
        checkpoint.load(path)


@pytest.mark.parametrize(
    ("entry", "value", "words"),
    [
        ("state_dict", [1, 2], "its 'state_dict' is list, not dict"),
        ("state_dict", {"encoder.0.0.weight": 1.0}, "not a tensor: encoder.0.0.weight"),
        ("config", None, "its 'config' is NoneType, not dict"),
        ("views", "front", "its 'views' is str, not list or tuple"),
        ("input_size", 80.0, "its 'input_size' is float, not int"),
        ("config", {"width": 8, "hidden": 32, "channels": 8, "depth": 3}, "does not fit"),
    ],
)
def test_entries_of_another_type_are_refused(saved, entry, value, words):
    path, payload = saved
    _damaged(path, {**payload, entry: value})
    with pytest.raises(CmnError) as refused:
        checkpoint.load(path)
    assert words in str(refused.value) and "\n" not in str(refused.value)


@pytest.mark.parametrize(
    ("value", "words"),
    [
        ("0.3", "its MPP is '0.3', not a positive number"),
        (True, "its MPP is True, not a positive number"),
        (float("nan"), "its MPP is nan, not a positive number"),
        (-0.3, "its MPP is -0.3, not a positive number"),
    ],
)
def test_an_mpp_that_is_no_positive_number_is_refused_where_it_is_read(saved, value, words):
    path, payload = saved
    _damaged(path, {**payload, "mpp": value})
    with pytest.raises(CmnError, match="is damaged") as refused:
        checkpoint.load_checked(path, 0.3)
    assert words in str(refused.value)
    _damaged(path, {k: v for k, v in payload.items() if k != "mpp"})
    with pytest.raises(CmnError, match="is damaged: it has no 'mpp'"):
        checkpoint.for_map(0.3, path)


@pytest.mark.parametrize("payload", [[1, 2, 3], "a checkpoint", torch.zeros(3)])
def test_a_file_holding_no_dictionary_is_no_checkpoint(tmp_path, payload):
    torch.save(payload, tmp_path / "x.pt")
    with pytest.raises(CmnError, match="is not a cmn_taichi local-occupancy checkpoint"):
        checkpoint.load(tmp_path / "x.pt")


def test_a_sound_checkpoint_loads_and_predicts_as_its_network(saved):
    path, payload = saved
    loaded = checkpoint.load_checked(path, 0.3)
    oracle = SmallCNN(width=8, hidden=32, channels=8).eval()
    oracle.load_state_dict({k: v.float() for k, v in payload["state_dict"].items()})
    panoramas = np.random.default_rng(0).integers(0, 256, (2, 4, 80, 80, 3), np.uint8)
    np.testing.assert_allclose(predict(loaded.model, panoramas), predict(oracle, panoramas))


def test_models_refuses_a_damaged_checkpoint_in_one_line(saved, capsys):
    from cmn_taichi.cli import main

    path, payload = saved
    _damaged(path, {k: v for k, v in payload.items() if k != "state_dict"})
    assert main(["models", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is damaged: it has no 'state_dict'" in err
