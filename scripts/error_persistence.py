"""How persistent the local-occupancy predictor's errors are along CMN's own Task CI episodes.

Each step, the prediction (32 x 32, rounded, in the map frame) is read as the 3 x 3 cells it
covers (a cell is predicted occupied where most of its pixels are) and compared with the coarse
map's cells around the robot's true cell. An error is a (world cell, step) that the prediction
gets wrong. If errors were independent from step to step, a cell wrong at one step would be
wrong at the next as often as any cell is wrong; the filter would average them out. The script
prints, per MPP, the error rate, P(wrong at t + 1 | wrong at t) and P(wrong at t + 1 | right at
t) for the same world cell seen at both steps (split by what the step did: a forward step that
stayed in the robot's cell, a turn, a step into another cell), and how many consecutive steps an
error lasts.

Two ways of changing the errors can be put in the predictor's place (``--prediction``):
``mirror-average``, each prediction averaged with that of the mirrored panorama, flipped back
(the consistency of a view and its mirror: fewer errors, but the same ones from step to step),
and ``dropout-sample``, the network's dropout left on, so that each step's prediction is one
sample of it (errors less persistent, but more of them).

    python scripts/error_persistence.py [--mpp 0.4,0.5] [--split val] [--episodes 20]
        [--houses 3] [--models DIR] [--seed 0] [--prediction as-trained] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
from collections import defaultdict

import numpy as np

from cmn_taichi.filter.upsampling import PREDICTION_SIZE

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

CELLS = 3  # the prediction covers the 3 x 3 cells around the robot


def predicted_cells(prediction: np.ndarray) -> np.ndarray:
    """(32, 32) prediction in the map frame -> (3, 3) bool: a cell is occupied where most of
    the rounded pixels whose centres lie in it are."""
    size = prediction.shape[0]
    index = np.minimum(((np.arange(size) + 0.5) * CELLS / size).astype(int), CELLS - 1)
    rounded = np.round(prediction)
    cells = np.zeros((CELLS, CELLS))
    counts = np.zeros((CELLS, CELLS))
    np.add.at(cells, (index[:, None], index[None, :]), rounded)
    np.add.at(counts, (index[:, None], index[None, :]), 1)
    return cells / counts > 0.5


class ChangedPrediction:
    """An occupancy source of Task CI whose predictions :meth:`predict` makes (egocentric),
    turned into the map frame by the heading."""

    last = np.zeros((0, PREDICTION_SIZE, PREDICTION_SIZE), np.float32)

    def predict(self, panoramas: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, observations, active):
        from cmn_taichi.actions import egocentric_to_map

        panoramas = observations["panorama"]
        if len(self.last) != len(panoramas):
            self.last = np.zeros((len(panoramas), PREDICTION_SIZE, PREDICTION_SIZE), np.float32)
        chosen = np.flatnonzero(active)
        if chosen.size:
            headings = np.asarray(observations["heading"], np.int64)[chosen]
            self.last[chosen] = egocentric_to_map(self.predict(panoramas[chosen]), headings)
        return self.last.copy()


class MirrorAverage(ChangedPrediction):
    """Each prediction averaged with that of the mirrored panorama, flipped back."""

    def __init__(self, model) -> None:
        from cmn_taichi.perception.inference import Predictor

        self.predictor = Predictor(model)

    def predict(self, panoramas: np.ndarray) -> np.ndarray:
        from cmn_taichi.perception.training import mirror_panoramas

        mirrored = self.predictor(np.ascontiguousarray(mirror_panoramas(panoramas)))
        return (self.predictor(panoramas) + mirrored[..., ::-1]) / 2


class DropoutSample(ChangedPrediction):
    """The network with its dropout left on (torch, seeded): one sample of it per step."""

    def __init__(self, model, seed: int) -> None:
        import torch

        torch.manual_seed(seed)
        self.model = model.eval()
        for module in self.model.modules():
            if isinstance(module, torch.nn.Dropout):
                module.train()

    def predict(self, panoramas: np.ndarray) -> np.ndarray:
        import torch

        from cmn_taichi.perception.model import to_input

        with torch.inference_mode():
            return torch.sigmoid(self.model(to_input(panoramas))).numpy()


class Recording:
    """Wraps an occupancy source: every active slot's prediction, with the robot's true cell
    and heading at that step, appended to the slot's current episode."""

    def __init__(self, inner, run) -> None:
        self.inner, self.run = inner, run
        self.episode = {}  # slot -> index of the episode it runs
        self.steps: dict[int, list[tuple]] = defaultdict(list)

    def __call__(self, observations, active):
        from cmn_taichi.maps.coarse import robot_cells

        out = self.inner(observations, active)
        poses = self.run.env.sim.poses()
        spec = self.run.env.coarse_map.spec
        cells = robot_cells(spec, poses[:, :2])
        for slot in np.flatnonzero(active):
            entry = (tuple(cells[slot]), int(poses[slot, 2]), predicted_cells(out[slot]))
            self.steps[self.episode[int(slot)]].append(entry)
        return out

    # the runner's recorder protocol: which episode each slot starts
    def reset(self, count: int) -> None:
        pass

    def begin(self, episodes, slots, observations, info, agent) -> None:
        for e, s in zip(episodes, slots, strict=True):
            self.episode[int(s)] = int(e)

    def record(self, *args) -> None:
        pass


def errors_of(steps: list[tuple], grid: np.ndarray) -> list[tuple[dict, tuple]]:
    """Each step's wrong world cells {cell: wrong} over its 3 x 3 window, with its pose."""
    rows, cols = grid.shape
    out = []
    for cell, heading, predicted in steps:
        wrong = {}
        for dr in range(CELLS):
            for dc in range(CELLS):
                r, c = cell[0] + dr - 1, cell[1] + dc - 1
                truth = bool(grid[r, c]) if 0 <= r < rows and 0 <= c < cols else True
                wrong[(r, c)] = bool(predicted[dr, dc]) != truth
        out.append((wrong, (cell, heading)))
    return out


def summarise(per_episode: list[list[tuple[dict, tuple]]]) -> dict:
    counts = defaultdict(lambda: np.zeros((2, 2), np.int64))  # kind -> [wrong at t, at t + 1]
    seen = wrong_total = 0
    runs: list[int] = []
    for steps in per_episode:
        current: dict = {}
        for t, (wrong, pose) in enumerate(steps):
            seen += len(wrong)
            wrong_total += sum(wrong.values())
            ended = [c for c in current if not wrong.get(c, False)]
            runs += [current.pop(c) for c in ended]
            for c, w in wrong.items():
                if w:
                    current[c] = current.get(c, 0) + 1
            if t == 0:
                continue
            before, last = steps[t - 1]
            kind = "same cell" if last == pose else ("turned" if last[0] == pose[0] else "new cell")
            for c, w in wrong.items():
                if c in before:
                    counts[kind][int(before[c]), int(w)] += 1
                    counts["all"][int(before[c]), int(w)] += 1
        runs += list(current.values())
    result = {"cell_steps": seen, "error_rate": wrong_total / max(seen, 1)}
    for kind, table in counts.items():
        result[kind] = {
            "pairs": int(table.sum()),
            "p_wrong_after_wrong": float(table[1, 1] / max(table[1].sum(), 1)),
            "p_wrong_after_right": float(table[0, 1] / max(table[0].sum(), 1)),
        }
    result["mean_error_run"] = float(np.mean(runs)) if runs else 0.0
    result["errors_lasting_3_or_more"] = float(np.mean(np.array(runs) >= 3)) if runs else 0.0
    return result


def measure(args: argparse.Namespace, mpp: float) -> dict:
    from cmn_taichi.evaluation.runs import build_run, episode_set
    from cmn_taichi.perception.checkpoint import for_map
    from cmn_taichi.scene.houses import house_names
    from cmn_taichi.sim.world import load_world

    per_episode = []
    successes = []
    for name in house_names(args.split)[: args.houses]:
        world = load_world(name)
        episodes = episode_set(world, "CI", mpp, args.episodes, args.seed)
        run = build_run(
            world, "CI", "cmn", mpp, episodes=episodes, seed=args.seed, models=args.model
        )
        source = run.agent.occupancy
        if args.prediction == "mirror-average":
            source = MirrorAverage(for_map(mpp, args.model).model)
        elif args.prediction == "dropout-sample":
            source = DropoutSample(for_map(mpp, args.model).model, args.seed)
        recording = Recording(source, run)
        run.agent.occupancy = recording
        results = run.run([recording])
        successes += [r.success for r in results]
        grid = run.env.coarse_map.grid
        per_episode += [errors_of(recording.steps[e], grid) for e in sorted(recording.steps)]
    summary = summarise(per_episode)
    summary["sr"] = float(np.mean(successes))
    summary["episodes"] = len(successes)
    summary["successes"] = [bool(s) for s in successes]  # episode by episode, for pairing
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mpp", default="0.4,0.5")
    parser.add_argument("--split", default="val", choices=("train", "val", "test"))
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--houses", type=int, default=3)
    parser.add_argument(
        "--model", default=None, help="a checkpoint or a folder of them (default bundled)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--prediction",
        choices=("as-trained", "mirror-average", "dropout-sample"),
        default="as-trained",
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from cmn_taichi.runtime import init_taichi

    init_taichi("cpu")
    report = {mpp: measure(args, float(mpp)) for mpp in args.mpp.split(",")}
    if args.json:
        print(json.dumps(report, indent=2))
        return
    for mpp, r in report.items():
        print(
            f"MPP {mpp}: {r['episodes']} episodes (CMN SR {100 * r['sr']:.1f}%), "
            f"{r['cell_steps']} cell-steps, cell error rate {100 * r['error_rate']:.1f}%"
        )
        for kind in ("all", "same cell", "turned", "new cell"):
            if kind in r:
                k = r[kind]
                ratio = k["p_wrong_after_wrong"] / max(k["p_wrong_after_right"], 1e-9)
                print(
                    f"  {kind:>9}: {k['pairs']:>7} pairs, P(wrong | wrong before) "
                    f"{100 * k['p_wrong_after_wrong']:5.1f}%, P(wrong | right before) "
                    f"{100 * k['p_wrong_after_right']:4.1f}% (x{ratio:.1f})"
                )
        print(
            f"  an error lasts {r['mean_error_run']:.1f} steps on average; "
            f"{100 * r['errors_lasting_3_or_more']:.0f}% last 3 steps or more"
        )


if __name__ == "__main__":
    main()
