"""The houses an evaluation runs on, with what every episode needs: navigable space, geodesic
distance and the coarse maps handed to the robot."""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cmn_taichi.config import CoarseMapConfig, NavigableConfig
from cmn_taichi.env import EnvConfig, Episode, NavigationEnv
from cmn_taichi.errors import CmnError
from cmn_taichi.maps.coarse import OccupancyMap, house_maps
from cmn_taichi.scene.geodesic import GeodesicDistance
from cmn_taichi.scene.mesh import TriangleMesh
from cmn_taichi.scene.navigable import NavigableSpace, compute_navigable_space


@dataclass
class World:
    """One house ready for episodes."""

    name: str
    space: NavigableSpace
    geodesic: GeodesicDistance
    metric: OccupancyMap
    coarse_maps: dict[float, OccupancyMap] = field(default_factory=dict)


def world_from_mesh(
    name: str,
    mesh: TriangleMesh,
    mpps: tuple[float, ...],
    coarse_config: CoarseMapConfig = CoarseMapConfig(),
) -> World:
    space = compute_navigable_space(mesh, NavigableConfig())
    metric, coarse = house_maps(space, mpps, coarse_config)
    return World(name, space, GeodesicDistance(space.navigable, space.spec), metric, coarse)


def split_mesh(name: str) -> TriangleMesh:
    """A generated house of the fixed set, built in memory from its seed."""
    from cmn_taichi.scene.houses import generate_house, house_seed
    from cmn_taichi.scene.loading import mesh_from_scene

    house = generate_house(house_seed(name), name)
    return mesh_from_scene(house.scene, up="z", source=name)


def user_coarse_map(
    path: Path, world: World, mpp: float, origin: tuple[float, float] | None
) -> OccupancyMap:
    """A coarse map the user made for ``world``'s house. It lies at ``origin`` if given, else
    where its sidecar says, else with its top-left corner at the north-west corner of the
    house's navigable bounds."""
    from cmn_taichi.maps.io import load_map, map_sidecar

    if origin is None and not map_sidecar(path).is_file():
        x_min, _, _, y_max = world.space.navigable_bounds()
        origin = (x_min, y_max)
    return load_map(path, meters_per_cell=mpp, origin=origin)


def episode_seed(seed: int, house: str, mpp: float) -> np.random.SeedSequence:
    """The seed of one (house, MPP) episode set: the same for every method, so that all methods
    face the same episodes."""
    return np.random.SeedSequence([seed, zlib.crc32(house.encode()), int(round(mpp * 1000))])


def agent_seed(seed: int, house: str, mpp: float, method: str) -> np.random.SeedSequence:
    """The seed of one method's own draws (p of eq. 1, ties, random actions) on an episode set."""
    entropy = list(episode_seed(seed, house, mpp).entropy)
    return np.random.SeedSequence([*entropy, zlib.crc32(method.encode())])


def sample_episodes(
    world: World,
    coarse_map: OccupancyMap,
    count: int,
    seed: np.random.SeedSequence,
    config: EnvConfig = EnvConfig(),
) -> list[Episode]:
    env = NavigationEnv(world.space, coarse_map, config, world.geodesic)
    rng = np.random.default_rng(seed)
    try:
        return [env.sample_episode(rng) for _ in range(count)]
    except ValueError as exc:
        raise CmnError(f"{world.name} at MPP {coarse_map.spec.cell_size:g}: {exc}") from None
