"""scripts/robustness.py's report on worked examples: SR and SPL with their sampling errors,
SR's paired difference, and the record-for-record check that noise at scale 0 is CMN."""

import math

import pytest
from helpers import script_module


@pytest.fixture(scope="module")
def robustness():
    return script_module("robustness")


def _records(successes, spls, mpp="0.3"):
    return {
        (mpp, "test_00", i): {
            "success": s,
            "spl": p,
            "steps": 10 + i,
            "path_length": 1.5,
            "final_distance": 0.2 if s else 2.0,
        }
        for i, (s, p) in enumerate(zip(successes, spls, strict=True))
    }


def test_rates_errors_and_the_paired_difference_by_hand(robustness):
    """Base: 3 of 4 succeed; other: 2 of 4, the second episode lost. SR 0.5 with standard error
    sqrt(1/3 / 4); SPL mean 0.3; differences (0, -1, 0, 0): mean -0.25, standard deviation
    0.5, error 0.25."""
    base = _records([True, True, True, False], [0.5, 0.5, 0.5, 0.0])
    other = _records([True, False, True, False], [0.6, 0.0, 0.6, 0.0])
    row = robustness.summarise(base, other, "0.3")
    assert row["episodes"] == 4
    assert row["sr"][0] == 0.5 and row["sr"][1] == pytest.approx(math.sqrt(1 / 3 / 4))
    assert row["spl"][0] == pytest.approx(0.3)
    assert row["sr_difference"][0] == -0.25 and row["sr_difference"][1] == pytest.approx(0.25)


def test_identical_means_every_outcome_field_of_every_episode(robustness):
    base = _records([True, False], [0.5, 0.0])
    assert robustness.identical(base, {k: dict(v) for k, v in base.items()})
    longer = {k: dict(v) for k, v in base.items()}
    longer[("0.3", "test_00", 1)]["steps"] += 1
    assert not robustness.identical(base, longer)
    assert not robustness.identical(base, dict(list(base.items())[:1]))


def test_a_variant_missing_episodes_is_an_error(robustness):
    base = _records([True, False], [0.5, 0.0])
    with pytest.raises(SystemExit, match="missing"):
        robustness.summarise(base, dict(list(base.items())[:1]), "0.3")
