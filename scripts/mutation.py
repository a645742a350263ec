"""Mutation testing: put small, realistic bugs into the core one at a time and check that the
test suite notices each.

    python scripts/mutation.py [--only NAME,...] [--json]

Each mutant replaces one snippet of one source file (the snippet must occur exactly once, so a
mutant whose code has moved on is reported ``stale`` instead of silently passing) in a copy of
the repository, and runs the tests that cover that code with ``pytest -x``. A mutant is
``killed`` when a test fails, ``survived`` when all pass. Every bug of issue 13 is in the set,
and two of each kind of bug that issue 24 found the tests missed.
It takes several minutes; CI does not run it, and changes to the core should.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COPIED = ("cmn_taichi", "tests", "meshes", "pyproject.toml", "setup.cfg", "README.md")


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]


SIM = ("tests/sim", "tests/agents", "tests/evaluation")
FILTER = ("tests/filter", "tests/agents")
MAPS = ("tests/maps", "tests/sim")
# Issue 24's mutants: the test file written for them first, then no folder that holds it
# (pytest would collect that folder's files in name order, and -x report whichever failed first)
MODEL_INPUT = ("tests/perception/test_model_input.py",)
TURNS = ("tests/filter/test_turns_leave_belief.py", "tests/agents")
GEODESIC = ("tests/scene/test_geodesic_by_hand.py", "tests/scene/test_geodesic.py", "tests/sim")
EPISODE_RULES = ("tests/sim/test_episode_rules.py", "tests/agents", "tests/evaluation")
PAD = ("tests/maps/test_pad_style.py", "tests/maps")

MUTANTS = (
    # --- the bugs of issue 13
    Mutant(
        "crop turned the wrong way for heading west",
        "cmn_taichi/actions.py",
        "return _rotate(local, heading, lambda h: NORTH - h)",
        "return _rotate(local, heading, lambda h: 1 if h == WEST else NORTH - h)",
        SIM,
    ),
    Mutant(
        "coarse map's occupied border not forced",
        "cmn_taichi/maps/coarse.py",
        "grid[:b, :] = grid[-b:, :] = grid[:, :b] = grid[:, -b:] = 1",
        "pass",
        MAPS,
    ),
    Mutant(
        "outside the map observed as free",
        "cmn_taichi/sim/sensors.py",
        "self._padded = np.pad(coarse_map.grid, size // 2, constant_values=1)",
        "self._padded = np.pad(coarse_map.grid, size // 2, constant_values=0)",
        SIM,
    ),
    Mutant(
        "belief never restarts when the estimate reaches the goal cell",
        "cmn_taichi/agents/navigator.py",
        "self.localizer.restart(np.array(lost, dtype=np.int64))",
        "self.localizer.restart(np.array([], dtype=np.int64))",
        SIM,
    ),
    Mutant(
        "rmn-matched: observation not upsampled",
        "cmn_taichi/agents/localizer.py",
        "local_occupancy = self._upsampled(np.asarray(local_occupancy))",
        "local_occupancy = np.asarray(local_occupancy)",
        FILTER,
    ),
    Mutant(
        "RMN draws p ~ U[0, 1] instead of p = 1",
        "cmn_taichi/agents/localizer.py",
        "p[b] = self._rng(b).uniform(0.0, 1.0) if self.noisy else 1.0",
        "p[b] = self._rng(b).uniform(0.0, 1.0) if True else 1.0",
        FILTER,
    ),
    Mutant(
        "episodes: coarse-map reachability check dropped",
        "cmn_taichi/sim/episodes.py",
        "return bool(labels[0] > 0 and labels[0] == labels[1])",
        "return True",
        SIM,
    ),
    Mutant(
        "episode seeds ignore the MPP",
        "cmn_taichi/evaluation/seeds.py",
        "zlib.crc32(house.encode()), int(round(mpp * 1000))])",
        "zlib.crc32(house.encode())])",
        ("tests/evaluation", "tests/cli/test_evaluate_cli.py"),
    ),
    Mutant(
        "w_obs and w_trans defaults swapped",
        "cmn_taichi/config.py",
        "w_obs: float = 2.0  # weight of the measurement log-likelihood in eq. 3\n"
        "    w_trans: float = 1.0",
        "w_obs: float = 1.0  # weight of the measurement log-likelihood in eq. 3\n"
        "    w_trans: float = 2.0",
        FILTER,
    ),
    Mutant(
        "CMN with p = 1",
        "cmn_taichi/agents/localizer.py",
        "p[b] = self._rng(b).uniform(0.0, 1.0) if self.noisy else 1.0",
        "p[b] = 1.0 if self.noisy else 1.0",
        FILTER,
    ),
    Mutant(
        "north and south swapped in the step table",
        "cmn_taichi/actions.py",
        "STEP = np.array([(0, 1), (-1, 0), (0, -1), (1, 0)], dtype=np.int64)",
        "STEP = np.array([(0, 1), (1, 0), (0, -1), (-1, 0)], dtype=np.int64)",
        FILTER,
    ),
    # --- the authors' RMN and protocol
    Mutant(
        "RMN threshold 0.5 instead of 0.8",
        "cmn_taichi/maps/rescale.py",
        "RMN_OCCUPIED_AT = 0.8",
        "RMN_OCCUPIED_AT = 0.5",
        ("tests/maps", "tests/agents"),
    ),
    Mutant(
        "exact-match score 1.0 / 0.0",
        "cmn_taichi/filter/bayes.py",
        "EXACT_MATCH, MISMATCH = 1.01, 0.01",
        "EXACT_MATCH, MISMATCH = 1.0, 0.0",
        FILTER,
    ),
    Mutant(
        "SPL without max(l, p)",
        "cmn_taichi/sim/measures.py",
        "shortest / np.maximum(np.maximum(shortest, taken), 1e-12)",
        "shortest / np.maximum(taken, 1e-12)",
        SIM,
    ),
    Mutant(
        "point sampling at the cell's corner, not its centre",
        "cmn_taichi/maps/coarse.py",
        "origin_x=float(ax - (border + 0.5) * meters_per_cell),",
        "origin_x=float(ax - border * meters_per_cell),",
        MAPS,
    ),
    Mutant(
        "area rule: at least, not more than, the threshold",
        "cmn_taichi/maps/coarse.py",
        "grid = (fraction > config.occupancy_threshold).astype(np.uint8)",
        "grid = (fraction >= config.occupancy_threshold - 0.2).astype(np.uint8)",
        MAPS,
    ),
    Mutant(
        "forward step blocked instead of sliding",
        "cmn_taichi/sim/motion.py",
        "if not self.config.sliding or blocked.size == 0:",
        "if True:",
        SIM,
    ),
    # --- filter, planning, metrics
    Mutant(
        "exact match accepts any crop",
        "cmn_taichi/filter/bayes.py",
        "EXACT_TOLERANCE = 1e-6",
        "EXACT_TOLERANCE = 1.0",
        FILTER,
    ),
    Mutant(
        "egocentric prediction turned into the map frame the wrong way",
        "cmn_taichi/actions.py",
        "return _rotate(local, heading, lambda h: h - NORTH)",
        "return _rotate(local, heading, lambda h: NORTH - h)",
        FILTER,
    ),
    Mutant(
        "tree planner prefers the last of tied leaves",
        "cmn_taichi/planning/tree_planner.py",
        "better = score > best + 1e-9",
        "better = score >= best - 1e-9",
        ("tests/planning", "tests/agents"),
    ),
    Mutant(
        "geodesic distance without knight moves",
        "cmn_taichi/scene/geodesic.py",
        "    (1, 2, ((0, 1), (1, 1))),\n",
        "",
        ("tests/scene/test_geodesic.py", "tests/sim"),
    ),
    Mutant(
        "success strictly inside the goal radius, checked before the step",
        "cmn_taichi/sim/simulator.py",
        "success = self.distance_to_goal()[indices] <= self.config.goal_radius",
        "success = self.distance_to_goal()[indices] < self.config.goal_radius - 0.1",
        SIM,
    ),
    Mutant(
        "world to cell rounds instead of flooring",
        "cmn_taichi/grid.py",
        "    floor = np.floor(coordinate)\n",
        "    floor = np.round(coordinate)\n",
        ("tests/test_grid.py", "tests/maps"),
    ),
    # --- meshes, runs and data
    Mutant(
        "up axis by flat area alone, without the storey height",
        "cmn_taichi/scene/loading.py",
        "    if storey:\n",
        "    if False:\n",
        ("tests/scene/test_loading.py",),
    ),
    Mutant(
        "a floor needs no headroom (roofs and wall tops taken)",
        "cmn_taichi/scene/navigable.py",
        "keep = (z <= top - headroom) & (area > 0)",
        "keep = area > 0",
        (
            "tests/scene/test_loading.py",
            "tests/scene/test_navigable.py",
            "tests/scene/test_storeys_and_floors.py",
        ),
    ),
    Mutant(
        "walls under a floor's edge taken for walls beside a table top (issue 39)",
        "cmn_taichi/scene/navigable.py",
        "beside = ~_under(surface, sides.mean(axis=1)[:, :2])",
        "beside = np.ones(len(sides), bool)",
        ("tests/scene/test_storeys_and_floors.py",),
    ),
    Mutant(
        "walls beside a table top taken for walls under it (issue 39)",
        "cmn_taichi/scene/navigable.py",
        "WALL_REACH = 0.5\n",
        "WALL_REACH = 2.0\n",
        ("tests/scene/test_storeys_and_floors.py",),
    ),
    Mutant(
        "far-off houses not recentred",
        "cmn_taichi/scene/loading.py",
        "if np.abs(xyz).max() > RECENTRE_BEYOND:",
        "if False:",
        ("tests/scene/test_loading.py",),
    ),
    Mutant(
        "a coarse map with no free cell accepted",
        "cmn_taichi/maps/coarse.py",
        "    if grid.all():\n",
        "    if False:\n",
        ("tests/maps/test_coarse.py",),
    ),
    Mutant(
        "run records without the inputs' hashes",
        "cmn_taichi/evaluation/experiment.py",
        'settings["inputs"] = input_digests(spec, [h.world for h in self.houses])',
        'settings["inputs"] = {}',
        ("tests/cli/test_evaluate_cli.py",),
    ),
    Mutant(
        "dataset shards drawn from one seed",
        "cmn_taichi/perception/dataset.py",
        '[manifest["seed"], split, int(round(manifest["mpp"] * 1000)), index]',
        '[manifest["seed"], split, int(round(manifest["mpp"] * 1000)), 0]',
        ("tests/perception",),
    ),
    Mutant(
        "floors running under the walls",
        "cmn_taichi/scene/layout.py",
        "floor[k] += sign * (dims.inner_wall if shared else dims.outer_wall) / 2",
        "floor[k] += 0.0",
        ("tests/scene/test_house_connectivity.py", "tests/scene/test_houses.py"),
    ),
    Mutant(
        "ROS maps: negate ignored",
        "cmn_taichi/maps/ros.py",
        "    if negate:\n        value = 255.0 - value",
        "    if False:\n        value = 255.0 - value",
        ("tests/maps",),
    ),
    # --- the local-occupancy predictor and Task CI
    Mutant(
        "mirrored panoramas keep left and right",
        "cmn_taichi/perception/training.py",
        "return panoramas[:, [0, 3, 2, 1], :, ::-1]",
        "return panoramas[:, :, :, ::-1]",
        ("tests/perception",),
    ),
    Mutant(
        "the prediction left in the robot's frame",
        "cmn_taichi/agents/occupancy.py",
        "self.last[chosen] = egocentric_to_map(predicted, headings[chosen])",
        "self.last[chosen] = predicted",
        ("tests/perception", "tests/evaluation"),
    ),
    Mutant(
        "MCSE particles moved by the step times their scale",
        "cmn_taichi/filter/particle_kernels.py",
        "along = step / scale * (1.0 + along_noise * noise[1])",
        "along = step * scale * (1.0 + along_noise * noise[1])",
        FILTER,
    ),
    Mutant(
        "MCSE particles walk into walls",
        "cmn_taichi/filter/particle_kernels.py",
        "if _cell_is_free(coarse_map, row, col):",
        "if True:",
        FILTER,
    ),
    Mutant(
        "MCSE weights not tempered by w_obs",
        "cmn_taichi/filter/particle_kernels.py",
        "factor = ti.pow(ti.max(lik, LOG_FLOOR), w_obs)",
        "factor = ti.max(lik, LOG_FLOOR)",
        FILTER,
    ),
    Mutant(
        "MCSE resampling pointers not spread",
        "cmn_taichi/filter/particle_kernels.py",
        "pointer = (u + i) / count * total",
        "pointer = u * total",
        FILTER,
    ),
    Mutant(
        "predicted maps thresholded at 0.4, not rounded",
        "cmn_taichi/filter/kernels.py",
        "rounded = pack_pixels(np.round(np.asarray(prediction, dtype=np.float32)) > 0.5)",
        "rounded = pack_pixels(np.asarray(prediction, dtype=np.float32) > 0.4)",
        FILTER,
    ),
    Mutant(
        "crop codes read transposed",
        "cmn_taichi/filter/kernels.py",
        "<< (i * n + j)",
        "<< (j * n + i)",
        FILTER,
    ),
    Mutant(
        "the last epoch kept, not the best",
        "cmn_taichi/perception/training.py",
        'if state["best"] is None or scores["accuracy"] > state["best"]["val_accuracy"]:',
        "if True:",
        ("tests/perception",),
    ),
    Mutant(
        "a checkpoint of any MPP accepted",
        "cmn_taichi/perception/checkpoint.py",
        "if abs(self.mpp - mpp) > MPP_TOLERANCE:",
        "if False:",
        ("tests/perception",),
    ),
    Mutant(
        "each step recorded with the pose after it",
        "cmn_taichi/evaluation/recorders.py",
        "            x, y, heading = self._poses[e]",
        '            x, y, heading = info["pose"][b]',
        ("tests/evaluation", "tests/cli/test_navigate_cli.py"),
    ),
    Mutant(
        "a given goal cell taken as (column, row)",
        "cmn_taichi/cli/navigate.py",
        'row, col = (int(v) for v in args.goal_cell.split(","))',
        'col, row = (int(v) for v in args.goal_cell.split(","))',
        ("tests/cli/test_navigate_cli.py",),
    ),
    # --- issue 20: episodes that do not depend on their batch
    Mutant(
        "every episode of a run draws from one shared generator",
        "cmn_taichi/evaluation/runs.py",
        "    rngs = agent_streams(seed, world.name, mpp, name, indices)\n",
        "    rngs = agent_streams(seed, world.name, mpp, name, [0]) * len(episodes)\n",
        ("tests/evaluation",),
    ),
    Mutant(
        "a new episode keeps its slot's old belief",
        "cmn_taichi/agents/localizer.py",
        "        self.filter.reset(np.asarray(slots, dtype=np.int64))\n",
        "        pass\n",
        ("tests/evaluation", "tests/agents"),
    ),
    # --- issue 24: kinds of bug the tests missed, two of each
    Mutant(
        "panoramas fed 0-255, not 0-1",
        "cmn_taichi/perception/model.py",
        "x = x.permute(0, 1, 4, 2, 3).float().div_(255.0)",
        "x = x.permute(0, 1, 4, 2, 3).float()",
        MODEL_INPUT,
    ),
    Mutant(
        "panoramas fed without dividing by ImageNet's deviation",
        "cmn_taichi/perception/model.py",
        "return (x - mean) / std",
        "return x - mean",
        MODEL_INPUT,
    ),
    Mutant(
        "panoramas fed in BGR order",
        "cmn_taichi/perception/model.py",
        "x = x.permute(0, 1, 4, 2, 3).float().div_(255.0)",
        "x = x.flip(-1).permute(0, 1, 4, 2, 3).float().div_(255.0)",
        MODEL_INPUT,
    ),
    Mutant(
        "ImageNet's mean in BGR order",
        "cmn_taichi/perception/model.py",
        "IMAGENET_MEAN = (0.485, 0.456, 0.406)",
        "IMAGENET_MEAN = (0.406, 0.456, 0.485)",
        MODEL_INPUT,
    ),
    Mutant(
        "turns move the belief as forward steps do",
        "cmn_taichi/agents/navigator.py",
        "moved = (self.last_actions == MOVE_FORWARD) & active",
        "moved = (self.last_actions >= 0) & active",
        TURNS,
    ),
    Mutant(
        "episodes that did not move get p = 1",
        "cmn_taichi/agents/localizer.py",
        "p = np.zeros(self.batch)",
        "p = np.ones(self.batch)",
        TURNS,
    ),
    Mutant(
        "geodesic distance on the 8 king moves alone",
        "cmn_taichi/scene/geodesic.py",
        "    (1, 2, ((0, 1), (1, 1))),\n"
        "    (2, 1, ((1, 0), (1, 1))),\n"
        "    (1, -2, ((0, -1), (1, -1))),\n"
        "    (2, -1, ((1, 0), (1, -1))),\n",
        "",
        GEODESIC,
    ),
    Mutant(
        "geodesic distance without diagonal moves",
        "cmn_taichi/scene/geodesic.py",
        "    (1, 1, ((0, 1), (1, 0))),\n    (1, -1, ((0, -1), (1, 0))),\n",
        "",
        GEODESIC,
    ),
    Mutant(
        "knight moves cut corners",
        "cmn_taichi/scene/geodesic.py",
        "(2, 1, ((1, 0), (1, 1))),",
        "(2, 1, ((1, 0),)),",
        GEODESIC,
    ),
    Mutant(
        "episodes: coarse map joined 8-connected",
        "cmn_taichi/sim/episodes.py",
        "self._components = ndimage.label(coarse_map.grid == 0)[0]",
        "self._components = ndimage.label(coarse_map.grid == 0, structure=np.ones((3, 3)))[0]",
        EPISODE_RULES,
    ),
    Mutant(
        "episodes: coarse map joined along rows only",
        "cmn_taichi/sim/episodes.py",
        "self._components = ndimage.label(coarse_map.grid == 0)[0]",
        "self._components = ndimage.label(coarse_map.grid == 0, structure=[[0, 0, 0], [1, 1, 1], "
        "[0, 0, 0]])[0]",
        EPISODE_RULES,
    ),
    Mutant(
        "horizon of 499 steps",
        "cmn_taichi/config.py",
        "horizon: int = 500  # [steps]",
        "horizon: int = 499  # [steps]",
        EPISODE_RULES,
    ),
    Mutant(
        "truncated one step after the horizon",
        "cmn_taichi/sim/simulator.py",
        "truncated = ~success & (self.steps[indices] >= self.horizons[indices])",
        "truncated = ~success & (self.steps[indices] > self.horizons[indices])",
        EPISODE_RULES,
    ),
    # --- issue 40: the importer's version 3, against the pad style's tests first
    Mutant(
        "a shape of the drawing's own colour taken for a mark",
        "cmn_taichi/maps/hand_drawn.py",
        "_hue_gap(_mean_hue(hue[labels == k]), ink_hue) < INK_HUE",
        "_hue_gap(_mean_hue(hue[labels == k]), ink_hue) < 0",
        PAD,
    ),
    Mutant(
        "a squared grid's crossings kept as ink",
        "cmn_taichi/maps/hand_drawn.py",
        "rules |= crossings & ink & ~_opened(ink, (thin + 1, thin + 1))",
        "rules |= crossings & False",
        PAD,
    ),
    Mutant(
        "a broad marker's pinholes left open",
        "cmn_taichi/maps/hand_drawn.py",
        "settled = _ridge_width(mask | (areas <= width * width)[holes])",
        "settled = _ridge_width(mask)",
        PAD,
    ),
    Mutant(
        "a room behind a doorway never kept inside",
        "cmn_taichi/maps/hand_drawn.py",
        "rooms = np.flatnonzero(unfilled[1:] >= size * size / 4) + 1",
        "rooms = np.flatnonzero(unfilled[1:] < 0) + 1",
        PAD,
    ),
    # --- issue 39: the importer's closings by distance, the animation's blitting
    Mutant(
        "the closings' disc half a pixel wider",
        "cmn_taichi/maps/hand_drawn.py",
        "radius = (size - 1) / 2",
        "radius = size / 2",
        ("tests/maps/test_importer_reads_real_drawings.py", "tests/maps"),
    ),
    Mutant(
        "the animation's panels drawn over their frames",
        "cmn_taichi/evaluation/animation.py",
        "changing = [pano_image, *ax_pano.spines.values(), local_image, *ax_local.spines.values()]",
        "changing = [pano_image, local_image]",
        ("tests/evaluation/test_animation.py",),
    ),
)


def run_mutant(mutant: Mutant, workdir: Path) -> tuple[str, str | None]:
    """``killed``, ``survived`` or ``stale`` (its snippet is not in the file exactly once), and
    the first test that failed."""
    target = workdir / mutant.file
    text = target.read_text()
    if text.count(mutant.old) != 1:
        return "stale", None
    target.write_text(text.replace(mutant.old, mutant.new))
    try:
        # the copy's cmn_taichi, not an installed one
        env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON", PYTHONPATH=str(workdir))
        env.pop("PYTHONSAFEPATH", None)
        result = subprocess.run(
            # one process (-n 0): -x stops at the first failure, and two workers per mutant
            # cost more to start than they save
            [sys.executable, "-m", "pytest", "-x", "-n", "0", "-rfE", "-p", "no:cacheprovider"]
            + list(mutant.tests),
            cwd=workdir,
            env=env,
            capture_output=True,
            text=True,
        )
    finally:
        target.write_text(text)
    if result.returncode == 0:
        return "survived", None
    failed = re.search(r"^(?:FAILED|ERROR) (\S+)", result.stdout, flags=re.M)
    return "killed", failed.group(1) if failed else "(collection or crash)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", help="comma-separated substrings of mutant names to run")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    mutants = MUTANTS
    if args.only:
        wanted = [w.strip().lower() for w in args.only.split(",")]
        mutants = tuple(m for m in MUTANTS if any(w in m.name.lower() for w in wanted))

    from tqdm import tqdm

    records = []
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        for name in COPIED:
            path = ROOT / name
            if path.is_dir():
                shutil.copytree(path, workdir / name, ignore=shutil.ignore_patterns("__pycache__"))
            else:
                shutil.copy2(path, workdir / name)
        for mutant in tqdm(mutants, desc="mutants", disable=args.json):
            status, test = run_mutant(mutant, workdir)
            records.append(
                {"name": mutant.name, "file": mutant.file, "status": status, "caught_by": test}
            )
            if not args.json:
                tqdm.write(f"{status:8s}  {mutant.name}  ({mutant.file})  {test or ''}")
    counts = {s: sum(r["status"] == s for r in records) for s in ("killed", "survived", "stale")}
    if args.json:
        print(json.dumps({**counts, "mutants": records}, indent=2))
    else:
        print(f"killed {counts['killed']}, survived {counts['survived']}, stale {counts['stale']}")
    sys.exit(1 if counts["survived"] or counts["stale"] else 0)


if __name__ == "__main__":
    main()
