"""The generated houses by name: the fixed house set (names, splits, seeds), the house a seed
generates, and its files.

:func:`generate_house` draws a house's floor plan (:mod:`cmn_taichi.scene.layout`), furnishes
each room by its kind (:mod:`cmn_taichi.scene.furniture`) and builds its textured meshes
(:mod:`cmn_taichi.scene.house_mesh`); floors and ceilings are one quad per room, 2.4-2.8 m apart.

World frame: metres, z up, floor at z = 0. :func:`write_house` rotates to glTF's y up.

The fixed 45-house set (:data:`SPLITS`) mirrors Gibson's: ``train_00``..``train_32`` have seeds
1000..1032, ``val_00``..``val_02`` seeds 2000..2002 and ``test_00``..``test_08`` seeds
3000..3008 (split offset + index).

Every random draw comes from ``numpy.random.default_rng(seed)``, so one seed gives the same
house, and the same ``.glb`` and ``.json`` bytes, in every process.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from cmn_taichi.errors import CmnError
from cmn_taichi.files import write_atomically
from cmn_taichi.scene.furniture import furnish
from cmn_taichi.scene.house_mesh import (
    _furniture_face_material,
    _MeshBuilder,
    _surfaces,
    _wall_face_material,
)
from cmn_taichi.scene.layout import (
    DOOR_HEIGHT,
    HouseStyle,
    _Dimensions,
    _Door,
    _door_floors,
    _door_zones,
    _draw_layout,
    _m,
    _rooms,
    _ticks,
    _wall_boxes,
    _walls,
)

GENERATOR_VERSION = 2

_SPLIT_SEEDS = {"train": (1000, 33), "val": (2000, 3), "test": (3000, 9)}

SPLITS: dict[str, list[tuple[str, int]]] = {
    split: [(f"{split}_{i:02d}", offset + i) for i in range(count)]
    for split, (offset, count) in _SPLIT_SEEDS.items()
}
"""The fixed house set: split -> [(name, seed)]; see the module docstring for the rule."""

_Z_UP_TO_Y_UP = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


# --------------------------------------------------------------------------------------------
# The fixed house set


def house_names(split: str) -> list[str]:
    """Names of the houses in ``split`` ("train", "val", "test" or "all")."""
    if split == "all":
        return [name for part in SPLITS.values() for name, _ in part]
    if split not in SPLITS:
        raise CmnError(f"unknown split {split!r}; choose one of train, val, test, all")
    return [name for name, _ in SPLITS[split]]


def house_seed(name: str) -> int:
    """The seed of the house called ``name`` in :data:`SPLITS`."""
    for part in SPLITS.values():
        for house, seed in part:
            if house == name:
                return seed
    raise CmnError(
        f"unknown house {name!r}; houses are train_00..train_32, val_00..val_02, test_00..test_08"
    )


# --------------------------------------------------------------------------------------------
# Houses


@dataclass
class House:
    """A generated house.

    Attributes:
        name: house name (``train_00``, ...).
        seed: the seed it was generated from.
        scene: textured meshes in the world frame (metres, z up, floor at z = 0), one geometry
            per material, named by what it is (``floor_bedroom_0``, ``wall_kitchen_0``,
            ``ceiling``, ``door_trim``, ``exterior``, ``furniture_wood_1``, ...).
        info: JSON-serialisable description: name, seed, generator_version, bounds (outer wall
            faces, [x_min, y_min, x_max, y_max]), wall_height, wall_thickness (inner, outer),
            floor_height, rooms (kind, name, bounds of the clear floor between the wall faces),
            doors (center, width, height, rooms [i, j], normal from room i to room j), furniture
            (kind, room index, bounds, height of its top, z_min of its bottom), num_triangles;
            lengths in metres.
    """

    name: str
    seed: int
    scene: trimesh.Scene
    info: dict


def _r(value: float) -> float:
    """Rounded for the info file: millimetres are plenty, and the numbers stay readable."""
    return round(float(value), 4)


def _door_info(door: _Door) -> dict:
    edge = door.edge
    along = (_m(door.start) + _m(door.end)) / 2
    center = [_m(edge.coord), along] if edge.axis == 0 else [along, _m(edge.coord)]
    return {
        "center": [_r(v) for v in center],
        "width": _r(_m(door.end - door.start)),
        "height": DOOR_HEIGHT,
        "rooms": [edge.low, edge.high],
        "normal": [1.0, 0.0] if edge.axis == 0 else [0.0, 1.0],
    }


def generate_house(seed: int, name: str | None = None, style: HouseStyle = HouseStyle()) -> House:
    """Generate the house for ``seed`` (bit for bit the same for the same seed and style).

    Args:
        seed: random seed.
        name: house name; defaults to ``house_<seed>``.
        style: the dimensions to build to.
    """
    layout_rng, look_rng, furniture_rng, dims_rng = np.random.default_rng(seed).spawn(4)
    layout = _draw_layout(layout_rng, style)
    dims = _Dimensions.draw(dims_rng, style)
    rooms = _rooms(layout, dims)
    wall_height = _m(_ticks(float(layout_rng.uniform(2.4, 2.8))))
    surfaces = _surfaces(look_rng, rooms)

    builder = _MeshBuilder()
    for room in rooms:
        x0, y0, x1, y1 = room.floor
        builder.add_face(f"floor_{room.name}", (x0, y0, 0.0, x1, y1, 0.0), 2, 1)
        x0, y0, x1, y1 = room.cell
        builder.add_face("ceiling", (x0, y0, wall_height, x1, y1, wall_height), 2, -1)
    for door in layout.doors:
        for index, (x0, y0, x1, y1) in _door_floors(door, rooms):
            builder.add_face(f"floor_{rooms[index].name}", (x0, y0, 0.0, x1, y1, 0.0), 2, 1)
    for wall in _walls(layout, dims):
        material_of = _wall_face_material(rooms, wall)
        for box in _wall_boxes(wall, wall_height):
            builder.add_box(box, material_of)
    furniture = []
    for index, room in enumerate(rooms):
        zones = _door_zones(index, room, layout)
        for piece in furnish(furniture_rng, room.kind, room.interior, zones, wall_height):
            for part in piece.parts:
                builder.add_box(part.box, _furniture_face_material(part.material, part.box))
            z_min, z_max = piece.z_range
            furniture.append(
                {
                    "kind": piece.kind,
                    "room": index,
                    "bounds": [_r(v) for v in piece.footprint],
                    "height": _r(z_max),
                    "z_min": _r(z_min),
                }
            )
    scene = builder.scene(surfaces)

    name = f"house_{seed}" if name is None else name
    cells = np.array([room.cell for room in rooms])
    half = dims.outer_wall / 2
    bounds = [
        cells[:, 0].min() - half,
        cells[:, 1].min() - half,
        cells[:, 2].max() + half,
        cells[:, 3].max() + half,
    ]
    info = {
        "name": name,
        "seed": int(seed),
        "generator_version": GENERATOR_VERSION,
        "bounds": [_r(v) for v in bounds],
        "wall_height": _r(wall_height),
        "wall_thickness": {"inner": dims.inner_wall, "outer": dims.outer_wall},
        "floor_height": 0.0,
        "rooms": [
            {"kind": r.kind, "name": r.name, "bounds": [_r(v) for v in r.interior]} for r in rooms
        ],
        "doors": [_door_info(door) for door in layout.doors],
        "furniture": furniture,
        "num_triangles": int(sum(len(g.faces) for g in scene.geometry.values())),
    }
    return House(name=name, seed=int(seed), scene=scene, info=info)


def _y_up(scene: trimesh.Scene) -> trimesh.Scene:
    """A copy with every vertex rotated (x, y, z) -> (x, z, -y), as glTF wants y up."""
    rotated = trimesh.Scene()
    for name, geometry in scene.geometry.items():
        mesh = geometry.copy()
        mesh.apply_transform(_Z_UP_TO_Y_UP)
        rotated.add_geometry(mesh, geom_name=name, node_name=name)
    return rotated


def glb_bytes(house: House) -> bytes:
    """The house's .glb file: y up, textures embedded."""
    return _y_up(house.scene).export(file_type="glb")


def write_house(house: House, out_dir: Path) -> tuple[Path, Path]:
    """Write ``<name>.glb`` (y up, textures embedded) and ``<name>.json`` (the info, z up, with
    the .glb's SHA-256 as ``glb_sha256``, so that a damaged .glb is known for one).

    Returns:
        The paths of the .glb and .json files.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    glb_path, json_path = out_dir / f"{house.name}.glb", out_dir / f"{house.name}.json"
    # Each file appears whole or not at all, the sidecar last, so that an interrupted run
    # leaves nothing that looks finished (``houses generate`` resumes from what is there).
    data = glb_bytes(house)
    write_atomically(glb_path, data)
    sidecar = {**house.info, "glb_sha256": hashlib.sha256(data).hexdigest()}
    write_atomically(json_path, json.dumps(sidecar, indent=2, sort_keys=True) + "\n")
    return glb_path, json_path


def generate_houses(
    names: list[str], out: Path, force: bool = False, progress: bool = True
) -> list[str]:
    """Write the generated houses ``names`` into ``out`` (as :func:`write_house`), those it does
    not hold yet: one there whole, of the same seed, is kept; one left half-written by an
    interrupted run is redone; ``force`` replaces every one. The names written.

    Raises:
        CmnError: ``out`` holds a file of one of the names that is not that house (and not
            ``force``), or another run holds the folder.
    """
    from tqdm import tqdm

    from cmn_taichi.folders import check_output_folder, hold

    out = Path(out)
    check_output_folder(out)
    with hold(out):  # for the run's life: a second run into the folder is refused
        todo = []
        for name in names:
            state = written_state(out, name, house_seed(name))
            if state == "foreign" and not force:
                raise CmnError(
                    f"{out / name}.* exist but are not house {name} (seed "
                    f"{house_seed(name)}); pass --force to overwrite them"
                )
            if state != "done" or force:
                todo.append(name)
        for name in tqdm(todo, desc="houses", unit="house", disable=not progress):
            write_house(generate_house(house_seed(name), name), out)
    return todo


def written_state(folder: Path, name: str, seed: int) -> str:
    """What ``folder`` holds of house ``name``: "absent"; "done" (both files, same seed, the
    .glb the one its sidecar names by hash); "partial" (ours, from an interrupted run, or
    damaged since: redone); or "foreign" (not ours: kept).

    The .glb is written before its sidecar, so a run interrupted between the two leaves a .glb
    alone: it is ours when its bytes are those the seed gives (generation is deterministic)."""
    from cmn_taichi.files import read_json

    glb, sidecar = folder / f"{name}.glb", folder / f"{name}.json"
    if not glb.exists() and not sidecar.exists():
        return "absent"
    if glb.is_file() and not sidecar.exists():
        ours = glb.read_bytes() == glb_bytes(generate_house(seed, name))
        return "partial" if ours else "foreign"
    try:
        info = read_json(sidecar, "house sidecar")
    except CmnError:
        info = None
    if not isinstance(info, dict) or info.get("seed") != seed:
        return "foreign"
    whole = glb.is_file() and hashlib.sha256(glb.read_bytes()).hexdigest() == info.get("glb_sha256")
    return "done" if whole else "partial"
