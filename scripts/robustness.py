"""CMN on a real robot's terms: the paper's robot, CMN reading its bump sensor, a robot not told
its heading, and LoCoBot actuation noise at scales 0, 0.5, 1 and 2 (with and without a
compass), in Tasks CG and CI: SR and SPL with their sampling errors, and SR's paired
difference from CMN on the same episodes.

Each (task, variant) is one experiment's run folder under --out (``TASK/VARIANT``: resumable,
and a finished one is read back, not run again), all run under one progress bar. Every run has
the same seed and so the same episodes. Sampling errors are those of the mean over the
episodes (standard deviation over sqrt(n)); a difference's is that of the mean of the paired
differences. Noise at scale 0 must give CMN's episodes exactly: the script checks it, record
by record, and says so.

    python scripts/robustness.py --out runs/robustness [--tasks CG,CI] [--mpp 0.3,0.4,0.5]
        [--episodes 50] [--houses 9] [--workers 2] [--seed 0] [--json]

Writes ``robustness.md``, ``robustness.json`` and ``robustness.png`` (SR against the noise
scale, per task and MPP) in --out, over every MPP the folders hold: a rerun with other --mpp
adds its MPPs' episodes and reports them all.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

NOISE = {"actuation_noise": "locobot"}
VARIANTS: dict[str, tuple[str, dict]] = {
    "CMN": ("cmn", {}),
    "CMN + bump": ("cmn-bump", {}),
    "heading unknown": ("cmn", {"heading": "unknown"}),
    "noise x0": ("cmn", {**NOISE, "actuation_noise_scale": 0.0}),
    "noise x0.5": ("cmn", {**NOISE, "actuation_noise_scale": 0.5}),
    "noise x1": ("cmn", NOISE),
    "noise x2": ("cmn", {**NOISE, "actuation_noise_scale": 2.0}),
    "noise x1, compass": ("cmn", {**NOISE, "compass": True}),
    "noise x1, compass, bump": ("cmn-bump", {**NOISE, "compass": True}),
}
"""Each variant's method and its robot (fields of :class:`~cmn_taichi.config.EnvConfig`)."""
BASE, ZERO = "CMN", "noise x0"  # scale 0 must be CMN's episodes exactly
OUTCOME = ("success", "spl", "steps", "path_length", "final_distance")


def folder_of(out: Path, task: str, variant: str) -> Path:
    slug = variant.replace(" + ", "_").replace(", ", "_").replace(" ", "_").replace(".", "")
    return out / task / slug


def experiment(args: argparse.Namespace, task: str, variant: str):
    """The variant's experiment: CMN's evaluation with the variant's robot."""
    from dataclasses import replace

    from cmn_taichi.config import EnvConfig, RunConfig
    from cmn_taichi.evaluation.experiment import Experiment
    from cmn_taichi.evaluation.spec import EvaluationSpec

    method, robot = VARIANTS[variant]
    spec = EvaluationSpec(
        task=task,
        methods=(method,),
        mpps=tuple(float(m) for m in args.mpp.split(",")),
        split="test",
        houses=args.houses,
        episodes=args.episodes,
        seed=args.seed,
        run=RunConfig(env=replace(EnvConfig(), **robot)),
    )
    return Experiment(spec, folder_of(args.out, task, variant))


def records(folder: Path) -> dict[tuple[str, str, int], dict]:
    """The folder's kept episodes by (MPP, house, episode)."""
    lines = (folder / "episodes.jsonl").read_text().splitlines()
    out = {}
    for record in map(json.loads, lines):
        if "dropped" not in record:
            out[(record["mpp"], record["house"], record["episode"])] = record
    return out


def mean_and_error(values: list[float]) -> tuple[float, float]:
    n = len(values)
    mean = sum(values) / n
    var = sum((v - mean) ** 2 for v in values) / max(n - 1, 1)
    return mean, math.sqrt(var / n)


def summarise(base: dict, other: dict, mpp: str) -> dict:
    """SR, SPL and SR's paired difference from ``base``, with sampling errors, at ``mpp``."""
    keys = sorted(k for k in base if k[0] == mpp)
    missing = [k for k in keys if k not in other]
    if missing:
        raise SystemExit(f"{len(missing)} of CMN's episodes are missing from a variant at {mpp}")
    sr = mean_and_error([float(other[k]["success"]) for k in keys])
    spl = mean_and_error([float(other[k]["spl"]) for k in keys])
    diff = mean_and_error([float(other[k]["success"]) - float(base[k]["success"]) for k in keys])
    return {"sr": sr, "spl": spl, "sr_difference": diff, "episodes": len(keys)}


def identical(base: dict, other: dict) -> bool:
    """Whether every episode of ``base`` has the same outcome in ``other``, field for field."""
    return base.keys() == other.keys() and all(
        all(base[k][f] == other[k][f] for f in OUTCOME) for k in base
    )


def markdown(report: dict) -> str:
    lines = [
        "# CMN on a real robot's terms",
        "",
        f"{report['houses']} test houses, {report['episodes']} episodes each, seed "
        f"{report['seed']}; SR and SPL in percent with their sampling errors; diff: SR minus "
        "CMN's on the same episodes.",
        "",
    ]
    for task, rows in report["tasks"].items():
        mpps = list(next(iter(rows.values())))
        lines += [f"## Task {task}", ""]
        header = "| Variant | " + " | ".join(f"SR {m} | SPL {m} | diff {m}" for m in mpps) + " |"
        lines += [header, "|---|" + "---:|---:|---:|" * len(mpps)]
        for variant, row in rows.items():
            cells = []
            for mpp in mpps:
                r = row[mpp]
                (sr, sr_e), (spl, spl_e), (d, d_e) = r["sr"], r["spl"], r["sr_difference"]
                cells += [
                    f"{100 * sr:.1f} ± {100 * sr_e:.1f}",
                    f"{100 * spl:.1f} ± {100 * spl_e:.1f}",
                    "" if variant == BASE else f"{100 * d:+.1f} ± {100 * d_e:.1f}",
                ]
            lines.append(f"| {variant} | " + " | ".join(cells) + " |")
        same = report["zero_is_noiseless"][task]
        lines += [
            "",
            f"Noise at scale 0 gives CMN's episodes exactly: {'yes' if same else 'NO'}, "
            "record for record.",
            "",
        ]
    return "\n".join(lines)


SCALES = {"noise x0": 0.0, "noise x0.5": 0.5, "noise x1": 1.0, "noise x2": 2.0}


def figure(report: dict, path: Path) -> None:
    """SR against the actuation noise's scale, one panel per task and a line per MPP, with the
    compass's SR at scale 1 beside it (hollow), error bars one sampling error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(report["tasks"])
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 4), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        rows = report["tasks"][task]
        for mpp in rows[BASE]:
            sr = [100 * rows[v][mpp]["sr"][0] for v in SCALES]
            error = [100 * rows[v][mpp]["sr"][1] for v in SCALES]
            line = ax.errorbar(list(SCALES.values()), sr, error, marker="o", capsize=3)
            compass = rows["noise x1, compass"][mpp]["sr"]
            ax.errorbar(
                [1.05],
                [100 * compass[0]],
                [100 * compass[1]],
                marker="o",
                mfc="none",
                color=line[0].get_color(),
                capsize=3,
                label=None,
            )
            line.set_label(f"MPP {mpp}")
        ax.set(
            title=f"Task {task} (hollow: with a compass)",
            xlabel="actuation noise scale (LoCoBot, habitat-sim's PyRobot model)",
            ylabel="SR [%]",
            ylim=(0, 102),
        )
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--tasks", default="CG,CI")
    parser.add_argument("--mpp", default="0.3,0.4,0.5")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--houses", type=int, default=9)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    args = parser.parse_args()

    from cmn_taichi.errors import CmnError
    from cmn_taichi.evaluation.executors import Executor
    from cmn_taichi.evaluation.experiment import run_experiments

    tasks = [t.strip().upper() for t in args.tasks.split(",") if t.strip()]
    try:
        experiments = [experiment(args, task, variant) for task in tasks for variant in VARIANTS]
        run_experiments(experiments, Executor(args.workers), name="robustness")
    except CmnError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2

    report: dict = {"houses": args.houses, "episodes": args.episodes, "seed": args.seed}
    report["tasks"], report["zero_is_noiseless"] = {}, {}
    for task in tasks:
        found = {v: records(folder_of(args.out, task, v)) for v in VARIANTS}
        base = found[BASE]
        mpps = sorted({mpp for mpp, _, _ in base}, key=float)  # all the folders hold
        report["tasks"][task] = {
            v: {mpp: summarise(base, found[v], mpp) for mpp in mpps} for v in VARIANTS
        }
        report["zero_is_noiseless"][task] = identical(base, found[ZERO])
    text = markdown(report)
    (args.out / "robustness.md").write_text(text)
    (args.out / "robustness.json").write_text(json.dumps(report, indent=2) + "\n")
    figure(report, args.out / "robustness.png")
    print(json.dumps(report, indent=2) if args.json else text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
