"""Seeds of an evaluation: one episode set per (house, MPP), faced by every method, and each
episode's own stream of a method's draws, keyed by the episode's index in its set, so that an
episode gives the same steps alone, in any batch, at any slot, resumed or on another machine."""

from __future__ import annotations

import zlib
from collections.abc import Iterable, Sequence
from typing import cast

import numpy as np

STREAMS_VERSION = 3
"""How agents' draws are seeded (1: one generator per batch; 2: one per episode; 3: MCSE draws
inside its kernels from a counter-based generator keyed by the episode's stream). A run folder
records it, so that records drawn one way are never resumed another."""


def episode_seed(seed: int, house: str, mpp: float) -> np.random.SeedSequence:
    """The seed of one (house, MPP) episode set: the same for every method, so that all methods
    face the same episodes."""
    return np.random.SeedSequence([seed, zlib.crc32(house.encode()), int(round(mpp * 1000))])


def agent_seed(seed: int, house: str, mpp: float, method: str) -> np.random.SeedSequence:
    """The seed of one method's draws (p of eq. 1, ties, random actions, MCSE's noise) on an
    episode set; each episode's stream is keyed from it (:func:`agent_streams`)."""
    # Seeded from a list, so the entropy is that list (the stubs allow an int or None too).
    entropy = list(cast(Sequence[int], episode_seed(seed, house, mpp).entropy))
    return np.random.SeedSequence([*entropy, zlib.crc32(method.encode())])


def agent_streams(
    seed: int, house: str, mpp: float, method: str, episodes: Iterable[int]
) -> list[np.random.Generator]:
    """The generators of ``method``'s draws in the given episodes (indices in their set)."""
    entropy = list(cast(Sequence[int], agent_seed(seed, house, mpp, method).entropy))
    return [np.random.default_rng([*entropy, int(index)]) for index in episodes]
