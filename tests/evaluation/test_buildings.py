"""The buildings table: each (task, band) part is the evaluation the module says (the office
test split, the four methods, MPP 0.3 and 0.5, trips in the band, the scaled horizon), its
folders are laid out by task and band, and buildings.md shows every cell, a missing one as
such. (The runs themselves are evaluations, tested as such; `reproduce --tables buildings
--quick` takes about ten minutes here.)"""

from pathlib import Path

import pytest

from cmn_taichi.evaluation.buildings import BANDS, MPPS, Buildings, markdown


def test_each_part_is_an_evaluation_of_its_band_with_the_scaled_horizon():
    buildings = Buildings(Path("b"), ("CG", "CI"), quick=True, seed=3)
    parts = buildings.folders()
    assert [(t, b, f.name) for t, b, f in parts] == [
        (t, b, f"{t}_{b}") for t in ("CG", "CI") for b in ("near", "mid", "far")
    ]
    for task, band, _ in parts:
        spec = buildings.spec(task, band)
        assert (spec.task, spec.split, spec.seed) == (task, "office_test", 3)
        assert spec.methods == ("rnd", "rmn", "mcse", "cmn") and spec.mpps == (0.3, 0.5)
        assert (spec.houses, spec.episodes) == (3, 3)
        env = spec.run.env
        assert env.geodesic_range == BANDS[band] and env.horizon_scale == 13.0
        # a 40 m trip gets 13 x 40 / 0.15 = 3,467 steps; a 3 m one the paper's 500
        assert (env.episode_horizon(40.0), env.episode_horizon(3.0)) == (3467, 500)
    full = Buildings(Path("b")).spec("CG", "far")
    assert (full.houses, full.episodes) == (None, 10)


def test_the_table_shows_every_cell_and_a_missing_one_as_such():
    entry = {"sr": 0.5, "spl": 0.25, "sr_interval": [0.2, 0.8], "spl_interval": [0.1, 0.4],
             "episodes": 90, "houses": 9}  # fmt: skip
    results = {"CG": {"near": {"cmn": {"0.3": entry}}}}
    text = markdown(results, 125.0, quick=False)
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert rows[0].startswith("| Method | trips | MPP 0.3 SR")
    assert len(rows) == 1 + 4 * len(BANDS)  # the header, then every method in every band
    assert "| CMN | near | 50.0% [20.0, 80.0] | 25.0% [10.0, 40.0] | 90 (9) | - | - | 0 |" in text
    assert "| RND | far | - | - | 0 | - | - | 0 |" in text
    assert "2 min 5 s" in text and len(MPPS) == 2


@pytest.mark.parametrize("tables", ["buildings,II", "II,buildings"])
def test_buildings_run_alone(tables, tmp_path, capsys):
    from cmn_taichi.cli import main

    assert main(["reproduce", "--tables", tables, "--out", str(tmp_path / "r")]) == 2
    assert "or buildings, alone" in capsys.readouterr().err
