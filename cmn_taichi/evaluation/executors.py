"""Where an evaluation's jobs run: one after another in this process, in worker processes on
this machine, or as Ray tasks on a cluster (``pip install '.[ray]'``).

A job is a call ``function(*arguments)`` that returns its result and depends on nothing but its
arguments: each episode draws from its own seeded stream, so a job gives the same result in
any process, on any machine, in any order. Every executor yields ``(index, result)`` as jobs
finish (in any order); the caller stores each result as it comes, so that an interrupted run
keeps what finished. A job whose worker dies runs again, up to :data:`RETRIES` times: on Ray only
that job; in processes here, every job its pool had not finished.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from cmn_taichi.errors import CmnError

RETRIES = 2  # reruns of a job whose worker died, before the run gives up
RAY_INSTALL = "pip install 'cmn_taichi[ray]'"
LOCAL_RAY = "local"  # --ray without an address: a Ray started on this machine for the run

Job = tuple[Any, ...]  # the arguments of one call


@dataclass(frozen=True)
class Executor:
    """Where jobs run: here (the default), in ``workers`` processes on this machine, or as Ray
    tasks (``ray``: a cluster's address, or :data:`LOCAL_RAY` for a Ray started here).

    Raises:
        CmnError: both workers and Ray, or Ray asked for and not installed.
    """

    workers: int = 1
    ray: str | None = None

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise CmnError(f"workers must be at least 1, got {self.workers}")
        if self.ray is not None and self.workers > 1:
            raise CmnError("--ray runs the jobs on Ray's workers; drop --workers")
        if self.ray is not None:
            require_ray()

    def map(self, function: Callable, jobs: Sequence[Job]) -> Iterator[tuple[int, Any]]:
        """``(index, function(*job, threads))`` for every job, as they finish."""
        return run_jobs(function, jobs, self.workers, self.ray)


def run_jobs(
    function: Callable, jobs: Sequence[Job], workers: int = 1, ray: str | None = None
) -> Iterator[tuple[int, Any]]:
    """``(index, function(*job, threads))`` for every job, as they finish: on Ray (``ray``: an
    address, or :data:`LOCAL_RAY` for a Ray started here), in ``workers`` processes of this
    machine, or here; ``threads`` is what each may use (None: all)."""
    if ray is not None:
        address = None if ray == LOCAL_RAY else ray
        return run_on_ray(function, [(*job, 1) for job in jobs], address)
    if workers > 1 and len(jobs) > 1:
        threads = worker_threads(workers)
        calls = [(*job, threads) for job in jobs]
        return run_in_processes(function, calls, min(workers, len(jobs)))
    return run_here(function, [(*job, None) for job in jobs])


def worker_threads(workers: int) -> int:
    """CPU threads each of ``workers`` processes on this machine gets: the cores shared out."""
    return max(1, (os.cpu_count() or 1) // workers)


def run_here(function: Callable, jobs: Sequence[Job]) -> Iterator[tuple[int, Any]]:
    """The jobs one after another in this process."""
    for index, arguments in enumerate(jobs):
        yield index, function(*arguments)


def die_with_parent(parent: int) -> None:
    """In a worker process: end when ``parent`` (the run) ends, however it ends. A run killed
    by SIGTERM or SIGKILL runs no clean-up, and its workers (and the resource tracker, which
    waits for them) would live on under PID 1, each with its house and model in memory. On
    Linux the kernel sends SIGTERM at the parent's death (``PR_SET_PDEATHSIG``); elsewhere a
    thread watches for the parent to go."""
    import signal
    import sys
    import threading
    import time

    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(1, signal.SIGTERM, 0, 0, 0) == 0:  # PR_SET_PDEATHSIG
            if os.getppid() != parent:  # it died before the call: end now
                os._exit(1)
            return

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="die_with_parent").start()


def run_in_processes(
    function: Callable, jobs: Sequence[Job], workers: int
) -> Iterator[tuple[int, Any]]:
    """The jobs in ``workers`` fresh processes on this machine (spawned, so that none inherits
    this one's Taichi or torch state). A job whose process dies runs again in a new pool."""
    import concurrent.futures as futures
    import multiprocessing
    from concurrent.futures.process import BrokenProcessPool

    waiting = dict(enumerate(jobs))
    tries = 0
    context = multiprocessing.get_context("spawn")
    while waiting:
        with futures.ProcessPoolExecutor(
            workers, mp_context=context, initializer=die_with_parent, initargs=(os.getpid(),)
        ) as pool:
            running = {pool.submit(function, *waiting[i]): i for i in sorted(waiting)}
            try:
                for future in futures.as_completed(running):
                    index = running[future]
                    result = future.result()
                    del waiting[index]
                    yield index, result
            except BrokenProcessPool:  # a worker died, and the jobs of the pool not yet
                tries += 1  # finished with it: they run again in a new pool
                if tries > RETRIES:
                    raise CmnError(
                        f"worker processes died {tries} times with {len(waiting)} jobs left; "
                        "is the machine out of memory?"
                    ) from None


def require_ray():
    """The ray module, or a one-line error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise CmnError(f"--ray needs Ray: {RAY_INSTALL}") from None
    return ray


RAY_CONNECT_TIMEOUT = 5.0  # [s]: a head that does not answer in this time is not there


def check_reachable(address: str) -> None:
    """Refuse a Ray ``address`` that is no HOST:PORT, or whose host does not answer on its port
    within :data:`RAY_CONNECT_TIMEOUT` (Ray itself would wait minutes without a word).

    Raises:
        CmnError: the address is malformed, its host unknown, or nothing listens there.
    """
    import socket

    host, _, port = address.rpartition(":")
    if address.startswith("ray://"):
        host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise CmnError(f"--ray {address}: give the head's HOST:PORT, e.g. 10.0.0.1:6379")
    try:
        socket.create_connection((host, int(port)), timeout=RAY_CONNECT_TIMEOUT).close()
    except OSError as exc:  # refused, timed out, unknown host
        why = "no answer" if isinstance(exc, TimeoutError) else exc.strerror or str(exc)
        raise CmnError(
            f"no Ray cluster at {address}: {why} (is `ray start --head` running there?)"
        ) from None


def run_on_ray(
    function: Callable, jobs: Sequence[Job], address: str | None
) -> Iterator[tuple[int, Any]]:
    """The jobs as Ray tasks: on the cluster at ``address`` (``ray start --head`` there, then
    workers joined to it), or with ``None`` on a Ray started here for this run. Each task asks
    for one CPU; Ray reruns a task whose worker died."""
    from cmn_taichi.evaluation.reaper import start_reaper, stop_reaper

    ray = require_ray()
    started = not ray.is_initialized()
    if started and address is not None:
        check_reachable(address)
    # the processes of a Ray started here end with the run, however it ends
    reaper = start_reaper() if started and address is None else None
    try:
        if started:
            try:
                if address is None:
                    ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False)
                else:
                    ray.init(address=address, log_to_driver=False, configure_logging=False)
            except ConnectionError as exc:
                raise CmnError(f"no Ray cluster at {address}: {exc}") from None
        task = ray.remote(num_cpus=1, max_retries=RETRIES)(function)
        pending = {task.remote(*arguments): i for i, arguments in enumerate(jobs)}
        while pending:
            finished, _ = ray.wait(list(pending), num_returns=1)
            for reference in finished:
                index = pending.pop(reference)
                try:
                    result = ray.get(reference)
                except ray.exceptions.RayTaskError as exc:
                    if isinstance(exc.cause, CmnError):  # the job's own one-line error
                        raise exc.cause from None
                    raise
                except ray.exceptions.WorkerCrashedError:
                    raise CmnError(
                        f"a Ray worker died {RETRIES + 1} times running job {index}"
                    ) from None
                except ray.exceptions.RayError as exc:  # a node or the cluster itself lost
                    first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
                    raise CmnError(f"Ray lost job {index}: {first}") from None
                yield index, result
    finally:
        if started:
            ray.shutdown()
        stop_reaper(reaper)
