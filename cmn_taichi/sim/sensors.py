"""Sensors: each turns the poses of B robots into stacked observations in one call (paper V-A).

Every sensor returns fresh arrays, never views of the simulator's state, and declares the
Gymnasium space of one robot's observation under each key it fills.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from gymnasium import spaces

from cmn_taichi.actions import map_to_egocentric
from cmn_taichi.config import EnvConfig, PanoramaCamera
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.sim.world import World


class Sensor(Protocol):
    def spaces(self) -> dict[str, spaces.Space]:
        """The space of one robot's observation, per key."""

    def observe(self, xy: np.ndarray, headings: np.ndarray) -> dict[str, np.ndarray]:
        """Observations of B robots at (B, 2) ``xy`` [m] with (B,) ``headings``, per key."""


class HeadingSensor:
    """The robot's heading (0 east, 1 north, 2 west, 3 south): known to the robot."""

    def spaces(self) -> dict[str, spaces.Space]:
        return {"heading": spaces.Discrete(4)}

    def observe(self, xy: np.ndarray, headings: np.ndarray) -> dict[str, np.ndarray]:
        return {"heading": np.array(headings, dtype=np.int64)}


class GridSensor:
    """Task CG: the n x n crop of the coarse map around the robot's true cell, egocentric
    (forward at the top row); outside the map counts as occupied."""

    def __init__(self, coarse_map: OccupancyMap, size: int = EnvConfig.grid_observation_size):
        if size < 1 or size % 2 == 0:
            raise ValueError(f"the grid observation's size must be odd and positive, got {size}")
        self.coarse_map, self.size = coarse_map, size
        self._padded = np.pad(coarse_map.grid, size // 2, constant_values=1)

    def spaces(self) -> dict[str, spaces.Space]:
        return {"grid": spaces.Box(0, 1, (self.size, self.size), np.uint8)}

    def observe(self, xy: np.ndarray, headings: np.ndarray) -> dict[str, np.ndarray]:
        rows, cols = self.coarse_map.spec.world_to_cell(xy[:, 0], xy[:, 1])
        # the coarse map covers navigable space; clipping only guards its last half cell
        rows = np.clip(rows, 0, self.coarse_map.spec.rows - 1)
        cols = np.clip(cols, 0, self.coarse_map.spec.cols - 1)
        offsets = np.arange(self.size)
        # padding shifts the map by size // 2, so the crop around (r, c) starts at (r, c)
        crops = self._padded[
            rows[:, None, None] + offsets[None, :, None], cols[:, None, None] + offsets[None, None]
        ]
        return {"grid": map_to_egocentric(crops, np.asarray(headings))}


class PanoramaSensor:
    """The 4-view RGB panorama (front, left, back, right) and, on request, its planar depth,
    for every robot from one ray-caster launch."""

    def __init__(self, world: World, camera: PanoramaCamera = PanoramaCamera(), depth=False):
        self.world, self.camera, self.depth = world, camera, depth

    def spaces(self) -> dict[str, spaces.Space]:
        shape = (4, self.camera.height, self.camera.width)
        out: dict[str, spaces.Space] = {"panorama": spaces.Box(0, 255, (*shape, 3), np.uint8)}
        if self.depth:
            out["depth"] = spaces.Box(0.0, np.inf, shape, np.float32)
        return out

    def observe(self, xy: np.ndarray, headings: np.ndarray) -> dict[str, np.ndarray]:
        poses = np.column_stack([xy, np.asarray(headings) * (np.pi / 2.0)])
        rendered = self.world.renderer(self.camera).render(poses)
        out = {"panorama": rendered.rgb}
        if self.depth:
            out["depth"] = rendered.depth
        return out
