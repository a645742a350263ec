"""The local-occupancy dataset: labels against crops worked out by hand for every heading, the
view order of its panoramas, and shards that repeat from their seed and resume."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import room_scene

from cmn_taichi.errors import CmnError
from cmn_taichi.perception.dataset import (
    MANIFEST,
    plan,
    read_dataset,
    render_samples,
    write_dataset,
)


@pytest.fixture(scope="module")
def room_world():
    from cmn_taichi.scene.loading import mesh_from_scene
    from cmn_taichi.sim.world import World

    return World("room", mesh_from_scene(room_scene(width=4.0, depth=3.0), up="z"))


def _by_hand(grid: np.ndarray, r: int, c: int, heading: int) -> np.ndarray:
    """The 3 x 3 crop at (r, c) as the robot sees it, forward at the top and left at the left,
    read cell by cell from the map (outside it: occupied)."""

    def at(i: int, j: int) -> int:
        inside = 0 <= i < grid.shape[0] and 0 <= j < grid.shape[1]
        return int(grid[i, j]) if inside else 1

    rule = {  # egocentric (i, j) -> map (row, col): forward-left is ego (0, 0)
        0: lambda i, j: (r - 1 + j, c + 1 - i),  # east: forward-left is north-east
        1: lambda i, j: (r - 1 + i, c - 1 + j),  # north: as the map lies
        2: lambda i, j: (r + 1 - j, c - 1 + i),  # west: forward-left is south-west
        3: lambda i, j: (r + 1 - i, c + 1 - j),  # south: forward-left is south-east
    }[heading]
    return np.array([[at(*rule(i, j)) for j in range(3)] for i in range(3)])


def test_labels_are_the_crops_worked_out_by_hand_for_every_heading(room_world, taichi_cpu):
    coarse = room_world.coarse_map(0.5)
    samples = render_samples(room_world, coarse, 48, np.random.default_rng(1))
    assert samples["panorama"].shape == (48, 4, 80, 80, 3) and samples["label"].shape == (48, 3, 3)
    assert set(samples["pose"][:, 2]) == {0.0, 1.0, 2.0, 3.0}
    for (x, y, heading), label in zip(samples["pose"], samples["label"], strict=True):
        r, c = coarse.spec.world_to_cell(x, y)
        assert room_world.space.is_navigable(x, y)
        np.testing.assert_array_equal(label, _by_hand(coarse.grid, int(r), int(c), int(heading)))


def test_panoramas_are_front_left_back_right(room_world, taichi_cpu):
    samples = render_samples(room_world, room_world.coarse_map(0.5), 4, np.random.default_rng(2))
    renderer = room_world.renderer()
    for x, y, heading in samples["pose"]:
        turned = [
            renderer.render(np.array([x, y, (heading + k) * np.pi / 2])).rgb[0] for k in (1, 2)
        ]
        stored = samples["panorama"][list(samples["pose"][:, 0]).index(x)]
        # facing one heading further left, the front view is this pose's left view, and so on
        np.testing.assert_array_equal(turned[0][0], stored[1])
        np.testing.assert_array_equal(turned[1][0], stored[2])
        assert stored.std() > 10  # the room is seen, not the void


def test_a_dataset_repeats_from_its_seed_resumes_and_refuses_another(
    tmp_path, room_world, taichi_cpu
):
    manifest = plan("val", 0.5, 10, seed=3, shard_size=4)
    assert [s["count"] for s in manifest["shards"]] == [4, 3, 3]
    assert [s["house"] for s in manifest["shards"]] == ["val_00", "val_01", "val_02"]
    # even a small dataset sees every house of its split, its samples spread evenly
    small = plan("train", 0.3, 40, seed=0)
    assert len({s["house"] for s in small["shards"]}) == 33
    assert sum(s["count"] for s in small["shards"]) == 40
    assert {s["count"] for s in small["shards"]} == {1, 2}
    world = lambda name: room_world  # noqa: E731  every house is the room here
    first = write_dataset(tmp_path / "a", manifest, load_world=world)
    again = write_dataset(tmp_path / "b", manifest, load_world=world)
    assert [s["sha256"] for s in first["shards"]] == [s["sha256"] for s in again["shards"]]
    assert len({s["sha256"] for s in first["shards"]}) == 3  # each shard its own draws

    # interrupted: a shard missing, and the manifest of that moment
    (tmp_path / "a" / "shard_00001.npz").unlink()
    resumed = write_dataset(tmp_path / "a", manifest, load_world=world)
    assert resumed["shards"] == first["shards"]
    loaded, load = read_dataset(tmp_path / "a")
    assert loaded["samples"] == 10 and load(2)["label"].shape == (3, 3, 3)

    other = plan("val", 0.5, 2, seed=4, shard_size=4)  # two shards: the third goes
    with pytest.raises(CmnError, match="another dataset"):
        write_dataset(tmp_path / "a", other, load_world=world)
    write_dataset(tmp_path / "a", other, force=True, load_world=world)
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == [
        MANIFEST,
        "shard_00000.npz",
        "shard_00001.npz",
    ]


def test_a_tampered_or_unfinished_dataset_is_refused(tmp_path, room_world, taichi_cpu):
    manifest = plan("val", 0.5, 3, seed=0, shard_size=3)
    write_dataset(tmp_path, manifest, load_world=lambda name: room_world)
    shard = tmp_path / "shard_00000.npz"
    with np.load(shard) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["label"][0] = 1 - arrays["label"][0]
    np.savez_compressed(shard, **arrays)
    _, load = read_dataset(tmp_path)
    with pytest.raises(CmnError, match="not the shard"):
        load(0)
    record = json.loads((tmp_path / MANIFEST).read_text())
    record["shards"][0]["sha256"] = None
    (tmp_path / MANIFEST).write_text(json.dumps(record))
    with pytest.raises(CmnError, match="unfinished"):
        read_dataset(tmp_path)


def test_the_dataset_command_writes_a_split(tmp_path, capsys, taichi_cpu):
    from cmn_taichi.cli import main

    out = tmp_path / "val"
    args = ["dataset", "--split", "val", "--samples", "5", "--shard-size", "2", "--out", str(out)]
    assert main([*args, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["shards"] == 3 and report["houses"] == ["val_00", "val_01", "val_02"]
    manifest, load = read_dataset(out)
    assert manifest["mpp"] == 0.3 and sum(len(load(k)["label"]) for k in range(3)) == 5


def test_labels_at_the_nearest_free_cell_have_a_free_centre(taichi_cpu):
    """--label-at nearest-free, on a bundled house at MPP 0.5, where navigable space reaches
    into occupied cells: where the robot's cell is free the label is its crop, as by default;
    where it is occupied, the crop of the nearest free cell (brute force over every free cell,
    where it is unique), whose centre is free, which the filter can match."""
    from cmn_taichi.sim.world import load_world

    world = load_world("test_00")
    coarse = world.coarse_map(0.5)
    samples = render_samples(world, coarse, 64, np.random.default_rng(1), label_at="nearest-free")
    free = np.argwhere(coarse.grid == 0)
    moved = 0
    for (x, y, heading), label in zip(samples["pose"], samples["label"], strict=True):
        r, c = (int(v) for v in coarse.spec.world_to_cell(x, y))
        if coarse.grid[r, c] != 0:
            distances = np.hypot(free[:, 0] - r, free[:, 1] - c)
            nearest = np.flatnonzero(distances == distances.min())
            if len(nearest) > 1:
                continue  # a tie: the placement is the authors' list order, not checked here
            r, c = free[nearest[0]]
            moved += 1
        np.testing.assert_array_equal(label, _by_hand(coarse.grid, int(r), int(c), int(heading)))
        assert label[1, 1] == 0
    assert moved >= 3  # the case the option is for does occur
    manifest = plan("train", 0.5, 10, 0, label_at="nearest-free")
    assert manifest["label_at"] == "nearest-free" and "label_at" not in plan("train", 0.5, 10, 0)
