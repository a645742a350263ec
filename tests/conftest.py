import os

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def taichi_cpu():
    """Initialise Taichi's CPU backend once per test session (never at import)."""
    from cmn_taichi.runtime import init_taichi

    init_taichi("cpu")
    yield


@pytest.fixture(scope="session")
def ray_here():
    """A Ray on this machine (two CPUs) for the tests that run jobs on one from this process:
    started once per test process, not once per test (8-10 s each here). Tests that use it are
    in the xdist group "ray", so that one worker starts it."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
