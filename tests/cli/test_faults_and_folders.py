"""Faults, folders and hostile files (issue 24): what a run does with a folder someone else
damaged, planted or is writing into, and with counts too large to hold.

Each case states what must hold afterwards, checked on the files themselves: a victim file
outside the folder keeps its bytes, a resumed run's records equal an undisturbed run's, a second
run into a held folder is refused while the first holds it.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cmn_taichi.cli import main
from cmn_taichi.errors import CmnError
from cmn_taichi.folders import LOCK, hold

HOUSE = str(Path(__file__).resolve().parents[2] / "meshes" / "test_01.glb")
CG = ["evaluate", "--task", "CG", HOUSE, "--mpp", "0.5", "--episodes", "2"]


def _one_error_line(capsys, *words: str) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def _records(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / "episodes.jsonl").read_text().splitlines()]


# --- 1. nothing is written outside --out


def test_a_planted_manifest_cannot_delete_a_file_outside_the_dataset(tmp_path, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    out = tmp_path / "data"
    out.mkdir()
    planted = {
        "split": "val",
        "mpp": 0.3,
        "samples": 1,
        "seed": 9,
        "shards": [{"file": "../victim.txt", "house": "val_00", "count": 1, "sha256": "0"}],
    }
    (out / "manifest.json").write_text(json.dumps(planted))
    args = ["dataset", "--split", "val", "--mpp", "0.5", "--samples", "2", "--out", str(out)]
    assert main([*args, "--force"]) == 2
    _one_error_line(capsys, "victim.txt", "damaged")
    assert victim.read_text() == "keep me"


@pytest.mark.parametrize("name", ["/etc/passwd", "sub/shard.npz", "..", ".hidden.npz", 7])
def test_a_record_naming_a_file_elsewhere_is_refused(tmp_path, name):
    from cmn_taichi.folders import inside

    with pytest.raises(CmnError, match="not a file of"):
        inside(tmp_path, name, "manifest")
    assert inside(tmp_path, "shard_00000.npz", "manifest") == tmp_path / "shard_00000.npz"


def test_records_are_never_written_through_a_symbolic_link(tmp_path, capsys, taichi_cpu):
    out = tmp_path / "run"
    assert main([*CG, "--method", "rnd", "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    victim = tmp_path / "victim.jsonl"
    victim.write_text("someone's file\n")
    (out / "episodes.jsonl").unlink()
    (out / "episodes.jsonl").symlink_to(victim)
    for extra in ([], ["--force"]):  # joining the run, or replacing it
        assert main([*CG, "--method", "rnd,cmn", "--out", str(out), *extra]) == 2
        _one_error_line(capsys, "symbolic link")
    assert victim.read_text() == "someone's file\n"


def test_an_append_refuses_a_link_and_an_atomic_write_replaces_it(tmp_path):
    from cmn_taichi.files import write_atomically
    from cmn_taichi.folders import append_text

    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    link = tmp_path / "records.jsonl"
    link.symlink_to(victim)
    with pytest.raises(CmnError, match="symbolic link"):
        append_text(link, "{}\n")
    write_atomically(link, "new\n")
    assert victim.read_text() == "keep"
    assert not link.is_symlink() and link.read_text() == "new\n"


# --- 2. every run resumes


def test_every_method_resumes_and_a_rerun_changes_nothing(tmp_path, capsys, taichi_cpu):
    """MCSE's parameters are tuples in the code and lists in run.json: the rerun compares them
    in one form. A job lost to an interruption (its records cut off) is run again to the same
    records, byte for byte."""
    out = tmp_path / "run"
    methods = ["--method", "cmn,rmn,mcse,rnd"]
    assert main([*CG, *methods, "--out", str(out), "--json"]) == 0
    first = (out / "episodes.jsonl").read_bytes()
    results = json.loads((out / "results.json").read_text())["results"]
    assert main([*CG, *methods, "--out", str(out), "--json"]) == 0  # nothing to run
    assert (out / "episodes.jsonl").read_bytes() == first
    lines = first.decode().splitlines(keepends=True)
    cut = next(i for i, line in enumerate(lines) if '"mcse"' in line)
    (out / "episodes.jsonl").write_text("".join(lines[:cut]) + lines[cut][:40])  # killed there
    capsys.readouterr()
    assert main([*CG, *methods, "--out", str(out), "--json"]) == 0
    assert (out / "episodes.jsonl").read_bytes() == first
    assert json.loads(capsys.readouterr().out)["results"] == results


RESULT_OPTIONS = [
    (["--tree-depth", "3"], "tree_depth"),
    (["--likelihood", "exact"], "likelihood"),
    (["--transition-p", "step"], "transition_p"),
    (["--no-sliding"], "sliding"),
    (["--spl-reference", "geodesic"], "spl_reference"),
    (["--lagged-update"], "lagged_update"),
    (["--path-connectivity", "4"], "path_connectivity"),
    (["--crop-at", "nearest-free"], "crop_at"),
    (["--cell-offset", "authors"], "cell_offset"),
    (["--actuation-noise", "locobot"], "actuation_noise"),
    (["--heading", "unknown"], "heading"),
    (["--max-steps", "400"], "max_steps"),
    (["--max-steps", "scaled"], "horizon_scale"),
    (["--geodesic-range", "1,20"], "geodesic_range"),
    (["--seed", "1"], "seed"),
    (["--coarse-method", "area"], "coarse_map_config"),
]


@pytest.mark.parametrize(("option", "setting"), RESULT_OPTIONS, ids=[s for _, s in RESULT_OPTIONS])
def test_a_rerun_with_an_option_that_changes_results_is_refused(
    tmp_path, capsys, taichi_cpu, option, setting
):
    """Every option that changes what a run's episodes give, changed between a run and its
    rerun into the same folder: refused, naming the setting, rather than one folder mixing two
    kinds of records (a changed tree depth would have mixed two depths)."""
    out = tmp_path / "run"
    argv = [*CG[:-1], "1", "--method", "cmn", "--out", str(out)]
    assert main(argv) == 0
    records = (out / "episodes.jsonl").read_bytes()
    capsys.readouterr()
    assert main([*argv, *option]) == 2
    err = capsys.readouterr().err
    assert "holds a run with other settings" in err and f"{setting}:" in err, err
    assert (out / "episodes.jsonl").read_bytes() == records


# --- 3. one run per folder


def test_a_held_folder_is_refused_to_a_second_run_with_its_holder_named(tmp_path, capsys):
    out = tmp_path / "run"
    with hold(out):
        assert main([*CG, "--method", "rnd", "--out", str(out)]) == 2
        _one_error_line(capsys, "in use by process", str(os.getpid()))
        with pytest.raises(CmnError, match="in use"):
            with hold(out):
                pass
    assert not out.exists()  # made for the hold, left empty: removed
    with hold(out):  # free again
        (out / "kept.txt").write_text("x")
    assert sorted(p.name for p in out.iterdir()) == ["kept.txt"]


def test_a_checkpoint_being_trained_is_held_by_name(tmp_path, capsys):
    """Two trainings into one checkpoint would share its resume file: the second is refused
    before any work; one into another file of the same folder is not."""
    from cmn_taichi.folders import checkpoint_lock

    out = tmp_path / "m.pt"
    with hold(tmp_path, name=checkpoint_lock(out)):
        assert main(["train", "--data", str(tmp_path / "none"), "--out", str(out)]) == 2
        _one_error_line(capsys, f"--out {out} is in use by process {os.getpid()}")
        with hold(tmp_path, name=checkpoint_lock(tmp_path / "other.pt")):
            pass
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_reproduction_whose_table_folder_is_a_link_is_refused(tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "paper"
    out.mkdir()
    (out / "table_III").symlink_to(elsewhere)
    assert main(["reproduce", "--quick", "--tables", "III", "--out", str(out)]) == 2
    _one_error_line(capsys, "symbolic link")
    assert list(elsewhere.iterdir()) == []


def test_a_killed_holder_leaves_the_folder_free(tmp_path):
    out = tmp_path / "run"
    script = textwrap.dedent(
        f"""
        import sys, time
        from cmn_taichi.folders import hold
        with hold({str(out)!r}):
            print("held", flush=True)
            time.sleep(60)
        """
    )
    holder = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        with pytest.raises(CmnError, match=f"process {holder.pid}"):
            with hold(out):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert (out / LOCK).exists()  # a crash leaves the file, but not the lock
    with hold(out):
        pass


def test_two_evaluations_into_one_folder_do_not_mix_their_records(tmp_path):
    """Two processes started together: one runs, the other is refused; the folder holds one
    run's records, each episode once."""
    out = tmp_path / "run"
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    runs = [
        subprocess.Popen(
            [sys.executable, "-m", "cmn_taichi", *CG, "--method", "rnd", "--seed", str(seed)]
            + ["--out", str(out)],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for seed in (1, 2)
    ]
    outcomes = [(run.wait(timeout=300), run.stderr.read()) for run in runs if run.stderr]
    codes = sorted(code for code, _ in outcomes)
    if codes == [0, 0]:  # the first ended before the second began: it then met other settings
        pytest.fail("both runs wrote into one folder")
    assert codes == [0, 2]
    refused = next(err for code, err in outcomes if code == 2)
    assert "in use by process" in refused or "other settings" in refused
    records = _records(out)
    assert len(records) == 2 and len({r["episode"] for r in records}) == 2


# --- 4. damaged records and caches


@pytest.mark.parametrize("garbage", [b"42\n", b"{}\n", b"null\n", b"\xff\xfe\x00garbage\n"])
def test_damaged_record_lines_are_run_again(tmp_path, capsys, taichi_cpu, garbage):
    out = tmp_path / "run"
    assert main([*CG, "--method", "rnd,cmn", "--out", str(out), "--json"]) == 0
    clean = (out / "episodes.jsonl").read_bytes()
    lines = clean.splitlines(keepends=True)
    (out / "episodes.jsonl").write_bytes(b"".join([lines[0], garbage, *lines[2:]]))
    capsys.readouterr()
    assert main([*CG, "--method", "rnd,cmn", "--out", str(out), "--json"]) == 0
    assert "1 damaged lines" in capsys.readouterr().err
    assert (out / "episodes.jsonl").read_bytes() == clean


def test_a_damaged_run_file_is_refused_in_one_line(tmp_path, capsys, taichi_cpu):
    out = tmp_path / "run"
    assert main([*CG, "--method", "rnd", "--out", str(out)]) == 0
    for garbage in (os.urandom(64), b"[1, 2]", b'{"methods": 5}'):
        (out / "run.json").write_bytes(garbage)
        capsys.readouterr()
        assert main([*CG, "--method", "rnd", "--out", str(out)]) == 2
        _one_error_line(capsys, "other settings", "--force")


@pytest.mark.parametrize(
    "manifest",
    [b"\x00\xff", b"[]", b'{"split": "val"}', b'{"split": "val", "mpp": 0.5, "samples": 2, '
     b'"seed": 1, "shards": [5]}'],
)  # fmt: skip
def test_a_damaged_manifest_is_refused_in_one_line(tmp_path, capsys, manifest):
    out = tmp_path / "data"
    out.mkdir()
    (out / "manifest.json").write_bytes(manifest)
    assert main(["dataset", "--split", "val", "--samples", "2", "--out", str(out)]) == 2
    _one_error_line(capsys, "manifest")


def test_a_damaged_shard_is_rendered_again(tmp_path, capsys, taichi_cpu):
    out = tmp_path / "data"
    args = ["dataset", "--split", "val", "--mpp", "0.5", "--samples", "2", "--shard-size", "1"]
    args += ["--out", str(out), "--json"]
    assert main(args) == 0
    shard = out / "shard_00001.npz"
    whole = shard.read_bytes()
    with np.load(shard) as data:
        arrays = {name: data[name] for name in data.files}
    flipped = bytearray(whole)
    flipped[len(whole) // 2] ^= 0xFF  # one byte inside the compressed panoramas
    for damage in (whole[: len(whole) // 2], b"", bytes(flipped)):
        shard.write_bytes(damage)
        assert main(args) == 0
        with np.load(shard) as data:
            assert data.files == list(arrays)
            assert all(np.array_equal(data[name], arrays[name]) for name in arrays)


def test_a_damaged_house_is_generated_again_and_a_damaged_sidecar_is_not_ours(tmp_path):
    from cmn_taichi.scene.houses import generate_house, house_seed, write_house
    from cmn_taichi.scene.houses import written_state as _written_state

    seed = house_seed("val_00")
    glb, sidecar = write_house(generate_house(seed, "val_00"), tmp_path)
    assert _written_state(tmp_path, "val_00", seed) == "done"
    whole = glb.read_bytes()
    glb.write_bytes(whole[:1000])  # cut short
    assert _written_state(tmp_path, "val_00", seed) == "partial"
    glb.write_bytes(whole)
    for garbage in (os.urandom(50), b"[]", b"null"):
        sidecar.write_bytes(garbage)
        assert _written_state(tmp_path, "val_00", seed) == "foreign"


# --- 5. sizes bounded where they are parsed


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["train", "--samples", "999999999999", "--out", "m.pt"], "at most 1000000"),
        (["train", "--threads", "99999999999", "--out", "m.pt"], "at most 1024"),
        (["train", "--seed", str(2**64), "--out", "m.pt"], "at most 4294967295"),
        (["dataset", "--samples", "999999999999", "--out", "d"], "at most 1000000"),
        (["evaluate", "--seed", str(2**64), "--out", "e"], "at most 4294967295"),
        (["evaluate", "--episodes", "10000000", "--out", "e"], "at most 100000"),
        (["evaluate", "--workers", "99999999", "--out", "e"], "at most 256"),
        (["render", HOUSE, "--threads", "99999999999", "--out", "p.png"], "at most 1024"),
    ],
)
def test_counts_are_bounded_at_parse_time(tmp_path, monkeypatch, capsys, args, words):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    _one_error_line(capsys, words)
    assert list(tmp_path.iterdir()) == []


# --- 7. partial outputs and paths


def test_outputs_into_new_folders_with_upper_case_suffixes_and_long_names(tmp_path):
    from cmn_taichi.files import atomic_path, write_atomically

    with atomic_path(tmp_path / "new" / "deeper" / "G.NPY") as partial:
        np.save(partial, np.eye(2))  # NumPy adds .npy to a name not ending in it
    assert np.array_equal(np.load(tmp_path / "new" / "deeper" / "G.NPY"), np.eye(2))
    long = tmp_path / ("x" * 246 + ".json")  # 251 bytes: the temporary name would be 260
    write_atomically(long, "{}")
    assert long.read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([long.name, "new"])


def test_maps_import_writes_into_a_new_folder_and_an_upper_case_suffix(tmp_path, capsys):
    sketch = ["houses", "sketch", "test_01", "--out", str(tmp_path / "sketch"), "--json"]
    assert main(sketch) == 0
    photo = tmp_path / "sketch" / "test_01_photo.jpg"
    out = tmp_path / "new" / "G.NPY"
    assert main(["maps", "import", str(photo), "--out", str(out), "--json"]) == 0
    expected = np.load(tmp_path / "sketch" / "test_01_drawn.npy")
    assert (np.load(out) == expected).mean() >= 0.97
    assert [p.name for p in out.parent.iterdir()] == ["G.NPY"]


def test_an_mp4_the_encoder_cut_short_is_not_left_under_its_name(tmp_path, monkeypatch):
    """OpenCV's writer drops frames silently on a full disk; the MP4 is read back first."""
    import cv2

    from cmn_taichi.evaluation import animation

    real = cv2.VideoWriter

    class FullDisk:  # writes its first 3 frames, then the disk is full
        fourcc = staticmethod(real.fourcc)

        def __init__(self, *args):
            self.writer, self.frames = real(*args), 0

        def isOpened(self):  # noqa: N802 (OpenCV's name)
            return self.writer.isOpened()

        def write(self, frame):
            self.frames += 1
            if self.frames <= 3:
                self.writer.write(frame)

        def release(self):
            self.writer.release()

    frames = [np.full((64, 64, 3), 20 * k, np.uint8) for k in range(8)]
    written = animation.write_animation(iter(frames), tmp_path / "a.gif", tmp_path / "a.mp4")
    if tmp_path / "a.mp4" not in written:
        pytest.skip("no MP4 encoder here")
    assert animation._frame_count(tmp_path / "a.mp4") == 8
    monkeypatch.setattr(cv2, "VideoWriter", FullDisk)
    (tmp_path / "a.mp4").unlink()
    with pytest.raises(OSError, match="came out short"):
        animation.write_animation(iter(frames), tmp_path / "b.gif", tmp_path / "b.mp4")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def test_the_progress_bar_moves_as_episodes_are_drawn_and_end(tmp_path, taichi_cpu):
    """A job run in this process reports each episode drawn (in the bar's text) and each
    episode's end (on the bar), not only the whole job's end; the bar still adds up."""
    from cmn_taichi.evaluation import experiment
    from cmn_taichi.evaluation.executors import Executor
    from cmn_taichi.evaluation.spec import EvaluationSpec

    class Bar:
        def __init__(self):
            self.updates, self.texts = [], []

        def update(self, count):
            self.updates.append(count)

        def set_postfix_str(self, text):
            self.texts.append(text)

        def close(self):
            pass

    spec = EvaluationSpec(methods=("cmn",), mpps=(0.5,), houses=1, episodes=4)
    run = experiment.Experiment(spec, tmp_path)
    run.prepare()
    progress = experiment.Progress(run.total, run.done, "evaluate", shown=False)
    progress.bar = bar = Bar()
    experiment._execute([run], progress, Executor(), "cpu")
    assert sum(bar.updates) == 4 and len([u for u in bar.updates if u]) >= 2
    assert any("drawing episodes" in t or "episodes drawn" in t for t in bar.texts)


@pytest.mark.parametrize("size", [(9000, 8000), (20000, 12000)])  # Pillow: a warning; an error
def test_an_image_too_large_is_refused_from_its_header(tmp_path, size):
    """A PNG of a single colour compresses to a few kB whatever its size: the bound must come
    from the header, before the pixels are decoded."""
    from PIL import Image

    from cmn_taichi.files import read_rgb

    path = tmp_path / "huge.png"
    Image.new("L", size).save(path, optimize=True)
    assert path.stat().st_size < 1_000_000
    with pytest.raises(CmnError, match="64,000,000"):
        read_rgb(path)


def test_a_run_without_home_runs_and_leaves_no_lock(tmp_path):
    """With HOME unset (a service, a bare container), Taichi's C++ side aborted the process
    (exit 134) and left the folder locked: now the run finishes and the folder holds no lock."""
    env = {k: v for k, v in os.environ.items() if k != "HOME"}
    env["TI_SKIP_VERSION_CHECK"] = "ON"
    out = tmp_path / "run"
    run = subprocess.run(
        [sys.executable, "-m", "cmn_taichi", *CG, "--method", "rnd", "--out", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert len(_records(out)) == 2
    assert not list(out.glob("*.lock"))


def _children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow  # 10-20 s: two worker processes started, then their run killed
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
@pytest.mark.parametrize("signal_name", ["SIGKILL", "SIGTERM"])
def test_the_workers_of_a_killed_run_end_with_it(tmp_path, signal_name):
    """evaluate --workers 2, killed once its workers run: within 15 s no process it started
    is left (they lived on under PID 1 before, about 400 MB each, with the resource tracker)."""
    import signal
    import time

    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    argv = ["evaluate", "--task", "CG", "--split", "test", "--episodes", "50", "--workers", "2"]
    run = subprocess.Popen(
        [sys.executable, "-m", "cmn_taichi", *argv, "--out", str(tmp_path / "run")],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    started: set[int] = set()
    deadline = time.monotonic() + 120
    while len(started) < 3 and time.monotonic() < deadline:  # 2 workers and the tracker
        started |= _children(run.pid)
        time.sleep(0.2)
    assert len(started) >= 3, started
    time.sleep(2.0)  # the workers past their start-up, into their jobs
    run.send_signal(getattr(signal, signal_name))
    run.wait(timeout=30)
    deadline = time.monotonic() + 15
    while any(_alive(p) for p in started) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = [p for p in started if _alive(p)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"left alive: {left}"


def _descendants(pid: int) -> set[int]:
    found, todo = set(), [pid]
    while todo:
        children = _children(todo.pop()) - found
        found |= children
        todo += children
    return found


@pytest.mark.slow  # 15-25 s: a Ray started, its run killed
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
def test_the_ray_of_a_killed_run_ends_with_it(tmp_path):
    """evaluate --ray (a Ray started for the run), SIGKILLed once its Ray tasks run: within
    15 s no process of that Ray is left (its dashboard and runtime-env agents lived on for about
    two minutes before, one spinning a core, waiting for the GCS that died with the run)."""
    pytest.importorskip("ray")
    import signal
    import time

    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    argv = ["evaluate", "--task", "CG", "--split", "test", "--episodes", "50", "--ray"]
    run = subprocess.Popen(
        [sys.executable, "-m", "cmn_taichi", *argv, "--out", str(tmp_path / "run")],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def tasks_run(pids: set[int]) -> bool:
        names = []
        for pid in pids:
            with contextlib.suppress(OSError):
                names.append(Path(f"/proc/{pid}/cmdline").read_bytes())
        return any(name.startswith(b"ray::evaluation_job") for name in names)

    started: set[int] = set()
    deadline = time.monotonic() + 120
    while not tasks_run(started) and time.monotonic() < deadline:
        started |= _descendants(run.pid)
        time.sleep(0.2)
    assert tasks_run(started), "Ray's tasks did not start"
    started |= _descendants(run.pid)
    assert len(started) >= 6, started  # the GCS, the raylet, the agents, the tasks, ...
    run.kill()
    run.wait(timeout=30)
    deadline = time.monotonic() + 15
    while any(_alive(p) for p in started) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = [p for p in started if _alive(p)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"left alive: {left}"
