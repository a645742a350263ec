"""The animation's frames, drawn by blitting (what changes drawn over the rest, drawn once),
against matplotlib's whole draw of the same figure at the same step."""

import numpy as np

from cmn_taichi.evaluation.animation import episode_frames
from cmn_taichi.evaluation.recorders import Step
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap


def _episode(rng: np.random.Generator, steps: int = 6):
    """A made-up episode on a 12 x 16 map: poses along a row, beliefs, predicted local maps
    (11 x 11) and panoramas drawn at random, the belief's estimate moving with the robot."""
    spec = GridSpec(0.0, 3.6, 0.3, 12, 16)
    grid = (rng.random(spec.shape) < 0.3).astype(np.uint8)
    grid[0, :] = grid[-1, :] = 1
    made = []
    for k in range(steps):
        belief = rng.random(spec.shape) ** 8
        made.append(
            Step(
                pose=(0.5 + 0.3 * k, 1.8, k % 4),
                action=int(rng.integers(0, 3)),
                distance=3.0 - 0.3 * k,
                estimate=(6, 1 + k),
                belief_peak=float(belief.max() / belief.sum()),
                belief=belief / belief.sum(),
                local_occupancy=rng.random((11, 11)),
            )
        )
    panoramas = rng.integers(0, 256, (steps + 1, 4, 20, 20, 3), dtype=np.uint8)
    return made, OccupancyMap(grid, spec), spec, panoramas


def test_each_blitted_frame_is_the_whole_draw_of_its_step():
    import matplotlib.pyplot as plt

    steps, robot_map, spec, panoramas = _episode(np.random.default_rng(3))
    frames = episode_frames(
        steps, np.array([2.3, 1.8, 1.0]), (4.0, 1.2), robot_map, spec, panoramas, 2, "t", "done"
    )
    for k, frame in enumerate(frames):
        fig = plt.gcf()  # the animation's, open until its last frame is taken
        animated = [a for a in fig.findobj() if a.get_animated()]
        for artist in animated:
            artist.set_animated(False)
        fig.canvas.draw()
        whole = np.asarray(fig.canvas.buffer_rgba())[..., :3]
        for artist in animated:
            artist.set_animated(True)
        assert animated, "nothing drawn over the background"
        np.testing.assert_array_equal(frame, whole, err_msg=f"frame {k}")
    assert k == len(steps)  # a frame per step and one of the end
