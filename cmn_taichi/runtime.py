"""Taichi initialisation, done once by the CLI or a test fixture, never at import."""

from __future__ import annotations

import os

ARCHS = ("cpu", "cuda", "vulkan", "metal", "opengl", "gpu")


def init_taichi(arch: str = "cpu", num_threads: int | None = None, debug: bool = False) -> None:
    """Initialise Taichi on ``arch`` (one of :data:`ARCHS`).

    Args:
        arch: backend name; ``gpu`` lets Taichi pick any available GPU backend.
        num_threads: CPU threads for the ``cpu`` backend (default: all cores).
        debug: Taichi's debug mode (bounds checks), slow.
    """
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    import taichi as ti

    from cmn_taichi.errors import CmnError

    if arch not in ARCHS:
        raise CmnError(f"unknown Taichi arch {arch!r}; choose one of {', '.join(ARCHS)}")
    kwargs: dict = {"arch": getattr(ti, arch), "debug": debug, "log_level": ti.WARN}
    if num_threads is not None and arch == "cpu":
        kwargs["cpu_max_num_threads"] = num_threads
    ti.init(**kwargs)
