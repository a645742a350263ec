"""Typed defaults, with units, from the paper and the authors' code (see DESIGN.md's table)."""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_MPPS = (0.3, 0.4, 0.5)  # coarse-map meters per pixel examined in the paper [m]


@dataclass(frozen=True)
class RobotConfig:
    """The robot body (Habitat's default agent, which the authors used)."""

    radius: float = 0.1  # [m]
    height: float = 1.5  # [m]


@dataclass(frozen=True)
class NavigableConfig:
    """How navigable space is cut out of a house mesh.

    Obstacles are the geometry between ``obstacle_min_height`` above the floor and the robot's
    height, dilated by the robot's radius; navigable space is the largest connected free part of
    the floor.
    """

    cell_size: float = 0.05  # fine grid cell [m]
    obstacle_min_height: float = 0.1  # geometry lower than this above the floor is stepped over [m]
    floor_tolerance: float = 0.05  # an upward face within this of the floor height is floor [m]
    floor_height: float | None = None  # [m]; None: the height holding the most upward-facing area
    robot: RobotConfig = RobotConfig()


@dataclass(frozen=True)
class CoarseMapConfig:
    """Coarse-grid maps (paper IV-A): a cell is occupied when the occupied fraction of the
    metric map's area it covers exceeds ``occupancy_threshold``.

    The default keeps every wall: in the metric map a wall is a band at least 0.3 m thick (a
    0.1 m wall plus the robot's radius on both sides), so wherever the band falls, one of the
    cell rows it crosses is at least 0.15 / MPP occupied, which is 0.3 or more up to MPP 0.5.
    A majority rule (0.5) erases walls that straddle two cell rows and opens passages that do
    not exist. Door openings (0.6 m and more of navigable width) stay open: a cell inside one
    holds at most a sliver of the jambs.
    """

    occupancy_threshold: float = 0.25  # occupied fraction above which a coarse cell is occupied
    border_cells: int = 1  # occupied border around the map [cells]
