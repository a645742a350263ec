"""Taichi initialisation, done once by the CLI or a test fixture, never at import."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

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
    """
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    with stdout_to_stderr():
        import taichi as ti

    from cmn_taichi.errors import CmnError

    if arch not in ARCHS:
        raise CmnError(f"unknown Taichi arch {arch!r}; choose one of {', '.join(ARCHS)}")
    kwargs: dict = {"arch": getattr(ti, arch), "debug": debug, "log_level": ti.WARN}
    if num_threads is not None and arch == "cpu":
        kwargs["cpu_max_num_threads"] = num_threads
    with stdout_to_stderr():
        ti.init(**kwargs)
    from taichi.lang import impl

    running = impl.current_cfg().arch.name  # x64, arm64, cuda, vulkan, metal, opengl
    running = "cpu" if running in ("x64", "arm64") else running
    if arch not in (running, "gpu") or (arch == "gpu" and running == "cpu"):
        print(
            f"warning: Taichi has no {arch} backend here; running on the {running}", file=sys.stderr
        )
    return running


def ensure_taichi(arch: str = "cpu", num_threads: int | None = None) -> None:
    """Initialise Taichi on ``arch`` (with ``num_threads`` CPU threads, None for all cores)
    unless something (the CLI, a test fixture, the user's own ``ti.init``) already did:
    re-initialising would destroy the data others hold."""
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    with stdout_to_stderr():
        from taichi.lang import impl

    if impl.get_runtime().prog is None:
        init_taichi(arch, num_threads=num_threads)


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
