import os

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def taichi_cpu():
    """Initialise Taichi's CPU backend once per test session (never at import)."""
    from cmn_taichi.runtime import init_taichi

    init_taichi("cpu")
    yield
