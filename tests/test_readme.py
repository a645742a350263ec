"""The README's Python API examples run as written."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow  # 5-6 s: the examples' episodes of CMN
def test_python_api_examples_run(taichi_cpu, capsys):
    text = README.read_text()
    section = text[text.index("## Python API") : text.index("## The world the robot lives in")]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 3
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)
    assert namespace["env"].unwrapped.spec.id == "cmn_taichi/CoarseMapNav-v0"
    assert not namespace["running"].any()
    printed = capsys.readouterr().out
    sr = float(re.search(r"SR (\d\.\d+)", printed).group(1))
    assert sr >= 0.75  # CMN on the bundled test house (Task CG)
    # the run builder: the three methods on the same eight episodes
    reached = {m: int(n) for m, n in re.findall(r"^(cmn|rmn|rnd) (\d) of 8$", printed, re.M)}
    assert set(reached) == {"cmn", "rmn", "rnd"}
    assert reached["cmn"] >= 7 and reached["rnd"] <= 2
