"""How fast the CLI answers: a refused input (``maps missing.npy``) and a command's ``--help``,
beside what the heavy libraries alone cost to import, each in a fresh interpreter.

    python scripts/bench_startup.py [--repeats 5] [--json]

The CLI imports PyTorch, Taichi, Open3D and matplotlib only where a command needs them, so a
refusal should cost about what Python, NumPy and Gymnasium cost, and a fraction of torch alone.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {  # each case's argv and the exit status it must give (the refusal's is 2)
    "python -m cmn_taichi maps missing.npy": (["-m", "cmn_taichi", "maps", "missing.npy"], 2),
    "python -m cmn_taichi evaluate --help": (["-m", "cmn_taichi", "evaluate", "--help"], 0),
    "python -c 'import numpy'": (["-c", "import numpy"], 0),
    "python -c 'import torch'": (["-c", "import torch"], 0),
    "python -c 'import taichi'": (["-c", "import taichi"], 0),
}


def wall_time(argv: list[str], expected: int, repeats: int, folder: Path) -> float:
    """The median wall time of ``python ARGV`` over ``repeats`` runs [s]; a run that exits
    with another status than ``expected`` ends the benchmark, as its time would mean nothing."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        done = subprocess.run([sys.executable, *argv], cwd=folder, capture_output=True, text=True)
        times.append(time.perf_counter() - start)
        if done.returncode != expected:
            raise SystemExit(
                f"python {' '.join(argv)} exited {done.returncode}, not {expected}: "
                f"{done.stderr.strip()[-500:]}"
            )
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        seconds = {
            name: wall_time(argv, expected, args.repeats, Path(folder))
            for name, (argv, expected) in CASES.items()
        }
    if args.json:
        print(json.dumps(seconds))
        return
    torch = seconds["python -c 'import torch'"]
    print(f"median of {args.repeats} runs, fresh interpreter each")
    for name, value in seconds.items():
        print(f"{name:<42} {value:6.2f} s   {value / torch:5.2f} x import torch")


if __name__ == "__main__":
    main()
