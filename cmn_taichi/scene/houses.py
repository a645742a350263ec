"""The generated buildings by name: the fixed house set and the office set (names, splits,
seeds), the house or office a seed generates, and its files.

:func:`generate_house` draws a house's floor plan (:mod:`cmn_taichi.scene.layout`), furnishes
each room by its kind (:mod:`cmn_taichi.scene.furniture`) and builds its textured meshes
(:mod:`cmn_taichi.scene.house_mesh`); floors and ceilings are one quad per room, 2.4-2.8 m apart.
:func:`generate_office` does the same with an office storey's plan
(:mod:`cmn_taichi.scene.office_layout`), 2.6-3.0 m high, furnishing rooms that are alike alike.

World frame: metres, z up, floor at z = 0. :func:`write_house` rotates to glTF's y up.

The fixed 45-house set (:data:`SPLITS`) mirrors Gibson's: ``train_00``..``train_32`` have seeds
1000..1032, ``val_00``..``val_02`` seeds 2000..2002 and ``test_00``..``test_08`` seeds
3000..3008 (split offset + index). The office set (:data:`OFFICE_SPLITS`) lies beside it:
``office_train_00``..``office_train_07`` have seeds 4000..4007 and ``office_test_00``..
``office_test_08`` seeds 5000..5008. Split "all" is the 45 houses; every name of both sets is
a house name wherever one is taken (:func:`is_generated`, :func:`generate_named`).

Every random draw comes from ``numpy.random.default_rng(seed)``, so one seed gives the same
building, and the same ``.glb`` and ``.json`` bytes, in every process.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from cmn_taichi.errors import CmnError
from cmn_taichi.files import write_atomically
from cmn_taichi.scene.furniture import Rect, _Piece, furnish
from cmn_taichi.scene.house_mesh import (
    _furniture_face_material,
    _MeshBuilder,
    _surfaces,
    _surfaces_by_kind,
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
    _Layout,
    _m,
    _Room,
    _rooms,
    _ticks,
    _wall_boxes,
    _walls,
)
from cmn_taichi.scene.office_layout import (
    OfficeStyle,
    _draw_office_dimensions,
    _draw_office_layout,
)
from cmn_taichi.scene.textures import Surface

GENERATOR_VERSION = 2
"""The house generator's version, in each house's info: a change to what a seed gives bumps it."""
OFFICE_GENERATOR_VERSION = 1
"""The office generator's version, in each office's info."""

_SPLIT_SEEDS = {"train": (1000, 33), "val": (2000, 3), "test": (3000, 9)}
_OFFICE_SPLIT_SEEDS = {"office_train": (4000, 8), "office_test": (5000, 9)}

SPLITS: dict[str, list[tuple[str, int]]] = {
    split: [(f"{split}_{i:02d}", offset + i) for i in range(count)]
    for split, (offset, count) in _SPLIT_SEEDS.items()
}
"""The fixed house set: split -> [(name, seed)]; see the module docstring for the rule."""
OFFICE_SPLITS: dict[str, list[tuple[str, int]]] = {
    split: [(f"{split}_{i:02d}", offset + i) for i in range(count)]
    for split, (offset, count) in _OFFICE_SPLIT_SEEDS.items()
}
"""The fixed office set: split -> [(name, seed)], by the same rule."""

_Z_UP_TO_Y_UP = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


# --------------------------------------------------------------------------------------------
# The fixed house set


def house_names(split: str) -> list[str]:
    """Names of the buildings in ``split``: the houses of "train", "val", "test" or "all" (the
    45 of :data:`SPLITS`), or the offices of "office_train" or "office_test"."""
    if split == "all":
        return [name for part in SPLITS.values() for name, _ in part]
    splits = {**SPLITS, **OFFICE_SPLITS}
    if split not in splits:
        raise CmnError(
            f"unknown split {split!r}; choose one of train, val, test, all, office_train, "
            "office_test"
        )
    return [name for name, _ in splits[split]]


def _registered(name: str) -> tuple[int, bool] | None:
    """The seed of the building called ``name``, and whether it is an office; None for a name
    of neither set."""
    for office, splits in ((False, SPLITS), (True, OFFICE_SPLITS)):
        for part in splits.values():
            for building, seed in part:
                if building == name:
                    return seed, office
    return None


def _entry(name: str) -> tuple[int, bool]:
    """As :func:`_registered`, for a name that must be one of the sets'.

    Raises:
        CmnError: no building of either set has that name.
    """
    found = _registered(name)
    if found is None:
        raise CmnError(
            f"unknown house {name!r}; houses are train_00..train_32, val_00..val_02, "
            "test_00..test_08, offices office_train_00..office_train_07, "
            "office_test_00..office_test_08"
        )
    return found


def is_generated(name: str) -> bool:
    """Whether ``name`` is a generated building's: a house of :data:`SPLITS` or an office of
    :data:`OFFICE_SPLITS`."""
    return _registered(name) is not None


def house_seed(name: str) -> int:
    """The seed of the house (or office) called ``name`` in :data:`SPLITS` (or
    :data:`OFFICE_SPLITS`)."""
    return _entry(name)[0]


def generator_version(name: str) -> int:
    """The version of the generator that builds the house or office called ``name``."""
    return OFFICE_GENERATOR_VERSION if _entry(name)[1] else GENERATOR_VERSION


def generate_named(name: str) -> House:
    """The generated house or office called ``name``, built from its seed.

    Raises:
        CmnError: no building of either set has that name.
    """
    seed, office = _entry(name)
    return (generate_office if office else generate_house)(seed, name)


def floor_plan(name: str) -> dict:
    """What the floor plan alone says of the house or office called ``name``, without building
    it: whether it is a "house" or an "office", its rooms, and its floor area (the rooms'
    clear floor between the wall faces) [m²]."""
    seed, office = _entry(name)
    plan_rng, _, _, dims_rng = np.random.default_rng(seed).spawn(4)
    layout: _Layout
    if office:
        dims, _ = _draw_office_dimensions(dims_rng, OfficeStyle())
        layout, _ = _draw_office_layout(plan_rng, OfficeStyle(), dims)
    else:
        layout = _draw_layout(plan_rng, HouseStyle())
        dims = _Dimensions.draw(dims_rng, HouseStyle())
    rooms = _rooms(layout, dims)
    area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in (room.interior for room in rooms))
    return {
        "kind": "office" if office else "house",
        "rooms": len(rooms),
        "floor_area": _r(area),
    }


# --------------------------------------------------------------------------------------------
# Houses


@dataclass
class House:
    """A generated house, or office storey.

    Attributes:
        name: house name (``train_00``, ``office_test_00``, ...).
        seed: the seed it was generated from.
        scene: textured meshes in the world frame (metres, z up, floor at z = 0), one geometry
            per material, named by what it is (``floor_bedroom_0``, ``wall_kitchen_0``,
            ``ceiling``, ``door_trim``, ``exterior``, ``furniture_wood_1``, ...).
        info: JSON-serialisable description: name, seed, generator_version, bounds (outer wall
            faces, [x_min, y_min, x_max, y_max]), wall_height, wall_thickness (inner, outer),
            floor_height, rooms (kind, name, bounds of the clear floor between the wall faces),
            doors (center, width, height, rooms [i, j], normal from room i to room j), furniture
            (kind, room index, bounds, height of its top, z_min of its bottom), num_triangles;
            lengths in metres. An office's also has its plan ("double_loaded" or "ring").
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

    def furnish_room(room: _Room, zones: list[Rect]) -> list[_Piece]:
        return furnish(furniture_rng, room.kind, room.interior, zones, wall_height)

    name = f"house_{seed}" if name is None else name
    header = {"name": name, "seed": int(seed), "generator_version": GENERATOR_VERSION}
    surfaces = _surfaces(look_rng, rooms)
    return _built(header, layout, dims, rooms, wall_height, surfaces, furnish_room)


def generate_office(
    seed: int, name: str | None = None, style: OfficeStyle = OfficeStyle()
) -> House:
    """Generate the office storey for ``seed`` (bit for bit the same for the same seed and
    style), built as a house is, but with every room of a kind finished alike and rooms that
    are alike (one kind, one size, their doors in the same places: the offices of a run)
    furnished alike, from one seed, and none of their free floor cut off by furniture.

    Args:
        seed: random seed.
        name: office name; defaults to ``office_<seed>``.
        style: the dimensions to build to.
    """
    layout_rng, look_rng, furniture_rng, dims_rng = np.random.default_rng(seed).spawn(4)
    dims, wall_height = _draw_office_dimensions(dims_rng, style)
    layout, plan = _draw_office_layout(layout_rng, style, dims)
    rooms = _rooms(layout, dims)
    furnishings: dict[tuple, tuple[int, Rect, list[Rect]]] = {}

    def furnish_alike(room: _Room, zones: list[Rect]) -> list[_Piece]:
        # each room is furnished in its own frame, so that rooms alike get the same pieces
        x0, y0, x1, y1 = room.interior
        local = [(a - x0, b - y0, c - x0, d - y0) for a, b, c, d in zones]
        size = (round(x1 - x0, 6), round(y1 - y0, 6))
        key = (room.kind, size, tuple(sorted(tuple(round(v, 6) for v in z) for z in local)))
        if key not in furnishings:
            own = int(furniture_rng.integers(2**63))
            furnishings[key] = (own, (0.0, 0.0, x1 - x0, y1 - y0), local)
        own, interior, own_zones = furnishings[key]
        rng = np.random.default_rng(own)
        pieces = furnish(rng, room.kind, interior, own_zones, wall_height, strict=True)
        return [piece.mapped(lambda x, y: (x + x0, y + y0)) for piece in pieces]

    name = f"office_{seed}" if name is None else name
    header = {
        "name": name,
        "seed": int(seed),
        "generator_version": OFFICE_GENERATOR_VERSION,
        "plan": plan,
    }
    surfaces = _surfaces_by_kind(look_rng, rooms)
    return _built(header, layout, dims, rooms, wall_height, surfaces, furnish_alike)


def _built(
    header: dict,
    layout: _Layout,
    dims: _Dimensions,
    rooms: list[_Room],
    wall_height: float,
    surfaces: dict[str, Surface],
    furnish_room: Callable[[_Room, list[Rect]], list[_Piece]],
) -> House:
    """The building of a drawn plan: its meshes (floors, ceilings, door floors, walls, and the
    furniture ``furnish_room`` gives each room, room by room) and its info, ``header`` first."""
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
        for piece in furnish_room(room, _door_zones(index, room, layout)):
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

    cells = np.array([room.cell for room in rooms])
    half = dims.outer_wall / 2
    bounds = [
        cells[:, 0].min() - half,
        cells[:, 1].min() - half,
        cells[:, 2].max() + half,
        cells[:, 3].max() + half,
    ]
    info = {
        **header,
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
    return House(name=header["name"], seed=header["seed"], scene=scene, info=info)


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
    """Write the generated houses (or offices) ``names`` into ``out`` (as :func:`write_house`),
    those it does not hold yet: one there whole, of the same seed, is kept; one left
    half-written by an interrupted run is redone; ``force`` replaces every one. The names
    written.

    Raises:
        CmnError: ``out`` holds a file of one of the names that is not that house (and not
            ``force``), or another run holds the folder.
    """
    from tqdm import tqdm

    from cmn_taichi.folders import check_output_folder, hold, refuse_run_folder

    out = Path(out)
    check_output_folder(out)
    refuse_run_folder(out)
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
            write_house(generate_named(name), out)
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
        found = _registered(name)
        generate = generate_office if found is not None and found[1] else generate_house
        ours = glb.read_bytes() == glb_bytes(generate(seed, name))
        return "partial" if ours else "foreign"
    try:
        info = read_json(sidecar, "house sidecar")
    except CmnError:
        info = None
    if not isinstance(info, dict) or info.get("seed") != seed:
        return "foreign"
    whole = glb.is_file() and hashlib.sha256(glb.read_bytes()).hexdigest() == info.get("glb_sha256")
    return "done" if whole else "partial"
