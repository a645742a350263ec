"""``python -m cmn_taichi reproduce``: the paper's tables beside ours, built on evaluate's run
folders (the same numbers as a separate evaluate run), resumed, and bad options refused."""

import json

import pytest

from cmn_taichi.cli import main
from cmn_taichi.evaluation import reproduction as reproduce_module
from cmn_taichi.evaluation.paper import PAPER_TABLES


@pytest.fixture()
def tiny(monkeypatch):
    """--quick made smaller still: one house, two episodes per map."""
    monkeypatch.setattr(reproduce_module, "QUICK_HOUSES", 1)
    monkeypatch.setattr(reproduce_module, "QUICK_EPISODES", 2)


def test_table_iii_beside_the_papers_and_as_evaluate_gives_it(tmp_path, tiny, capsys, taichi_cpu):
    out = tmp_path / "paper"
    argv = ["reproduce", "--quick", "--tables", "iii", "--seed", "3", "--out", str(out)]
    assert main([*argv, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    rows = report["tables"]["III"]["rows"]
    assert [(r["method"], r["mpp"]) for r in rows] == [
        (m, mpp) for m in ("rmn", "cmn") for mpp in ("0.3", "0.4", "0.5")
    ]
    results = json.loads((out / "table_III" / "results.json").read_text())["results"]["CG"]
    text = (out / "tables.md").read_text()
    for row in rows:
        ours = results[row["method"]][row["mpp"]]
        assert row["sr"] == pytest.approx(100 * ours["sr"], abs=0.05)
        assert row["episodes"] == ours["episodes"] == 2 and row["houses"] == 1
        paper = PAPER_TABLES["III"].numbers[row["method"]][row["mpp"]]
        assert (row["paper_sr"], row["paper_spl"]) == paper
        line = f"| {row['mpp']} | {row['sr']:.1f} | {paper[0]:.1f} | {row['sr'] - paper[0]:+.1f} |"
        assert line in text
    assert "Its jobs took" in text and "Wall-clock time" in text

    # the same numbers, byte for byte, as evaluate's own run of the table
    alone = tmp_path / "alone"
    evaluate = ["evaluate", "--task", "CG", "--method", "rmn,cmn", "--split", "test"]
    evaluate += ["--houses", "1", "--episodes", "2", "--seed", "3", "--out", str(alone)]
    assert main(evaluate) == 0
    for name in ("episodes.jsonl", "results.json"):
        assert (alone / name).read_bytes() == (out / "table_III" / name).read_bytes()

    # rerun, a finished reproduction runs nothing and keeps its records
    records = (out / "table_III" / "episodes.jsonl").read_bytes()
    capsys.readouterr()
    assert main(argv) == 0
    assert "reproduce" not in capsys.readouterr().err.replace("reproduce: 100%", "")
    assert (out / "table_III" / "episodes.jsonl").read_bytes() == records

    # the paper's size in the same folder is another run: refused unless --force
    assert main(["reproduce", "--tables", "III", "--seed", "3", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--tables", "II,V"], "unknown table V"),
        (["--workers", "2", "--ray"], "drop --workers"),
    ],
)
def test_bad_options_are_one_error_line(tmp_path, capsys, argv, message):
    assert main(["reproduce", *argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_a_folder_holding_something_else_is_refused(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["reproduce", "--quick", "--out", str(tmp_path)]) == 2
    assert "holds no reproduction" in capsys.readouterr().err
    assert (tmp_path / "notes.txt").read_text() == "mine"
