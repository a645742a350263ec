"""Recorders: what an episode leaves behind besides its measures (trajectories, beliefs, every
step, frames), for ``evaluate --figures`` and ``navigate``'s records and pictures alike.

The runner calls ``reset`` once with the first observations, then ``record`` after every step
with the (B,) ``actions`` just taken, the episodes that took them (``stepped``) and those that
just ended (``ended``). At that point the agent's state is still the one it chose the actions
in, and ``observations`` and ``info`` are those after the step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cmn_taichi.agents.base import Agent


class Recorder(Protocol):
    def reset(self, observations: dict, info: dict, agent: Agent) -> None: ...

    def record(
        self,
        observations: dict,
        info: dict,
        agent: Agent,
        actions: np.ndarray,
        stepped: np.ndarray,
        ended: np.ndarray,
    ) -> None: ...


class TrajectoryRecorder:
    """Every episode's poses: ``trajectories[b]`` is a (T + 1, 3) array of x [m], y [m],
    heading, from the start to the last step."""

    def reset(self, observations: dict, info: dict, agent: Agent) -> None:
        self._poses = [[pose] for pose in info["pose"]]

    def record(self, observations, info, agent, actions, stepped, ended) -> None:
        for b in stepped:
            self._poses[b].append(info["pose"][b])

    @property
    def trajectories(self) -> list[np.ndarray]:
        return [np.array(poses) for poses in self._poses]


class BeliefRecorder:
    """The agent's belief at each episode's end; None for agents that keep no belief."""

    def reset(self, observations: dict, info: dict, agent: Agent) -> None:
        self.final: list[np.ndarray | None] = [None] * len(info["pose"])
        self.spec = None

    def record(self, observations, info, agent, actions, stepped, ended) -> None:
        if not ended.size:
            return
        state = agent.state()
        if state.belief is None:
            return
        self.spec = state.belief_spec
        for b in ended:
            self.final[b] = state.belief[b].copy()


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
        from cmn_taichi.actions import ACTION_NAMES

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

    def reset(self, observations: dict, info: dict, agent: Agent) -> None:
        self.steps: list[list[Step]] = [[] for _ in info["pose"]]
        self.spec = None
        self._poses = np.array(info["pose"], dtype=np.float64)

    def record(self, observations, info, agent, actions, stepped, ended) -> None:
        state = agent.state()
        if state.belief is not None:
            self.spec = state.belief_spec
        for b in stepped:
            x, y, heading = self._poses[b]
            step = Step((x, y, int(heading)), int(actions[b]), float(info["distance_to_goal"][b]))
            if state.belief is not None:
                step.estimate = tuple(int(v) for v in state.estimates[b])
                step.belief_peak = float(state.belief[b].max())
                if self.arrays:
                    step.belief = state.belief[b].copy()
            if self.arrays and state.local_occupancy is not None:
                step.local_occupancy = np.array(state.local_occupancy[b])
            self.steps[b].append(step)
        self._poses = np.array(info["pose"], dtype=np.float64)


class FrameRecorder:
    """Every episode's observations of ``keys`` after each step (e.g. its panoramas), for
    animations; ``frames[b][key]`` is a (T + 1, ...) array."""

    def __init__(self, keys: tuple[str, ...] = ("panorama",)):
        self.keys = keys

    def reset(self, observations: dict, info: dict, agent: Agent) -> None:
        self._frames = [
            {key: [observations[key][b]] for key in self.keys if key in observations}
            for b in range(len(info["pose"]))
        ]

    def record(self, observations, info, agent, actions, stepped, ended) -> None:
        for b in stepped:
            for key, frames in self._frames[b].items():
                frames.append(observations[key][b])

    @property
    def frames(self) -> list[dict[str, np.ndarray]]:
        return [{key: np.stack(v) for key, v in f.items()} for f in self._frames]
