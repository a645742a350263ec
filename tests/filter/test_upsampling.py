"""Local maps upsampled to the predictor's 32 x 32 as scikit-image resizes."""

import numpy as np
import pytest

from cmn_taichi.filter.upsampling import upsample_labels


def test_labels_upsample_as_scikit_image_resizes():
    skimage = pytest.importorskip("skimage.transform")
    rng = np.random.default_rng(0)
    crops = (rng.random((5, 3, 3)) < 0.5).astype(np.uint8)
    up = upsample_labels(crops)
    assert up.shape == (5, 32, 32) and up.dtype == np.float32
    for crop, mine in zip(crops, up, strict=True):
        np.testing.assert_allclose(mine, skimage.resize(crop.astype(float), (32, 32)), atol=1e-6)
    # a wall along the forward row: the top third of the map, rounded
    wall = np.zeros((3, 3))
    wall[0] = 1
    rounded = np.round(upsample_labels(wall))
    assert rounded[:10].all() and not rounded[12:].any()
