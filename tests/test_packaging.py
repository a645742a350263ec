"""The wheel holds every module of cmn_taichi and the bundled houses, and an installed copy finds
its default house inside itself (not in the repository's ``meshes/``).

The wheel is built, without network and without build isolation, from a copy of the repository:
setuptools does not clean ``build/lib``, so a build in the repository itself would write into the
working tree and could ship stale modules of an earlier build, hiding a package left out of
setup.cfg's explicit list.
"""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cmn_taichi.perception.checkpoint import BUNDLED
from cmn_taichi.perception.checkpoint import bundled_name as model_name

ROOT = Path(__file__).resolve().parents[1]
HOUSES = ("test_00", "test_01", "train_00")
# Build outputs, caches and VCS data: never inputs of a build.
SKIPPED_NAMES = {".git", "__pycache__", ".pytest_cache", ".ruff_cache", ".venv", "venv"}
SKIPPED_TOP = {"build", "dist", "out", "data", "cmn_data"}  # top-level, ignored by .gitignore


def _ignore(folder: str, names: list[str]) -> set[str]:
    skipped = {n for n in names if n in SKIPPED_NAMES or n.endswith(".egg-info")}
    if Path(folder) == ROOT:
        skipped |= SKIPPED_TOP & set(names)
    return skipped


def _pip(*args: str, cwd: Path) -> None:
    cmd = [sys.executable, "-m", "pip", *args, "--no-index", "--no-deps", "--no-build-isolation"]
    cmd += ["--disable-pip-version-check", "--quiet"]
    result = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("packaging")
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=_ignore)
    _pip("wheel", "-w", str(tmp / "dist"), str(source), cwd=tmp)
    (built,) = (tmp / "dist").glob("cmn_taichi-*.whl")
    return built


def _repo_modules() -> list[str]:
    """Wheel paths of the repository's ``.py`` files: cmn_taichi/ and the mapped meshes/."""
    found = [p.relative_to(ROOT).as_posix() for p in (ROOT / "cmn_taichi").rglob("*.py")]
    found += [f"cmn_taichi/meshes/{p.name}" for p in (ROOT / "meshes").glob("*.py")]
    return sorted(found)


def test_wheel_holds_modules_houses_and_typing_marker(wheel):
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())

    houses = [f"cmn_taichi/meshes/{h}{ext}" for h in HOUSES for ext in (".glb", ".json")]
    assert [n for n in houses if n not in names] == []
    assert "cmn_taichi/meshes/test_00.png" in names
    modules = _repo_modules()
    assert "cmn_taichi/meshes/__init__.py" in modules
    assert [m for m in modules if m not in names] == [], "a package missing from setup.cfg?"
    assert "cmn_taichi/py.typed" in names
    models = [f"cmn_taichi/perception/models/{p.name}" for p in BUNDLED.glob("*.pt")]
    assert models and [m for m in models if m not in names] == []


@pytest.mark.slow  # 4-7 s: installs the wheel and runs it
def test_installed_wheel_finds_its_default_house(wheel, tmp_path):
    target = tmp_path / "target"
    _pip("install", "--target", str(target), str(wheel), cwd=tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = (
        "import cmn_taichi\n"
        "from cmn_taichi.scene.catalog import DEFAULT_HOUSE, bundled_houses, resolve_house\n"
        "print(cmn_taichi.__file__)\n"
        "print(resolve_house(None))\n"
        "print(','.join(bundled_houses()))\n"
        "assert DEFAULT_HOUSE == 'test_00'\n"
        "from cmn_taichi.perception.checkpoint import for_map\n"
        "print(for_map(0.3).path)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(target), "TI_SKIP_VERSION_CHECK": "ON"}
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    package, house, houses, model = result.stdout.split()
    assert Path(package) == target / "cmn_taichi" / "__init__.py"
    assert Path(house) == target / "cmn_taichi" / "meshes" / "test_00.glb"
    assert houses.split(",") == sorted(HOUSES)
    assert Path(model) == target / "cmn_taichi" / "perception" / "models" / model_name(0.3)
