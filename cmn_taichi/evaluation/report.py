"""Results of an evaluation: per-episode records, the results object, the Markdown table."""

from __future__ import annotations

import numpy as np

from cmn_taichi.evaluation.methods import METHODS

TASK_TITLES = {
    "CG": "Task CG: coarse-grid maps with grid observations",
    "CI": "Task CI: coarse-grid maps with image observations",
    "HD": "Task HD: hand-drawn maps with image observations",
}


def mpp_key(mpp: float) -> str:
    """MPP as written in results and file names, e.g. "0.3"."""
    return f"{mpp:g}"


def house_averaged(records: list[dict], key: str) -> float:
    """Mean over houses of the per-house mean of ``key``, as the paper reports (V-B)."""
    houses = sorted({r["house"] for r in records})
    if not houses:
        return float("nan")
    return float(np.mean([np.mean([r[key] for r in records if r["house"] == h]) for h in houses]))


def summarise(records: list[dict]) -> dict:
    """``results[task][method][mpp]`` = {sr, spl, episodes, houses}: house-averaged means, and
    ``dropped``, where episodes of an episodes file were dropped (records with ``dropped``,
    which count in no mean)."""
    results: dict = {}
    keys = sorted({(r["task"], r["method"], r["mpp"]) for r in records})
    for task, method, mpp in keys:
        cell = [r for r in records if (r["task"], r["method"], r["mpp"]) == (task, method, mpp)]
        chosen = [r for r in cell if "dropped" not in r]
        entry = {
            "sr": house_averaged(chosen, "success"),
            "spl": house_averaged(chosen, "spl"),
            "spl_geodesic": house_averaged([_geodesic_spl(r) for r in chosen], "spl"),
            "episodes": len(chosen),
            "houses": len({r["house"] for r in chosen}),
        }
        if len(chosen) < len(cell):
            entry["dropped"] = len(cell) - len(chosen)
        results.setdefault(task, {}).setdefault(method, {})[mpp] = entry
    return results


def _geodesic_spl(record: dict) -> dict:
    """The record with its SPL taken against the geodesic distance as l."""
    shortest = record["geodesic_distance"]
    taken = max(shortest, record["path_length"])
    return {**record, "spl": float(record["success"]) * shortest / taken}


def markdown_table(results: dict, task: str, methods: list[str], mpps: list[str]) -> str:
    """SR and SPL per method per MPP, laid out like the paper's Tables II and III (and, for
    Task HD, whose drawings have no one MPP, like Table IV)."""
    header = "| Method | " + " | ".join(f"MPP = {m} SR | MPP = {m} SPL" for m in mpps) + " |"
    if task == "HD":
        header = "| Method | " + " | ".join("SR | SPL" for _ in mpps) + " |"
    rule = "|---|" + "---:|" * (2 * len(mpps))
    lines = [f"**{TASK_TITLES.get(task, task)}**", "", header, rule]
    for method in methods:
        cells = []
        for mpp in mpps:
            entry = results.get(task, {}).get(method, {}).get(mpp)
            cells += (
                ["-", "-"]
                if entry is None
                else [f"{100 * entry['sr']:.1f}%", f"{100 * entry['spl']:.1f}%"]
            )
        label = METHODS[method].label if method in METHODS else method
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
