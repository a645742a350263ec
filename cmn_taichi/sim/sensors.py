"""Sensors: each turns the poses of B robots into stacked observations in one call (paper V-A).

Every sensor returns fresh arrays, never views of the simulator's state, and declares the
Gymnasium space of one robot's observation under each key it fills.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from gymnasium import spaces

# runtime registers a fork handler, which must be in place before a process that ran Taichi
# forks (as an async vector env of panorama envs does)
import cmn_taichi.runtime  # noqa: F401
from cmn_taichi.actions import map_to_egocentric
from cmn_taichi.config import EnvConfig, PanoramaCamera
from cmn_taichi.maps.coarse import NearestFreeCell, OccupancyMap, robot_cells
from cmn_taichi.sim.world import World


class Sensor(Protocol):
    def spaces(self) -> dict[str, spaces.Space]:
        """The space of one robot's observation, per key."""

    def observe(
        self, xy: np.ndarray, headings: np.ndarray, yaw_offsets: np.ndarray | None = None
    ) -> dict[str, np.ndarray]:
        """Observations of B robots at (B, 2) ``xy`` [m] facing (B,) ``headings`` (0 east ..
        3 south) turned by ``yaw_offsets`` [rad, counter-clockwise; None: 0], per key."""


class GridSensor:
    """Task CG: the n x n crop of the coarse map around the robot's true cell, egocentric
    (forward at the top row); outside the map counts as occupied."""

    def __init__(
        self,
        coarse_map: OccupancyMap,
        size: int = EnvConfig.grid_observation_size,
        crop_at: str = EnvConfig.crop_at,
        cell_offset: str = EnvConfig.cell_offset,
    ):
        """``crop_at``, ``cell_offset``: where the crop is centred (see :class:`EnvConfig`)."""
        if size < 1 or size % 2 == 0:
            raise ValueError(f"the grid observation's size must be odd and positive, got {size}")
        self.coarse_map, self.size = coarse_map, size
        self.cell_offset = cell_offset
        self._nearest_free = NearestFreeCell(coarse_map) if crop_at == "nearest-free" else None
        self._padded = np.pad(coarse_map.grid, size // 2, constant_values=1)

    def spaces(self) -> dict[str, spaces.Space]:
        return {"grid": spaces.Box(0, 1, (self.size, self.size), np.uint8)}

    def observe(
        self, xy: np.ndarray, headings: np.ndarray, yaw_offsets: np.ndarray | None = None
    ) -> dict[str, np.ndarray]:
        """A grid has no angles between its four: the crop faces the nearest heading, and
        ``yaw_offsets`` changes nothing."""
        # the coarse map covers navigable space; the cells are clipped to guard its last half cell
        cells = robot_cells(self.coarse_map.spec, np.asarray(xy), self.cell_offset)
        if self._nearest_free is not None:
            cells = self._nearest_free.of_cells(cells)
        rows, cols = cells[:, 0], cells[:, 1]
        offsets = np.arange(self.size)
        # padding shifts the map by size // 2, so the crop around (r, c) starts at (r, c)
        crops = self._padded[
            rows[:, None, None] + offsets[None, :, None], cols[:, None, None] + offsets[None, None]
        ]
        return {"grid": map_to_egocentric(crops, np.asarray(headings))}


class PanoramaSensor:
    """The 4-view RGB panorama (front, left, back, right) and, on request, its planar depth,
    for every robot from one ray-caster launch.

    A robot observed where one stood at the sensor's last call (the same position, bit for bit:
    it only turned) is not rendered again: its views are those of the last call turned
    (:func:`~cmn_taichi.render.panorama.rotate_views`), which is what the renderer would draw,
    bit for bit, since a quarter turn's views have exact axes. In the paper's action set a
    third to a half of all actions are turns. A robot turned off the four headings
    (``yaw_offsets``, actuation noise) is rendered at its true heading; it is taken as turned
    only where its offset is the last call's too."""

    def __init__(self, world: World, camera: PanoramaCamera = PanoramaCamera(), depth=False):
        self.world, self.camera, self.depth = world, camera, depth
        self._last: dict[bytes, int] = {}  # the last call's rows, by position
        self._last_views: tuple[np.ndarray, np.ndarray, np.ndarray] = (np.zeros(0),) * 3
        self.rendered = 0  # panoramas the ray caster drew (the rest were turned)

    def spaces(self) -> dict[str, spaces.Space]:
        shape = (4, self.camera.height, self.camera.width)
        out: dict[str, spaces.Space] = {"panorama": spaces.Box(0, 255, (*shape, 3), np.uint8)}
        if self.depth:
            out["depth"] = spaces.Box(0.0, np.inf, shape, np.float32)
        return out

    def observe(
        self, xy: np.ndarray, headings: np.ndarray, yaw_offsets: np.ndarray | None = None
    ) -> dict[str, np.ndarray]:
        from cmn_taichi.render.panorama import rotate_views

        xy = np.ascontiguousarray(xy, dtype=np.float64)
        headings = np.asarray(headings, dtype=np.int64)
        offsets = np.zeros(len(xy)) if yaw_offsets is None else np.asarray(yaw_offsets, float)
        keys = [p.tobytes() + o.tobytes() for p, o in zip(xy, offsets, strict=True)]
        seen = np.array([key in self._last for key in keys], dtype=bool)
        cam = self.camera
        rgb = np.empty((len(xy), 4, cam.height, cam.width, 3), np.uint8)
        depth = np.empty((len(xy), 4, cam.height, cam.width), np.float32)
        fresh = np.flatnonzero(~seen)
        if fresh.size:
            yaws = headings[fresh] * (np.pi / 2.0) + offsets[fresh]  # exact where offsets are 0
            poses = np.column_stack([xy[fresh], yaws])
            rendered = self.world.renderer(cam).render(poses)
            rgb[fresh], depth[fresh] = rendered.rgb, rendered.depth
            self.rendered += fresh.size
        turned = np.flatnonzero(seen)
        if turned.size:
            rows = np.array([self._last[keys[b]] for b in turned])
            last_headings, last_rgb, last_depth = self._last_views
            turns = (headings[turned] - last_headings[rows]) % 4
            rgb[turned] = rotate_views(last_rgb[rows], turns)
            depth[turned] = rotate_views(last_depth[rows], turns)
        self._last = {key: b for b, key in enumerate(keys)}
        self._last_views = (headings.copy(), rgb.copy(), depth.copy())  # the caller's are its own
        out: dict[str, np.ndarray] = {"panorama": rgb}
        if self.depth:
            out["depth"] = depth
        return out
