"""The method table: every navigation method once, with what it sees, the map it is handed in
each task, the model it reads panoramas with, its agent and its own parameters. ``navigate``,
``evaluate``, the scripts and the tables read methods from here alone; adding a method is one
entry and its agent module.

CMN, the RMN baselines and MCSE are configurations of :class:`~cmn_taichi.agents.navigator.
Navigator` (an occupancy source, a localizer and the planner); RND acts at random. Nothing heavy
is imported here: the agents' modules load Taichi's kernels, and the CLI reads this table before
it knows what it will run.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

from cmn_taichi.config import TASKS, RunConfig
from cmn_taichi.errors import CmnError


@dataclass(frozen=True)
class MethodSpec:
    """One navigation method.

    Attributes:
        name: as the CLI and the records write it.
        label: as the tables write it.
        help: one line for the CLI.
        agent: builds its agent from the run's configs and its occupancy source (where its
            local occupancy comes from: the true crop in Task CG, the predictor in CI and HD).
        sees_images: in Tasks CI and HD it reads the panorama through the local-occupancy
            model (RND is blind).
        tasks: the tasks it has a form for.
        rescaled: it is handed the task's map rescaled to cells of one forward step with the
            privileged MPP (the authors' RMN).
        model_cells: the cells its local-occupancy model was trained on: ``"map"``, those of
            the task's map (the authors' RMN runners load CMN's checkpoint even on the
            rescaled map), or ``"step"``, those of one forward step.
        parameters: the field of :class:`~cmn_taichi.config.RunConfig` holding its own
            parameters, None where it has none.
        blind: it has a form for a robot not told its heading (``EnvConfig.heading``
            "unknown").
    """

    name: str
    label: str
    help: str
    agent: Callable
    sees_images: bool = True
    tasks: tuple[str, ...] = TASKS
    rescaled: bool = False
    model_cells: Literal["map", "step"] = "map"
    parameters: str | None = None
    blind: bool = False

    def check_heading(self, configs: RunConfig) -> None:
        """Raises CmnError where the run's robot is not told its heading and this method
        needs it."""
        if configs.env.heading == "unknown" and not self.blind:
            forms = ", ".join(spec.name for spec in METHODS.values() if spec.blind)
            raise CmnError(
                f"{self.name} needs the robot's heading: it has no --heading unknown form "
                f"({forms} have)"
            )

    def model_mpp(self, mpp: float, configs: RunConfig) -> float:
        """The MPP of the local-occupancy model it reads panoramas with, on maps of ``mpp``."""
        return configs.env.forward_step if self.model_cells == "step" else mpp

    def own_parameters(self, configs: RunConfig) -> dict:
        """Its own parameters as a run folder records them: round-tripped through JSON, so
        that they compare equal to what a folder reads back (tuples become lists)."""
        if self.parameters is None:
            return {}
        return json.loads(json.dumps(dataclasses.asdict(getattr(configs, self.parameters))))


def _navigator(configs: RunConfig, occupancy, localizer, bump: bool = False):
    """The navigator of ``localizer`` with the run's planner and update order (reading the
    bump sensor with ``bump``)."""
    from cmn_taichi.agents.navigator import Navigator

    agent = configs.agent
    return Navigator(
        occupancy,
        localizer,
        agent.tree_depth,
        agent.path_connectivity,
        agent.lagged_update,
        configs.bump if bump else None,
    )


def _cmn_localizer(configs: RunConfig):
    """CMN's belief: over the coarse map's cells, or over (cell, heading) for a robot not told
    its heading."""
    from cmn_taichi.agents.localizer import GridLocalizer, HeadingLocalizer

    blind = configs.env.heading == "unknown"
    kind = HeadingLocalizer if blind else GridLocalizer
    return kind(configs.agent, forward_step=configs.env.forward_step)


def _cmn(configs: RunConfig, occupancy):
    return _navigator(configs, occupancy, _cmn_localizer(configs))


def _cmn_bump(configs: RunConfig, occupancy):
    return _navigator(configs, occupancy, _cmn_localizer(configs), bump=True)


def _rmn(configs: RunConfig, occupancy):
    """The authors' RMN on its rescaled map: their exact match, w_obs = w_trans = 1, p = 1."""
    from cmn_taichi.agents.localizer import GridLocalizer

    authors = replace(configs.agent, w_obs=1.0, w_trans=1.0, likelihood="exact")
    return _navigator(configs, occupancy, GridLocalizer(authors, noisy=False))


def _rmn_matched(configs: RunConfig, occupancy):
    from cmn_taichi.agents.localizer import GridLocalizer

    localizer = GridLocalizer(configs.agent, rescale_to=configs.env.forward_step, noisy=False)
    return _navigator(configs, occupancy, localizer)


def _mcse(configs: RunConfig, occupancy):
    from cmn_taichi.agents.localizer import ParticleLocalizer

    exact = configs.agent.likelihood == "exact"
    if configs.agent.lagged_update:
        raise CmnError("the lagged update is the authors' CMN code's; MCSE weighs as it moves")
    localizer = ParticleLocalizer(
        configs.mcse, configs.env.forward_step, configs.agent.w_obs, exact
    )
    return _navigator(configs, occupancy, localizer)


def _rnd(configs: RunConfig, occupancy):
    from cmn_taichi.agents.random_agent import RandomAgent

    return RandomAgent()


METHODS_VERSION = 2
"""Raised whenever a method's definition changes what its episodes are, so that a run folder of
an older definition is not resumed (version 2: RMN reads panoramas with the coarse map's
model)."""

METHODS: dict[str, MethodSpec] = {
    spec.name: spec
    for spec in (
        MethodSpec(
            "cmn",
            "CMN",
            "the Coarse Map Navigator: a belief on the coarse map, noisy transition (eq. 1)",
            _cmn,
            blind=True,
        ),
        MethodSpec(
            "cmn-bump",
            "CMN + bump",
            "CMN reading its bump sensor (ours): a blocked forward step moves no belief and "
            "weighs it towards cells whose next cell ahead is occupied",
            _cmn_bump,
            parameters="bump",
            blind=True,
        ),
        MethodSpec(
            "rmn",
            "RMN",
            "the authors' Rescaled Map Navigator: the coarse map resized bilinearly to cells of "
            "one forward step (occupied where >= 0.8), its own 3 x 3 crop as the observation, "
            "exact match, w_obs = 1, p = 1; in Tasks CI and HD it reads panoramas with the "
            "coarse map's model, as the authors' runners do",
            _rmn,
            rescaled=True,
        ),
        MethodSpec(
            "rmn-step-model",
            "RMN, 0.15 m model",
            "RMN reading panoramas with a model trained on cells of one forward step, its "
            "rescaled map's own (ours; Tasks CI and HD)",
            _rmn,
            tasks=("CI", "HD"),
            rescaled=True,
            model_cells="step",
        ),
        MethodSpec(
            "rmn-matched",
            "RMN, matched (ours)",
            "our RMN ablation: nearest-neighbour rescaling, CMN's observation upsampled to the "
            "same ground, CMN's likelihood and weights, p = 1 (Task CG only)",
            _rmn_matched,
            tasks=("CG",),
        ),
        MethodSpec(
            "mcse",
            "MCSE",
            "Monte-Carlo Scale Estimation (Behzadian et al. 2015): a particle filter over "
            "position and the map's local scale, CMN's likelihood, the same planner",
            _mcse,
            parameters="mcse",
        ),
        MethodSpec("rnd", "RND", "uniformly random actions", _rnd, sees_images=False, blind=True),
    )
}


def register_method(spec: MethodSpec, replace: bool = False) -> MethodSpec:
    """Add a method of your own to the table, so that :class:`~cmn_taichi.evaluation.spec.
    EvaluationSpec`, :func:`~cmn_taichi.evaluation.runs.build_run` and the tables take it by
    name. Its ``agent`` factory should be a module-level function, so that worker processes
    and Ray can run it too.

    Raises:
        CmnError: a method of that name exists (unless ``replace``).
    """
    if not spec.name or spec.name != spec.name.strip().lower() or "," in spec.name:
        raise CmnError(f"a method's name is lower-case, without commas: {spec.name!r}")
    if spec.name in METHODS and not replace and METHODS[spec.name] != spec:
        raise CmnError(f"a method named {spec.name!r} exists; pass replace=True to replace it")
    METHODS[spec.name] = spec
    return spec


def method(name: str) -> MethodSpec:
    """The entry of ``name``.

    Raises:
        CmnError: no such method.
    """
    if name not in METHODS:
        raise CmnError(f"unknown method {name!r}; choose from {', '.join(METHODS)}")
    return METHODS[name]


def make_agent(name: str, configs: RunConfig = RunConfig(), occupancy=None):
    """The agent of method ``name``, reading local occupancy from ``occupancy`` (default the
    true crop, Task CG)."""
    spec = method(name)
    spec.check_heading(configs)
    if occupancy is None:
        from cmn_taichi.agents.occupancy import TrueLocalOccupancy

        occupancy = TrueLocalOccupancy()
    return spec.agent(configs, occupancy)
