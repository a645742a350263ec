"""Results of an evaluation: per-episode records, the results object, the Markdown table; each
SR and SPL with its episode count and a 95 % interval."""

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


BOOTSTRAP_RESAMPLES = 2000
Z_95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def wilson(successes: int, n: int) -> list[float]:
    """Wilson's score interval (95 %) of a success rate of ``successes`` in ``n``."""
    p, z2 = successes / n, Z_95**2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z_95 * np.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return [float(max(0.0, centre - half)), float(min(1.0, centre + half))]


def interval(records: list[dict], key: str) -> list[float] | None:
    """A 95 % interval of the house-averaged mean of ``key`` (:func:`house_averaged`).

    Over several houses, a two-level percentile bootstrap: the houses resampled, and the
    episodes within each resampled house, so that both how houses differ and how few episodes
    each has widen it; for a success rate it is never narrower than Wilson's interval over the
    cell's episodes taken together (a bootstrap of all failures, or of houses that happen to
    agree, would shrink to a point). In one house, Wilson's interval for a success rate, and a
    bootstrap over the episodes for SPL. The resamples come from a fixed seed, so that a table
    is the same every time. None without records.
    """
    if not records:
        return None
    houses = sorted({r["house"] for r in records})
    pooled = wilson(sum(bool(r[key]) for r in records), len(records)) if key == "success" else None
    if len(houses) == 1 and pooled is not None:
        return pooled
    rng = np.random.default_rng(0)
    values = [np.array([float(r[key]) for r in records if r["house"] == h]) for h in houses]
    picks = rng.integers(0, len(houses), (BOOTSTRAP_RESAMPLES, len(houses)))
    means = np.empty(picks.shape)
    for h, episodes in enumerate(values):  # each pick of a house resamples its episodes anew
        where = picks == h
        draws = rng.integers(0, len(episodes), (int(where.sum()), len(episodes)))
        means[where] = episodes[draws].mean(axis=1)
    low, high = (float(v) for v in np.quantile(means.mean(axis=1), [0.025, 0.975]))
    if pooled is not None:
        low, high = min(low, pooled[0]), max(high, pooled[1])
    return [low, high]


def summarise(records: list[dict]) -> dict:
    """``results[task][method][mpp]`` = {sr, spl, sr_interval, spl_interval, episodes,
    houses}: house-averaged means with their 95 % intervals (:func:`interval`), and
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
            "sr_interval": interval(chosen, "success"),
            "spl_interval": interval(chosen, "spl"),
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
    Task HD, whose drawings have no one MPP, like Table IV), each with its 95 % interval in
    brackets, and the episodes (houses) behind each MPP's pair."""
    header = "| Method | " + " | ".join(f"MPP = {m} SR | MPP = {m} SPL | n" for m in mpps) + " |"
    if task == "HD":
        header = "| Method | " + " | ".join("SR | SPL | n" for _ in mpps) + " |"
    rule = "|---|" + "---:|" * (3 * len(mpps))
    lines = [f"**{TASK_TITLES.get(task, task)}**", "", header, rule]
    for method in methods:
        cells = []
        for mpp in mpps:
            cells += result_cells(results.get(task, {}).get(method, {}).get(mpp))
        label = METHODS[method].label if method in METHODS else method
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "95 % intervals in brackets; n: the episodes (houses) behind each pair."]
    return "\n".join(lines) + "\n"


def result_cells(entry: dict | None) -> list[str]:
    """One cell of a results table as its three columns: SR and SPL with their 95 % intervals,
    and the episodes (houses) behind them; "-", "-", "0" where no episode ran."""
    if entry is None:
        return ["-", "-", "0"]
    return [
        with_interval(entry["sr"], entry.get("sr_interval"), "%"),
        with_interval(entry["spl"], entry.get("spl_interval"), "%"),
        f"{entry['episodes']} ({entry['houses']})",
    ]


def with_interval(value: float, bounds: list[float] | None, unit: str = "") -> str:
    """``value`` in percent with its interval: "95.3% [91.2, 97.6]"."""
    text = f"{100 * value:.1f}{unit}"
    if bounds is None:
        return text
    return f"{text} [{100 * bounds[0]:.1f}, {100 * bounds[1]:.1f}]"
