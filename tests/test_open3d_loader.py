"""Open3D through its loader: the libusb it links comes from the ``libusb-package`` wheel, so a
machine without the system package imports it too; a failed import is one line."""

import builtins
import subprocess
import sys
from pathlib import Path

import pytest

from cmn_taichi import open3d_loader
from cmn_taichi.errors import CmnError


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Open3D links libusb on Linux")
def test_open3d_links_the_wheels_libusb():
    """In a fresh interpreter, after the import, the libusb mapped into the process is the
    wheel's file (read from /proc/self/maps, the loader's own record), whatever the system
    has."""
    code = (
        "from cmn_taichi.open3d_loader import import_open3d\n"
        "o3d = import_open3d()\n"
        "o3d.geometry.TriangleMesh.create_box()\n"
        "print([l.split()[-1] for l in open('/proc/self/maps') if 'libusb' in l][0])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    import libusb_package

    assert Path(out.stdout.strip()).resolve() == Path(libusb_package.get_library_path()).resolve()


def test_a_failed_import_says_what_is_missing_in_one_line(monkeypatch):
    real_import = builtins.__import__

    def no_libusb(name, *args, **kwargs):
        if name == "open3d":
            raise ImportError("libusb-1.0.so.0: cannot open shared object file\nmore")
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(sys.modules, "open3d", raising=False)
    monkeypatch.setattr(builtins, "__import__", no_libusb)
    with pytest.raises(CmnError) as error:
        open3d_loader.import_open3d()
    message = str(error.value)
    assert "\n" not in message
    assert "libusb-1.0.so.0" in message and "pip install libusb-package" in message
