"""What every agent is: a batch of slots on one coarse map, stepped in lockstep (``reset``, then
``start`` episodes in slots and ``act``), and what it can show of itself (``state``) for
recorders and figures."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap


@dataclass
class AgentState:
    """What an agent believes, for recorders; None where it keeps no such thing.

    Attributes:
        belief: (B, H, W) belief over the cells of ``belief_spec``'s grid.
        belief_spec: where the belief's grid lies.
        estimates: (B, 2) the location estimate, a cell of that grid.
        local_occupancy: (B, n, n) the last local occupancy, in the map frame.
    """

    belief: np.ndarray | None = None
    belief_spec: GridSpec | None = None
    estimates: np.ndarray | None = None
    local_occupancy: np.ndarray | None = None


class Agent(Protocol):
    """B slots on one map; an episode runs in a slot from :meth:`start` until it ends, and a slot
    may take a new episode at any step (the others go on as they were). Every random draw of an
    episode comes from its own generator, so that it gives the same steps alone, in any batch,
    at any slot."""

    def reset(self, coarse_map: OccupancyMap, batch: int) -> None:
        """``batch`` slots on ``coarse_map``, none running an episode yet."""

    def start(
        self, slots: np.ndarray, goal_cells: np.ndarray, rngs: Sequence[np.random.Generator]
    ) -> None:
        """Episodes begin in ``slots`` (K,): ``goal_cells`` (K, 2) are their goals as marked on
        the map, ``rngs`` (K) the generators of their draws; what the slots held is dropped."""

    def act(self, observations: dict[str, np.ndarray], active: np.ndarray) -> np.ndarray:
        """(B,) actions for the batch's stacked ``observations``; ``active`` (B,) marks the
        slots whose episodes are running (the others' actions are ignored)."""

    def state(self) -> AgentState:
        """What the agent believes now."""
