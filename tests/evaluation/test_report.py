"""The house-averaged tables on hand-worked records."""

import pytest

from cmn_taichi.evaluation.report import house_averaged, markdown_table, summarise


def _record(house, success, spl_value, method="cmn", mpp="0.3", geodesic=3.0, path=6.0):
    return {
        "task": "CG",
        "method": method,
        "mpp": mpp,
        "house": house,
        "success": success,
        "spl": spl_value,
        "geodesic_distance": geodesic,
        "path_length": path,
    }


def test_results_average_the_per_house_means():
    # house a: 1 of 1 episodes succeeds; house b: 1 of 3. Per house 1.0 and 1/3 -> SR 2/3,
    # not the episode mean 2/4.
    records = [_record("a", True, 0.5)] + [
        _record("b", s, v) for s, v in [(True, 0.9), (False, 0.0), (False, 0.0)]
    ]
    assert house_averaged(records, "success") == pytest.approx(2 / 3)
    results = summarise(records + [_record("a", False, 0.0, method="rnd")])
    entry = results["CG"]["cmn"]["0.3"]
    assert entry["sr"] == pytest.approx(2 / 3)
    assert entry["spl"] == pytest.approx((0.5 + 0.3) / 2)
    # against the geodesic l = 3 m, a 6 m path scores 0.5 (house a: 0.5; house b: 0.5 / 3)
    assert entry["spl_geodesic"] == pytest.approx((0.5 + 0.5 / 3) / 2)
    assert entry["episodes"] == 4 and entry["houses"] == 2
    table = markdown_table(results, "CG", ["rnd", "cmn"], ["0.3", "0.4"])
    lines = table.splitlines()
    assert lines[2].startswith("| Method | MPP = 0.3 SR | MPP = 0.3 SPL | n | MPP = 0.4 SR")
    # RND: 0 of 1 in one house, Wilson's [0, 0.793] (the SPL of one failure: a point)
    assert lines[4] == "| RND | 0.0% [0.0, 79.3] | 0.0% [0.0, 0.0] | 1 (1) | - | - | 0 |"
    # CMN: its intervals (test_intervals.py) in brackets, and the 4 episodes of 2 houses
    assert lines[5].startswith("| CMN | 66.7% [") and "| 40.0% [" in lines[5]
    assert lines[5].endswith("| 4 (2) | - | - | 0 |")
