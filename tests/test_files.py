"""Outputs appear whole or not at all."""

import numpy as np
import pytest

from cmn_taichi.files import atomic_path, write_atomically


def test_a_write_that_fails_midway_leaves_neither_the_file_nor_a_partial(tmp_path):
    target = tmp_path / "metric.npy"
    with pytest.raises(OSError, match="disk quota"):
        with atomic_path(target) as partial:
            partial.write_bytes(b"\x93NUMPY half of it")
            raise OSError("disk quota exceeded")
    assert list(tmp_path.iterdir()) == []


def test_an_old_file_stays_whole_until_the_new_one_is(tmp_path):
    target = tmp_path / "table.md"
    write_atomically(target, "old\n")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as partial:
            partial.write_text("new, but cut")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old\n"
    with atomic_path(target) as partial:  # writers choosing their format by suffix still can
        assert partial.suffix == ".md" and partial.parent == tmp_path
        partial.write_text("new\n")
    assert target.read_text() == "new\n" and [p.name for p in tmp_path.iterdir()] == ["table.md"]


def test_save_map_writes_every_file_whole(tmp_path, monkeypatch):
    from cmn_taichi.grid import GridSpec
    from cmn_taichi.maps import io
    from cmn_taichi.maps.coarse import OccupancyMap

    grid = np.zeros((4, 5), np.uint8)
    grid[0] = 1
    occupancy = OccupancyMap(grid, GridSpec(0.0, 2.0, 0.5, 4, 5))

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io.cv2, "imwrite", full_disk)  # the .png after the .npy
    with pytest.raises(OSError):
        io.save_map(occupancy, tmp_path / "coarse_0.5")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["coarse_0.5.npy"]
    np.testing.assert_array_equal(np.load(tmp_path / "coarse_0.5.npy"), grid)
