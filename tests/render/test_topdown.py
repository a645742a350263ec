"""The top-down view on a hand-made scene whose every pixel's colour is known."""

import numpy as np
import trimesh
from helpers import box

from cmn_taichi.grid import GridSpec
from cmn_taichi.render.topdown import BACKGROUND, SECTION_COLOR, top_down_view
from cmn_taichi.scene.loading import mesh_from_scene


def _coloured(mesh: trimesh.Trimesh, rgb) -> trimesh.Trimesh:
    mesh.visual.face_colors = np.tile([*rgb, 255], (len(mesh.faces), 1))
    return mesh


def test_floor_furniture_ceiling_and_cut_walls(taichi_cpu):
    scene = trimesh.Scene()
    scene.add_geometry(_coloured(box([4, 4, 0.02], [2, 2, -0.01]), (255, 0, 0)), geom_name="floor")
    scene.add_geometry(_coloured(box([1, 1, 0.5], [1, 1, 0.25]), (0, 0, 255)), geom_name="bed")
    scene.add_geometry(_coloured(box([0.2, 4, 2.5], [3.5, 2, 1.25]), (0, 255, 0)), geom_name="wall")
    # a closed ceiling slab above the wall (where a wall's top touches a ceiling at exactly the
    # same height, either face is the nearest and the view may show either)
    ceiling = _coloured(box([4, 4, 0.02], [2, 2, 2.61]), (255, 255, 0))
    scene.add_geometry(ceiling, geom_name="ceiling")
    mesh = mesh_from_scene(scene, up="z")
    spec = GridSpec(-1.0, 5.0, 0.1, 60, 60)  # x in [-1, 5], y in [-1, 5]
    image = top_down_view(mesh, spec, cut_height=2.0).astype(float) / 255

    def at(x, y):
        row, col = spec.world_to_cell(x, y)
        return image[row, col]

    np.testing.assert_allclose(at(2.5, 3.5), [1, 0, 0], atol=0.01)  # the floor, flat: unshaded
    np.testing.assert_allclose(at(1.0, 1.0), [0, 0, 1], atol=0.01)  # the bed's top
    np.testing.assert_allclose(at(3.5, 2.0), SECTION_COLOR, atol=0.01)  # a wall top above the cut
    np.testing.assert_allclose(at(-0.5, -0.5), BACKGROUND, atol=0.01)  # outside the house
    assert not np.any(np.all(np.abs(image - [1, 1, 0]) < 0.05, axis=-1))  # the ceiling never shows
