"""Every (seed, house, MPP) gets its own episode set, shared by every method, and every method
its own draws on it."""

import itertools

import numpy as np

from cmn_taichi.evaluation.seeds import agent_seed, agent_streams, episode_seed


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


def test_each_episode_has_its_own_stream_whatever_is_asked_with_it():
    alone = agent_streams(0, "test_00", 0.4, "cmn", [3])[0].random(4)
    among = agent_streams(0, "test_00", 0.4, "cmn", [7, 0, 3, 5])[2].random(4)
    np.testing.assert_array_equal(alone, among)
    others = agent_streams(0, "test_00", 0.4, "cmn", range(8))
    assert len({tuple(rng.random(4)) for rng in others}) == 8
    assert tuple(agent_streams(0, "test_00", 0.4, "rmn", [3])[0].random(4)) != tuple(alone)
