"""Taichi's runtime in one process: init_taichi keeps the runtime it made when asked the same
again, and a new runtime's ndarrays survive those of the old one dying after it."""

import subprocess
import sys
import textwrap

# Taichi 1.7 deletes an ndarray on the runtime current when its Python object dies: ndarrays
# of a replaced runtime, collected after the ti.init that replaced it, deleted live ndarrays of
# the new one wherever their freed addresses had been reused ("RuntimeError: argument not
# found", as one test of the suite gave at random). Before the fix, each of 20 trials below
# failed so, in two runs of three, and the third crashed. They replace the runtime as a
# notebook does that changes the threads.
TRIALS = textwrap.dedent(
    """
    import gc
    import numpy as np
    import taichi as ti
    from cmn_taichi.runtime import init_taichi

    @ti.kernel
    def fill(a: ti.types.ndarray(dtype=ti.f32, ndim=1), v: ti.f32):
        for i in a:
            a[i] = v

    failed = []
    for trial in range(TRIALS):
        init_taichi("cpu", num_threads=1 + trial % 2)
        old = [ti.ndarray(ti.f32, 100) for _ in range(40)]
        init_taichi("cpu", num_threads=2 - trial % 2)  # a new runtime
        new = [ti.ndarray(ti.f32, 100) for _ in range(40)]
        del old
        gc.collect()  # the old runtime's ndarrays die now, under the new one
        try:
            for k, a in enumerate(new):
                fill(a, float(k))
                assert np.all(a.to_numpy() == k), "a live ndarray lost its memory"
        except Exception as exc:
            failed.append(f"{type(exc).__name__}: {exc}")
    print(len(failed), failed[:2])
    """
)


def test_a_new_runtime_keeps_its_ndarrays_when_the_old_ones_die(tmp_path):
    script = tmp_path / "trials.py"  # a file: Taichi reads a kernel's source from it
    script.write_text(TRIALS.replace("range(TRIALS)", "range(10)"))
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.splitlines()[-1].startswith("0 "), result.stdout


def test_init_taichi_asked_the_same_again_keeps_the_runtime_and_its_ndarrays(taichi_cpu):
    import numpy as np
    import taichi as ti
    from taichi.lang import impl

    from cmn_taichi.runtime import init_taichi

    init_taichi("cpu")
    program = impl.get_runtime().prog
    kept = ti.ndarray(ti.f32, 4)
    kept.from_numpy(np.arange(4, dtype=np.float32))
    assert init_taichi("cpu") == "cpu"
    assert impl.get_runtime().prog is program
    assert kept.to_numpy().tolist() == [0.0, 1.0, 2.0, 3.0]
