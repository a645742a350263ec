"""What the local-occupancy predictor takes in, and the names of its networks: importable
without PyTorch, for the command line."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cmn_taichi.errors import CmnError

VIEWS = ("front", "left", "back", "right")
"""The panorama's views, in the order the networks concatenate them."""
INPUT_SIZE = 80
"""Side of each view [pixels] (the authors' 80 x 80 cameras)."""
ARCHITECTURE_NAMES = ("efficientnet-lite0-frozen", "small-cnn")
"""The networks :mod:`cmn_taichi.perception.model` builds, by name."""


def read_panorama(path: Path, order: list[int] | None = None) -> np.ndarray:
    """(4, 80, 80, 3) uint8 RGB views from an image of four views side by side; ``order[k]``
    is the place, from the left, of view k (front, left, back, right).

    Raises:
        CmnError: the image is missing or unreadable, or too small to hold four views.
    """
    import cv2

    from cmn_taichi.files import read_rgb

    rgb = read_rgb(path)
    height, width = rgb.shape[:2]
    if width < 4 or height < 1:
        raise CmnError(f"{path} is {width} x {height}: too small for four views side by side")
    side = width // 4
    places = order or list(range(4))
    views = []
    for place in places:
        view = rgb[:, place * side : (place + 1) * side]
        shrink = view.shape[0] > INPUT_SIZE or view.shape[1] > INPUT_SIZE
        interpolation = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
        views.append(cv2.resize(view, (INPUT_SIZE, INPUT_SIZE), interpolation=interpolation))
    return np.stack(views)
