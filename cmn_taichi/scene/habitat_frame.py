"""Habitat's frame and ours, both ways, in this one place.

Habitat's world is y up with the agent looking along -z at rotation identity; ours is z up, x
east, y north, headings counterclockwise from east. The mesh loader takes a Habitat scene (a
Gibson or Matterport3D ``.glb``, gravity along -z in the file, or a y-up one) to the same frame
as Habitat's world turned to z up, so that

    ours (x, y, z) = Habitat (x, -z, y),       Habitat (x, y, z) = ours (x, z, -y).

North is Habitat's -z: ``get_topdown_view``'s rows run along +z, southward, which is our grid's
layout (row 0 north). Habitat's rotations are quaternions stored as [x, y, z, w] (habitat-lab's
episode files); an agent turned by ``theta`` about +y looks along (-sin theta, 0, -cos theta),
which is our heading ``theta + pi / 2``.
"""

from __future__ import annotations

import math

import numpy as np


def from_habitat(points) -> np.ndarray:
    """(..., 3) Habitat points in our frame."""
    p = np.asarray(points, dtype=np.float64)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def to_habitat(points) -> np.ndarray:
    """(..., 3) points of our frame in Habitat's."""
    p = np.asarray(points, dtype=np.float64)
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


def heading_from_rotation(rotation) -> float:
    """Our heading [rad, in [0, 2 pi)] of an agent whose Habitat rotation is the quaternion
    ``rotation`` [x, y, z, w]: the direction its -z axis looks, projected on the floor."""
    x, y, z, w = (float(v) for v in rotation)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"not a rotation quaternion: {list(rotation)}")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    # the rotated -z axis: minus the third column of the rotation matrix
    look = np.array([-(2 * (x * z + w * y)), -(2 * (y * z - w * x)), -(1 - 2 * (x * x + y * y))])
    east, north = look[0], -look[2]
    if math.hypot(east, north) < 1e-9:
        raise ValueError(f"the rotation {list(rotation)} looks straight up or down")
    return math.atan2(north, east) % (2 * math.pi)


def rotation_from_heading(heading: float) -> list[float]:
    """The Habitat rotation [x, y, z, w] about +y of an agent facing our ``heading`` [rad]."""
    theta = heading - math.pi / 2
    return [0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)]
