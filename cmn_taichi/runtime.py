"""Taichi's runtime in this process: initialised once by the CLI or a test fixture (never at
import), replaced in a child forked from a process that ran Taichi, and the ndarrays made again
in each runtime (:class:`TaichiCopies`).

A forked child holds a copy of its parent's Taichi runtime but none of its worker threads (a fork
copies the forking thread alone), so the first parallel kernel it launches there waits for ever
for the threads of the CPU backend's pool, and tearing that runtime down waits for them too
(``taichi::ThreadPool``). This is how ``gym.make_vec(..., vectorization_mode="async")`` hung
after a panorama env had rendered in the parent. A fork handler, registered when this module is
imported, marks such an inherited runtime, and keeps it alive to the end of the process;
:func:`ensure_taichi` then initialises a new one in the child, as in a fresh process.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np

ARCHS = ("cpu", "cuda", "vulkan", "metal", "opengl", "gpu")


def init_taichi(arch: str = "cpu", num_threads: int | None = None, debug: bool = False) -> str:
    """Initialise Taichi on ``arch`` (one of :data:`ARCHS`).

    Args:
        arch: backend name; ``gpu`` lets Taichi pick any available GPU backend.
        num_threads: CPU threads for the ``cpu`` backend (default: all cores).
        debug: Taichi's debug mode (bounds checks), slow.

    Returns:
        The backend that runs: Taichi falls back to the CPU where the one asked for is missing,
        and then a warning on stderr says so.

    A runtime this function made, asked the same again (the CLI's commands run one after the
    other in a notebook or a test), is kept: a new one would compile every kernel again and
    leave what others hold unusable. Before a new one replaces another, the old runtime's
    ndarrays are kept from being deleted on the new one (see :func:`_park_ndarrays`).
    """
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    if not os.environ.get("HOME"):  # Taichi's C++ side reads it for its cache, and aborts
        os.environ["HOME"] = _home()
    with stdout_to_stderr():
        import taichi as ti

    from cmn_taichi.errors import CmnError

    if arch not in ARCHS:
        raise CmnError(f"unknown Taichi arch {arch!r}; choose one of {', '.join(ARCHS)}")
    from taichi.lang import impl

    asked = (arch, num_threads, debug)
    program = impl.get_runtime().prog
    if program is not None and _initialised.get("program") is program:
        if _initialised["asked"] == asked:  # as asked already: keep it, and what it holds
            return _initialised["running"]
    if program is not None:
        _park_ndarrays()
    kwargs: dict = {"arch": getattr(ti, arch), "debug": debug, "log_level": ti.WARN}
    if num_threads is not None and arch == "cpu":
        kwargs["cpu_max_num_threads"] = num_threads
    with stdout_to_stderr():
        ti.init(**kwargs)

    running = impl.current_cfg().arch.name  # x64, arm64, cuda, vulkan, metal, opengl
    running = "cpu" if running in ("x64", "arm64") else running
    _initialised.update(program=impl.get_runtime().prog, asked=asked, running=running)
    if arch not in (running, "gpu") or (arch == "gpu" and running == "cpu"):
        print(
            f"warning: Taichi has no {arch} backend here; running on the {running}", file=sys.stderr
        )
    return running


_initialised: dict[str, Any] = {}  # the runtime init_taichi made last, what it was asked, what runs
_PARKED: list[Any] = []  # ndarrays of runtimes that a later ti.init replaced


def _park_ndarrays() -> None:
    """Before a ti.init replaces the runtime: keep every ndarray of the old one from ever being
    deleted. Taichi 1.7 deletes an ndarray on the runtime current when its Python object dies,
    so one made before a ti.init and collected after it is deleted on the new runtime, and
    where its freed address has been reused, that deletes a live ndarray of the new one: a later
    kernel launch then fails ("argument not found") or reads freed memory. Garbage is
    collected first, so that what can be deleted is deleted on its own runtime."""
    import gc

    from taichi.lang._ndarray import Ndarray

    gc.collect()
    _PARKED.extend(o for o in gc.get_objects() if isinstance(o, Ndarray))


def _home() -> str:
    """The user's home as the password database gives it (where a login would have set
    ``HOME``), or the temporary folder where it gives none."""
    import pwd
    import tempfile

    try:
        return pwd.getpwuid(os.getuid()).pw_dir or tempfile.gettempdir()
    except KeyError:  # a user id without an entry, as in some containers
        return tempfile.gettempdir()


def ensure_taichi(arch: str = "cpu", num_threads: int | None = None) -> None:
    """Initialise Taichi on ``arch`` (with ``num_threads`` CPU threads, None for all cores)
    unless something in this process (the CLI, a test fixture, the user's own ``ti.init``)
    already did: re-initialising would destroy the data others hold. A runtime inherited
    through a fork is no one's here, and is replaced (see the module's documentation).

    Raises:
        CmnError: the inherited runtime ran on a GPU, whose context a fork does not carry
            over: such a child must be started with the ``spawn`` or ``forkserver`` method.
    """
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    with stdout_to_stderr():
        from taichi.lang import impl

    program = impl.get_runtime().prog
    if program is not None and not any(program is old for old in _INHERITED):
        return
    if program is not None and program.config().arch.name not in ("x64", "arm64"):
        from cmn_taichi.errors import CmnError

        raise CmnError(
            f"this process was forked from one that ran Taichi on {program.config().arch.name}, "
            "and a GPU context does not survive a fork: start it with the 'spawn' or "
            "'forkserver' method (gym.make_vec(..., vector_kwargs={'context': 'forkserver'}))"
        )
    # ti.init finalises the inherited runtime (its C++ side allows one at a time), and the
    # reference _forked_child holds keeps it from being destroyed.
    init_taichi(arch, num_threads=num_threads)


_INHERITED: list[Any] = []  # Taichi programs this process inherited through a fork


def _forked_child() -> None:
    """In a forked child: mark the Taichi program inherited, if any, for :func:`ensure_taichi`,
    and make it immortal: its destructor would wait for the worker threads the fork did not
    copy (also at the child's exit, if it exits through Python's finalisation)."""
    impl = sys.modules.get("taichi.lang.impl")
    program = None if impl is None else impl.get_runtime().prog
    if program is not None:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(program))
        _INHERITED.append(program)
    _initialised.clear()  # the parent's runtime is no runtime of this process's asking


if hasattr(os, "register_at_fork"):  # not on Windows, which cannot fork
    os.register_at_fork(after_in_child=_forked_child)


class TaichiCopies:
    """Host arrays and their copies as Taichi ndarrays of the Taichi runtime in use.

    An ndarray belongs to the runtime it was made on: it does not pickle, and a new
    ``ti.init`` (or a forked child's, :func:`ensure_taichi`) leaves it unusable. So the host
    arrays are kept, the ndarrays are made on construction and again on first use in each new
    runtime (which :func:`ensure_taichi` starts on the CPU if there is none), and the copies
    pickle as their host arrays alone.

    An (N,) host array becomes an ndarray of N scalars, an (N, K) one of N K-vectors, of the
    host array's dtype (float32, int32 or uint8); N must be positive.
    """

    def __init__(self, *host: np.ndarray) -> None:
        self.host = tuple(np.ascontiguousarray(array) for array in host)
        self._runtime: object | None = None
        self._ndarrays: tuple = ()
        self.ndarrays()

    def ndarrays(self) -> tuple:
        """The ndarrays on the runtime in use, in the order of the host arrays."""
        ensure_taichi()
        from taichi.lang import impl

        runtime = impl.get_runtime()  # every ti.init makes a new one
        if runtime is not self._runtime:
            self._ndarrays = tuple(_ndarray(array) for array in self.host)
            self._runtime = runtime
        return self._ndarrays

    def __getstate__(self) -> dict:
        return {"host": self.host}

    def __setstate__(self, state: dict) -> None:
        self.host, self._runtime, self._ndarrays = state["host"], None, ()


def _ndarray(host: np.ndarray) -> Any:
    import taichi as ti

    dtype = {"float32": ti.f32, "int32": ti.i32, "uint8": ti.u8}[host.dtype.name]
    if host.ndim == 1:
        array = ti.ndarray(dtype, shape=host.shape[0])
    else:
        array = ti.Vector.ndarray(host.shape[1], dtype, shape=host.shape[0])
    array.from_numpy(host)
    return array


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send what is written to stdout to stderr meanwhile: Taichi prints banners on stdout (from
    Python and from C++) at import and init, and stdout carries results (--json)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        if sys.stdout is sys.__stdout__:  # Python's prints reach file descriptor 1
            yield
        else:  # stdout is replaced (captured, wrapped): redirect at the Python level too
            with contextlib.redirect_stdout(sys.stderr):
                yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def use_threads(arch: str, threads: int | None) -> None:
    """Initialise Taichi on ``arch`` with ``threads`` CPU threads in a worker process that has
    not (None: leave an initialised one as it is, or take every core), and give torch as many."""
    ensure_taichi(arch, threads)
    if threads is not None:
        import torch

        torch.set_num_threads(threads)
