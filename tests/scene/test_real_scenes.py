"""The rules that refuse a mesh, tried on real scenes made by others where they are at hand:
habitat-sim's test scenes (``data/test_assets/scenes`` of facebookresearch/habitat-sim) in the
folder that ``CMN_REAL_SCENES`` names. They are not ours to ship, so without that folder these
tests skip; ``test_storeys_and_floors.py`` holds the same rules on generated scenes built as
these are (a floor on a slab that the walls pass through)."""

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from cmn_taichi.errors import CmnError
from cmn_taichi.scene.loading import load_mesh
from cmn_taichi.scene.navigable import compute_navigable_space

FOLDER = Path(os.environ.get("CMN_REAL_SCENES", "/nonexistent"))


def _scene(name: str) -> Path:
    path = FOLDER / name
    if not path.is_file():
        pytest.skip(f"{name} not at hand (set CMN_REAL_SCENES to a folder holding it)")
    return path


def test_habitat_sims_simple_room_stands_on_its_floor():
    """simple_room.glb, z up: its floor is its largest upward face (57 m² at 0.145 m, read with
    trimesh here), on a slab whose sides reach 0.21 m below it; it was refused as 'no floor'."""
    path = _scene("simple_room.glb")
    oracle = trimesh.load(path, force="mesh")
    up = oracle.face_normals[:, 2] > 0.7
    largest = np.argmax(np.where(up, oracle.area_faces, 0.0))
    mesh = load_mesh(path)
    assert mesh.up_axis == "z"
    space = compute_navigable_space(mesh)
    assert space.floor_height == pytest.approx(oracle.triangles_center[largest, 2], abs=0.01)
    assert space.navigable.sum() * space.spec.cell_size**2 > 50.0  # most of its 11 x 11 m


def test_habitat_sims_terrain_loads_and_its_plane_has_no_room():
    """stage_floor1.glb is a 20 x 20 m terrain, y up, that loads; plane.glb is one plane with
    nothing above it: no floor, in one line."""
    terrain = load_mesh(_scene("stage_floor1.glb"))
    assert terrain.up_axis == "y"
    assert compute_navigable_space(terrain).navigable.any()
    with pytest.raises(CmnError, match="no floor: no upward-facing surface has 1.5 m"):
        compute_navigable_space(load_mesh(_scene("plane.glb")))
