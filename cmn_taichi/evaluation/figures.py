"""An episode in pictures, like the paper's Fig. 5: the true trajectory on the metric map and
the final belief on the map the robot was given, with the location estimates over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cmn_taichi.evaluation.runner import EpisodeResult
from cmn_taichi.grid import GridSpec, WarpedGridSpec
from cmn_taichi.maps.coarse import OccupancyMap


class MapPanel:
    """Where a panel of the robot's map draws things: in metres for a map laid over the world
    at one scale; in the drawing's own cells (columns right, rows down) for a hand-drawn map,
    which no one scale lays over the house (:class:`~cmn_taichi.grid.WarpedGridSpec`), with
    world points carried through its warp."""

    def __init__(self, spec: GridSpec):
        self.spec, self.warped = spec, isinstance(spec, WarpedGridSpec)
        self.extent = (0, spec.cols, spec.rows, 0) if self.warped else spec.extent
        self.cell = 1.0 if self.warped else spec.cell_size  # a cell's side, in panel units
        self.north = -1.0 if self.warped else 1.0  # the panel's y of a step north, per unit

    def points(self, x, y):
        """World point(s) (x, y) in the panel's coordinates."""
        if not self.warped:
            return np.asarray(x), np.asarray(y)
        row, col = self.spec.world_to_grid(x, y)
        return col, row

    def cell_centres(self, row, col):
        """The centre(s) of cell(s) (row, col) in the panel's coordinates."""
        if not self.warped:
            return self.spec.cell_to_world(row, col)
        return np.asarray(col) + 0.5, np.asarray(row) + 0.5

    def label(self, ax) -> None:
        ax.set_xlabel("column" if self.warped else "x [m]")
        ax.set_ylabel("row" if self.warped else "y [m]")


def episode_figure(
    result: EpisodeResult,
    trajectory: np.ndarray,
    metric: OccupancyMap,
    coarse_map: OccupancyMap,
    belief: np.ndarray | None,
    belief_spec: GridSpec | None,
    title: str,
    out: Path,
    estimates: np.ndarray | None = None,
) -> None:
    """Draw ``result`` with its (T + 1, 3) ``trajectory`` (x, y, heading) to the PNG ``out``;
    ``estimates`` (T, 2) are the cells of ``belief_spec``'s grid the robot believed it was in at
    each step, drawn coloured by time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 5))
    xs, ys = trajectory[:, 0], trajectory[:, 1]
    start, goal = result.episode.start, result.episode.goal
    left.imshow(1 - metric.grid, extent=metric.spec.extent, cmap="gray", vmin=0, vmax=1)
    left.plot(xs, ys, "-", color="tab:blue", lw=1.5, label="trajectory")
    left.set_title(
        f"metric map, {'success' if result.success else 'failure'} in {result.steps} steps"
    )

    panel = MapPanel(coarse_map.spec)
    right.imshow(1 - coarse_map.grid, extent=panel.extent, cmap="gray", vmin=0, vmax=1)
    if belief is not None and belief_spec is not None:
        shown = np.ma.masked_less_equal(belief, belief.max() * 1e-3)
        right.imshow(shown, extent=MapPanel(belief_spec).extent, cmap="magma_r", alpha=0.75)
    right.plot(*panel.points(xs, ys), "-", color="tab:blue", lw=1.0, alpha=0.6)
    if estimates is not None and len(estimates) and belief_spec is not None:
        ex, ey = MapPanel(belief_spec).cell_centres(estimates[:, 0], estimates[:, 1])
        dots = right.scatter(
            ex, ey, c=np.arange(len(ex)), cmap="viridis", s=14, zorder=3, label="estimate"
        )
        fig.colorbar(dots, ax=right, fraction=0.04, pad=0.02, label="step of the estimate")
    if panel.warped:
        right.set_title("final belief on the hand-drawn map (its own cells)")
    else:
        right.set_title(f"final belief on the coarse map (MPP {coarse_map.spec.cell_size:g})")
    for ax, where in ((left, MapPanel(metric.spec)), (right, panel)):
        ax.plot(*where.points(start.x, start.y), "o", color="tab:green", ms=8, label="start")
        ax.plot(*where.points(*goal), "*", color="tab:red", ms=12, label="goal")
        where.label(ax)
        ax.set_aspect("equal")
    left.legend(loc="lower right", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    from cmn_taichi.files import atomic_path

    with atomic_path(out) as partial:
        fig.savefig(partial, dpi=100)
    plt.close(fig)
