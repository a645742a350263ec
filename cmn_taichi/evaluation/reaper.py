"""The processes of a Ray started here for one run, ended with the run however it ends.

``ray.shutdown()`` ends them when the run ends by itself or by Ctrl-C. A run killed by SIGTERM
or SIGKILL runs no clean-up: the GCS server and the raylet go with it, but Ray's dashboard and
runtime-env agents wait for a GCS that is gone, one of them spinning a core, for about two
minutes (Ray 2.61 on Linux, measured). So a run that starts a Ray of its own starts this reaper
beside it, ``python -m cmn_taichi.evaluation.reaper``: it notes the run's descendant Ray
processes every half second, and when its pipe from the run closes (the run ended its Ray, or
died) it kills those still there, each checked by its start time, so that a process id used
again by another process is left alone. It needs Linux's ``/proc``; elsewhere there is none.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
from pathlib import Path

PROC = Path("/proc")
POLL = 0.5  # [s] between looks at the run


def start_reaper() -> subprocess.Popen | None:
    """Start the reaper of this process's descendant Ray processes (None where there is no
    ``/proc``); :func:`stop_reaper` ends it."""
    if not (PROC / str(os.getpid())).is_dir():
        return None
    return subprocess.Popen(
        [sys.executable, "-m", "cmn_taichi.evaluation.reaper", str(os.getpid())],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def stop_reaper(reaper: subprocess.Popen | None) -> None:
    """After ``ray.shutdown()``: the reaper kills what is left of the Ray, and ends."""
    if reaper is None:
        return
    assert reaper.stdin is not None
    reaper.stdin.close()
    try:
        reaper.wait(timeout=10)
    except subprocess.TimeoutExpired:
        reaper.kill()


def _started(pid: int) -> int | None:
    """The start time of process ``pid`` (clock ticks since boot), or None if it is gone."""
    try:
        stat = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    return int(stat.rsplit(")", 1)[1].split()[19])  # field 22, after the command's name


def _is_ray(pid: int) -> bool:
    """A process of Ray's: its programs (gcs_server, raylet, the dashboard's) live in the ray
    package, and its workers and agents are named ``ray::...``."""
    try:
        command = (PROC / str(pid) / "cmdline").read_bytes()
    except OSError:
        return False
    return command.startswith(b"ray::") or b"/ray/" in command


def descendants(root: int) -> dict[int, int]:
    """Every living descendant of process ``root``, with its start time."""
    children: dict[int, list[int]] = {}
    for entry in PROC.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        parent = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(parent, []).append(int(entry.name))
    found: dict[int, int] = {}
    todo = list(children.get(root, []))
    while todo:
        pid = todo.pop()
        started = _started(pid)
        if started is not None and pid not in found:
            found[pid] = started
            todo += children.get(pid, [])
    return found


def reap(run: int) -> None:
    """Note the Ray processes of ``run`` until its pipe to this process closes, then kill
    those still there."""
    seen: dict[int, int] = {}
    while True:
        seen.update({p: s for p, s in descendants(run).items() if _is_ray(p)})
        ready, _, _ = select.select([sys.stdin], [], [], POLL)
        if ready and not os.read(sys.stdin.fileno(), 4096):
            break
    for pid, started in seen.items():
        if _started(pid) == started:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


if __name__ == "__main__":
    # Ctrl-C and a SIGTERM to the run's process group reach the reaper too: it outlives the run
    # by a moment, to end what the run started.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    reap(int(sys.argv[1]))
