"""cmn_taichi: the Coarse Map Navigator (CMN) with Taichi kernels.

The names a user needs are here, loaded on first use, so that ``import cmn_taichi`` loads
neither torch nor Taichi::

    import cmn_taichi as cmn

    spec = cmn.EvaluationSpec(task="CG", methods=("cmn", "rmn"), mpps=(0.4,), episodes=10)
    results = cmn.Experiment(spec, "runs/first").run()
    print(results.to_markdown())

Importing the package registers the Gymnasium environment ``cmn_taichi/CoarseMapNav-v0`` (see
:mod:`cmn_taichi.sim.env` and :mod:`cmn_taichi.sim.vector_env`). Taichi is never initialised at
import time; :func:`init_taichi` (or any experiment's run) does it.
"""

import importlib
import os

# Without this every ``ti.init`` starts a thread that tries to reach the network.
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

from gymnasium.envs.registration import register  # noqa: E402

__version__ = "0.2.0"

ENV_ID = "cmn_taichi/CoarseMapNav-v0"

register(
    id=ENV_ID,
    entry_point="cmn_taichi.sim.env:CoarseMapNavEnv",
    vector_entry_point="cmn_taichi.sim.vector_env:CoarseMapNavVectorEnv",
)

_PUBLIC = {
    # worlds
    "World": "cmn_taichi.sim.world",
    "load_world": "cmn_taichi.sim.world",
    "WorldSpec": "cmn_taichi.sim.world_spec",
    # experiments
    "EvaluationSpec": "cmn_taichi.evaluation.spec",
    "Experiment": "cmn_taichi.evaluation.experiment",
    "Results": "cmn_taichi.evaluation.experiment",
    "load_results": "cmn_taichi.evaluation.experiment",
    "run_experiments": "cmn_taichi.evaluation.experiment",
    "Executor": "cmn_taichi.evaluation.executors",
    "Reproduction": "cmn_taichi.evaluation.reproduction",
    "Buildings": "cmn_taichi.evaluation.buildings",
    # episodes watched one by one (navigate)
    "NavigationSpec": "cmn_taichi.evaluation.navigation",
    "Navigation": "cmn_taichi.evaluation.navigation",
    "navigate": "cmn_taichi.evaluation.navigation",
    "episode_record": "cmn_taichi.evaluation.navigation",
    # training the local-occupancy predictor
    "TrainingSpec": "cmn_taichi.perception.training_run",
    "TrainingRun": "cmn_taichi.perception.training_run",
    "TrainingResults": "cmn_taichi.perception.training_run",
    "list_models": "cmn_taichi.perception.training_run",
    # methods and runs
    "METHODS": "cmn_taichi.evaluation.methods",
    "MethodSpec": "cmn_taichi.evaluation.methods",
    "register_method": "cmn_taichi.evaluation.methods",
    "make_agent": "cmn_taichi.evaluation.methods",
    "build_run": "cmn_taichi.evaluation.runs",
    "episode_set": "cmn_taichi.evaluation.runs",
    # configs
    "RunConfig": "cmn_taichi.config",
    "EnvConfig": "cmn_taichi.config",
    "AgentConfig": "cmn_taichi.config",
    "MCSEConfig": "cmn_taichi.config",
    "BumpConfig": "cmn_taichi.config",
    "CoarseMapConfig": "cmn_taichi.config",
    "NavigableConfig": "cmn_taichi.config",
    "RobotConfig": "cmn_taichi.config",
    "PanoramaCamera": "cmn_taichi.config",
    # hand-drawn maps (Task HD)
    "import_drawing": "cmn_taichi.maps.hand_drawn",
    "read_image": "cmn_taichi.maps.hand_drawn",
    "Corrections": "cmn_taichi.maps.hand_drawn",
    "ImportedDrawing": "cmn_taichi.maps.hand_drawn",
    # the rest
    "CmnError": "cmn_taichi.errors",
    "init_taichi": "cmn_taichi.runtime",
}

__all__ = ["ENV_ID", "__version__", *_PUBLIC]


def __getattr__(name: str):
    """The public names, imported when first asked for."""
    if name not in _PUBLIC:
        raise AttributeError(f"module 'cmn_taichi' has no attribute {name!r}")
    value = getattr(importlib.import_module(_PUBLIC[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
