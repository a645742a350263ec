"""The environments across processes: Gymnasium's async vector env of panorama envs started from
a process that rendered and a pickled env, each held to single envs run in this process (the
same seeds and actions); forked children of processes that ran Taichi, in fresh interpreters
(a hang fails the test); and reset options that are not a dict."""

import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from helpers import apartment_scene

import cmn_taichi
from cmn_taichi.config import PanoramaCamera
from cmn_taichi.scene.loading import mesh_from_scene
from cmn_taichi.sim.env import CoarseMapNavEnv
from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv
from cmn_taichi.sim.world import World

CAMERA = PanoramaCamera(width=16, height=8)
MPP = 0.5
WAIT_S = 60  # a child's reset or step that takes longer hangs: the test fails, not blocks
ACTIONS = [[0, 1], [0, 0], [2, 0]]


@pytest.fixture(scope="module")
def world():
    return World("apartment", mesh_from_scene(apartment_scene(), up="z"))


def _single_env_run(world: World, seed: int, actions: list[int]) -> list[dict]:
    env = CoarseMapNavEnv(world, mpp=MPP, observation="both", camera=CAMERA)
    observations = [env.reset(seed=seed)[0]]
    observations += [env.step(action)[0] for action in actions]
    return observations


@pytest.mark.parametrize("context", ["fork", "forkserver"])
def test_an_async_vector_env_started_after_rendering_steps_as_single_envs(
    world, taichi_cpu, context
):
    """After this process has rendered (so its Taichi runtime runs worker threads), forked
    children replace the runtime they inherit, and render with the world's renderer, which the
    fork copied (``fork``) or pickled (``forkserver``)."""
    if context not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {context} start method here")
    seed = 3
    expected = [_single_env_run(world, seed + i, [a[i] for a in ACTIONS]) for i in range(2)]
    envs = gym.make_vec(
        cmn_taichi.ENV_ID,
        num_envs=2,
        vectorization_mode="async",
        vector_kwargs={"context": context},
        house=world,
        mpp=MPP,
        observation="both",
        camera=CAMERA,
    )
    try:
        envs.reset_async(seed=seed)
        observed = [envs.reset_wait(timeout=WAIT_S)[0]]
        for actions in ACTIONS:
            envs.step_async(np.array(actions))
            observed.append(envs.step_wait(timeout=WAIT_S)[0])
    finally:
        envs.close(terminate=True)
    for t, batch in enumerate(observed):
        for i in range(2):
            for key in ("heading", "grid", "panorama"):
                np.testing.assert_array_equal(batch[key][i], expected[i][t][key], f"{t} {i}")


SETTINGS = {"mpp": MPP, "observation": "both", "camera": CAMERA, "depth": True}


@pytest.mark.parametrize(
    ("make", "actions"),
    [
        pytest.param(lambda world: CoarseMapNavEnv(world, **SETTINGS), [0, 1, 0], id="single"),
        pytest.param(
            lambda world: CoarseMapNavVectorEnv(2, world, **SETTINGS),
            [np.array(a) for a in ACTIONS],
            id="vector",
        ),
    ],
)
def test_a_pickled_panorama_env_sees_what_the_original_sees(world, taichi_cpu, make, actions):
    env = make(world)
    env.reset(seed=1)  # it has rendered: its renderer holds Taichi ndarrays
    unpickled = pickle.loads(pickle.dumps(env))
    assert unpickled.sim.world is not env.sim.world
    runs = []
    for each in (env, unpickled):
        runs.append([each.reset(seed=7)[0]] + [each.step(action)[0] for action in actions])
    for original, copy in zip(*runs, strict=True):
        assert set(copy) == {"heading", "bump", "grid", "panorama", "depth"}
        for key, value in original.items():
            np.testing.assert_array_equal(copy[key], value, key)


@pytest.mark.parametrize("options", [5, "episode", [("episode", None)]])
def test_reset_options_that_are_not_a_dict_are_refused(world, options):
    for env in (CoarseMapNavEnv(world, mpp=MPP), CoarseMapNavVectorEnv(2, world, mpp=MPP)):
        with pytest.raises(TypeError, match="reset options must be a dict, not"):
            env.reset(options=options)


def _run_python(script: str) -> subprocess.CompletedProcess:
    """``script`` run by a fresh interpreter; the test fails where it hangs, and then the
    interpreter and every process it started are killed."""
    process = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(script)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, children included
    )
    try:
        stdout, stderr = process.communicate(timeout=2 * WAIT_S)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        pytest.fail(f"hung; its stderr:\n{process.communicate()[1]}")
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


def test_a_forked_child_casts_rays_with_its_parents_caster_and_exits_through_python():
    """The child replaces the Taichi runtime it inherited, uploads the caster's scene to its
    own, and exits through Python's finalisation, which leaves the inherited runtime alone
    (tearing it down waits for worker threads the fork did not copy)."""
    done = _run_python(
        """
        import os, sys
        import numpy as np
        from cmn_taichi.render.raycast import RayCaster
        from cmn_taichi.runtime import init_taichi

        init_taichi("cpu")
        caster = RayCaster(np.array([[[1, -1, -1], [1, 1, -1], [1, 0, 1]]], np.float32))
        origin, direction = np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0]])
        assert caster.cast(origin, direction).t[0] == 1.0
        pid = os.fork()
        if pid == 0:
            sys.exit(0 if caster.cast(origin, direction).t[0] == 1.0 else 3)
        sys.exit(os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]))
        """
    )
    assert done.returncode == 0, done.stderr


def test_an_async_vector_env_forks_from_a_process_that_initialised_taichi_itself():
    """The fork handler is in place before the first fork once an env is made, however Taichi
    was initialised (here by the user's own ``ti.init``, without the package's runtime)."""
    done = _run_python(
        f"""
        import sys
        import gymnasium as gym
        import taichi as ti
        import cmn_taichi
        from cmn_taichi.config import PanoramaCamera
        from cmn_taichi.scene.loading import mesh_from_scene
        from cmn_taichi.sim.world import World

        sys.path.insert(0, {str(Path(__file__).parents[1])!r})
        from helpers import apartment_scene

        ti.init(arch=ti.cpu)
        ti.ndarray(ti.f32, shape=4).fill(1.0)  # a parallel kernel: the worker threads run
        world = World("apartment", mesh_from_scene(apartment_scene(), up="z"))
        envs = gym.make_vec(
            cmn_taichi.ENV_ID, num_envs=2, vectorization_mode="async",
            vector_kwargs={{"context": "fork"}}, house=world, mpp={MPP},
            observation="panorama", camera=PanoramaCamera(16, 8),
        )
        envs.reset_async(seed=0)
        observations = envs.reset_wait(timeout={WAIT_S})[0]
        envs.close(terminate=True)
        assert observations["panorama"].shape == (2, 4, 8, 16, 3)
        assert observations["panorama"].any()
        """
    )
    assert done.returncode == 0, done.stderr


def test_a_child_forked_from_a_gpu_runtime_is_told_to_start_otherwise(monkeypatch):
    """A GPU context does not survive a fork, so the child is refused, not left to hang or
    crash; a stand-in for the inherited CUDA program (no GPU here)."""
    from taichi.lang import impl

    from cmn_taichi import runtime
    from cmn_taichi.errors import CmnError

    program = SimpleNamespace(config=lambda: SimpleNamespace(arch=SimpleNamespace(name="cuda")))
    monkeypatch.setattr(impl, "get_runtime", lambda: SimpleNamespace(prog=program))
    monkeypatch.setattr(runtime, "_INHERITED", [program])
    with pytest.raises(CmnError, match="ran Taichi on cuda.*'forkserver'"):
        runtime.ensure_taichi()
