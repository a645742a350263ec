"""The local-occupancy dataset (paper IV-B): 4-view panoramas rendered by the Taichi ray caster
at random navigable poses, each with its label, the 3 x 3 coarse-map crop around the robot's
cell, egocentric (forward at the top row), exactly what Task CG observes.

A dataset is a folder of shards (``shard_00000.npz``: ``panorama`` (n, 4, H, W, 3) uint8,
``label`` (n, 3, 3) uint8, ``pose`` (n, 3) float64 x, y [m] and heading index) and a
``manifest.json`` holding what it is: split, MPP, seed, sample count, shard plan (one house per
shard, in turn), camera, coarse-map method and code version, and each finished shard's content
hash. Shard k draws its poses from its own seed (the dataset's seed, split, MPP and k), so a
dataset is the same for the same seed, shard by shard, and an interrupted run resumes at the
first missing shard. Shards are written whole or not at all.
"""

from __future__ import annotations

import hashlib
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from cmn_taichi.config import CROP_AT, CoarseMapConfig, PanoramaCamera
from cmn_taichi.errors import CmnError
from cmn_taichi.folders import holds_files

MANIFEST = "manifest.json"
SHARD_SIZE = 256
"""Most samples per shard (one house's world is built once per shard); a dataset has at least
one shard per house of its split."""
LABEL_SIZE = 3
"""The label is the 3 x 3 coarse-map crop around the robot's cell (the authors' local map)."""
RENDER_BATCH = 64
"""Panoramas per ray-caster launch."""


def shard_name(index: int) -> str:
    return f"shard_{index:05d}.npz"


def plan(
    split: str,
    mpp: float,
    samples: int,
    seed: int,
    shard_size: int = SHARD_SIZE,
    label_at: str = "sample",
) -> dict:
    """What a dataset is, before any of it is rendered: its settings and shard plan.
    ``label_at`` places the label as Task CG's crop (:class:`EnvConfig`'s ``crop_at``): around
    the robot's cell, or around the free cell nearest to it where that one is occupied (the
    authors' placement), which the manifest then records.

    Raises:
        CmnError: a count or MPP out of range, or an unknown split.
    """
    from cmn_taichi import __version__
    from cmn_taichi.scene.houses import generator_version, house_names

    if samples < 1 or shard_size < 1:
        raise CmnError(
            f"--samples and the shard size must be positive, got {samples}, {shard_size}"
        )
    if not (np.isfinite(mpp) and mpp > 0):
        raise CmnError(f"--mpp must be a positive number, got {mpp}")
    houses = house_names(split)
    # at least one shard per house, so that even a small dataset sees every house, and the
    # samples spread evenly over the shards
    count = max(-(-samples // shard_size), min(samples, len(houses)))
    sizes = [samples // count + (k < samples % count) for k in range(count)]
    shards = [
        {"file": shard_name(k), "house": houses[k % len(houses)], "count": size}
        for k, size in enumerate(sizes)
    ]
    if label_at not in CROP_AT:
        raise CmnError(f"unknown label placement {label_at!r}; use {' or '.join(CROP_AT)}")
    placement = {} if label_at == "sample" else {"label_at": label_at}  # older manifests have none
    return {
        **placement,
        "split": split,
        "mpp": float(mpp),
        "samples": int(samples),
        "seed": int(seed),
        "label_size": LABEL_SIZE,
        "views": ["front", "left", "back", "right"],
        "camera": asdict(PanoramaCamera()),
        "coarse_map": asdict(CoarseMapConfig()),
        "generator_version": generator_version(houses[0]),
        "code_version": __version__,
        "shards": shards,
    }


def label_placement(manifest: dict) -> str:
    """Where a dataset's labels lie (:func:`plan`'s ``label_at``): "sample" where the manifest
    names none, as manifests written before the option do."""
    return manifest.get("label_at", "sample")


def shard_seed(manifest: dict, index: int) -> np.random.SeedSequence:
    """The seed of shard ``index``: its poses depend on nothing else."""
    split = zlib.crc32(manifest["split"].encode())
    return np.random.SeedSequence(
        [manifest["seed"], split, int(round(manifest["mpp"] * 1000)), index]
    )


def render_samples(
    world, coarse_map, count: int, rng: np.random.Generator, camera=None, label_at="sample"
) -> dict:
    """``count`` samples in ``world``: poses uniform over its navigable space (a fine cell, then
    a point in it) with a uniform heading of the four; their panoramas and labels (placed as
    ``label_at`` says, see :func:`plan`).

    Returns:
        ``panorama`` (count, 4, H, W, 3) uint8, ``label`` (count, 3, 3) uint8 egocentric,
        ``pose`` (count, 3) float64: x, y [m] and the heading index (0 east, 1 north, ...).
    """
    from cmn_taichi.sim.sensors import GridSensor

    camera = PanoramaCamera() if camera is None else camera
    cells = world.navigable_cells
    spec = world.space.spec
    chosen = cells[rng.integers(len(cells), size=count)]
    x, y = spec.cell_to_world(chosen[:, 0], chosen[:, 1])
    jitter = (rng.random((count, 2)) - 0.5) * spec.cell_size
    xy = np.column_stack([x + jitter[:, 0], y + jitter[:, 1]])
    headings = rng.integers(4, size=count)
    labels = GridSensor(coarse_map, LABEL_SIZE, crop_at=label_at).observe(xy, headings)["grid"]
    renderer = world.renderer(camera)
    panoramas = np.empty((count, 4, camera.height, camera.width, 3), np.uint8)
    for start in range(0, count, RENDER_BATCH):
        part = slice(start, start + RENDER_BATCH)
        poses = np.column_stack([xy[part], headings[part] * (np.pi / 2.0)])
        panoramas[part] = renderer.render(poses).rgb
    pose = np.column_stack([xy, headings.astype(np.float64)])
    return {"panorama": panoramas, "label": labels.astype(np.uint8), "pose": pose}


def content_hash(arrays: dict) -> str:
    """A hash of a shard's arrays (names, shapes, dtypes and bytes), independent of how the file
    was compressed."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        array = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{array.dtype.str}:{array.shape}".encode())
        h.update(array.tobytes())
    return h.hexdigest()


def write_dataset(
    out: Path,
    manifest: dict,
    force: bool = False,
    progress: Callable[[int], None] | None = None,
    load_world: Callable | None = None,
    run: Callable | None = None,
) -> dict:
    """Render every shard of ``manifest`` that ``out`` lacks (resuming an interrupted run) and
    write the manifest with each shard's content hash; returns it.

    ``out`` may hold the same dataset, finished or not; a different one is refused unless
    ``force``, and then replaced shard by shard as the new one is written. ``run`` says where
    the shards render: ``run(render_shard, jobs)`` yields ``(index, result)`` of each job as it
    finishes (:func:`cmn_taichi.evaluation.executors.run_jobs`); by default they render here,
    one after another, with ``load_world`` (default :func:`cmn_taichi.sim.world.load_world`).
    A shard depends on nothing but its seed, so the dataset is the same wherever they render.

    Raises:
        CmnError: ``out`` holds another dataset (without ``force``), or a house fails.
    """
    from cmn_taichi.files import dumps, write_atomically

    out = Path(out)
    previous = check_folder(out, manifest, force)
    same = previous is not None and _settings(previous) == _settings(manifest)
    # ``same`` holds only with a previous manifest (mypy cannot see that through ``same``)
    hashes = (
        {s["file"]: s.get("sha256") for s in previous["shards"]}
        if same and previous is not None
        else {}
    )
    planned = {s["file"] for s in manifest["shards"]}
    stale = (
        []
        if same or previous is None
        else [s["file"] for s in previous["shards"] if s["file"] not in planned]
    )
    out.mkdir(parents=True, exist_ok=True)
    shards = [dict(shard) for shard in manifest["shards"]]
    intact = intact_shards(out, previous) if same and previous is not None else set()
    missing = []
    for index, shard in enumerate(shards):
        if shard["file"] in intact:
            shard["sha256"] = hashes[shard["file"]]
            if progress is not None:
                progress(shard["count"])
        else:
            missing.append(index)  # not rendered yet, or damaged since: rendered again
    if run is None:
        results = ((i, _render(manifest, i, load_world)) for i in missing)
    else:  # ``run`` numbers its jobs; job k renders shard missing[k]
        jobs = run(render_shard, [(manifest, i) for i in missing])
        results = ((missing[k], result) for k, result in jobs)

    def write_manifest() -> None:
        write_atomically(out / MANIFEST, dumps({**manifest, "shards": shards}, indent=2) + "\n")

    for index, (data, digest) in results:
        write_atomically(out / shards[index]["file"], data)
        shards[index]["sha256"] = digest
        for name in stale:  # the replaced dataset's other shards go once the new one begins
            (out / name).unlink(missing_ok=True)  # names inside ``out`` (_read_manifest)
        stale = []
        write_manifest()  # after every shard: a resumed run trusts exactly the shards it names
        if progress is not None:
            progress(shards[index]["count"])
    if not missing:
        write_manifest()
    return {**manifest, "shards": shards}


def render_shard(manifest: dict, index: int, threads: int | None) -> tuple[bytes, str]:
    """Shard ``index`` of ``manifest`` rendered in whatever process runs it (``threads``: the
    CPU threads it may use, None for all): its ``.npz`` file's bytes and its content hash."""
    from cmn_taichi.runtime import use_threads

    use_threads("cpu", threads)
    return _render(manifest, index, None)


def _render(manifest: dict, index: int, load_world: Callable | None) -> tuple[bytes, str]:
    """Shard ``index``: its ``.npz`` bytes and content hash; the process keeps the last house."""
    import io

    global _last_world
    shard = manifest["shards"][index]
    if _last_world is None or _last_world[0] != (shard["house"], load_world):
        _last_world = None  # one house at a time: its renderer holds the BVH
        if load_world is None:
            from cmn_taichi.sim.world import load_world as default

            world = default(shard["house"])
        else:
            world = load_world(shard["house"])
        _last_world = ((shard["house"], load_world), world)
    world = _last_world[1]
    rng = np.random.default_rng(shard_seed(manifest, index))
    coarse_map = world.coarse_map(manifest["mpp"])
    label_at = label_placement(manifest)
    arrays = render_samples(world, coarse_map, shard["count"], rng, label_at=label_at)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue(), content_hash(arrays)


_last_world: tuple | None = None  # _render's, per process


def check_folder(
    out: Path,
    manifest: dict,
    force: bool,
    remedy: str = "pass --force to replace it, or choose another --out",
) -> dict | None:
    """The manifest of the dataset ``out`` holds, if any, once it is clear that ``manifest``
    may be written there.

    Raises:
        CmnError: ``out`` holds another dataset (unless ``force``; the message ends with
            ``remedy``) or other files.
    """
    out = Path(out)
    previous = _read_manifest(out)
    if previous is not None and _settings(previous) != _settings(manifest) and not force:
        raise CmnError(
            f"{out} holds another dataset ({previous.get('split')}, MPP {previous.get('mpp')}, "
            f"{previous.get('samples')} samples, seed {previous.get('seed')}, labels at the "
            f"{label_placement(previous)} cell); {remedy}"
        )
    if previous is None and holds_files(out) and not force:
        raise CmnError(f"{out} is not empty and holds no dataset; choose another folder")
    return previous


def read_dataset(folder: Path, verify: bool = True) -> tuple[dict, Callable[[int], dict]]:
    """The manifest of a finished dataset and a function loading shard k's arrays (checked
    against the manifest's hash with ``verify``).

    Raises:
        CmnError: no dataset there, or an unfinished one.
    """
    folder = Path(folder)
    manifest = _read_manifest(folder)
    if manifest is None:
        raise CmnError(f"{folder} holds no dataset (no {MANIFEST})")
    missing = [s["file"] for s in manifest["shards"] if not s.get("sha256")]
    if missing:
        raise CmnError(f"dataset {folder} is unfinished ({len(missing)} shards to go); rerun it")

    def load(index: int) -> dict:
        shard = manifest["shards"][index]
        try:
            with np.load(folder / shard["file"]) as data:
                arrays = {name: data[name] for name in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise CmnError(f"cannot read {folder / shard['file']}: {exc}") from None
        if verify and content_hash(arrays) != shard["sha256"]:
            raise CmnError(f"{folder / shard['file']} is not the shard its manifest names")
        return arrays

    return manifest, load


def intact_shards(folder: Path, manifest: dict) -> set[str]:
    """The shard files of ``manifest`` that ``folder`` holds whole: each read back and its
    arrays' hash found equal to the manifest's (a file cut short or changed is not)."""
    intact = set()
    for shard in manifest["shards"]:
        path = Path(folder) / shard["file"]
        if not shard.get("sha256") or not path.is_file() or path.is_symlink():
            continue
        try:
            with np.load(path) as data:
                arrays = {name: data[name] for name in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error):
            continue
        if content_hash(arrays) == shard["sha256"]:
            intact.add(shard["file"])
    return intact


def _settings(manifest: dict) -> dict:
    from cmn_taichi.files import canonical

    return canonical(
        {k: v for k, v in manifest.items() if k != "shards"}
        | {"plan": [(s["file"], s["house"], s["count"]) for s in manifest["shards"]]}
    )


MANIFEST_SHAPE: dict[str, type | tuple] = {
    "split": str,
    "mpp": float,
    "samples": int,
    "seed": int,
    "shards": list,
}
SHARD_SHAPE: dict[str, type | tuple] = {"file": str, "house": str, "count": int}


def _read_manifest(folder: Path) -> dict | None:
    """The manifest in ``folder`` (None where there is none), checked for its shape and for
    shard files that lie in the folder itself.

    Raises:
        CmnError: a manifest that is not JSON, not of that shape, or names a file elsewhere.
    """
    from cmn_taichi.files import read_json, shape_error
    from cmn_taichi.folders import inside

    path = Path(folder) / MANIFEST
    manifest = read_json(path, "dataset manifest", MANIFEST_SHAPE)
    if manifest is None:
        return None
    for shard in manifest["shards"]:
        finished = isinstance(shard, dict) and "sha256" in shard
        wrong = shape_error(shard, SHARD_SHAPE | ({"sha256": str} if finished else {}))
        if wrong:
            raise CmnError(f"dataset manifest {path} is damaged: a shard entry: {wrong}")
        inside(Path(folder), shard["file"], f"dataset manifest {path}")
    return manifest
