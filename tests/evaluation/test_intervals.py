"""Every SR and SPL with its 95 % interval: Wilson's for a success rate in one house (SciPy's
the oracle), a bootstrap over houses where a cell averages houses (worked examples), and in the
tables that evaluate writes."""

import json

import numpy as np
import pytest
from scipy.stats import binomtest

from cmn_taichi.cli import main
from cmn_taichi.evaluation.report import interval, summarise, wilson


@pytest.mark.parametrize(("k", "n"), [(0, 5), (3, 10), (7, 10), (50, 50), (441, 450)])
def test_wilson_is_scipys(k, n):
    expected = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    np.testing.assert_allclose(wilson(k, n), [expected.low, expected.high], atol=1e-12)


def _records(per_house: dict[str, list[float]], key: str = "success") -> list[dict]:
    return [{"house": h, key: v} for h, values in per_house.items() for v in values]


def test_one_house_takes_wilson_for_sr():
    records = _records({"a": [1, 1, 0, 1]})
    assert interval(records, "success") == wilson(3, 4)


def test_a_bootstrap_over_houses_by_hand():
    """Two houses, SR 0 and 1 (each constant within): a resample of two houses averages 0, 0.5
    or 1 with chances 1/4, 1/2, 1/4, so its 2.5 % and 97.5 % quantiles are 0 and 1 (wider than
    Wilson's over the 5 episodes). Houses constant within and alike give a point."""
    assert interval(_records({"a": [0, 0, 0], "b": [1, 1]}), "success") == [0.0, 1.0]
    alike = _records({"a": [0.5, 0.5], "b": [0.5], "c": [0.5, 0.5]}, "spl")
    assert interval(alike, "spl") == pytest.approx([0.5, 0.5])


def test_few_episodes_widen_the_interval_even_where_houses_agree():
    """Three houses of SPL 1, 0 each average 0.5: resampling their episodes spreads it; and 15
    failures over three houses are never a point for SR but Wilson's 0 of 15 (SciPy's)."""
    low, high = interval(_records({h: [1.0, 0.0] for h in "abc"}, "spl"), "spl")
    assert low < 0.5 < high and high - low > 0.3
    failures = interval(_records({h: [0] * 5 for h in "abc"}), "success")
    expected = binomtest(0, 15).proportion_ci(confidence_level=0.95, method="wilson")
    np.testing.assert_allclose(failures, [expected.low, expected.high], atol=1e-12)


def test_intervals_hold_the_estimate_and_are_the_same_every_time():
    rng = np.random.default_rng(4)
    records = [
        {"house": f"h{h}", "task": "CG", "method": "cmn", "mpp": "0.5", "success": s, "spl": p,
         "geodesic_distance": 3.0, "path_length": 4.0}
        for h in range(5)
        for s, p in zip(rng.random(20) < 0.2 * (h + 1), rng.random(20), strict=True)
    ]  # fmt: skip
    cell = summarise(records)["CG"]["cmn"]["0.5"]
    assert cell["sr_interval"][0] < cell["sr"] < cell["sr_interval"][1]
    assert cell["spl_interval"][0] < cell["spl"] < cell["spl_interval"][1]
    assert summarise(records)["CG"]["cmn"]["0.5"] == cell


def test_evaluate_tables_show_intervals_and_counts(tmp_path, capsys, taichi_cpu):
    argv = ["evaluate", "--task", "CG", "--method", "rnd", "--mpp", "0.5", "--houses", "2"]
    assert main([*argv, "--episodes", "3", "--json", "--out", str(tmp_path)]) == 0
    cell = json.loads(capsys.readouterr().out)["results"]["CG"]["rnd"]["0.5"]
    table = (tmp_path / "table.md").read_text()
    low, high = (100 * v for v in cell["sr_interval"])
    assert f"{100 * cell['sr']:.1f}% [{low:.1f}, {high:.1f}]" in table
    assert "| 6 (2) |" in table
