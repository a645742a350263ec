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


def test_every_open3d_import_goes_through_the_loader():
    """No module of the package, its tests or its scripts imports Open3D but the loader (an
    import elsewhere fails on a machine without the system libusb)."""
    import ast

    root = Path(__file__).resolve().parents[1]
    offenders = []
    for path in [
        *root.glob("cmn_taichi/**/*.py"),
        *root.glob("tests/**/*.py"),
        *root.glob("scripts/*.py"),
    ]:
        if path.name == "open3d_loader.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "importorskip":
                names = [a.value for a in node.args if isinstance(a, ast.Constant)]
            if any(str(n).split(".")[0] == "open3d" for n in names):
                offenders.append(f"{path.relative_to(root)}:{node.lineno}")
    assert not offenders, offenders
