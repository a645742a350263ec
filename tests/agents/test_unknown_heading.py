"""CMN not told its heading (``--heading unknown``): the navigator counts its turns, hands the
(cell, heading) localizer its egocentric observations and plans from the most probable (cell,
heading); methods that need the heading are refused; a run with it goes end to end."""

import json

import numpy as np
import pytest
from helpers import CORRIDOR, CORRIDOR_MAP, corridor_observations

from cmn_taichi.actions import EAST, MOVE_FORWARD, STEP, TURN_LEFT, TURN_RIGHT
from cmn_taichi.cli import main
from cmn_taichi.config import AgentConfig, EnvConfig, RunConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import make_agent

BLIND = RunConfig(env=EnvConfig(heading="unknown"), agent=AgentConfig(likelihood="exact"))


def test_a_blind_robot_finds_its_heading_at_a_dead_end_and_walks_the_corridor(taichi_cpu):
    """Worked by hand on the corridor: the robot stands at the east dead end (1, 4) facing
    east, and the goal is the west end (1, 1). Its first crop (walls ahead and on both sides)
    fits only (1, 4) facing east, so it turns about (two turns) and walks three cells west.
    The world is stepped here by hand: a turn changes the true heading, a step moves one cell
    where the next is free. After every observation the estimate is the true (cell, heading)."""
    agent = make_agent("cmn", BLIND)
    agent.reset(CORRIDOR_MAP, 1)
    agent.start(np.array([0]), np.array([[1, 1]]), [np.random.default_rng(0)])
    cell, heading = (1, 4), EAST
    taken = []
    for _ in range(12):
        observations, _ = corridor_observations([cell], [heading])
        del observations["heading"]  # not told
        observations["bump"] = np.array([0])
        action = int(agent.act(observations, np.array([True]))[0])
        assert tuple(agent.estimates[0]) == cell
        assert agent.localizer.headings[0] == heading
        taken.append(action)
        if action == MOVE_FORWARD:
            ahead = (cell[0] + STEP[heading][0], cell[1] + STEP[heading][1])
            cell = ahead if CORRIDOR[ahead] == 0 else cell
        else:
            heading = (heading + (1 if action == TURN_LEFT else -1)) % 4
        if cell == (1, 1):
            break
    assert cell == (1, 1)
    assert taken[:2] in ([TURN_LEFT] * 2, [TURN_RIGHT] * 2)
    assert taken[2:] == [MOVE_FORWARD] * 3


@pytest.mark.parametrize("name", ["rmn", "rmn-matched", "mcse"])
def test_methods_that_need_the_heading_are_refused(name):
    with pytest.raises(CmnError, match="needs the robot's heading"):
        make_agent(name, BLIND)


def test_evaluate_runs_blind_and_records_it(tmp_path, capsys):
    """Task CG on one house, heading unknown: the run records the option, every episode ends,
    and rmn is refused in one error line before anything runs."""
    base = ["evaluate", "--task", "CG", "--houses", "1", "--mpp", "0.3", "--episodes", "4"]
    out = tmp_path / "blind"
    assert (
        main([*base, "--method", "cmn", "--heading", "unknown", "--out", str(out), "--json"]) == 0
    )
    run = json.loads((out / "run.json").read_text())
    assert run["heading"] == "unknown"
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 4 and all(0 < r["steps"] <= 500 for r in records)
    capsys.readouterr()
    refused = tmp_path / "refused"
    code = main([*base, "--method", "rmn", "--heading", "unknown", "--out", str(refused)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("error:") == 1 and "Traceback" not in err
    assert "rmn needs the robot's heading" in err
    assert not refused.exists()
