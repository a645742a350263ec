"""Where jobs run: here, in worker processes, on Ray; every result comes back once, and a job
whose worker dies runs again."""

import os
from pathlib import Path

import pytest

from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation import executors


def square_dying_once(marker: str, value: int) -> int:
    """value squared; the first call for 3 kills its own process instead (a worker that dies,
    as one killed for memory does)."""
    if value == 3 and not Path(marker).exists():
        Path(marker).write_text("died once")
        os._exit(1)
    return value * value


def square_or_refuse(value: int) -> int:
    if value == 2:
        raise CmnError("job 2 is refused")
    return value * value


def test_jobs_here_come_back_in_order():
    assert list(executors.run_here(pow, [(2, 3), (3, 2)])) == [(0, 8), (1, 9)]


@pytest.mark.slow  # 5-10 s: two pools of spawned processes
def test_a_dead_worker_process_costs_its_pool_a_rerun_and_loses_nothing(tmp_path):
    jobs = [(str(tmp_path / "marker"), v) for v in range(6)]
    results = dict(executors.run_in_processes(square_dying_once, jobs, 2))
    assert (tmp_path / "marker").exists()  # the job's worker did die
    assert results == {v: v * v for v in range(6)}


def test_a_jobs_error_reaches_the_caller_from_a_worker_process():
    with pytest.raises(CmnError, match="job 2 is refused"):
        list(executors.run_in_processes(square_or_refuse, [(v,) for v in range(4)], 2))


@pytest.mark.slow  # 5-10 s on the tests' Ray
@pytest.mark.xdist_group("ray")
def test_on_ray_a_dead_worker_loses_only_its_job_which_runs_again(tmp_path, ray_here):
    """On a Ray already started (run_on_ray's own start is the Ray of a killed run's test,
    tests/cli/test_faults_and_folders.py)."""
    ray = ray_here
    import sys

    # Ray's workers cannot import this test module: send its functions by value.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    jobs = [(str(tmp_path / "marker"), v) for v in range(6)]
    results = dict(executors.run_on_ray(square_dying_once, jobs, None))
    assert (tmp_path / "marker").exists()
    assert results == {v: v * v for v in range(6)}
    with pytest.raises(CmnError, match="job 2 is refused"):
        list(executors.run_on_ray(square_or_refuse, [(v,) for v in range(4)], None))


def test_without_ray_the_error_says_how_to_install_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    with pytest.raises(CmnError, match=r"pip install 'cmn_taichi\[ray\]'"):
        executors.require_ray()


def test_a_ray_address_that_nothing_answers_is_refused_at_once():
    """A malformed address, and a port nothing listens on (one just freed here), each give one
    error line within seconds, where Ray itself waits minutes."""
    import socket
    import time

    from cmn_taichi.errors import CmnError
    from cmn_taichi.evaluation.executors import check_reachable

    for address in ("banana", "host:port", "10.0.0.1:0", "10.0.0.1:70000"):
        with pytest.raises(CmnError, match="give the head's HOST:PORT"):
            check_reachable(address)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    began = time.monotonic()
    with pytest.raises(CmnError, match=f"no Ray cluster at 127.0.0.1:{port}: Connection refused"):
        check_reachable(f"127.0.0.1:{port}")
    assert time.monotonic() - began < 5
    with socket.socket() as listening:  # something that answers is taken as the head
        listening.bind(("127.0.0.1", 0))
        listening.listen()
        check_reachable(f"127.0.0.1:{listening.getsockname()[1]}")
