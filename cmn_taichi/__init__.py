"""cmn_taichi: the Coarse Map Navigator (CMN) with Taichi kernels.

Taichi is never initialised at import time; see :func:`cmn_taichi.runtime.init_taichi`.
"""

import os

# Without this every ``ti.init`` starts a thread that tries to reach the network.
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

__version__ = "0.1.0"
