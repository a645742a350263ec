"""The predictor prepared for inference predicts what the network does in evaluation mode, with
its batch norms folded away, and leaves the network handed in (the one training goes on with)
as it was."""

import numpy as np
import pytest
import torch

from cmn_taichi.perception.checkpoint import bundled, load
from cmn_taichi.perception.inference import (
    Predictor,
    fold_batch_norms,
    onnxruntime_available,
    prepare,
)
from cmn_taichi.perception.model import PretrainedFeatureHead, SmallCNN, predict, to_input

needs_onnxruntime = pytest.mark.skipif(
    not onnxruntime_available(), reason="onnxruntime and onnx are optional"
)


def _batch_norms(model):
    return [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]


def _trained_looking(model, seed=0):
    """``model`` with batch-norm statistics and affine parameters far from their initial
    identity, which a fold that ignored any of them would get wrong."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for norm in _batch_norms(model):
            n = norm.num_features
            norm.running_mean.copy_(torch.randn(n, generator=generator))
            norm.running_var.copy_(torch.rand(n, generator=generator) * 2 + 0.1)
            norm.weight.copy_(torch.randn(n, generator=generator))
            norm.bias.copy_(torch.randn(n, generator=generator))
    return model


def _panoramas(batch, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (batch, 4, 80, 80, 3), np.uint8)


def test_folding_removes_every_batch_norm_and_leaves_the_network_as_it_was():
    torch.manual_seed(0)
    model = _trained_looking(SmallCNN(width=8, hidden=32, channels=8)).train()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    prepared = prepare(model)
    assert len(_batch_norms(model)) == 4
    assert _batch_norms(prepared) == []
    assert not any(isinstance(m, torch.nn.Dropout) for m in prepared.modules())
    assert not prepared.training and not any(p.requires_grad for p in prepared.parameters())
    # the network handed in trains on: its mode, batch norms and weights as they were
    assert model.training and all(p.requires_grad for p in model.parameters())
    assert model.state_dict().keys() == before.keys()
    for key, value in model.state_dict().items():
        torch.testing.assert_close(value, before[key], rtol=0, atol=0)


def test_the_prepared_network_predicts_as_the_original_in_evaluation_mode():
    torch.manual_seed(1)
    model = _trained_looking(SmallCNN(width=8, hidden=32, channels=8), seed=1).eval()
    prepared = prepare(model)
    x = to_input(_panoramas(6, seed=1))
    untrained = SmallCNN(width=8, hidden=32, channels=8).eval()
    untrained.load_state_dict(model.state_dict())
    for norm in _batch_norms(untrained):
        norm.reset_parameters()  # the statistics and affine maps of a fresh batch norm
    with torch.inference_mode():
        expected, got = model(x), prepared(x)
        assert (untrained(x) - expected).abs().max() > 1e-3  # the batch norms count
    torch.testing.assert_close(got, expected, rtol=0, atol=1e-5)
    np.testing.assert_allclose(
        predict(prepared, _panoramas(6, seed=1)), predict(model, _panoramas(6, seed=1)), atol=1e-5
    )


def test_the_prepared_pretrained_head_predicts_as_the_original_in_evaluation_mode():
    """The pretrained head has no batch norm but dropout, which evaluation mode skips."""
    torch.manual_seed(2)
    model = PretrainedFeatureHead().eval()
    features = torch.randn(5, 4, 1280)
    prepared = prepare(model)
    with torch.inference_mode():
        torch.testing.assert_close(prepared(features), model(features), rtol=0, atol=1e-5)


@pytest.mark.parametrize("path", bundled(), ids=lambda p: p.stem)
def test_the_bundled_models_predict_the_same_prepared(path):
    model = load(path).model
    assert len(_batch_norms(model)) == 4
    panoramas = _panoramas(4, seed=3)
    np.testing.assert_allclose(
        Predictor(model, "torch")(panoramas), predict(model, panoramas), rtol=0, atol=1e-5
    )


@needs_onnxruntime
def test_onnxruntime_predicts_as_torch():
    model = load(bundled()[0]).model
    predictor = Predictor(model)
    assert predictor.runtime == "onnxruntime"  # the default for a SmallCNN where installed
    for batch in (1, 5):
        panoramas = _panoramas(batch, seed=4)
        got = predictor(panoramas)
        assert got.dtype == np.float32 and got.shape == (batch, 32, 32)
        np.testing.assert_allclose(got, predict(model, panoramas), rtol=0, atol=1e-5)
    assert predictor(_panoramas(0)).shape == (0, 32, 32)


def test_without_onnxruntime_torch_predicts(monkeypatch):
    import cmn_taichi.perception.inference as inference

    monkeypatch.setattr(inference, "onnxruntime_available", lambda: False)
    model = load(bundled()[0]).model
    predictor = Predictor(model)
    assert predictor.runtime == "torch"
    assert _batch_norms(predictor.model) == []
    panoramas = _panoramas(3, seed=5)
    np.testing.assert_allclose(predictor(panoramas), predict(model, panoramas), rtol=0, atol=1e-5)


def test_a_batch_norm_after_no_convolution_is_refused():
    model = torch.nn.Sequential(torch.nn.BatchNorm2d(3), torch.nn.Conv2d(3, 4, 3))
    with pytest.raises(ValueError, match="follows no convolution"):
        fold_batch_norms(model)


@pytest.mark.parametrize("runtime", [pytest.param("onnxruntime", marks=needs_onnxruntime), "torch"])
def test_a_turned_robots_views_are_not_encoded_again_and_predict_the_same(runtime, monkeypatch):
    """The occupancy source reuses the features of a panorama whose views are the last ones
    turned by the heading's change, and encodes the rest: its predictions are the fresh
    predictor's on the same robots, bit for bit (a view's features do not depend on the views
    encoded beside it)."""
    import cmn_taichi.perception.inference as inference
    from cmn_taichi.actions import egocentric_to_map
    from cmn_taichi.agents.occupancy import PredictedLocalOccupancy
    from cmn_taichi.render.panorama import rotate_views

    if runtime == "torch":
        monkeypatch.setattr(inference, "onnxruntime_available", lambda: False)
    model = load(bundled()[0]).model
    source, fresh = PredictedLocalOccupancy(model), Predictor(model, runtime)
    assert source.predictor.runtime == runtime
    panoramas, headings = _panoramas(4, seed=6), np.array([0, 1, 2, 3])
    active = np.ones(4, bool)
    source({"panorama": panoramas, "heading": headings}, active)
    assert source.encoded == 4
    turns = np.array([1, 3, 1, 0])
    turned = rotate_views(panoramas, turns)
    turned[2, 0, 0, 0, 0] ^= 1  # robot 2 turned, but a pixel changed: encoded again
    turned[3] = _panoramas(1, seed=7)[0]  # robot 3 moved
    headings = (headings + turns) % 4
    active[1] = False  # robot 1's episode ended
    got = source({"panorama": turned, "heading": headings}, active)
    assert source.encoded == 4 + 2
    expected = egocentric_to_map(fresh(turned[active]), headings[active])
    np.testing.assert_array_equal(got[active], expected)
