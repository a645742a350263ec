"""Where a run's time goes: :class:`Stages` times bound methods under stage names (the
profiling scripts wrap the sensors, the predictor, the localizer and the planner with it)."""

from __future__ import annotations

import time
from collections import defaultdict


class Stages:
    """Seconds spent per stage; :meth:`wrap` times a bound method under a stage's name."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, owner, name: str, stage: str) -> None:
        method = getattr(owner, name)

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds[stage] += time.perf_counter() - start

        setattr(owner, name, timed)
