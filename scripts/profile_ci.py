"""Where the time of a Task CI step goes: agent-steps per second of CMN with image observations
at batch 1, 8, 32 and 128, beside the ray caster's panoramas per second rendering the same poses
and nothing else, and each stage's share of a step (render, predict, filter, plan, env).

    python scripts/profile_ci.py [--house test_00] [--mpp 0.3] [--steps 60] [--batches 1,8,32,128]
                                 [--rounds 3] [--arch cpu] [--model CKPT] [--json]

Each run steps B seeded episodes of the house through the vector environment (one ray-caster
launch renders the panorama of every active episode that moved; a robot that turned gets its
last views turned) with the bundled model (one batched pass), after a warm-up (kernel
compilation, BVH build). Stages are timed by wrapping the calls that make them: ``render`` the
panorama sensor, ``predict`` the occupancy source, ``filter`` the localizer's predict, correct
and estimate, ``plan`` the planner, ``env`` the rest of the environment's step (motion,
collisions, measures). The poses the sensor observed are then rendered again, every one of them,
alone, launch by launch: ``render_only_panoramas_per_s``, the agent-steps per second of a ray
caster that rendered a panorama every step and did nothing else. Each batch runs ``--rounds``
rounds, each the loop and then its poses alone, seconds apart, and reports the medians: this
machine is shared, and its speed drifts by a third from one hour, or minute, to the next, so
compare shares and ratios, not absolute times.

``--json`` prints one object: ``steps_per_s``, ``render_only_panoramas_per_s``, ``ratio``
(the two medians divided), ``ratio_per_round`` (each round's own), ``predict_ms_per_panorama``
(the predictor's time per panorama observed) and ``stage_share`` (for every batch, keyed by
stage, over all rounds), each keyed by batch ("1", "8", "32", "128").
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import defaultdict

import numpy as np

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")


def profile(world, mpp: float, batch: int, steps: int, models, seed: int, rounds: int) -> dict:
    """Agent-steps per second of ``steps`` lockstep steps of ``batch`` CMN episodes, their
    stages' shares, and the panoramas per second of rendering their poses alone: the median of
    ``rounds`` rounds, each the loop and then its poses alone."""
    from cmn_taichi.evaluation.runs import build_run, episode_set
    from cmn_taichi.evaluation.stages import Stages

    episodes = episode_set(world, "CI", mpp, batch, seed)
    built = build_run(world, "CI", "cmn", mpp, episodes=episodes, seed=seed, models=models)
    env, agent = built.env, built.agent
    slots = np.arange(batch)
    stages = Stages()
    poses: list[np.ndarray] = []  # of every launch of the timed run

    def run(count: int, timed: bool) -> tuple[float, int]:
        observations, info = env.reset(options={"episodes": episodes})
        agent.reset(env.coarse_map, batch)
        agent.start(slots, info["goal_cell"], built.rngs)  # reused: the timing, not the steps
        if timed:  # the planner is made anew by each reset
            stages.wrap(agent.planner, "next_cell", "plan")
            stages.wrap(agent.planner, "actions", "plan")
            stages.seconds.clear()  # the reset's render is not a step's
            poses.clear()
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
    observe = sensor.observe

    def recorded(xy, headings, yaw_offsets=None):
        yaws = np.asarray(headings) * (np.pi / 2.0)
        if yaw_offsets is not None:
            yaws = yaws + yaw_offsets
        poses.append(np.column_stack([xy, yaws]))
        return observe(xy, headings, yaw_offsets)

    sensor.observe = recorded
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
    renderer = world.renderer(sensor.camera)
    rates, replays, predict_ms = [], [], []
    stage_seconds: dict[str, float] = defaultdict(float)
    total = 0.0
    for _ in range(rounds):  # the loop, then its poses alone, seconds apart: the same hour
        seconds, agent_steps = run(steps, timed=True)
        rates.append(agent_steps / seconds)
        predict_ms.append(1e3 * stages.seconds["predict"] / agent_steps)
        for stage, spent in stages.seconds.items():
            stage_seconds[stage] += spent
        total += seconds
        start = time.perf_counter()
        for launch in poses:
            renderer.render(launch)
        replays.append(sum(len(p) for p in poses) / (time.perf_counter() - start))
    shares = {k: v / total for k, v in sorted(stage_seconds.items())}
    shares["other"] = max(0.0, 1.0 - sum(stage_seconds.values()) / total)
    return {
        "steps_per_s": float(np.median(rates)),
        "render_only_panoramas_per_s": float(np.median(replays)),
        "ratio_per_round": [r / q for r, q in zip(rates, replays, strict=True)],
        "predict_ms_per_panorama": float(np.median(predict_ms)),
        "share": shares,
    }


def main() -> None:
    from cmn_taichi.runtime import ARCHS

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--house", default="test_00", help="a bundled house or a mesh file")
    parser.add_argument("--mpp", type=float, default=0.3)
    parser.add_argument("--steps", type=int, default=60, help="lockstep steps per run")
    parser.add_argument("--rounds", type=int, default=3, help="runs per batch (median)")
    parser.add_argument("--batches", default="1,8,32,128", help="batch sizes to profile")
    parser.add_argument("--arch", default="cpu", choices=ARCHS, help="Taichi backend")
    parser.add_argument("--model", default=None, help="checkpoint (default: the bundled one)")
    parser.add_argument("--threads", type=int, default=2, help="Taichi and torch CPU threads")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()

    import torch

    from cmn_taichi.perception.checkpoint import find
    from cmn_taichi.runtime import init_taichi
    from cmn_taichi.sim.world import load_world

    torch.set_num_threads(args.threads)
    backend = init_taichi(args.arch, num_threads=args.threads)
    model = find(args.mpp, args.model)
    world = load_world(args.house)
    batches = [str(int(b)) for b in args.batches.split(",")]
    runs = {
        b: profile(world, args.mpp, int(b), args.steps, model, args.seed, args.rounds)
        for b in batches
    }
    report = {
        "house": args.house,
        "mpp": args.mpp,
        "arch": backend,
        "threads": args.threads,
        "model": str(model),
        "steps_per_s": {b: r["steps_per_s"] for b, r in runs.items()},
        "render_only_panoramas_per_s": {
            b: r["render_only_panoramas_per_s"] for b, r in runs.items()
        },
        "ratio": {b: r["steps_per_s"] / r["render_only_panoramas_per_s"] for b, r in runs.items()},
        "ratio_per_round": {b: r["ratio_per_round"] for b, r in runs.items()},
        "predict_ms_per_panorama": {b: r["predict_ms_per_panorama"] for b, r in runs.items()},
        "stage_share": {b: r["share"] for b, r in runs.items()},
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(
        f"Task CI step, CMN on {args.house} at MPP {args.mpp:g}, Taichi on {backend}, "
        f"{args.threads} threads"
    )
    stages = sorted({s for r in runs.values() for s in r["share"]})
    print(
        f"{'batch':>6} {'agent-steps/s':>14} {'render-only/s':>14} {'ratio':>6} "
        f"{'predict ms':>11} " + " ".join(f"{s:>8}" for s in stages)
    )
    for b, r in runs.items():
        shares = " ".join(f"{100 * r['share'].get(s, 0.0):7.1f}%" for s in stages)
        print(
            f"{b:>6} {r['steps_per_s']:14.1f} {r['render_only_panoramas_per_s']:14.1f} "
            f"{100 * report['ratio'][b]:5.0f}% {r['predict_ms_per_panorama']:11.2f} {shares}"
        )
    for b, r in runs.items():
        rounds = ", ".join(f"{100 * x:.0f}%" for x in r["ratio_per_round"])
        print(f"batch {b}: the ratio of each round {rounds}")
    print(
        "ratio: agent-steps per second over render-only panoramas per second (medians of the "
        "rounds); predict ms: the predictor's time per panorama in the loop"
    )
    if len(batches) > 1:
        first, last = batches[0], batches[-1]
        scale = runs[last]["steps_per_s"] / runs[first]["steps_per_s"]
        print(f"batch {last} runs {scale:.1f}x the agent-steps per second of batch {first}")


if __name__ == "__main__":
    main()
