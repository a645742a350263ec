"""Outputs appear whole or not at all; inputs are read bounded, upright and at their full range."""

import os

import numpy as np
import pytest
from PIL import Image

from cmn_taichi.errors import CmnError
from cmn_taichi.files import atomic_path, read_bounded, read_rgb, read_yaml, write_atomically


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


def test_a_phone_photo_turned_by_its_exif_tag_reads_upright(tmp_path):
    """A 20 x 40 picture, left half white, saved with EXIF orientation 6 (the phone held turned:
    rotate 90 degrees clockwise to view): it reads 40 x 20, its top half white."""
    pixels = np.zeros((20, 40, 3), np.uint8)
    pixels[:, :20] = 255
    picture = Image.fromarray(pixels)
    exif = picture.getexif()
    exif[0x0112] = 6
    picture.save(tmp_path / "turned.jpg", exif=exif, quality=95)
    upright = read_rgb(tmp_path / "turned.jpg").mean(axis=2)
    assert upright.shape == (40, 20)
    assert upright[:18].min() > 200 and upright[22:].max() < 50


def test_a_16_bit_image_reads_at_its_full_range(tmp_path):
    """A 16-bit grey PNG of 0, 32896 and 65535 reads as 0, 128 and 255 (clipping it to 8 bits
    made every ink stroke white)."""
    Image.fromarray(np.array([[0, 32896, 65535]], np.uint16)).save(tmp_path / "deep.png")
    assert read_rgb(tmp_path / "deep.png")[0, :, 0].tolist() == [0, 128, 255]


def test_small_text_files_are_read_bounded_and_only_when_regular(tmp_path):
    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(CmnError, match="not a regular file"):
        read_bounded(tmp_path / "pipe", "map file")
    (tmp_path / "big").write_bytes(b"x" * 11)
    with pytest.raises(CmnError, match="larger than the 10 bytes"):
        read_bounded(tmp_path / "big", "map file", limit=10)
    (tmp_path / "a.yaml").write_text("a: &x 1\nb: *x\n")
    with pytest.raises(CmnError, match="holds an alias"):
        read_yaml(tmp_path / "a.yaml", "ROS map")
    (tmp_path / "t.yaml").write_text("image: !!python/object:os.system ls\n")
    with pytest.raises(CmnError, match="cannot read ROS map"):
        read_yaml(tmp_path / "t.yaml", "ROS map")
    (tmp_path / "ok.yaml").write_text("resolution: 0.05\norigin: [1, 2, 0]\n")
    assert read_yaml(tmp_path / "ok.yaml", "ROS map") == {"resolution": 0.05, "origin": [1, 2, 0]}


def test_a_failed_write_names_its_file(tmp_path, monkeypatch):
    """A full disk (ENOSPC) or a file too large (EFBIG) raised by a write names no file; the
    error says which output it was, not the hidden temporary name."""
    import errno
    from pathlib import Path

    def full(self, data):
        raise OSError(errno.EFBIG, "File too large")

    monkeypatch.setattr(Path, "write_bytes", full)
    with pytest.raises(OSError) as failed:
        write_atomically(tmp_path / "results.json", "{}")
    assert failed.value.filename == str(tmp_path / "results.json")
    assert not list(tmp_path.iterdir())
