"""The navigator of paper IV: an occupancy source, a localizer and the planner. The location
estimate's shortest path to the goal gives the heuristic vector, the lookahead tree the action.
CMN, RMN and MCSE are configurations of it (:mod:`cmn_taichi.evaluation.methods`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from cmn_taichi.actions import (
    ACTIONS,
    MOVE_FORWARD,
    NORTH,
    egocentric_to_map,
    map_to_egocentric,
    quarter_turns,
)
from cmn_taichi.agents.base import AgentState
from cmn_taichi.agents.localizer import GridLocalizer, HeadingLocalizer, Localizer
from cmn_taichi.agents.occupancy import OccupancySource
from cmn_taichi.config import BumpConfig
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.planning.planner import GoalPlanner


class Navigator:
    """Localize, then plan towards the goal from the location estimate, for B slots."""

    def __init__(
        self,
        occupancy: OccupancySource,
        localizer: Localizer,
        tree_depth: int = 2,
        connectivity: int = 8,
        lagged: bool = False,
        bump: BumpConfig | None = None,
    ):
        """``connectivity``: the heuristic path's moves (4 or 8); ``lagged``: weigh the belief,
        moved by the last action, by the observation from before it, as the authors' code
        does (the first action then comes from the uniform belief); ``bump``: read the bump
        sensor (``cmn-bump``): a blocked step moves no belief and weighs it by the bump (a
        :class:`~cmn_taichi.agents.localizer.GridLocalizer`'s), where None ignores it.

        With a :class:`~cmn_taichi.agents.localizer.HeadingLocalizer` the robot is not told
        its heading: it counts its own turns, hands the localizer its observations egocentric
        and the turns it took, and plans from the most probable (cell, heading)."""
        self.occupancy, self.localizer, self.tree_depth = occupancy, localizer, tree_depth
        self.connectivity, self.lagged, self.bump = connectivity, lagged, bump
        if bump is not None and not isinstance(localizer, GridLocalizer):
            raise ValueError("the bump's evidence weighs a grid belief: give a GridLocalizer")

    def reset(self, coarse_map: OccupancyMap, batch: int) -> None:
        self.batch = batch
        self.localizer.reset(coarse_map, batch)
        if self.bump is not None:
            self.free_ahead = self.bump.free_ahead_at(coarse_map.spec.cell_size)
        self.planner = GoalPlanner(
            self.localizer.map.grid, batch, self.tree_depth, self.connectivity
        )
        self.previous: np.ndarray | None = None  # the last step's local occupancy (lagged)
        self.rngs: list[np.random.Generator | None] = [None] * batch
        self.last_actions = np.full(batch, -1)
        self.estimates = np.full((batch, 2), -1, dtype=np.int64)
        self.local_occupancy: np.ndarray | None = None
        self.turns = np.zeros(batch, dtype=np.int64)  # quarter turns since the episode began

    def start(
        self, slots: np.ndarray, goal_cells: np.ndarray, rngs: Sequence[np.random.Generator]
    ) -> None:
        slots = np.asarray(slots, dtype=np.int64)
        for slot, rng in zip(slots, rngs, strict=True):
            self.rngs[slot] = rng
        self.localizer.start(slots, rngs)
        self.planner.set_goals(slots, self.localizer.cells(goal_cells))
        self.last_actions[slots] = -1
        self.estimates[slots] = -1
        self.turns[slots] = 0

    def act(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        blind = isinstance(self.localizer, HeadingLocalizer)
        if blind:
            turned = active * quarter_turns(self.last_actions)
            if np.any(turned):
                cast(HeadingLocalizer, self.localizer).turn(turned)
            self.turns = (self.turns + turned) % 4
            # the occupancy sources turn their egocentric grids by a heading: by the turns
            # counted (north at the start), which the localizer's input undoes below
            observations = {**observations, "heading": (self.turns + NORTH) % 4}
        headings = np.asarray(observations["heading"])
        moved = (self.last_actions == MOVE_FORWARD) & active
        if self.bump is not None:
            bumped = moved & (np.asarray(observations["bump"]) != 0)
            moved &= ~bumped
            if np.any(bumped):
                cast(GridLocalizer, self.localizer).bump(headings, bumped, self.free_ahead)
        if np.any(moved):
            self.localizer.predict(headings, moved)
        self.local_occupancy = self.occupancy(observations, active)
        observed = self.local_occupancy
        if blind:
            observed = map_to_egocentric(self.local_occupancy, headings)
        if not self.lagged:
            self.localizer.correct(observed)
        else:
            acted = active & (self.last_actions >= 0)  # a slot's first step has no earlier one
            if acted.any():
                assert self.previous is not None  # set at every slot's earlier step
                self.localizer.correct(self.previous, acted)
            self.previous = np.array(observed, copy=True)

        actions = np.full(self.batch, MOVE_FORWARD)
        lost, planned, next_cells = [], [], []
        for b in np.flatnonzero(active):
            estimate = self.localizer.estimate(int(b))
            self.estimates[b] = estimate
            next_cell = self.planner.next_cell(int(b), estimate)
            if next_cell is None:
                # The estimate is at the goal cell, yet the robot is not at the goal: start the
                # belief afresh from the observation and move at random (the authors' code).
                lost.append(b)
                rng = self.rngs[b]
                assert rng is not None  # a running slot was started
                actions[b] = rng.choice(ACTIONS)
            else:
                planned.append(b)
                next_cells.append(next_cell)
        if planned:
            if blind:  # from the heading of the most probable (cell, heading)
                headings = cast(HeadingLocalizer, self.localizer).headings
            actions[planned] = self.planner.actions(
                self.estimates[planned], np.array(next_cells), headings[planned]
            )
        self.localizer.restart(np.array(lost, dtype=np.int64))
        if blind:  # shown in the map frame of the estimated headings
            estimated = cast(HeadingLocalizer, self.localizer).headings
            self.local_occupancy = egocentric_to_map(observed, estimated)
        self.last_actions = np.where(active, actions, -1)
        return actions

    def state(self) -> AgentState:
        return AgentState(
            belief=self.localizer.belief(),
            belief_spec=self.localizer.map.spec,
            estimates=self.estimates.copy(),
            local_occupancy=self.local_occupancy,
        )
