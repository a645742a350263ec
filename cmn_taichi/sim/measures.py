"""Navigation measures over a batch of episodes (paper V-B), each a small object that reads what
it needs from the simulator, as habitat-lab's measures do."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from cmn_taichi.sim.simulator import Simulator


class Measure(Protocol):
    name: str

    def __call__(self, sim: Simulator) -> np.ndarray:
        """(B,) the measure of every episode."""


class DistanceToGoal:
    """Straight-line distance from the robot to the goal [m]."""

    name = "distance_to_goal"

    def __call__(self, sim: Simulator) -> np.ndarray:
        return sim.distance_to_goal()


class Success:
    """1 when the robot came within the goal radius after a step (there is no stop action)."""

    name = "success"

    def __call__(self, sim: Simulator) -> np.ndarray:
        return sim.success.astype(np.float64)


class PathLength:
    """p of SPL [m]: one forward step per move_forward issued, blocked or not (as the authors
    count)."""

    name = "path_length"

    def __call__(self, sim: Simulator) -> np.ndarray:
        return sim.forward_actions * sim.config.forward_step


class SPL:
    """Success weighted by Path Length, S * l / max(l, p) (Anderson et al., "On Evaluation of
    Embodied Navigation Agents", 2018), with p the :class:`PathLength` and l the episode's
    ``shortest_path_length``: by default the authors' l, 0.15 m for each forward action a greedy
    geodesic follower issues until it is within the goal radius, or with
    ``EnvConfig.spl_reference="geodesic"`` the geodesic distance from start to goal."""

    name = "spl"

    def __call__(self, sim: Simulator) -> np.ndarray:
        shortest, taken = sim.shortest_path_lengths, PathLength()(sim)
        return np.where(sim.success, shortest / np.maximum(np.maximum(shortest, taken), 1e-12), 0.0)


MEASURES: tuple[Measure, ...] = (DistanceToGoal(), Success(), PathLength(), SPL())


def measure_all(sim: Simulator) -> dict[str, np.ndarray]:
    """Every measure of :data:`MEASURES`, by name."""
    return {measure.name: measure(sim) for measure in MEASURES}
