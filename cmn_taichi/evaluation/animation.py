"""An episode as an animation, one frame per step: the panorama the robot saw, the local
occupancy it observed (the prediction, in Task CI), its belief on the map it was given with the
location estimate, the lookahead tree's leaves and the action it chose; written as a GIF, and as
an MP4 where OpenCV has an encoder."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal, cast

import numpy as np

from cmn_taichi.actions import ACTION_NAMES, UNIT_VECTOR, map_to_egocentric
from cmn_taichi.evaluation.figures import MapPanel
from cmn_taichi.evaluation.recorders import Step
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.planning.tree_planner import tree_leaves

if TYPE_CHECKING:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

FRAME_SIZE = (8.0, 4.5)  # inches, at FRAME_DPI: 800 x 450 pixels
FRAME_DPI = 100
FPS = 5


def episode_frames(
    steps: Sequence[Step],
    final_pose: np.ndarray,
    goal: tuple[float, float],
    robot_map: OccupancyMap,
    belief_spec: GridSpec | None,
    panoramas: np.ndarray | None,
    tree_depth: int,
    title: str,
    outcome: str,
) -> Iterator[np.ndarray]:
    """The frames (H, W, 3) uint8 of an episode: one per step, then one of where it ended.

    Args:
        steps: the episode's steps (:class:`~cmn_taichi.evaluation.recorders.StepRecorder`
            with ``arrays=True``).
        final_pose: (3,) x, y, heading after the last step.
        robot_map: the map the robot was given.
        panoramas: (T + 1, 4, h, w, 3) the panoramas it saw before each step and after the
            last, or None where none were rendered.
        outcome: the text of the last frame.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=FRAME_SIZE, dpi=FRAME_DPI)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.2], height_ratios=[0.8, 1.6])
    ax_pano = fig.add_subplot(grid[0, 0])
    below = grid[1, 0].subgridspec(1, 2, width_ratios=[1.0, 0.9])
    ax_local = fig.add_subplot(below[0, 0])
    ax_text = fig.add_subplot(below[0, 1])
    ax_text.axis("off")
    ax_map = fig.add_subplot(grid[:, 1])
    fig.suptitle(title, fontsize=10)

    blank_pano = np.zeros((80, 320, 3), np.uint8)
    pano_image = ax_pano.imshow(blank_pano)
    ax_pano.set_title("panorama: front | left | back | right", fontsize=8)
    if panoramas is None:
        ax_pano.text(160, 40, "not rendered", color="w", ha="center", va="center", fontsize=8)
    local_image = ax_local.imshow(np.zeros((3, 3)), cmap="gray_r", vmin=0, vmax=1)
    local_title = ax_local.set_title("", fontsize=8)
    if all(step.local_occupancy is None for step in steps):
        local_title.set_text("no local occupancy (blind)")
    status = ax_text.text(0.0, 0.5, "", fontsize=8, va="center", family="monospace")
    for ax in (ax_pano, ax_local):
        ax.set_xticks([])
        ax.set_yticks([])

    panel = MapPanel(robot_map.spec)
    ax_map.imshow(1 - robot_map.grid, extent=panel.extent, cmap="gray", vmin=0, vmax=1)
    spec = belief_spec if belief_spec is not None else robot_map.spec
    belief_panel = MapPanel(spec)
    empty = np.ma.masked_all(spec.shape)
    belief_image = ax_map.imshow(
        empty, extent=belief_panel.extent, cmap="magma_r", alpha=0.75, vmin=0
    )
    (path_line,) = ax_map.plot([], [], "-", color="tab:blue", lw=1.2)
    (goal_mark,) = ax_map.plot(*panel.points(*goal), "*", color="tab:red", ms=12)
    (leaves_other,) = ax_map.plot([], [], "o", color="tab:cyan", ms=3)
    (leaves_chosen,) = ax_map.plot([], [], "o", color="tab:orange", ms=5)
    (estimate_mark,) = ax_map.plot([], [], "s", mfc="none", mec="tab:cyan", ms=9, mew=2)
    (robot_mark,) = ax_map.plot([], [], "o", color="tab:green", ms=7)
    (heading_line,) = ax_map.plot([], [], "-", color="tab:green", lw=2)
    legend = "robot (green), goal (star)"
    if belief_spec is not None:
        legend = "belief, estimate (square), tree leaves (orange: the action's), robot (green)"
    ax_map.set_title(legend, fontsize=8)
    ax_map.tick_params(labelsize=7)
    fig.tight_layout()

    first_actions, displacements = tree_leaves(tree_depth)
    xs, ys = panel.points(
        [s.pose[0] for s in steps] + [float(final_pose[0])],
        [s.pose[1] for s in steps] + [float(final_pose[1])],
    )
    arrow = 2.5 * panel.cell

    def place_robot(k: int, heading: int) -> None:
        path_line.set_data(xs[: k + 1], ys[: k + 1])
        robot_mark.set_data([xs[k]], [ys[k]])
        dx, dy = UNIT_VECTOR[heading] * arrow
        heading_line.set_data([xs[k], xs[k] + dx], [ys[k], ys[k] + panel.north * dy])

    # What changes from step to step is drawn over the rest, drawn once (blitting: the axes,
    # their ticks and titles took nine tenths of a frame), in the order a whole draw takes.
    changing = [pano_image, *ax_pano.spines.values(), local_image, *ax_local.spines.values()]
    changing += [local_title, status, belief_image, path_line, goal_mark, leaves_other]
    changing += [leaves_chosen, estimate_mark, robot_mark, heading_line, *ax_map.spines.values()]
    for artist in changing:
        artist.set_animated(True)
    canvas = cast("FigureCanvasAgg", fig.canvas)  # the Agg backend's, chosen above
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def frame() -> np.ndarray:
        canvas.restore_region(background)
        for artist in changing:
            fig.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    for k, step in enumerate(steps):
        heading = int(step.pose[2])
        if panoramas is not None:
            pano_image.set_data(np.concatenate(list(panoramas[k]), axis=1))
        if step.local_occupancy is not None:
            local = map_to_egocentric(step.local_occupancy, heading)
            local_image.set_data(local)
            local_image.set_extent((-0.5, local.shape[1] - 0.5, local.shape[0] - 0.5, -0.5))
            kind = "observed" if local.shape[0] <= 3 else "predicted"
            local_title.set_text(f"{kind} local occupancy\n(forward at the top)")
        if step.belief is not None:
            belief = step.belief
            belief_image.set_data(np.ma.masked_less_equal(belief, belief.max() * 1e-3))
            belief_image.set_clim(0, max(float(belief.max()), 1e-12))
        if step.estimate is not None:
            ex, ey = belief_panel.cell_centres(*step.estimate)
            estimate_mark.set_data([ex], [ey])
            leaf_x = ex + displacements[heading, :, 0] * belief_panel.cell
            leaf_y = ey + displacements[heading, :, 1] * belief_panel.cell * belief_panel.north
            chosen = first_actions == step.action
            leaves_chosen.set_data(leaf_x[chosen], leaf_y[chosen])
            leaves_other.set_data(leaf_x[~chosen], leaf_y[~chosen])
        place_robot(k, heading)
        peak = "" if step.belief_peak is None else f"\nbelief peak {step.belief_peak:.3f}"
        cell = "" if step.estimate is None else f"\nestimate {tuple(step.estimate)}"
        action = ACTION_NAMES[step.action]
        status.set_text(f"step {k + 1}\n{action}{peak}{cell}\n{step.distance:.2f} m to the goal")
        yield frame()

    if panoramas is not None:
        pano_image.set_data(np.concatenate(list(panoramas[len(steps)]), axis=1))
    place_robot(len(steps), int(final_pose[2]))
    leaves_chosen.set_data([], [])
    leaves_other.set_data([], [])
    status.set_text(outcome)
    yield frame()
    plt.close(fig)


def write_animation(
    frames: Iterator[np.ndarray], gif: Path, mp4: Path | None, fps: int = FPS
) -> list[Path]:
    """Write ``frames`` as the GIF ``gif`` and, where OpenCV can encode MP4 (``mp4v``), as the
    MP4 ``mp4``; the files written, each whole or not at all.

    OpenCV's writer reports no failed write (a full disk), so the MP4 is read back and renamed
    to ``mp4`` only when it holds every frame.

    Raises:
        OSError: the MP4 could not be written whole.
    """
    import errno
    import os

    import cv2
    from PIL import Image

    from cmn_taichi.files import atomic_path, partial_path

    images: list[Image.Image] = []
    written: list[Path] = []
    partial_mp4 = None if mp4 is None else partial_path(mp4)
    writer: cv2.VideoWriter | Literal[False] | None = None
    count = 0
    try:
        for array in frames:
            images.append(Image.fromarray(array).quantize(128, method=Image.Quantize.FASTOCTREE))
            if partial_mp4 is not None and writer is None:
                size = (array.shape[1], array.shape[0])
                fourcc = cv2.VideoWriter.fourcc(*"mp4v")
                writer = cv2.VideoWriter(str(partial_mp4), fourcc, fps, size)
                if not writer.isOpened():
                    writer = False  # no encoder here: the GIF alone
            if writer:
                writer.write(cv2.cvtColor(array, cv2.COLOR_RGB2BGR))
                count += 1
        if writer:
            assert partial_mp4 is not None and mp4 is not None  # a writer is made for an MP4
            writer.release()
            if _frame_count(partial_mp4) != count:
                raise OSError(errno.EIO, "the MP4 came out short (is the disk full?)", str(mp4))
            os.replace(partial_mp4, mp4)
            written.append(mp4)
        elif mp4 is not None:
            mp4.unlink(missing_ok=True)  # an older one would not be of these frames
    finally:
        if partial_mp4 is not None:
            partial_mp4.unlink(missing_ok=True)
    with atomic_path(gif) as partial:
        images[0].save(
            partial, save_all=True, append_images=images[1:], duration=1000 // fps, loop=0
        )
    return [gif, *written]


def _frame_count(path: Path) -> int:
    """The frames that OpenCV decodes from the video ``path`` (0 for no readable video)."""
    import cv2

    capture = cv2.VideoCapture(str(path))
    try:
        count = 0
        while capture.isOpened() and capture.grab():
            count += 1
        return count
    finally:
        capture.release()
