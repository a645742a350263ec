"""The CLI starts without the heavy libraries: a command that fails on its input, or that
only parses its options, never imports PyTorch, Taichi, Open3D or matplotlib (each loads only
where a command needs it), and a Task CG evaluation runs without PyTorch. Checked in a fresh
interpreter, by what it has imported."""

import json
import subprocess
import sys

HEAVY = ("torch", "taichi", "open3d", "matplotlib")

PROBE = f"""
import json, sys
from cmn_taichi.cli import main
status = main(sys.argv[1:])
print(json.dumps({{"status": status, "heavy": [m for m in {HEAVY!r} if m in sys.modules]}}))
"""


def _imports(*argv: str) -> dict:
    result = subprocess.run(
        [sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, check=True
    )
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_a_refused_input_loads_no_heavy_library(tmp_path):
    outcome = _imports("maps", str(tmp_path / "missing.npy"))
    assert outcome == {"status": 2, "heavy": []}


HELPS = f"""
import contextlib, io, json, sys
from cmn_taichi.cli import main
loaded = {{}}
for command in sys.argv[1:]:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
        main([command, "--help"])
    loaded[command] = [m for m in {HEAVY!r} if m in sys.modules]
print(json.dumps(loaded))
"""


def test_every_command_s_help_loads_no_heavy_library():
    """Each command's help in turn, in one interpreter: after each, none is loaded."""
    commands = ("navigate", "evaluate", "train", "predict", "dataset", "houses", "render")
    result = subprocess.run(
        [sys.executable, "-c", HELPS, *commands], capture_output=True, text=True, check=True
    )
    loaded = json.loads(result.stdout.strip().splitlines()[-1])
    assert loaded == {command: [] for command in commands}


def test_a_task_cg_evaluation_loads_no_torch(tmp_path):
    """Task CG observes the map, so it runs, and digests its inputs, without PyTorch (2 s of
    every such run's start, and of each of its worker processes')."""
    out = tmp_path / "cg"
    outcome = _imports("evaluate", "test_00", "--mpp", "0.5", "--episodes", "1", "--out", str(out))
    assert outcome["status"] == 0 and "torch" not in outcome["heavy"], outcome
    assert (out / "episodes.jsonl").is_file()
