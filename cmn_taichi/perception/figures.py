"""The figure of one prediction, like the paper's Fig. 4: the panorama's four views, the
predicted local occupancy and, where known, the label it should match."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cmn_taichi.perception.inputs import VIEWS


def prediction_figure(
    panorama: np.ndarray,
    prediction: np.ndarray,
    label: np.ndarray | None,
    title: str,
    out: Path,
) -> None:
    """Write the figure to ``out``: (4, H, W, 3) ``panorama``, (32, 32) egocentric
    ``prediction`` (probabilities), (32, 32) upsampled ``label`` or None."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmn_taichi.files import atomic_path
    from cmn_taichi.perception.labels import accuracy

    maps = [("predicted occupancy", prediction), ("predicted, rounded", np.round(prediction))]
    if label is not None:
        maps += [("label (coarse crop)", label), ("label, rounded", np.round(label))]
    fig = plt.figure(figsize=(12, 6.2), constrained_layout=True)
    grid = fig.add_gridspec(2, 4, height_ratios=[1, 1.25])
    for k, name in enumerate(VIEWS):
        ax = fig.add_subplot(grid[0, k])
        ax.imshow(panorama[k])
        ax.set_title(name)
        ax.axis("off")
    for k, (name, image) in enumerate(maps):
        ax = fig.add_subplot(grid[1, k])
        ax.imshow(image, cmap="gray_r", vmin=0, vmax=1, interpolation="nearest")
        ax.set_title(name)
        # the 3 x 3 coarse cells; the robot in the middle one, facing up
        for edge in (32 / 3, 64 / 3):
            ax.axhline(edge - 0.5, color="tab:blue", lw=0.6)
            ax.axvline(edge - 0.5, color="tab:blue", lw=0.6)
        ax.plot(15.5, 15.5, marker="^", color="tab:red", markersize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    if label is not None:
        score = float(accuracy(prediction, label))
        title += f"; accuracy {100 * score:.1f}% (the authors' rounded score)"
    fig.suptitle(title + "\nforward at the top; black = occupied")
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as partial:
        fig.savefig(partial, dpi=80)
    plt.close(fig)
