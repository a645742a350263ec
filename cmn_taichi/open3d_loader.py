"""Open3D, imported so that ``pip install`` alone sets it up: every Open3D import goes through
:func:`import_open3d`.

Open3D's Linux wheels link ``libusb-1.0.so.0`` at import time, which a fresh Debian machine, a
container or a cluster node often lacks and a user without sudo cannot install. The
``libusb-package`` wheel ships that library; loading it with ``RTLD_GLOBAL`` before Open3D's
first import satisfies Open3D's link, as the dynamic loader matches an already loaded library by
its soname. Where a system libusb exists the wheel's copy is loaded all the same (it is the same
library), so the import does not depend on the machine.
"""

from __future__ import annotations

import ctypes
import sys
from types import ModuleType

from cmn_taichi.errors import CmnError

_LIBUSB: ctypes.CDLL | None = None  # the wheel's libusb, once loaded


def preload_libusb() -> str | None:
    """Load the ``libusb-package`` wheel's libusb for the whole process (once); its path, or
    None off Linux or without the wheel."""
    global _LIBUSB
    if not sys.platform.startswith("linux"):
        return None
    try:
        import libusb_package
    except ImportError:
        return None
    path = str(libusb_package.get_library_path())
    if _LIBUSB is None:
        _LIBUSB = ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
    return path


def import_open3d() -> ModuleType:
    """The ``open3d`` module, its libusb preloaded.

    Raises:
        CmnError: Open3D cannot be imported; the message says what is missing.
    """
    preload_libusb()
    try:
        import open3d
    except ImportError as exc:
        missing = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        hint = (
            "pip install libusb-package"
            if "libusb" in missing
            else "pip install open3d-cpu (or reinstall cmn_taichi)"
        )
        raise CmnError(f"Open3D cannot be imported ({missing}); {hint}") from None
    return open3d
