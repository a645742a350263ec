"""Fixtures of the renderer's tests."""

import pytest
from render_scenes import room_scene


@pytest.fixture(scope="module")
def room():
    """The triangles of a furnished room (see :func:`render_scenes.room_scene`)."""
    return room_scene(seed=3)
