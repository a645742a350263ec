"""The navigation environment: a robot of four headings moving on a house's navigable space,
given a coarse map of the house with the goal marked on it.

Actions are move_forward (0.15 m), turn_left and turn_right (90 degrees). A forward step that
would leave navigable space slides along the obstacle, as Habitat's agents do (the authors'
set-up): the robot ends at the navigable point within one step's reach, joined to its start by a
free straight segment, that lies nearest to where the step would have taken it. With sliding off,
a blocked step leaves the robot where it was. An episode succeeds when, after a step, the robot
is within the goal radius; it is cut off at the horizon. The robot knows its heading, never its
position.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cmn_taichi.filter.headings import UNIT_VECTOR, map_to_egocentric
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.planning.shortest_path import ShortestPaths
from cmn_taichi.planning.tree_planner import MOVE_FORWARD, TURN_LEFT
from cmn_taichi.scene.geodesic import GeodesicDistance
from cmn_taichi.scene.navigable import NavigableSpace


@dataclass(frozen=True)
class EnvConfig:
    """Episode rules (paper V-A; goal radius from the authors' code)."""

    forward_step: float = 0.15  # [m]
    goal_radius: float = 0.4  # [m]
    horizon: int = 500  # [steps]
    sliding: bool = True
    grid_observation_size: int = 3  # Task CG: n x n coarse cells around the robot [cells]
    max_sampling_tries: int = 10_000  # start/goal draws before sampling gives up


@dataclass(frozen=True)
class Pose:
    x: float  # [m]
    y: float  # [m]
    heading: int  # 0 east, 1 north, 2 west, 3 south


@dataclass(frozen=True)
class Episode:
    """A start and a goal; ``shortest_path_length`` is the geodesic distance l [m]."""

    start: Pose
    goal: tuple[float, float]
    shortest_path_length: float

    def to_dict(self) -> dict:
        return {
            "start": [self.start.x, self.start.y, self.start.heading],
            "goal": list(self.goal),
            "shortest_path_length": self.shortest_path_length,
        }


class NavigationEnv:
    """Gymnasium-style: ``reset(seed=...)`` draws an episode, ``step(action)`` moves the robot.

    Observations are dicts: ``heading`` (known to the robot) and ``grid``, the Task CG
    observation (the n x n crop of the coarse map around the robot's true cell, egocentric:
    forward at the top; outside the map counts as occupied). ``info`` holds what the robot must
    not see: its pose and the distance to the goal.
    """

    def __init__(
        self,
        space: NavigableSpace,
        coarse_map: OccupancyMap,
        config: EnvConfig = EnvConfig(),
        geodesic: GeodesicDistance | None = None,
    ):
        self.space = space
        self.coarse_map = coarse_map
        self.config = config
        self.geodesic = geodesic or GeodesicDistance(space.navigable, space.spec)
        self._slide_offsets = _disk_offsets(config.forward_step, space.spec.cell_size / 2)
        self._navigable_cells = np.argwhere(space.navigable)
        half = config.grid_observation_size // 2
        self._padded_map = np.pad(coarse_map.grid, half, constant_values=1)
        self.pose: Pose | None = None
        self.episode: Episode | None = None
        self.steps = 0
        self.forward_actions = 0

    # -- episodes ---------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: ``options["episode"]`` if given, else one drawn from ``seed``.

        Returns:
            (observation, info)
        """
        episode = (options or {}).get("episode")
        if episode is None:
            episode = self.sample_episode(np.random.default_rng(seed))
        if not self.space.is_navigable(episode.start.x, episode.start.y):
            raise ValueError(
                f"episode start ({episode.start.x:.2f}, {episode.start.y:.2f}) is not navigable"
            )
        self.episode, self.pose = episode, episode.start
        self.steps = self.forward_actions = 0
        return self._observation(), self._info()

    def sample_episode(self, rng: np.random.Generator) -> Episode:
        """A random start (with heading) and goal on navigable space, as the authors drew them:
        pairs are dropped when they share a coarse cell, when either coarse cell is occupied,
        when no path joins them in the house or on the coarse map, or when the start is already
        within the goal radius.

        Raises:
            ValueError: no valid pair after ``max_sampling_tries`` draws.
        """
        spec = self.coarse_map.spec
        for _ in range(self.config.max_sampling_tries):
            (sx, sy), (gx, gy) = (
                self._random_navigable_point(rng),
                self._random_navigable_point(rng),
            )
            start_cell, goal_cell = spec.world_to_cell(sx, sy), spec.world_to_cell(gx, gy)
            if start_cell == goal_cell or not (
                self._free_on_map(start_cell) and self._free_on_map(goal_cell)
            ):
                continue
            if not ShortestPaths(self.coarse_map.grid, goal_cell).reachable(start_cell):
                continue
            length = self.geodesic.distance((sx, sy), (gx, gy))
            if not np.isfinite(length) or length <= self.config.goal_radius:
                continue
            return Episode(Pose(sx, sy, int(rng.integers(4))), (gx, gy), length)
        raise ValueError("no start/goal pair found: is the coarse map connected?")

    def _random_navigable_point(self, rng: np.random.Generator) -> tuple[float, float]:
        row, col = self._navigable_cells[rng.integers(len(self._navigable_cells))]
        jitter = (rng.random(2) - 0.5) * self.space.spec.cell_size
        x, y = self.space.spec.cell_to_world(row, col)
        return float(x + jitter[0]), float(y + jitter[1])

    def _free_on_map(self, cell: tuple[int, int]) -> bool:
        return bool(
            self.coarse_map.spec.contains(*cell) and self.coarse_map.grid[cell[0], cell[1]] == 0
        )

    # -- stepping ---------------------------------------------------------------------------

    def step(self, action: int):
        """Apply ``action``.

        Returns:
            (observation, reward, terminated, truncated, info); terminated means success,
            reward is 1 on success and 0 otherwise.
        """
        pose = self.pose
        if action == MOVE_FORWARD:
            self.forward_actions += 1
            x, y = self._move(pose.x, pose.y, pose.heading)
            pose = Pose(x, y, pose.heading)
        else:
            turn = 1 if action == TURN_LEFT else -1
            pose = Pose(pose.x, pose.y, (pose.heading + turn) % 4)
        self.pose = pose
        self.steps += 1
        success = self.distance_to_goal() <= self.config.goal_radius
        truncated = not success and self.steps >= self.config.horizon
        return self._observation(), float(success), success, truncated, self._info()

    def distance_to_goal(self) -> float:
        gx, gy = self.episode.goal
        return float(np.hypot(self.pose.x - gx, self.pose.y - gy))

    @property
    def path_length(self) -> float:
        """p of SPL: 0.15 m per forward action issued, blocked or not (as the authors count)."""
        return self.forward_actions * self.config.forward_step

    def _observation(self) -> dict:
        """The robot's heading and its Task CG grid observation (egocentric)."""
        row, col = self.coarse_map.spec.world_to_cell(self.pose.x, self.pose.y)
        rows, cols = self.coarse_map.grid.shape
        # the coarse map covers navigable space; clipping only guards its last half cell
        row, col = int(np.clip(row, 0, rows - 1)), int(np.clip(col, 0, cols - 1))
        n = self.config.grid_observation_size
        crop = self._padded_map[row : row + n, col : col + n]  # padding shifts by n // 2
        return {"heading": self.pose.heading, "grid": map_to_egocentric(crop, self.pose.heading)}

    def _info(self) -> dict:
        return {"pose": self.pose, "distance_to_goal": self.distance_to_goal()}

    def _move(self, x: float, y: float, heading: int) -> tuple[float, float]:
        target = np.array([x, y]) + self.config.forward_step * UNIT_VECTOR[heading]
        if self._segment_free(np.array([[x, y]]), target[None])[0]:
            return float(target[0]), float(target[1])
        if not self.config.sliding:
            return x, y
        candidates = np.array([x, y]) + self._slide_offsets
        ok = self._segment_free(np.broadcast_to([x, y], candidates.shape), candidates)
        if not np.any(ok):
            return x, y
        candidates = candidates[ok]
        best = candidates[np.argmin(np.linalg.norm(candidates - target, axis=1))]
        return float(best[0]), float(best[1])

    def _segment_free(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Whether each straight segment stays on navigable cells (sampled at 1/4 cell)."""
        length = np.linalg.norm(ends - starts, axis=1).max(initial=0.0)
        samples = max(2, int(np.ceil(length / (self.space.spec.cell_size / 4))) + 1)
        t = np.linspace(0.0, 1.0, samples)[None, :, None]
        points = starts[:, None, :] + t * (ends - starts)[:, None, :]
        ok = self.space.is_navigable(points[..., 0].ravel(), points[..., 1].ravel())
        return ok.reshape(points.shape[:2]).all(axis=1)


def _disk_offsets(radius: float, spacing: float) -> np.ndarray:
    """Offsets on a square lattice of ``spacing`` within ``radius`` of the origin, origin left
    out."""
    k = int(np.floor(radius / spacing))
    grid = np.arange(-k, k + 1) * spacing
    offsets = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    distance = np.linalg.norm(offsets, axis=1)
    return offsets[(distance <= radius + 1e-9) & (distance > 0)]
