"""The CLI starts without the heavy libraries: a command that fails on its input, or that
only parses its options, never imports PyTorch, Taichi, Open3D or matplotlib (each loads only
where a command needs it). Checked in a fresh interpreter, by what it has imported."""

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


def test_every_command_s_help_loads_no_heavy_library():
    for command in ("navigate", "evaluate", "train", "predict", "dataset", "houses", "render"):
        outcome = _imports(command, "--help")
        assert outcome == {"status": 0, "heavy": []}, command
