"""Where the time of a Task CI step goes: agent-steps per second of CMN with image observations
at batch 1 and 32, and each stage's share (render, predict, filter, plan, env), plus the
predictor's own time per panorama at batch 32.

    python scripts/profile_ci.py [--house test_00] [--mpp 0.3] [--steps 60] [--model CKPT] [--json]

Each run steps B seeded episodes of the house through the vector environment (one ray-caster
launch renders every active episode's panorama) with the bundled model (one batched forward
pass), after a warm-up (kernel compilation, BVH build). Stages are timed by wrapping the calls
that make them: ``render`` the panorama sensor, ``predict`` the occupancy source, ``filter``
the localizer's predict, correct and estimate, ``plan`` the planner, ``env`` the rest of the
environment's step (motion, collisions, measures). This machine is shared: compare shares and
ratios, not absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import defaultdict

import numpy as np

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")


class Stages:
    """Seconds spent per stage; :meth:`wrap` times a bound method under a stage's name."""

    def __init__(self):
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, owner, name: str, stage: str) -> None:
        method = getattr(owner, name)

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds[stage] += time.perf_counter() - start

        setattr(owner, name, timed)


def profile(world, mpp: float, batch: int, steps: int, checkpoint, seed: int) -> dict:
    """Agent-steps per second of ``steps`` lockstep steps of ``batch`` CMN episodes."""
    from cmn_taichi.evaluation.runs import build_run, episode_set

    episodes = episode_set(world, "CI", mpp, batch, seed)
    built = build_run(world, "CI", "cmn", mpp, episodes=episodes, seed=seed, models=checkpoint.path)
    env, agent = built.env, built.agent
    slots = np.arange(batch)
    stages = Stages()

    def run(count: int, timed: bool) -> tuple[float, int]:
        observations, info = env.reset(options={"episodes": episodes})
        agent.reset(env.coarse_map, batch)
        agent.start(slots, info["goal_cell"], built.rngs)  # reused: the timing, not the steps
        if timed:  # the planner is made anew by each reset
            stages.wrap(agent.planner, "next_cell", "plan")
            stages.wrap(agent.planner, "actions", "plan")
            stages.seconds.clear()  # the reset's render is not a step's
        active = np.ones(batch, bool)
        agent_steps = 0
        start = time.perf_counter()
        for _ in range(count):
            actions = agent.act(observations, active)
            agent_steps += int(active.sum())
            observations, _, terminated, truncated, _ = env.step(actions)
            active &= ~(terminated | truncated)
            if not active.any():
                break
        return time.perf_counter() - start, agent_steps

    run(3, timed=False)  # warm-up: compile kernels, build the BVH
    sensor = next(s for s in env.sim.sensors if type(s).__name__ == "PanoramaSensor")
    stages.wrap(sensor, "observe", "render")
    stages.wrap(agent, "occupancy", "predict")
    for name in ("predict", "correct", "estimate"):
        stages.wrap(agent.localizer, name, "filter")
    step = env.step

    def timed_step(actions):
        start = time.perf_counter()
        render_before = stages.seconds["render"]
        try:
            return step(actions)
        finally:
            inside = stages.seconds["render"] - render_before
            stages.seconds["env"] += time.perf_counter() - start - inside

    env.step = timed_step
    seconds, agent_steps = run(steps, timed=True)
    accounted = sum(stages.seconds.values())
    shares = {k: v / seconds for k, v in sorted(stages.seconds.items())}
    shares["other"] = max(0.0, 1.0 - accounted / seconds)
    return {"steps_per_s": agent_steps / seconds, "agent_steps": agent_steps, "share": shares}


def predictor_ms(checkpoint, batch: int = 32, repeats: int = 20) -> float:
    """The model's best time per panorama [ms] over ``repeats`` batches of ``batch``."""
    from cmn_taichi.perception.model import predict

    panoramas = np.random.default_rng(0).integers(0, 256, (batch, 4, 80, 80, 3), np.uint8)
    predict(checkpoint.model, panoramas)
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        predict(checkpoint.model, panoramas)
        best = min(best, time.perf_counter() - start)
    return 1e3 * best / batch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--house", default="test_00", help="a bundled house or a mesh file")
    parser.add_argument("--mpp", type=float, default=0.3)
    parser.add_argument("--steps", type=int, default=60, help="lockstep steps per run")
    parser.add_argument("--batches", default="1,32", help="batch sizes to profile")
    parser.add_argument("--model", default=None, help="checkpoint (default: the bundled one)")
    parser.add_argument("--threads", type=int, default=2, help="Taichi and torch CPU threads")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()

    import torch

    from cmn_taichi.perception.checkpoint import for_map
    from cmn_taichi.runtime import init_taichi
    from cmn_taichi.sim.world import load_world

    torch.set_num_threads(args.threads)
    init_taichi("cpu", num_threads=args.threads)
    checkpoint = for_map(args.mpp, args.model)
    world = load_world(args.house)
    batches = [int(b) for b in args.batches.split(",")]
    runs = {str(b): profile(world, args.mpp, b, args.steps, checkpoint, args.seed) for b in batches}
    report = {
        "house": args.house,
        "mpp": args.mpp,
        "threads": args.threads,
        "model": str(checkpoint.path),
        "predict_ms_per_panorama_batch32": predictor_ms(checkpoint),
        "steps_per_s": {b: r["steps_per_s"] for b, r in runs.items()},
        "stage_share": {b: r["share"] for b, r in runs.items()},
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"Task CI step, CMN on {args.house} at MPP {args.mpp:g}, {args.threads} threads")
    stages = sorted({s for r in runs.values() for s in r["share"]})
    print(f"{'batch':>6} {'agent-steps/s':>14} " + " ".join(f"{s:>8}" for s in stages))
    for b, r in runs.items():
        shares = " ".join(f"{100 * r['share'].get(s, 0.0):7.1f}%" for s in stages)
        print(f"{b:>6} {r['steps_per_s']:14.1f} {shares}")
    if len(batches) > 1:
        first, last = str(batches[0]), str(batches[-1])
        ratio = runs[last]["steps_per_s"] / runs[first]["steps_per_s"]
        print(f"batch {last} runs {ratio:.1f}x the agent-steps per second of batch {first}")
    print(f"predictor: {report['predict_ms_per_panorama_batch32']:.2f} ms per panorama at batch 32")


if __name__ == "__main__":
    main()
