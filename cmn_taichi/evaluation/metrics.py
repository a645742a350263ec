"""Navigation metrics (paper V-B)."""

from __future__ import annotations

import numpy as np


def spl(success: bool, shortest_path_length: float, path_length: float) -> float:
    """Success weighted by Path Length of one episode: S * l / max(l, p).

    Anderson et al., "On Evaluation of Embodied Navigation Agents", 2018. ``l`` is the geodesic
    distance from start to goal [m], ``p`` the length of the path taken [m].
    """
    if not success:
        return 0.0
    return float(shortest_path_length / max(shortest_path_length, path_length))


def house_averaged(records: list[dict], key: str) -> float:
    """Mean over houses of the per-house mean of ``key``, as the paper reports (V-B)."""
    houses = sorted({r["house"] for r in records})
    if not houses:
        return float("nan")
    return float(np.mean([np.mean([r[key] for r in records if r["house"] == h]) for h in houses]))
