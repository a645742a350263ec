"""cmn_taichi: the Coarse Map Navigator (CMN) with Taichi kernels.

Importing the package registers the Gymnasium environment ``cmn_taichi/CoarseMapNav-v0`` (see
:mod:`cmn_taichi.sim.env` and :mod:`cmn_taichi.sim.vector_env`). Taichi is never initialised at
import time; see :func:`cmn_taichi.runtime.init_taichi`.
"""

import os

# Without this every ``ti.init`` starts a thread that tries to reach the network.
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

from gymnasium.envs.registration import register  # noqa: E402

__version__ = "0.1.0"

ENV_ID = "cmn_taichi/CoarseMapNav-v0"

register(
    id=ENV_ID,
    entry_point="cmn_taichi.sim.env:CoarseMapNavEnv",
    vector_entry_point="cmn_taichi.sim.vector_env:CoarseMapNavVectorEnv",
)
