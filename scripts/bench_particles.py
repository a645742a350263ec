"""Speed of MCSE's particle filter: one filter step (a forward move, then the weighting by a
3 x 3 observation, resampling where the effective sample size is low, and the belief per cell)
of the batched Taichi kernels against the NumPy reference, one episode at a time (its draws
made by the same counter-based generator, vectorised over the episode's particles), with CMN's
grid filter step beside them; side by side in one run.

The map is a bundled house's coarse map at MPP 0.3; batches of 1, 16 and 64 episodes of 4,000
particles each (MCSE's default). Every contender gets the same inputs and 2 CPU threads; the
printed numbers are best-of-N wall times and the ratios between them.

    python scripts/bench_particles.py [--mesh PATH] [--repeats 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
# its sibling bench_filter.py, also where PYTHONSAFEPATH keeps the script's folder off the path
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from bench_filter import best_time  # noqa: E402

THREADS = 2
BATCHES = (1, 16, 64)


def numpy_step(state, coarse_map, headings, local, keys, events, config) -> None:
    """The reference's step, episode after episode, in place on ``state``; its draws made as
    the filter makes them, by the counter-based generator from each episode's key in ``keys``
    and its count of random events in ``events`` (counted on here)."""
    from cmn_taichi.config import AgentConfig
    from cmn_taichi.filter import bayes, particles

    w_obs = AgentConfig.w_obs  # MCSE's weights are tempered by CMN's w_obs
    for b in range(len(headings)):
        noise = particles.motion_noise(keys[b], events[b], config.particles)
        events[b] += 1
        rows, cols, scales = particles.move(
            state["rows"][b], state["cols"][b], state["scales"][b], coarse_map, headings[b],
            0.15, noise, config.scale_walk, config.along_noise, config.lateral_noise,
            config.scale_range,
        )  # fmt: skip
        likelihood = bayes.measurement_likelihood(local[b], coarse_map)
        weights = particles.weigh(state["weights"][b], rows, cols, likelihood, w_obs)
        if particles.effective_sample_size(weights) < config.resample_below * len(weights):
            u = particles.resampling_pointer(keys[b], events[b])
            events[b] += 1
            chosen = particles.low_variance_resample(weights, u)
            rows, cols, scales = rows[chosen], cols[chosen], scales[chosen]
            weights = np.full_like(weights, 1.0 / len(weights))
        state["rows"][b], state["cols"][b], state["scales"][b] = rows, cols, scales
        state["weights"][b] = weights
        particles.belief(weights, rows, cols, coarse_map.shape)


def bench(coarse_map, batch: int, repeats: int) -> dict:
    from cmn_taichi.config import MCSEConfig
    from cmn_taichi.filter.kernels import BatchBayesFilter
    from cmn_taichi.filter.particle_kernels import BatchParticleFilter

    config = MCSEConfig()
    rng = np.random.default_rng(batch)
    headings = rng.integers(0, 4, batch)
    moved = np.ones(batch, dtype=bool)
    local = (rng.random((batch, 3, 3)) < 0.4).astype(np.float32)
    particles = BatchParticleFilter(coarse_map, batch, config)
    particles.reset(np.arange(batch), [np.random.default_rng([0, b]) for b in range(batch)])
    state = particles.particles()
    keys = [np.random.default_rng([1, b]).integers(2**64, dtype=np.uint64) for b in range(batch)]
    events = [1] * batch  # after the placement, as in the filter
    grid = BatchBayesFilter(coarse_map, batch)
    p = rng.random(batch)

    def taichi_step():
        particles.predict(headings, moved, 0.15)
        particles.correct(local)
        particles.belief()

    def grid_step():
        grid.predict(headings, p)
        grid.correct(local)
        grid.belief()

    return {
        "numpy": best_time(
            lambda: numpy_step(state, coarse_map, headings, local, keys, events, config), repeats
        ),
        "taichi": best_time(taichi_step, repeats),
        "cmn_grid_filter": best_time(grid_step, repeats),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mesh", default=None, help="house of the map (default test_00)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from cmn_taichi.runtime import init_taichi
    from cmn_taichi.sim.world import load_world

    init_taichi("cpu", num_threads=THREADS)
    world = load_world(args.mesh)
    coarse_map = world.coarse_map(0.3).grid
    rows = {batch: bench(coarse_map, batch, args.repeats) for batch in BATCHES}
    if args.json:
        print(json.dumps({"map": list(coarse_map.shape), "threads": THREADS, "batches": rows}))
        return
    shape = f"{coarse_map.shape[0]} x {coarse_map.shape[1]}"
    print(f"MCSE step, 4,000 particles per episode, {world.name} MPP 0.3 ({shape}), 2 threads")
    head = ("batch", "NumPy", "Taichi", "speed-up", "CMN grid", "MCSE/CMN")
    print(" ".join(f"{h:>{w}}" for h, w in zip(head, (5, 10, 10, 9, 10, 9), strict=True)))
    for batch, t in rows.items():
        print(
            f"{batch:>5} {1e3 * t['numpy']:>8.2f}ms {1e3 * t['taichi']:>8.2f}ms "
            f"{t['numpy'] / t['taichi']:>8.1f}x {1e3 * t['cmn_grid_filter']:>8.2f}ms "
            f"{t['taichi'] / t['cmn_grid_filter']:>8.1f}x"
        )


if __name__ == "__main__":
    main()
