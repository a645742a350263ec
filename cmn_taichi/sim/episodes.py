"""Navigation episodes: a start pose and a goal, drawn on navigable space as the authors drew
them (paper V-B), with the l of SPL."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from cmn_taichi.config import EnvConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.maps.coarse import NearestFreeCell, OccupancyMap
from cmn_taichi.sim.motion import Motion
from cmn_taichi.sim.world import World


@dataclass(frozen=True)
class Pose:
    x: float  # [m]
    y: float  # [m]
    heading: int  # 0 east, 1 north, 2 west, 3 south


@dataclass(frozen=True)
class Episode:
    """A start and a goal.

    ``shortest_path_length`` is the l of SPL [m]: by default (``EnvConfig.spl_reference``
    ``actions``) the authors' one, a forward step for each forward action a greedy geodesic
    follower issues until it is within the goal radius; with ``geodesic``, the geodesic
    distance, which is kept here either way.
    """

    start: Pose
    goal: tuple[float, float]  # [m]
    shortest_path_length: float  # [m]
    geodesic_distance: float  # [m]

    def to_dict(self) -> dict:
        """The episode as records write it: the start heading in degrees counter-clockwise from
        east (0, 90, 180, 270), as ``navigate --start`` takes it."""
        return {
            "start": [self.start.x, self.start.y, 90 * self.start.heading],
            "goal": list(self.goal),
            "shortest_path_length": self.shortest_path_length,
            "geodesic_distance": self.geodesic_distance,
        }


NOT_JOINED = "no path on the coarse map joins the free cells nearest to them"
OUT_OF_RANGE = "their geodesic distance lies outside the geodesic range"


class EpisodeSampler:
    """Random episodes in ``world`` for a robot given ``coarse_map``, drawn as the authors drew
    them: start (with a heading) and goal uniform on navigable space, kept when a path joins them
    in the house and a 4-connected path joins, on the coarse map, the free cells nearest to them;
    dropped when the start is already within the goal radius (l = 0), or where the greedy
    follower that measures l gets stuck.
    """

    def __init__(self, world: World, coarse_map: OccupancyMap, config: EnvConfig = EnvConfig()):
        self.world, self.coarse_map, self.config = world, coarse_map, config
        self.motion = Motion(world.space, config)
        # Moves on the coarse map never cut corners, so two free cells are joined by a path
        # exactly when they share a 4-connected component.
        self._components = ndimage.label(coarse_map.grid == 0)[0]
        self._nearest_free = NearestFreeCell(coarse_map)

    def sample(
        self,
        rng: np.random.Generator,
        start: Pose | None = None,
        goal: tuple[float, float] | None = None,
    ) -> Episode:
        """One episode drawn with ``rng``. A given ``start`` or ``goal`` is kept and the other
        drawn; with both given, the episode between them.

        Raises:
            CmnError: a given start or goal off navigable space, a given pair that is no
                episode (say why), or no valid pair within ``config.max_sampling_tries`` draws.
        """
        for what, point in (
            ("start", None if start is None else (start.x, start.y)),
            ("goal", goal),
        ):
            if point is not None and not self.world.space.is_navigable(*point):
                raise CmnError(
                    f"the {what} ({point[0]:g}, {point[1]:g}) is not on navigable space (inside "
                    "an obstacle, too near a wall for the robot, or off the house)"
                )
        if start is not None and goal is not None:
            episode = self.episode_between((start.x, start.y), goal, start.heading)
            if isinstance(episode, str):
                raise CmnError(
                    f"no episode from ({start.x:g}, {start.y:g}) to ({goal[0]:g}, {goal[1]:g}): "
                    f"{episode}"
                )
            return episode
        apart = outside = 0  # draws the coarse map does not join; out of the geodesic range
        for _ in range(self.config.max_sampling_tries):
            start_xy = (start.x, start.y) if start is not None else self._navigable_point(rng)
            goal_xy = goal if goal is not None else self._navigable_point(rng)
            heading = start.heading if start is not None else None
            episode = self.episode_between(start_xy, goal_xy, heading, rng)
            if not isinstance(episode, str):
                return episode
            apart += episode == NOT_JOINED
            outside += episode.startswith(OUT_OF_RANGE)
        tries = self.config.max_sampling_tries
        free = int((self.coarse_map.grid == 0).sum())
        if outside:
            low, high = self.config.geodesic_range or (0.0, np.inf)
            why = (
                f"{outside} outside the geodesic range {low:g}-{high:g} m, {apart} not joined "
                f"on the coarse map, the rest too close or with no way from start to goal (does "
                f"the house hold trips of that length?)"
            )
        elif apart == tries:
            why = (
                f"the coarse map joins none of them ({free} free cells; does it lie over the "
                "house, and is its MPP right?)"
            )
        else:
            why = (
                f"{apart} not joined on the coarse map, the rest too close (within "
                f"{self.config.goal_radius:g} m) or with no way from start to goal"
            )
        raise CmnError(
            f"{self.world.name} at MPP {self.coarse_map.spec.cell_size:g}: no start/goal pair "
            f"in {tries} draws: {why}"
        )

    def episode_between(
        self,
        start: tuple[float, float],
        goal: tuple[float, float],
        heading: int | None,
        rng: np.random.Generator | None = None,
    ) -> Episode | str:
        """The episode from ``start`` to ``goal`` (its heading drawn with ``rng`` if None), or
        why there is none."""
        if not self._joined_on_map(start, goal):
            return NOT_JOINED
        field = self.world.geodesic.distance_field(*goal)
        geodesic = float(self.world.space.spec.value_at(field, start[0], start[1], outside=np.inf))
        if not np.isfinite(geodesic):
            return "no path joins them in the house"
        if np.hypot(*np.subtract(start, goal)) <= self.config.goal_radius:
            return f"the start is already within the goal radius ({self.config.goal_radius:g} m)"
        if self.config.geodesic_range is not None:
            low, high = self.config.geodesic_range
            if not low <= geodesic <= high:
                return f"{OUT_OF_RANGE} ({geodesic:.2f} m)"
        if self.config.spl_reference == "geodesic":
            length = geodesic
        else:
            actions = greedy_forward_actions(self.motion, field, start, goal, self.config)
            if not np.isfinite(actions):
                return "the greedy follower that measures l of SPL gets stuck on the way"
            length = actions * self.config.forward_step
        if heading is None:
            assert rng is not None  # only a drawn start comes without a heading, with its rng
            heading = int(rng.integers(4))
        return Episode(Pose(*start, heading), goal, length, geodesic)

    def sample_many(
        self,
        count: int,
        rng: np.random.Generator,
        progress: Callable[[int], None] | None = None,
        start: Pose | None = None,
        goal: tuple[float, float] | None = None,
    ) -> list[Episode]:
        """``count`` episodes drawn one after another from ``rng``, each keeping ``start`` or
        ``goal`` where given (see :meth:`sample`); ``progress(k)`` is told of each k-th drawn."""
        episodes = []
        for k in range(count):
            episodes.append(self.sample(rng, start, goal))
            if progress is not None:
                progress(k + 1)
        return episodes

    def _navigable_point(self, rng: np.random.Generator) -> tuple[float, float]:
        cells = self.world.navigable_cells
        row, col = cells[rng.integers(len(cells))]
        spec = self.world.space.spec
        jitter = (rng.random(2) - 0.5) * spec.cell_size
        x, y = spec.cell_to_world(row, col)
        return float(x + jitter[0]), float(y + jitter[1])

    def _joined_on_map(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """A path on the coarse map joins the free cells nearest to world points a and b."""
        cells = self._nearest_free(np.array([a, b]))
        labels = self._components[cells[:, 0], cells[:, 1]]
        return bool(labels[0] > 0 and labels[0] == labels[1])


def greedy_forward_actions(
    motion: Motion,
    distance_to_goal: np.ndarray,
    start: tuple[float, float],
    goal: tuple[float, float],
    config: EnvConfig,
) -> float:
    """The forward actions a greedy geodesic follower issues from ``start`` until it is within
    the goal radius: the authors' l of SPL in forward steps (they count those of Habitat's
    greedy geodesic follower, which turns by 90 degrees). At each step the follower takes, of
    the four headings, the forward move (under the motion model, sliding included) that lands
    nearest the goal along navigable space; turns are not counted. inf where no move gets
    nearer, or the episode's horizon runs out.

    Args:
        distance_to_goal: the geodesic distance field of the goal on the fine grid [m].
    """
    spec = motion.space.spec
    xy = np.array([start], dtype=np.float64)
    here = spec.value_at(distance_to_goal, xy[0, 0], xy[0, 1], outside=np.inf)
    headings = np.arange(4)
    horizon = config.episode_horizon(here) if np.isfinite(here) else config.horizon
    for actions in range(horizon + 1):
        if np.hypot(*(xy[0] - goal)) <= config.goal_radius:
            return float(actions)
        moved = motion.forward(np.repeat(xy, 4, axis=0), headings)
        distances = spec.value_at(distance_to_goal, moved[:, 0], moved[:, 1], outside=np.inf)
        best = int(np.argmin(distances))
        if not distances[best] < here - 1e-9:
            return np.inf
        xy, here = moved[best : best + 1], distances[best]
    return np.inf
