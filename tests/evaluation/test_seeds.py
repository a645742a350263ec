"""Every (seed, house, MPP) gets its own episode set, shared by every method, and every method
its own draws on it."""

import itertools

import numpy as np

from cmn_taichi.evaluation.seeds import agent_seed, episode_seed


def _draws(sequence: np.random.SeedSequence) -> tuple[float, ...]:
    return tuple(np.random.default_rng(sequence).random(4))


def test_episode_sets_differ_by_seed_house_and_mpp_and_repeat():
    keys = list(itertools.product((0, 1), ("test_00", "test_01"), (0.3, 0.4, 0.5)))
    draws = {key: _draws(episode_seed(*key)) for key in keys}
    assert len(set(draws.values())) == len(keys)
    assert all(_draws(episode_seed(*key)) == draws[key] for key in keys)


def test_methods_share_the_episodes_but_not_their_own_draws():
    methods = ("cmn", "rmn", "rmn-matched", "rnd")
    draws = {m: _draws(agent_seed(0, "test_00", 0.4, m)) for m in methods}
    assert len(set(draws.values())) == len(methods)
    assert _draws(agent_seed(0, "test_00", 0.4, "cmn")) != _draws(
        agent_seed(0, "test_00", 0.5, "cmn")
    )
