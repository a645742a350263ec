"""What the local-occupancy models are fed: panoramas as the authors normalised them (pixels
/ 255, then ImageNet's mean and deviation, red channel first), worked out by hand; and each
bundled model, fed through the navigation loop's predictor, scoring far above a model fed
otherwise on samples rendered here from houses it never saw in training."""

import numpy as np
import pytest

from cmn_taichi.filter.upsampling import upsample_labels
from cmn_taichi.perception.checkpoint import bundled, load
from cmn_taichi.perception.dataset import render_samples
from cmn_taichi.perception.inference import Predictor
from cmn_taichi.perception.labels import accuracy, occupied_iou
from cmn_taichi.perception.model import to_input

HOUSES = ("test_00", "test_03", "test_06", "test_08")  # the test split: unseen in training
SAMPLES = 64  # per house, drawn from default_rng(the house's place in HOUSES)
MARGIN_OVER_ALL_FREE = 0.025  # accuracy a model must add to predicting every pixel free
MIN_OCCUPIED_IOU = 0.45


def test_a_panorama_is_scaled_to_0_1_and_normalised_red_first_as_worked_by_hand():
    """ImageNet's published mean (0.485, 0.456, 0.406) and deviation (0.229, 0.224, 0.225) of
    red, green and blue, written out here: a pixel (255, 0, 51) becomes
    ((1 - 0.485) / 0.229, (0 - 0.456) / 0.224, (0.2 - 0.406) / 0.225) and a black one
    (-0.485 / 0.229, -0.456 / 0.224, -0.406 / 0.225), in the layout (B, view, channel, row,
    column). A view of 2 x 3 pixels tells rows from columns, and a pixel in the left view tells
    the views apart. Pixels fed 0-255 or in BGR order, or the constants in BGR order, give other
    numbers; this is the check that sees a channel swap, which the scores below cannot (the
    bundled models are all but colour-blind: see the next test)."""
    panorama = np.zeros((1, 4, 2, 3, 3), np.uint8)
    panorama[0, 1, 0, 2] = (255, 0, 51)  # the left view, top row, right column
    x = to_input(panorama).numpy()
    assert x.shape == (1, 4, 3, 2, 3)
    black = np.array([-0.485 / 0.229, -0.456 / 0.224, -0.406 / 0.225])
    expected = np.broadcast_to(black[None, None, :, None, None], x.shape).copy()
    expected[0, 1, :, 0, 2] = ((1 - 0.485) / 0.229, (0 - 0.456) / 0.224, (0.2 - 0.406) / 0.225)
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-5)


@pytest.fixture(scope="module")
def worlds():
    from cmn_taichi.sim.world import load_world

    return [load_world(house) for house in HOUSES]


@pytest.mark.slow
@pytest.mark.parametrize("path", bundled(), ids=lambda p: p.stem)
def test_each_bundled_model_scores_far_above_a_model_fed_otherwise(path, worlds, taichi_cpu):
    """Each bundled model, through the navigation loop's predictor (torch), on 4 x 64 samples
    rendered by the dataset code with their labels (the coarse crops: the oracle), must beat
    predicting every pixel free (a score the labels alone give) by ``MARGIN_OVER_ALL_FREE`` in
    the authors' accuracy, and reach ``MIN_OCCUPIED_IOU``.

    Measured on these samples (accuracy above all free / occupied IoU); "0-255": pixels not
    divided by 255, "no ImageNet": divided by 255 only, "no deviation": the mean subtracted but
    not divided by the deviation, "BGR": the channels reversed:

    ======  ===========  ============  ============  ============  ===========
    MPP     as fed       0-255         no ImageNet   no deviation  BGR
    ======  ===========  ============  ============  ============  ===========
    0.15    +0.046/0.50  +0.004/0.33   -0.652/0.13   -0.485/0.16   +0.045/0.50
    0.3     +0.095/0.54  -0.002/0.32   -0.559/0.21   -0.514/0.22   +0.091/0.51
    0.4     +0.111/0.55  -0.217/0.31   -0.506/0.25   -0.307/0.31   +0.105/0.52
    0.5     +0.128/0.53  -0.143/0.39   -0.276/0.34   -0.144/0.39   +0.128/0.53
    ======  ===========  ============  ============  ============  ===========

    Over these and two more seeds of the samples no correctly fed model scored below
    +0.046 / 0.50 and no wrongly scaled one above +0.009 / 0.41: the bounds sit between, with
    margin both ways. A channel swap (of the pixels or of the constants) scores as the right
    order does, within 0.01: the models read shape and brightness, not hue, so the test above
    holds the channel order; it also tells apart pixels scaled to [-1, 1], which score
    +0.024 / 0.49 at MPP 0.15, +0.028 / 0.48 at 0.3 and as well as the right scaling at 0.4
    and 0.5.
    """
    checkpoint = load(path)
    predictor = Predictor(checkpoint.model, runtime="torch")
    panoramas, labels = [], []
    for index, world in enumerate(worlds):
        coarse_map = world.coarse_map(checkpoint.mpp)
        samples = render_samples(world, coarse_map, SAMPLES, np.random.default_rng(index))
        panoramas.append(samples["panorama"])
        labels.append(samples["label"])
    targets = upsample_labels(np.concatenate(labels))
    predictions = predictor(np.concatenate(panoramas))
    all_free = accuracy(np.zeros_like(targets), targets).mean()
    assert accuracy(predictions, targets).mean() >= all_free + MARGIN_OVER_ALL_FREE
    assert occupied_iou(predictions, targets) >= MIN_OCCUPIED_IOU
