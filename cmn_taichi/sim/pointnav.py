"""habitat-lab's PointNav episode files (``*.json.gz``), both ways: the episodes everyone else in
the field runs, read into ours, and ours written so that the same episodes run in Habitat.

A file holds ``{"episodes": [...]}``, each episode with ``episode_id``, ``scene_id`` (a scene's
path as the dataset names it, e.g. ``data/scene_datasets/gibson/Allensville.glb``),
``start_position`` [x, y, z] and ``start_rotation`` (a quaternion [x, y, z, w]) in Habitat's
frame, ``goals`` (the first one's ``position`` is the goal) and ``info.geodesic_distance``
(Habitat's, on its navmesh). Positions turn into our frame in
:mod:`cmn_taichi.scene.habitat_frame`; the start heading is snapped to the nearest of the
robot's four; an imported episode keeps the file's geodesic distance, and its l of SPL is
measured here as for any episode. Episodes the house or the coarse map cannot hold (the start
or goal off navigable space, start and goal not joined on the coarse map, the start within
the goal radius) are dropped, each with its reason.
"""

from __future__ import annotations

import gzip
import json
import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cmn_taichi.config import EnvConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.files import dumps, write_atomically
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.scene.habitat_frame import (
    from_habitat,
    heading_from_rotation,
    rotation_from_heading,
    to_habitat,
)
from cmn_taichi.sim.episodes import Episode, EpisodeSampler
from cmn_taichi.sim.world import World

OFF_NAVIGABLE = "the start or the goal is off navigable space"


@dataclass(frozen=True)
class PointNavEpisode:
    """One habitat-lab PointNav episode, in Habitat's frame."""

    episode_id: str
    scene_id: str
    start: tuple[float, float, float]
    rotation: tuple[float, float, float, float]  # [x, y, z, w]
    goal: tuple[float, float, float]
    geodesic_distance: float | None

    @property
    def scene_name(self) -> str:
        """The scene's file stem, e.g. ``Allensville``."""
        return Path(self.scene_id).stem


MAX_FILE_BYTES = 64_000_000
"""Most bytes an episodes file may hold, or inflate to where it is gzipped (about 150,000
PointNav episodes; habitat-lab's Gibson and MP3D splits hold a few thousand a file): a larger
one is refused before it is all read or inflated."""
MAX_FILE_EPISODES = 100_000  # as many as --episodes takes


def read_episodes(path: str | Path) -> list[PointNavEpisode]:
    """The episodes of a habitat-lab PointNav file (``.json.gz``, or plain ``.json``).

    Raises:
        CmnError: the file is missing, not a regular file, larger than :data:`MAX_FILE_BYTES`
            (inflated), of more than :data:`MAX_FILE_EPISODES` episodes, unreadable, or an
            episode lacks what PointNav needs or holds a value that means nothing (a position
            not finite, a rotation of length 0, a geodesic distance below 0 or not finite).
    """
    from cmn_taichi.files import read_bounded

    path = Path(path)
    what = "episodes file"
    raw = read_bounded(path, what, MAX_FILE_BYTES)
    try:
        text = _inflated(raw, path) if raw[:2] == b"\x1f\x8b" else raw
        data = json.loads(text)
    except (OSError, EOFError, ValueError, zlib.error, RecursionError) as exc:
        kind = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
        raise CmnError(f"cannot read {what} {path}: {kind}") from None
    items = data.get("episodes") if isinstance(data, dict) else None
    if not isinstance(items, list):
        raise CmnError(f"{what} {path} holds no 'episodes' list")
    if len(items) > MAX_FILE_EPISODES:
        raise CmnError(
            f"{what} {path} holds {len(items):,} episodes, more than the "
            f"{MAX_FILE_EPISODES:,} a run takes; split it"
        )
    episodes = []
    for i, item in enumerate(items):
        try:
            if not isinstance(item, dict):
                raise TypeError(f"an episode is a JSON object, not {type(item).__name__}")
            info = item.get("info") or {}
            if not isinstance(info, dict):
                raise TypeError(f"info is a JSON object, not {type(info).__name__}")
            distance = info.get("geodesic_distance")
            if distance is not None:
                (distance,) = _floats([distance], 1)
                if distance < 0:
                    raise ValueError(f"geodesic_distance {distance:g} < 0")
            rotation = _floats(item["start_rotation"], 4)
            if not math.hypot(*rotation) > 1e-9:
                raise ValueError("start_rotation has length 0, no rotation")
            episodes.append(
                PointNavEpisode(
                    episode_id=str(item.get("episode_id", i)),
                    scene_id=str(item["scene_id"]),
                    start=_floats(item["start_position"], 3),
                    rotation=rotation,
                    goal=_floats(item["goals"][0]["position"], 3),
                    geodesic_distance=distance,
                )
            )
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise CmnError(
                f"{what} {path}: episode {i} is not a PointNav episode ({exc!r} missing "
                "or malformed; it needs scene_id, start_position, start_rotation, goals)"
            ) from None
    if not episodes:
        raise CmnError(f"{what} {path} holds no episode")
    return episodes


def _inflated(raw: bytes, path: Path) -> bytes:
    """A gzip file's content, inflated no further than :data:`MAX_FILE_BYTES`."""
    inflate = zlib.decompressobj(wbits=16 + zlib.MAX_WBITS)
    text = inflate.decompress(raw, MAX_FILE_BYTES + 1)
    if len(text) > MAX_FILE_BYTES:
        raise CmnError(
            f"episodes file {path} inflates to more than the {MAX_FILE_BYTES:,} bytes such a "
            "file holds"
        )
    if not inflate.eof:
        raise EOFError("the gzip stream is cut short")
    return text


def _floats(values, count: int) -> tuple:
    if isinstance(values, str | bytes) or any(isinstance(v, bool | str) for v in values):
        raise TypeError(f"{count} numbers, not {values!r}")
    out = tuple(float(v) for v in values)
    if len(out) != count or not all(math.isfinite(v) for v in out):
        raise ValueError(f"{count} finite numbers")
    return out


def find_scene(scene_id: str, scenes_dir: Path) -> Path:
    """The scene file ``scene_id`` names, under ``scenes_dir``: the path as written, then with
    its leading folders dropped one by one (``data/scene_datasets/gibson/X.glb`` is found as
    ``gibson/X.glb`` or ``X.glb``), then any file of that name below. Only files under
    ``scenes_dir`` are taken (``..`` and a leading ``/`` are dropped, a link out is not
    followed), and a name is taken as written, never as a wildcard.

    Raises:
        CmnError: no such file.
    """
    if any(c in scene_id for c in "*?[") or not Path(scene_id).name:
        raise CmnError(f"scene id {scene_id!r} is no file name (wildcards are not expanded)")
    inside = scenes_dir.resolve()
    parts = [p for p in Path(scene_id).parts if p not in (Path(scene_id).anchor, "..", ".")]
    for start in range(len(parts)):
        candidate = scenes_dir.joinpath(*parts[start:])
        if candidate.is_file() and candidate.resolve().is_relative_to(inside):
            return candidate
    found = sorted(scenes_dir.rglob(Path(scene_id).name)) if scenes_dir.is_dir() else []
    found = [f for f in found if f.resolve().is_relative_to(inside)]
    if found:
        return found[0]
    raise CmnError(f"scene {scene_id} not found under {scenes_dir} (give --scenes-dir)")


def to_episodes(
    world: World,
    coarse_map: OccupancyMap,
    items: Sequence[PointNavEpisode],
    config: EnvConfig = EnvConfig(),
) -> list[Episode | str]:
    """Each PointNav episode as ours in ``world`` with ``coarse_map``, or why it is dropped."""
    sampler = EpisodeSampler(world, coarse_map, config)
    out: list[Episode | str] = []
    for item in items:
        start = world.from_file_frame(*from_habitat(item.start)[:2])
        goal = world.from_file_frame(*from_habitat(item.goal)[:2])
        if not all(world.space.is_navigable(*p) for p in (start, goal)):
            out.append(OFF_NAVIGABLE)
            continue
        heading = snap_heading(item.rotation)
        episode = sampler.episode_between(
            (float(start[0]), float(start[1])), (float(goal[0]), float(goal[1])), heading
        )
        if isinstance(episode, Episode) and item.geodesic_distance is not None:
            episode = Episode(
                episode.start, episode.goal, episode.shortest_path_length, item.geodesic_distance
            )
        out.append(episode)
    return out


def to_pointnav(episode_id: str, scene_id: str, record: dict, heights: tuple) -> dict:
    """A PointNav episode of an episode record (start [x, y, heading in degrees], goal [x, y] in the
    file's frame, its geodesic distance), its start and goal at Habitat heights ``heights``."""
    x, y, heading = record["start"]
    gx, gy = record["goal"]
    start = to_habitat([x, y, heights[0]])
    goal = to_habitat([gx, gy, heights[1]])
    return {
        "episode_id": episode_id,
        "scene_id": scene_id,
        "start_position": [float(v) for v in start],
        "start_rotation": rotation_from_heading(round(heading / 90) * math.pi / 2),
        "info": {"geodesic_distance": float(record["geodesic_distance"])},
        "goals": [{"position": [float(v) for v in goal], "radius": None}],
        "shortest_paths": None,
        "start_room": None,
    }


def write_episodes(path: str | Path, episodes: Sequence[dict]) -> None:
    """Write PointNav ``episodes`` (:func:`to_pointnav`'s) as habitat-lab reads them: gzipped
    JSON for ``.gz``, plain JSON otherwise."""
    path = Path(path)
    text = dumps({"episodes": list(episodes)}).encode()
    data = gzip.compress(text, mtime=0) if path.suffix.lower() == ".gz" else text
    write_atomically(path, data)


def habitat_heights(world: World, points) -> list[float]:
    """The Habitat heights (y) at which the robot stands at (N, 2) points of the file's frame:
    the navmesh's surface under each (its nearest point, as ``snap_point`` finds it) for a
    world on a navmesh, else the floor's height."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    floor = world.navmesh_floor
    if floor is None:
        offset = 0.0 if world.mesh is None else float(world.mesh.offset[2])
        return [float(world.floor_height) + offset] * len(points)
    query = to_habitat(np.column_stack([points, np.zeros(len(points))]))
    query[:, 1] = floor.height
    heights = floor.navmesh.navigable_heights(query)
    return [float(h) if np.isfinite(h) else float(floor.level.height) for h in heights]


def snap_heading(rotation) -> int:
    """The nearest of the robot's four headings (0 east, 1 north, ...) to a Habitat rotation."""
    return int(round(heading_from_rotation(rotation) / (math.pi / 2))) % 4
