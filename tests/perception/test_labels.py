"""The authors' score and IoU of a prediction, and the trivial predictors, worked by hand."""

import numpy as np
import pytest

from cmn_taichi.perception.labels import accuracy, occupied_iou, trivial_predictors


def test_the_score_and_the_iou_worked_by_hand():
    label = np.zeros((32, 32))
    label[:8, :] = 1.0  # 256 occupied pixels
    prediction = np.zeros((32, 32))
    prediction[:8, :16] = 0.9  # rounds to 1 on 128 of them
    prediction[20:24, :] = 0.6  # and wrongly on 128 more
    assert accuracy(prediction, label) == pytest.approx(1 - 256 / 1024)
    assert occupied_iou(prediction, label) == pytest.approx(128 / 384)
    assert accuracy(np.full((32, 32), 0.49), label) == pytest.approx(1 - 256 / 1024)
    assert occupied_iou(np.zeros((32, 32)), np.zeros((32, 32))) == 1.0
    # pooled over samples: an empty crop predicted empty adds nothing, all free scores 0
    both = np.stack([label, np.zeros((32, 32))])
    assert occupied_iou(np.stack([prediction, np.zeros((32, 32))]), both) == pytest.approx(
        128 / 384
    )
    assert occupied_iou(np.zeros((32, 32))[None], both) == 0.0


def test_the_trivial_predictors():
    labels = np.zeros((4, 3, 3), np.uint8)
    labels[:3, 0, :] = 1  # three of four crops have a wall ahead
    baselines = trivial_predictors(labels)
    assert not baselines["all free"].any()
    mean = baselines["training mean"]
    # pixel row 0 is centred 0.453 of a cell from the crop's first row centre, mirrored at the
    # edge: a wall there upsamples to 1 - 0.453125, present in three crops of four
    np.testing.assert_allclose(mean[0], 0.75 * (1 - 0.453125), atol=1e-6)
    np.testing.assert_allclose(mean[-1], 0.0, atol=1e-6)
