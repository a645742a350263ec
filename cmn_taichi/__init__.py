"""cmn_taichi: the Coarse Map Navigator (CMN) with Taichi kernels.

Importing the package registers the Gymnasium environment ``cmn_taichi/CoarseMapNav-v0`` (see
:mod:`cmn_taichi.sim.env` and :mod:`cmn_taichi.sim.vector_env`). Taichi is never initialised at
import time; see :func:`cmn_taichi.runtime.init_taichi`.
"""

import os

# Without this every ``ti.init`` starts a thread that tries to reach the network.
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
# NumPy's BLAS (OpenBLAS) serves one small product a step (the predicted map against every crop
# pattern, filter.kernels.pattern_scores); its idle threads spin on the cores afterwards and
# slow the Taichi kernels that follow by about 30 %. One thread, unless the user says otherwise
# (read when NumPy loads, so only where cmn_taichi is imported before NumPy).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from gymnasium.envs.registration import register  # noqa: E402

__version__ = "0.1.0"

ENV_ID = "cmn_taichi/CoarseMapNav-v0"

register(
    id=ENV_ID,
    entry_point="cmn_taichi.sim.env:CoarseMapNavEnv",
    vector_entry_point="cmn_taichi.sim.vector_env:CoarseMapNavVectorEnv",
)
