"""The Bayes filter over (cell, heading), for a robot not told its heading: the Taichi kernels
(:mod:`cmn_taichi.filter.heading_kernels`) against the NumPy reference
(:mod:`cmn_taichi.filter.heading_bayes`), and both against worked examples on the hand-made
corridor of tests/helpers.py."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from helpers import CORRIDOR

from cmn_taichi.actions import EAST, NORTH, SOUTH, WEST, map_to_egocentric
from cmn_taichi.filter import bayes
from cmn_taichi.filter import heading_bayes as reference
from cmn_taichi.filter.upsampling import upsample_labels

ATOL = 1e-6


def _random_map(rng, shape):
    grid = (rng.random(shape) < 0.3).astype(np.uint8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 1
    return grid


def _observations(rng, coarse_map, batch, n):
    """(B, n, n) egocentric observations: half of them what a robot on a random free cell facing
    a random heading sees (so that exact matches occur), the others random occupancy."""
    padded = np.pad(coarse_map, n // 2, constant_values=1).astype(np.float32)
    free = np.argwhere(coarse_map == 0)
    out = (rng.random((batch, n, n)) < 0.4).astype(np.float32)
    for b in range(0, batch, 2):
        r, c = free[rng.integers(len(free))]
        out[b] = map_to_egocentric(padded[r : r + n, c : c + n], rng.integers(4))
    return out


def _stepped_filter(rng, coarse_map, batch, steps=3, n=3, **kwargs):
    """A filter after a few predict / turn / correct steps, so that beliefs differ between
    episodes, layers and cells."""
    from cmn_taichi.filter.heading_kernels import HeadingBayesFilter

    taichi_filter = HeadingBayesFilter(coarse_map, batch, **kwargs)
    for _ in range(steps):
        taichi_filter.predict(rng.uniform(0, 1, size=batch))
        taichi_filter.turn(rng.integers(-1, 2, size=batch))
        taichi_filter.correct(_observations(rng, coarse_map, batch, n))
    return taichi_filter


def _assert_normalised(belief):
    np.testing.assert_allclose(belief.sum(axis=(1, 2, 3)), 1.0, atol=1e-5)


@pytest.mark.parametrize(("n", "exact"), [(3, False), (5, False), (3, True)])
def test_every_step_matches_the_numpy_reference(taichi_cpu, n, exact):
    """Each method against its reference function, applied to the belief the filter held
    before it (random after the first steps), on a random map wider than a chunk of columns;
    episodes that p = 0, turn 0, no bump or no choice leave alone keep their bits."""
    from cmn_taichi.filter.heading_kernels import HeadingBayesFilter

    rng = np.random.default_rng(17 + n + exact)
    coarse_map = _random_map(rng, (13, 70))
    batch, w_obs, w_trans, free_ahead = 4, 2.0, 1.0, 0.2
    taichi_filter = HeadingBayesFilter(coarse_map, batch, w_obs, w_trans, exact)
    uniform = reference.uniform_heading_belief(coarse_map)
    assert uniform.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(taichi_filter.belief(), np.stack([uniform] * batch), atol=1e-9)
    for _ in range(5):
        p = rng.uniform(0, 1, size=batch) * (rng.random(batch) < 0.7)  # some p = 0
        before = taichi_filter.belief()
        taichi_filter.predict(p)
        after = taichi_filter.belief()
        for b in range(batch):
            expected = reference.heading_predictive_belief(before[b], coarse_map, p[b])
            np.testing.assert_allclose(after[b], expected, atol=ATOL)
        np.testing.assert_array_equal(after[p == 0], before[p == 0])
        _assert_normalised(after)

        turns = rng.integers(-1, 2, size=batch)
        before = taichi_filter.belief()
        taichi_filter.turn(turns)
        after = taichi_filter.belief()
        for b in range(batch):  # a turn copies: bit for bit
            np.testing.assert_array_equal(after[b], reference.turned_belief(before[b], turns[b]))

        local = _observations(rng, coarse_map, batch, n)
        chosen = rng.random(batch) < 0.75
        before = taichi_filter.belief()
        taichi_filter.correct(local, chosen)
        after, likelihood = taichi_filter.belief(), taichi_filter.likelihood()
        for b in range(batch):
            lik = reference.heading_likelihood(local[b], coarse_map, exact)
            np.testing.assert_allclose(likelihood[b], lik, rtol=1e-6, atol=ATOL)
            if chosen[b]:
                expected = reference.heading_corrected_belief(before[b], lik, w_obs, w_trans)
                np.testing.assert_allclose(after[b], expected, atol=ATOL)
            else:
                np.testing.assert_array_equal(after[b], before[b])
        _assert_normalised(after)

        bumped = rng.random(batch) < 0.5
        before = taichi_filter.belief()
        taichi_filter.bump(bumped, free_ahead)
        after = taichi_filter.belief()
        for b in np.flatnonzero(bumped):
            expected = reference.heading_bump_belief(before[b], coarse_map, free_ahead)
            np.testing.assert_allclose(after[b], expected, atol=ATOL)
        np.testing.assert_array_equal(after[~bumped], before[~bumped])
        _assert_normalised(after)

    before, likelihood = taichi_filter.belief(), taichi_filter.likelihood()
    taichi_filter.reset_to_likelihood(np.array([0, 2]))
    after = taichi_filter.belief()
    for b in (0, 2):
        np.testing.assert_allclose(after[b], likelihood[b] / likelihood[b].sum(), rtol=1e-5)
    np.testing.assert_array_equal(after[[1, 3]], before[[1, 3]])
    taichi_filter.reset(np.arange(batch) == 1)  # a boolean mask
    taichi_filter.reset([3])  # indices
    np.testing.assert_allclose(taichi_filter.belief()[[1, 3]], np.stack([uniform] * 2), atol=1e-9)
    np.testing.assert_array_equal(taichi_filter.belief()[[0, 2]], after[[0, 2]])


def test_predicted_maps_match_the_numpy_reference(taichi_cpu):
    """Egocentric 32 x 32 predicted maps, all 4 rotations scored in one lookup launch: against
    :func:`heading_predicted_likelihood` and eq. 3; a prediction that is a cell's own
    upsampled crop as a robot facing south sees it scores 1 at that (south, cell)."""
    rng = np.random.default_rng(23)
    coarse_map = _random_map(rng, (9, 67))
    r, c = np.argwhere(coarse_map == 0)[10]
    padded = np.pad(coarse_map, 1, constant_values=1)
    own = map_to_egocentric(upsample_labels(padded[r : r + 3, c : c + 3].astype(float)), SOUTH)
    predictions = np.stack([own, rng.random((32, 32)), 0.45 + 0.1 * rng.random((32, 32))])
    taichi_filter = _stepped_filter(rng, coarse_map, 3, w_obs=2.0, w_trans=1.0)
    before = taichi_filter.belief()
    taichi_filter.correct(predictions.astype(np.float32))
    likelihood, after = taichi_filter.likelihood(), taichi_filter.belief()
    for b in range(3):
        lik = reference.heading_predicted_likelihood(predictions[b], coarse_map)
        np.testing.assert_allclose(likelihood[b], lik, atol=ATOL)
        expected = reference.heading_corrected_belief(before[b], lik, 2.0, 1.0)
        np.testing.assert_allclose(after[b], expected, atol=ATOL)
    assert likelihood[0, SOUTH, r, c] == pytest.approx(1.0)
    _assert_normalised(after)


def test_an_observation_no_cell_explains_keeps_the_prediction(taichi_cpu):
    """The fallbacks: an observation whose likelihood is <= 0 on every (heading, cell) keeps
    the predictive belief (the reference normalises it, a no-op up to rounding), and resetting
    to that likelihood keeps the belief as it is."""
    rng = np.random.default_rng(8)
    coarse_map = _random_map(rng, (12, 17))
    taichi_filter = _stepped_filter(rng, coarse_map, 3)
    local = _observations(rng, coarse_map, 3, 3)
    local[1] = 2.0  # |2 - m| >= 1 everywhere: 1 - mean difference <= 0
    before = taichi_filter.belief()
    taichi_filter.correct(local)
    assert taichi_filter.likelihood()[1].max() <= 0.0
    np.testing.assert_array_equal(taichi_filter.belief()[1], before[1])
    expected = reference.heading_corrected_belief(
        before[1].astype(np.float64), reference.heading_likelihood(local[1], coarse_map)
    )
    np.testing.assert_allclose(taichi_filter.belief()[1], expected, atol=ATOL)
    kept = taichi_filter.belief()
    taichi_filter.reset_to_likelihood([1])
    np.testing.assert_array_equal(taichi_filter.belief(), kept)


# The worked examples: CORRIDOR (tests/helpers.py), five free cells, a corridor of four running
# east from (1, 1) to its dead end (1, 4), and (2, 1) south of its west end:
#     1 1 1 1 1 1
#     1 0 0 0 0 1
#     1 0 1 1 1 1
#     1 1 1 1 1 1
# A robot at the dead end (1, 4) facing east has walls ahead and on both sides, the corridor
# behind it: egocentric (forward at the top)
DEAD_END = np.array([[1, 1, 1], [1, 0, 1], [1, 0, 1]], dtype=np.float32)
# Rotated into the map frame for each heading, this is a cell open to the west only (east), to
# the south only (north), to the east only (west), to the north only (south). Only (1, 4) is
# open on one side, the west: every other (heading, cell) differs from its crop.
FREE_CELLS = [(1, 1), (1, 2), (1, 3), (1, 4), (2, 1)]


@pytest.mark.parametrize("implementation", ["numpy", "taichi"])
def test_a_dead_end_rules_out_every_heading_but_east(taichi_cpu, implementation):
    """With the exact score, the dead-end view matches (east, (1, 4)) alone: 1.01 there, 0.01 on
    the 19 other free (heading, cell), 0 on occupied cells. From the uniform 1/20, eq. 3 with
    w_obs = 2, w_trans = 1 gives (east, (1, 4)) 1.01^2 / (1.01^2 + 19 x 0.01^2) and each other
    0.01^2 over the same. Two left turns then face the robot west, layer 2, and a sure step
    (p = 1) carries that mass to (1, 3)."""
    likelihood, belief = _dead_end_step(implementation, exact=True)
    expected_likelihood = np.zeros((4, *CORRIDOR.shape))
    for r, c in FREE_CELLS:
        expected_likelihood[:, r, c] = bayes.MISMATCH
    expected_likelihood[EAST, 1, 4] = bayes.EXACT_MATCH
    np.testing.assert_allclose(likelihood, expected_likelihood, rtol=1e-6)
    total = 1.01**2 + 19 * 0.01**2
    expected = expected_likelihood**2 / total
    np.testing.assert_allclose(belief["corrected"], expected, rtol=1e-5)
    assert belief["corrected"][EAST, 1, 4] == pytest.approx(0.99814, abs=1e-5)
    assert belief["corrected"][[NORTH, WEST, SOUTH]].max() < 1e-4
    moved = belief["moved"]
    assert np.unravel_index(moved.argmax(), moved.shape) == (WEST, 1, 3)
    assert moved[WEST, 1, 3] == pytest.approx(1.01**2 / total, rel=1e-5)


@pytest.mark.parametrize("implementation", ["numpy", "taichi"])
def test_the_dead_end_soft_scores_by_hand(taichi_cpu, implementation):
    """With eq. 2's soft score ``1 - |m_hat - m| / 9``: at (1, 4) the view facing east matches
    (1); facing north it reads the open west cell as a wall and the wall south as open, and
    likewise for west and south, two cells off each (7/9). At (1, 1) facing north the view has
    the south open as the crop does, but walls the east that is open (8/9). From the uniform
    prior the corrected belief at (1, 4) is in the ratio (9/7)^2 = 81/49 between east and each
    other heading (w_obs = 2, w_trans = 1)."""
    likelihood, belief = _dead_end_step(implementation, exact=False)
    np.testing.assert_allclose(likelihood[:, 1, 4], [1.0, 7 / 9, 7 / 9, 7 / 9], rtol=1e-6)
    assert likelihood[NORTH, 1, 1] == pytest.approx(8 / 9, rel=1e-6)
    corrected = belief["corrected"]
    for heading in (NORTH, WEST, SOUTH):
        assert corrected[EAST, 1, 4] / corrected[heading, 1, 4] == pytest.approx(81 / 49, rel=1e-5)
    assert corrected.sum() == pytest.approx(1.0, abs=1e-6)


def _dead_end_step(implementation, exact):
    """The likelihood of the dead-end view from the uniform belief on CORRIDOR, the corrected
    belief, and that belief after two left turns and a sure step."""
    if implementation == "numpy":
        likelihood = reference.heading_likelihood(DEAD_END, CORRIDOR, exact)
        corrected = reference.heading_corrected_belief(
            reference.uniform_heading_belief(CORRIDOR), likelihood, 2.0, 1.0
        )
        turned = reference.turned_belief(reference.turned_belief(corrected, 1), 1)
        return likelihood, {
            "corrected": corrected,
            "moved": reference.heading_predictive_belief(turned, CORRIDOR, 1.0),
        }
    from cmn_taichi.filter.heading_kernels import HeadingBayesFilter

    taichi_filter = HeadingBayesFilter(CORRIDOR, 1, 2.0, 1.0, exact)
    taichi_filter.correct(DEAD_END[None])
    corrected = taichi_filter.belief()[0]
    taichi_filter.turn([1])
    taichi_filter.turn([1])
    taichi_filter.predict([1.0])
    return taichi_filter.likelihood()[0], {
        "corrected": corrected,
        "moved": taichi_filter.belief()[0],
    }


@pytest.mark.parametrize("implementation", ["numpy", "taichi"])
def test_a_bump_in_the_corridor_by_hand(taichi_cpu, implementation):
    """From the uniform belief, a bump with free_ahead = f: of the 20 (heading, cell), 12 face
    a wall (east: (1, 4), (2, 1); north: the four corridor cells; west: (1, 1), (2, 1); south:
    (1, 2), (1, 3), (1, 4), (2, 1)) and keep weight 1, the 8 others f, so 1 / (12 + 8 f) and
    f / (12 + 8 f)."""
    f = 0.25
    blocked = {
        EAST: [(1, 4), (2, 1)],
        NORTH: [(1, 1), (1, 2), (1, 3), (1, 4)],
        WEST: [(1, 1), (2, 1)],
        SOUTH: [(1, 2), (1, 3), (1, 4), (2, 1)],
    }
    expected = np.zeros((4, *CORRIDOR.shape))
    for heading in range(4):
        for r, c in FREE_CELLS:
            expected[heading, r, c] = (1.0 if (r, c) in blocked[heading] else f) / (12 + 8 * f)
    if implementation == "numpy":
        belief = reference.heading_bump_belief(
            reference.uniform_heading_belief(CORRIDOR), CORRIDOR, f
        )
    else:
        from cmn_taichi.filter.heading_kernels import HeadingBayesFilter

        taichi_filter = HeadingBayesFilter(CORRIDOR, 3)
        taichi_filter.bump(np.array([False, True, False]), f)
        belief = taichi_filter.belief()[1]
        uniform = HeadingBayesFilter(CORRIDOR, 2).belief()
        np.testing.assert_array_equal(taichi_filter.belief()[[0, 2]], uniform)  # not bumped
    np.testing.assert_allclose(belief, expected, rtol=1e-6)


def test_turns_permute_layers_and_the_no_ops_keep_every_bit(taichi_cpu):
    """A left turn moves layer k to layer k + 1; left then right, and four lefts, give the
    belief back bit for bit, as do p = 0, turn 0, a bump of no episode and a correction of
    none."""
    rng = np.random.default_rng(31)
    coarse_map = _random_map(rng, (11, 14))
    taichi_filter = _stepped_filter(rng, coarse_map, 3)
    start = taichi_filter.belief()
    taichi_filter.turn([1, 1, 1])
    np.testing.assert_array_equal(taichi_filter.belief()[:, NORTH], start[:, EAST])
    np.testing.assert_array_equal(taichi_filter.belief()[:, EAST], start[:, SOUTH])
    taichi_filter.turn([-1, -1, -1])
    np.testing.assert_array_equal(taichi_filter.belief(), start)
    taichi_filter.turn([1, -1, 0])
    taichi_filter.turn([-1, 1, 0])
    np.testing.assert_array_equal(taichi_filter.belief(), start)
    for _ in range(4):
        taichi_filter.turn([1, 1, 1])
    np.testing.assert_array_equal(taichi_filter.belief(), start)
    taichi_filter.predict(np.zeros(3))
    taichi_filter.turn(np.zeros(3, dtype=np.int64))
    taichi_filter.bump(np.zeros(3, dtype=bool), 0.1)
    taichi_filter.correct(_observations(rng, coarse_map, 3, 3), np.zeros(3, dtype=bool))
    np.testing.assert_array_equal(taichi_filter.belief(), start)


def test_two_identical_runs_give_identical_bits(taichi_cpu):
    """No float atomics: the sums run in a fixed order, so a run repeats bit for bit, every
    step (predict, turn, correct, bump) included."""
    coarse_map = _random_map(np.random.default_rng(2), (21, 75))
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(9)
        taichi_filter = _stepped_filter(rng, coarse_map, 5, steps=4)
        taichi_filter.bump(rng.random(5) < 0.5, 0.3)
        runs.append((taichi_filter.belief(), taichi_filter.likelihood()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    _assert_normalised(runs[0][0])


def test_torch_tensors_give_the_same_beliefs_as_numpy(taichi_cpu):
    torch = pytest.importorskip("torch")
    from cmn_taichi.filter.heading_kernels import HeadingBayesFilter

    rng = np.random.default_rng(6)
    coarse_map = _random_map(rng, (10, 13))
    from_numpy, from_torch = HeadingBayesFilter(coarse_map, 3), HeadingBayesFilter(coarse_map, 3)
    for _ in range(2):
        p = rng.uniform(0, 1, size=3).astype(np.float32)
        local = _observations(rng, coarse_map, 3, 3)
        from_numpy.predict(p)
        from_numpy.correct(local)
        from_torch.predict(torch.from_numpy(p))
        from_torch.correct(torch.from_numpy(local))
    np.testing.assert_array_equal(from_torch.belief(), from_numpy.belief())


def test_importing_initialises_nothing_and_kernels_compile_without_warnings():
    """In a fresh process (kernels compile once per process, at first call): importing the
    module leaves Taichi uninitialised, and every method compiles without a warning."""
    script = textwrap.dedent(
        """
        import warnings
        import numpy as np
        from taichi.lang import impl
        from cmn_taichi.filter.heading_kernels import HeadingBayesFilter
        assert impl.get_runtime().prog is None, "importing the module initialised Taichi"
        from cmn_taichi.runtime import init_taichi
        init_taichi("cpu", num_threads=1)
        warnings.simplefilter("error")
        taichi_filter = HeadingBayesFilter(np.zeros((6, 9), np.uint8), 2)
        for size in (3, 5, 9, 32):
            taichi_filter.predict(np.array([0.5, 1.0]))
            taichi_filter.turn(np.array([1, -1]))
            taichi_filter.correct(np.ones((2, size, size), np.float32), np.array([True, False]))
            taichi_filter.bump(np.array([True, False]), 0.2)
        taichi_filter.reset([1])
        taichi_filter.reset_to_likelihood([0])
        """
    )
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    assert "Warning" not in result.stderr, result.stderr
