"""The authors' code's four choices that ours differ from, one at a time and together: SR of
each beside ours on the same episodes, with the paired difference and its sampling error.

Each variant is one experiment's run folder under --out (resumable; a finished one is read
back, not run again): ours, ``--lagged-update``, ``--path-connectivity 4``, ``--crop-at
nearest-free`` (Task CG only: Task CI observes no crop), the three together, and ``--protocol
authors-code`` (the three and ``--cell-offset authors``). Every run has the same seed, so the
same episodes: a variant's difference from ours is taken episode by episode, and its standard
error is that of the mean of the paired differences.

    python scripts/ablation.py --out runs/ablation [--task CG] [--mpp 0.4,0.5] [--episodes 50]
        [--houses 9] [--workers 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

VARIANTS = {
    "ours": {},
    "lagged update": {"lagged_update": True},
    "4-connected path": {"path_connectivity": 4},
    "crop at nearest free": {"crop_at": "nearest-free"},
    "first three": {"lagged_update": True, "path_connectivity": 4, "crop_at": "nearest-free"},
    "authors' code (all four)": "authors-code",
}
"""Each variant: the fields of :class:`~cmn_taichi.config.EnvConfig` or
:class:`~cmn_taichi.config.AgentConfig` it changes, or a protocol
(:meth:`~cmn_taichi.config.RunConfig.with_protocol`)."""


GRID_ONLY = ("crop at nearest free",)
"""Variants that change only Task CG's crop: Task CI observes panoramas, and runs them as ours."""


def variant_config(variant: dict | str):
    """The run config of a variant."""
    from dataclasses import fields, replace

    from cmn_taichi.config import EnvConfig, RunConfig

    if isinstance(variant, str):
        return RunConfig().with_protocol(variant)
    env_fields = {f.name for f in fields(EnvConfig)}
    env = {k: v for k, v in variant.items() if k in env_fields}
    agent = {k: v for k, v in variant.items() if k not in env_fields}
    base = RunConfig()
    return replace(base, env=replace(base.env, **env), agent=replace(base.agent, **agent))


def folder_of(out: Path, name: str) -> Path:
    slug = name.replace(" ", "_").replace("'", "").replace("(", "").replace(")", "")
    return out / slug


def successes(folder: Path, mpp: str) -> dict[tuple[str, int], bool]:
    records = [json.loads(line) for line in (folder / "episodes.jsonl").read_text().splitlines()]
    return {(r["house"], r["episode"]): bool(r["success"]) for r in records if r["mpp"] == mpp}


def paired(base: dict, other: dict) -> tuple[float, float, float]:
    """(SR of other, its difference from base, the standard error of that difference)."""
    keys = sorted(base)
    d = [float(other[k]) - float(base[k]) for k in keys]
    n = len(d)
    mean = sum(d) / n
    var = sum((x - mean) ** 2 for x in d) / max(n - 1, 1)
    return sum(other[k] for k in keys) / n, mean, math.sqrt(var / n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--task", default="CG", choices=("CG", "CI"))
    parser.add_argument("--method", default="cmn")
    parser.add_argument("--mpp", default="0.4,0.5")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--houses", type=int, default=9)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    variants = {
        name: variant
        for name, variant in VARIANTS.items()
        if args.task == "CG" or name not in GRID_ONLY  # Task CI observes no crop
    }
    from cmn_taichi.evaluation.executors import Executor
    from cmn_taichi.evaluation.experiment import Experiment, run_experiments
    from cmn_taichi.evaluation.spec import EvaluationSpec

    experiments = [
        Experiment(
            EvaluationSpec(
                task=args.task,
                methods=(args.method,),
                mpps=tuple(float(m) for m in args.mpp.split(",")),
                episodes=args.episodes,
                split="test",
                seed=args.seed,
                houses=args.houses,
                run=variant_config(variant),
            ),
            folder_of(args.out, name),
        )
        for name, variant in variants.items()
    ]
    run_experiments(experiments, Executor(args.workers), progress=not args.json, name="ablation")
    folders = {name: e.out for name, e in zip(variants, experiments, strict=True)}
    mpps = args.mpp.split(",")
    rows = {}
    for name, folder in folders.items():
        rows[name] = {}
        for mpp in mpps:
            base = successes(folders["ours"], mpp)
            sr, diff, se = paired(base, successes(folder, mpp))
            rows[name][mpp] = {"sr": sr, "difference": diff, "se": se, "episodes": len(base)}
    if args.json:
        print(json.dumps({"task": args.task, "method": args.method, "rows": rows}, indent=2))
        return
    n = rows["ours"][mpps[0]]["episodes"]
    print(f"Task {args.task}, {args.method}, {n} episodes per MPP ({args.houses} test houses)")
    print("| variant | " + " | ".join(f"SR MPP {m} | vs ours" for m in mpps) + " |")
    print("|---|" + "---:|---:|" * len(mpps))
    for name, row in rows.items():
        cells = []
        for mpp in mpps:
            r = row[mpp]
            cells += [f"{100 * r['sr']:.1f}", f"{100 * r['difference']:+.1f} ± {100 * r['se']:.1f}"]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
