"""Small hand-made scenes for tests (independent of the house generator)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import trimesh

from cmn_taichi.actions import TURN_LEFT, map_to_egocentric
from cmn_taichi.agents.base import AgentState
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap

# A coarse map of five free cells worked by hand: a corridor of four running east, and one cell
# south of its west end (0.3 m cells).
CORRIDOR = np.array(
    [
        [1, 1, 1, 1, 1, 1],
        [1, 0, 0, 0, 0, 1],
        [1, 0, 1, 1, 1, 1],
        [1, 1, 1, 1, 1, 1],
    ],
    dtype=np.uint8,
)
CORRIDOR_MAP = OccupancyMap(CORRIDOR, GridSpec(0.0, 1.2, 0.3, *CORRIDOR.shape))


def corridor_observations(cells, headings) -> tuple[dict, list[np.ndarray]]:
    """Task CG observations of robots at ``cells`` of CORRIDOR facing ``headings``: each
    robot's egocentric crop, cut out by hand, and the crops in the map frame."""
    padded = np.pad(CORRIDOR, 1, constant_values=1)
    crops = [padded[r : r + 3, c : c + 3] for r, c in cells]
    grids = np.stack([map_to_egocentric(crop, h) for crop, h in zip(crops, headings, strict=True)])
    return {"heading": np.array(headings), "grid": grids}, crops


def box(extents, center) -> trimesh.Trimesh:
    return trimesh.creation.box(extents, trimesh.transformations.translation_matrix(center))


def room_scene(width: float = 4.0, depth: float = 3.0, table: bool = True) -> trimesh.Scene:
    """A z-up room [0, width] x [0, depth] with 0.1 m walls, a 2.5 m ceiling and a table whose
    top (1 x 1 m at 0.75 m) stands on four legs, so that it is open underneath."""
    scene = trimesh.Scene()
    scene.add_geometry(box([width, depth, 0.02], [width / 2, depth / 2, -0.01]), geom_name="floor")
    walls = [
        ([width + 0.2, 0.1, 2.5], [width / 2, -0.05, 1.25]),
        ([width + 0.2, 0.1, 2.5], [width / 2, depth + 0.05, 1.25]),
        ([0.1, depth, 2.5], [-0.05, depth / 2, 1.25]),
        ([0.1, depth, 2.5], [width + 0.05, depth / 2, 1.25]),
    ]
    for i, (extents, center) in enumerate(walls):
        scene.add_geometry(box(extents, center), geom_name=f"wall_{i}")
    if table:
        cx, cy = width / 2, depth / 2
        scene.add_geometry(box([1.0, 1.0, 0.05], [cx, cy, 0.75]), geom_name="table_top")
        for j, (dx, dy) in enumerate([(-0.45, -0.45), (-0.45, 0.45), (0.45, -0.45), (0.45, 0.45)]):
            scene.add_geometry(box([0.05, 0.05, 0.725], [cx + dx, cy + dy, 0.3625]), f"leg_{j}")
    return scene


def flatten(scene: trimesh.Scene) -> trimesh.Trimesh:
    return trimesh.util.concatenate(scene.dump())


def rotate_to_up(mesh: trimesh.Trimesh, up: str) -> trimesh.Trimesh:
    """A copy of a z-up mesh re-expressed so that ``up`` is its up axis."""
    to = {
        "z": np.eye(3),
        "y": np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float),  # (x, y, z) -> (x, z, -y)
        "x": np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float),  # (x, y, z) -> (z, y, -x)
    }[up]
    out = mesh.copy()
    out.vertices = mesh.vertices @ to.T
    return out


def apartment_scene() -> trimesh.Scene:
    """A z-up flat of two rooms, 6.03 x 4.07 m inside, joined by a 0.9 m door in the 0.12 m
    wall between them, with a table on legs and a sofa-like block; no ceiling. Its walls lie
    off the 5 cm grid, so that formats that round coordinates differently cut the same cells."""
    width, depth, height, x_wall = 6.03, 4.07, 2.5, 3.013
    scene = room_scene(width=width, depth=depth, table=False)
    door = (1.513, 2.413)  # y range of the doorway
    scene.add_geometry(
        box([0.12, door[0], height], [x_wall, door[0] / 2, height / 2]), geom_name="wall_south"
    )
    north = depth - door[1]
    scene.add_geometry(
        box([0.12, north, height], [x_wall, door[1] + north / 2, height / 2]),
        geom_name="wall_north",
    )
    scene.add_geometry(box([0.12, 0.9, 0.4], [x_wall, sum(door) / 2, 2.3]), geom_name="lintel")
    cx, cy = 1.513, 2.913
    scene.add_geometry(box([1.0, 0.8, 0.04], [cx, cy, 0.75]), geom_name="table_top")
    for j, (dx, dy) in enumerate([(-0.45, -0.35), (-0.45, 0.35), (0.45, -0.35), (0.45, 0.35)]):
        scene.add_geometry(box([0.05, 0.05, 0.73], [cx + dx, cy + dy, 0.365]), f"leg_{j}")
    scene.add_geometry(box([0.9, 2.0, 0.8], [5.513, 1.313, 0.4]), geom_name="sofa")
    return scene


def script_module(name: str):
    """``scripts/NAME.py`` loaded as a module ``script_NAME``, for tests of a script's own
    functions; it is registered in ``sys.modules``, where a dataclass looks up its module."""
    path = Path(__file__).parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"script_{name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


class TurnsInPlace:
    """An agent that only ever turns left: it never moves, so it never reaches a goal drawn
    farther than the goal radius."""

    def reset(self, coarse_map, batch):
        self.batch = batch

    def start(self, slots, goal_cells, rngs):
        pass

    def act(self, observations, active):
        return np.full(self.batch, TURN_LEFT)

    def state(self):
        return AgentState()


def write_tiny_datasets(folder: Path) -> Path:
    """The train, val and test datasets (40, 9 and 9 samples at MPP 0.5, the seeds ``train``
    draws them from) that a tiny ``train`` run looks for, rendered in a 4 x 3 m room, so that
    the run finds them finished and renders nothing. Taichi must be initialised."""
    from cmn_taichi.perception.dataset import plan, write_dataset
    from cmn_taichi.perception.training_run import DATA_SEEDS
    from cmn_taichi.scene.loading import mesh_from_scene
    from cmn_taichi.sim.world import World

    world = World("room", mesh_from_scene(room_scene(width=4.0, depth=3.0), up="z"))
    for split, samples in (("train", 40), ("val", 9), ("test", 9)):
        manifest = plan(split, 0.5, samples, DATA_SEEDS[split])
        write_dataset(folder / f"{split}_0.5", manifest, load_world=lambda name: world)
    return folder


DRAWING_PX = 30  # pixels per cell of the hand-made drawings


def two_room_drawing() -> np.ndarray:
    """12 x 16 cells: a closed outer wall, an inner wall with a door, two rooms."""
    g = np.zeros((12, 16), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    g[:, 8] = 1
    g[5:7, 8] = 0  # the inner door
    return g


def drawing_sheet(
    cells: np.ndarray, ink=(25, 25, 30), paper=(240, 238, 230), margin: int = 4
) -> np.ndarray:
    """``cells`` drawn as DRAWING_PX-pixel squares of ``ink`` on ``paper`` (RGB), ``margin``
    cells around."""
    px = DRAWING_PX
    mask = np.pad(np.kron(cells, np.ones((px, px), np.uint8)), margin * px).astype(bool)
    sheet = np.empty((*mask.shape, 3), np.uint8)
    sheet[:] = paper
    sheet[mask] = ink
    return sheet
