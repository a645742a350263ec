"""The paper's evaluation (section V): what each of Tables II-IV runs, and the numbers it
reports (SR and SPL in percent, averaged over Gibson's test houses, 50 episodes each)."""

from __future__ import annotations

from dataclasses import dataclass

from cmn_taichi.config import DEFAULT_MPPS, HD_MPP


@dataclass(frozen=True)
class PaperTable:
    """One of the paper's tables: its task, the methods in its rows (in the paper's order),
    the MPPs of its columns, and its numbers, ``numbers[method][mpp] = (SR, SPL)`` [%]."""

    name: str
    title: str
    task: str
    methods: tuple[str, ...]
    mpps: tuple[float, ...]
    numbers: dict[str, dict[str, tuple[float, float]]]


def _columns(*cells: tuple[float, float]) -> dict[str, tuple[float, float]]:
    return {f"{mpp:g}": cell for mpp, cell in zip(DEFAULT_MPPS, cells, strict=True)}


PAPER_TABLES = {
    "II": PaperTable(
        "II",
        "Task CI: coarse-grid maps with image observations",
        "CI",
        ("rnd", "rmn", "mcse", "cmn"),
        DEFAULT_MPPS,
        {
            "rnd": _columns((10.7, 9.5), (10.7, 9.5), (10.7, 9.5)),
            "rmn": _columns((53.3, 45.8), (54.1, 11.4), (49.3, 11.3)),
            "mcse": _columns((78.9, 28.4), (76.9, 28.8), (70.0, 30.4)),
            "cmn": _columns((91.6, 50.7), (87.8, 51.2), (70.0, 37.7)),
        },
    ),
    "III": PaperTable(
        "III",
        "Task CG: coarse-grid maps with grid observations",
        "CG",
        ("rmn", "cmn"),
        DEFAULT_MPPS,
        {
            "rmn": _columns((70.4, 33.4), (63.0, 29.1), (57.8, 26.2)),
            "cmn": _columns((94.7, 58.0), (95.7, 57.3), (83.8, 51.9)),
        },
    ),
    "IV": PaperTable(
        "IV",
        "Task HD: hand-drawn maps with image observations",
        "HD",
        ("rmn", "cmn"),
        (HD_MPP,),  # the drawings have no one MPP: imported at cells of about HD_MPP
        {
            "rmn": {f"{HD_MPP:g}": (58.5, 23.8)},
            "cmn": {f"{HD_MPP:g}": (75.6, 36.5)},
        },
    ),
}
PAPER_EPISODES = 50  # per house and map (V-B)
PAPER_SPLIT = "test"  # Gibson's test houses; here the generated test split, 9 houses
