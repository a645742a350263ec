"""The README's Python API examples run as written."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow  # 10 s: the examples' episodes of CMN, and two small experiments
def test_python_api_examples_run(taichi_cpu, capsys, tmp_path, monkeypatch):
    text = README.read_text()
    section = text[text.index("## Python API") : text.index("## The world the robot lives in")]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 5
    monkeypatch.chdir(tmp_path)  # the experiments write their run folders under runs/
    namespace: dict = {}
    try:
        for block in blocks:
            exec(compile(block, str(README), "exec"), namespace)
    finally:
        from cmn_taichi.evaluation.methods import METHODS

        METHODS.pop("left", None)  # the example's own method, registered for it alone
    assert namespace["env"].unwrapped.spec.id == "cmn_taichi/CoarseMapNav-v0"
    assert not namespace["running"].any()
    printed = capsys.readouterr().out
    sr = float(re.search(r"SR (\d\.\d+)", printed).group(1))
    assert sr >= 0.75  # CMN on the bundled test house (Task CG)
    # the run builder: the three methods on the same eight episodes
    reached = {m: int(n) for m, n in re.findall(r"^(cmn|rmn|rnd) (\d) of 8$", printed, re.M)}
    assert set(reached) == {"cmn", "rmn", "rnd"}
    assert reached["cmn"] >= 7 and reached["rnd"] <= 2
    # the experiments: the table written, and the method of one's own that never moves
    assert (tmp_path / "runs" / "sweep" / "table.md").read_text() in printed
    assert "left: SR 0.0" in printed
    assert float(re.search(r"CMN at MPP 0.5: SR ([\d.]+)", printed).group(1)) >= 0.5
