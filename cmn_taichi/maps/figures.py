"""Pictures of a house and its maps, laid out like the paper's Fig. 3."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cmn_taichi.maps.coarse import OccupancyMap


def house_figure(
    top_down: np.ndarray,
    top_down_extent: tuple[float, float, float, float],
    metric: OccupancyMap,
    coarse: dict[float, OccupancyMap],
    title: str,
    out: Path,
) -> None:
    """Top-down view, metric map and coarse maps side by side, on common world axes [m]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("top-down view", top_down, top_down_extent)]
    panels.append((f"metric map {_shape(metric)}", _as_image(metric), metric.spec.extent))
    for mpp, occupancy in sorted(coarse.items()):
        panels.append(
            (
                f"coarse map MPP {mpp:g} {_shape(occupancy)}",
                _as_image(occupancy),
                occupancy.spec.extent,
            )
        )
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 4.0), squeeze=False)
    for ax, (label, image, extent) in zip(axes[0], panels, strict=True):
        ax.imshow(image, extent=extent, interpolation="nearest", cmap="gray", vmin=0, vmax=1)
        ax.set_title(label, fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_aspect("equal")
    axes[0][0].set_ylabel("y [m]")
    fig.suptitle(title)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    from cmn_taichi.files import atomic_path

    with atomic_path(out) as partial:
        fig.savefig(partial, dpi=110)
    plt.close(fig)


def _as_image(occupancy: OccupancyMap) -> np.ndarray:
    return 1.0 - occupancy.grid.astype(np.float32)  # occupied black, free white


def _shape(occupancy: OccupancyMap) -> str:
    return f"{occupancy.grid.shape[0]} x {occupancy.grid.shape[1]}"
