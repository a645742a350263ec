"""How the robot moves (paper V-A): move_forward 0.15 m, turn_left / turn_right 90 degrees, for a
batch of robots at once.

A forward step that would leave navigable space slides along the obstacle, as Habitat's agents
do (the authors' set-up): the robot ends at the navigable point within one step's reach, joined
to its start by a free straight segment, that lies nearest to where the step would have taken
it. With sliding off, a blocked step leaves the robot where it was. A noisy action's
displacement (:mod:`cmn_taichi.sim.actuation`) is filtered the same way (:meth:`Motion.move`),
within the longest displacement the noise can draw.
"""

from __future__ import annotations

import numpy as np

from cmn_taichi.actions import MOVE_FORWARD, UNIT_VECTOR, quarter_turns
from cmn_taichi.config import EnvConfig
from cmn_taichi.scene.navigable import NavigableSpace


class Motion:
    """The motion model on one house's navigable space."""

    def __init__(
        self, space: NavigableSpace, config: EnvConfig = EnvConfig(), reach: float | None = None
    ):
        """``reach``: the longest displacement :meth:`move` is given [m] (default one forward
        step)."""
        self.space, self.config = space, config
        reach = config.forward_step if reach is None else reach
        cell = space.spec.cell_size
        self._slide_offsets = _disk_offsets(reach, cell / 2)
        self._slide_lengths = np.linalg.norm(self._slide_offsets, axis=1)
        # segments are checked at points at most a quarter cell apart
        self._samples = int(np.floor(reach / (cell / 4) + 1e-6)) + 2
        # A point whose cell lies more than this many cells (centre to centre) from every cell
        # off navigable space has all of navigable space within one reach around it: the
        # distance to the nearest such cell's edge is at least (d - 1/2 - sqrt(2)/2) cells.
        self._clear_cells = reach / cell + 0.5 + np.sqrt(0.5) + 1e-6

    def apply(
        self, xy: np.ndarray, headings: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Poses after ``actions``.

        Args:
            xy: (B, 2) positions [m].
            headings: (B,) 0 east, 1 north, 2 west, 3 south.
            actions: (B,) MOVE_FORWARD, TURN_LEFT or TURN_RIGHT.

        Returns:
            New (B, 2) positions and (B,) headings (fresh arrays).
        """
        xy = np.array(xy, dtype=np.float64)
        headings = np.array(headings, dtype=np.int64)
        forward = actions == MOVE_FORWARD
        if np.any(forward):
            xy[forward] = self.forward(xy[forward], headings[forward])
        headings = (headings + quarter_turns(actions)) % 4
        return xy, headings

    def forward(self, xy: np.ndarray, headings: np.ndarray) -> np.ndarray:
        """(B, 2) positions after one move_forward from (B, 2) ``xy`` along ``headings``."""
        return self.move(xy, xy + self.config.forward_step * UNIT_VECTOR[headings])

    def move(self, xy: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(B, 2) positions after displacements from (B, 2) ``xy`` towards ``target``, no longer
        than the reach: the target where the straight way there is free, else the slide."""
        free = self.segment_free(xy, target)
        out = np.where(free[:, None], target, xy)
        blocked = np.flatnonzero(~free)
        if not self.config.sliding or blocked.size == 0:
            return out
        # a slide goes no farther than the displacement would have (all of a step's disk)
        length = np.linalg.norm(target[blocked] - xy[blocked], axis=1)
        near = self._slide_lengths <= length.max() + 1e-9
        if not near.any():  # displacements shorter than the lattice: nowhere to slide to
            return out
        offsets, lengths = self._slide_offsets[near], self._slide_lengths[near]
        candidates = xy[blocked, None, :] + offsets[None]  # (b, K, 2)
        starts = np.broadcast_to(xy[blocked, None, :], candidates.shape)
        ok = self.segment_free(starts.reshape(-1, 2), candidates.reshape(-1, 2)).reshape(
            candidates.shape[:2]
        )
        ok &= lengths[None, :] <= length[:, None] + 1e-9
        distance = np.linalg.norm(candidates - target[blocked, None, :], axis=2)
        best = np.argmin(np.where(ok, distance, np.inf), axis=1)  # the first of equals
        slides = ok.any(axis=1)
        out[blocked[slides]] = candidates[slides, best[slides]]
        return out

    def segment_free(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """(N,) whether each straight segment from (N, 2) ``starts`` to ``ends`` stays on
        navigable cells (segments no longer than the reach), checked at points a quarter
        cell apart where the start is not clear of every obstacle by the reach."""
        clearance = self.space.spec.value_at(
            self.space.clearance, starts[:, 0], starts[:, 1], outside=0.0
        )
        clear = clearance > self._clear_cells
        near = np.flatnonzero(~clear)
        if near.size:
            t = np.linspace(0.0, 1.0, self._samples)[None, :, None]
            points = starts[near, None, :] + t * (ends[near] - starts[near])[:, None, :]
            ok = self.space.is_navigable(points[..., 0].ravel(), points[..., 1].ravel())
            clear[near] = ok.reshape(points.shape[:2]).all(axis=1)
        return clear


def _disk_offsets(radius: float, spacing: float) -> np.ndarray:
    """Offsets on a square lattice of ``spacing`` within ``radius`` of the origin, origin left
    out."""
    k = int(np.floor(radius / spacing))
    grid = np.arange(-k, k + 1) * spacing
    offsets = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    distance = np.linalg.norm(offsets, axis=1)
    return offsets[(distance <= radius + 1e-9) & (distance > 0)]
