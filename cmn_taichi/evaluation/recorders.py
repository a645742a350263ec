"""Recorders: what an episode leaves behind besides its measures (trajectories, beliefs, every
step, frames), for ``evaluate --figures`` and ``navigate``'s records and pictures alike.

Recorders keep what they record by episode (its index in the run), not by the slot of the batch
it ran in: a slot takes a new episode when one ends. The runner calls ``reset`` with the number
of episodes, ``begin`` when episodes start in slots (with the observations and info after the
reset), and ``record`` after every step with the episodes that took it, their slots, the (B,)
``actions`` just taken and which of those episodes just ended. At that point the agent's state
is still the one it chose the actions in, and ``observations`` and ``info`` are those after the
step (stacked over slots).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cmn_taichi.actions import ACTION_NAMES
from cmn_taichi.agents.base import Agent


class Recorder(Protocol):
    def reset(self, count: int) -> None:
        """A run of ``count`` episodes begins."""

    def begin(
        self, episodes: np.ndarray, slots: np.ndarray, observations: dict, info: dict, agent: Agent
    ) -> None:
        """Episodes ``episodes[k]`` began in ``slots[k]``."""

    def record(
        self,
        episodes: np.ndarray,
        slots: np.ndarray,
        observations: dict,
        info: dict,
        agent: Agent,
        actions: np.ndarray,
        ended: np.ndarray,
    ) -> None:
        """Episodes ``episodes[k]`` in ``slots[k]`` took ``actions[slots[k]]``; ``ended[k]``
        says whether that ended them."""


class EndCounter:
    """Calls ``on_end(n)`` with the ``n`` episodes that ended at a step, where any did (for a
    progress bar that moves as episodes end, not only as whole runs do)."""

    def __init__(self, on_end: Callable[[int], None]):
        self.on_end = on_end

    def reset(self, count: int) -> None:
        pass

    def begin(self, episodes, slots, observations, info, agent) -> None:
        pass

    def record(self, episodes, slots, observations, info, agent, actions, ended) -> None:
        count = int(np.count_nonzero(ended))
        if count:
            self.on_end(count)


class TrajectoryRecorder:
    """Every episode's poses: ``trajectories[e]`` is a (T + 1, 3) array of x [m], y [m],
    heading, from the start to the last step."""

    def reset(self, count: int) -> None:
        self._poses: list[list[np.ndarray]] = [[] for _ in range(count)]

    def begin(self, episodes, slots, observations, info, agent) -> None:
        for e, b in zip(episodes, slots, strict=True):
            self._poses[e] = [info["pose"][b]]

    def record(self, episodes, slots, observations, info, agent, actions, ended) -> None:
        for e, b in zip(episodes, slots, strict=True):
            self._poses[e].append(info["pose"][b])

    @property
    def trajectories(self) -> list[np.ndarray]:
        return [np.array(poses) for poses in self._poses]


class BeliefRecorder:
    """The agent's belief at each episode's end; None for agents that keep no belief."""

    def reset(self, count: int) -> None:
        self.final: list[np.ndarray | None] = [None] * count
        self.spec = None

    def begin(self, episodes, slots, observations, info, agent) -> None:
        pass

    def record(self, episodes, slots, observations, info, agent, actions, ended) -> None:
        if not np.any(ended):
            return
        state = agent.state()
        if state.belief is None:
            return
        self.spec = state.belief_spec
        for e, b in zip(episodes[ended], slots[ended], strict=True):
            self.final[e] = state.belief[b].copy()


@dataclass
class Step:
    """One step of one episode: what the robot did and what it believed when it chose to (the
    belief after the step's update; restarted, where the estimate reached the goal cell while
    the robot had not reached the goal).

    Attributes:
        pose: (x [m], y [m], heading) where it stood.
        action: the action it took there.
        distance: its straight-line distance to the goal after the action [m].
        estimate: its location estimate (row, col) on the belief's grid; None without a belief.
        belief_peak: the belief's largest value; None without a belief.
        belief: the (H, W) belief itself (``StepRecorder(arrays=True)``).
        local_occupancy: the local occupancy it corrected the belief with, in the map frame
            (``StepRecorder(arrays=True)``).
    """

    pose: tuple[float, float, int]
    action: int
    distance: float
    estimate: tuple[int, int] | None = None
    belief_peak: float | None = None
    belief: np.ndarray | None = None
    local_occupancy: np.ndarray | None = None

    def to_dict(self) -> dict:
        return {
            "pose": [float(self.pose[0]), float(self.pose[1]), int(self.pose[2])],
            "action": ACTION_NAMES[self.action],
            "distance_to_goal": float(self.distance),
            "estimate": None if self.estimate is None else [int(v) for v in self.estimate],
            "belief_peak": None if self.belief_peak is None else float(self.belief_peak),
        }


class StepRecorder:
    """Every step of every episode (:class:`Step`), with ``arrays`` its belief and local
    occupancy too."""

    def __init__(self, arrays: bool = False):
        self.arrays = arrays

    def reset(self, count: int) -> None:
        self.steps: list[list[Step]] = [[] for _ in range(count)]
        self.spec = None
        self._poses: dict[int, np.ndarray] = {}  # where each running episode's robot stands

    def begin(self, episodes, slots, observations, info, agent) -> None:
        for e, b in zip(episodes, slots, strict=True):
            self.steps[e] = []
            self._poses[e] = np.array(info["pose"][b], dtype=np.float64)

    def record(self, episodes, slots, observations, info, agent, actions, ended) -> None:
        state = agent.state()
        if state.belief is not None:
            self.spec = state.belief_spec
        for e, b in zip(episodes, slots, strict=True):
            x, y, heading = self._poses[e]
            step = Step((x, y, int(heading)), int(actions[b]), float(info["distance_to_goal"][b]))
            if state.belief is not None:
                row, col = state.estimates[b]
                step.estimate = (int(row), int(col))
                step.belief_peak = float(state.belief[b].max())
                if self.arrays:
                    step.belief = state.belief[b].copy()
            if self.arrays and state.local_occupancy is not None:
                step.local_occupancy = np.array(state.local_occupancy[b])
            self.steps[e].append(step)
            self._poses[e] = np.array(info["pose"][b], dtype=np.float64)


class FrameRecorder:
    """Every episode's observations of ``keys`` after each step (e.g. its panoramas), for
    animations; ``frames[e][key]`` is a (T + 1, ...) array."""

    def __init__(self, keys: tuple[str, ...] = ("panorama",)):
        self.keys = keys

    def reset(self, count: int) -> None:
        self._frames: list[dict[str, list[np.ndarray]]] = [{} for _ in range(count)]

    def begin(self, episodes, slots, observations, info, agent) -> None:
        for e, b in zip(episodes, slots, strict=True):
            self._frames[e] = {k: [observations[k][b]] for k in self.keys if k in observations}

    def record(self, episodes, slots, observations, info, agent, actions, ended) -> None:
        for e, b in zip(episodes, slots, strict=True):
            for key, frames in self._frames[e].items():
                frames.append(observations[key][b])

    @property
    def frames(self) -> list[dict[str, np.ndarray]]:
        return [{key: np.stack(v) for key, v in f.items()} for f in self._frames]
