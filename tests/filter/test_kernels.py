"""The batched Taichi kernels against the NumPy reference (:mod:`cmn_taichi.filter.bayes`)."""

import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

from cmn_taichi.filter import bayes

ODD_SIZES = (3, 5, 7, 9, 11)  # CMN observes 3 x 3; RMN's rescaled observations reach 11 x 11


def _random_map(rng, shape):
    grid = (rng.random(shape) < 0.3).astype(np.uint8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 1
    return grid


def _stepped_filter(rng, coarse_map, batch, steps=4, n=3):
    """A filter after a few predict / correct steps, so that beliefs differ between episodes."""
    from cmn_taichi.filter.kernels import BatchBayesFilter

    taichi_filter = BatchBayesFilter(coarse_map, batch)
    for _ in range(steps):
        taichi_filter.predict(rng.integers(0, 4, size=batch), rng.uniform(0, 1, size=batch))
        taichi_filter.correct((rng.random((batch, n, n)) < 0.4).astype(np.float32))
    return taichi_filter


def test_measurement_likelihood_any_odd_n_matches_numpy_without_warnings(taichi_cpu):
    import taichi as ti

    from cmn_taichi.filter import kernels

    rng = np.random.default_rng(11)
    coarse_map = _random_map(rng, (19, 70))
    batch = 3
    taichi_filter = kernels.BatchBayesFilter(coarse_map, batch)
    local = {n: rng.random((batch, n, n)).astype(np.float32) for n in ODD_SIZES}
    padded = {n: taichi_filter.measurement.padded_map(n) for n in ODD_SIZES}
    out = ti.ndarray(ti.f32, (batch, *coarse_map.shape))
    runtime = ti.lang.impl.get_runtime()
    compiled = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # any warning fails the test, listed (not only the first)
        for n in ODD_SIZES:
            kernels.measurement_likelihood(local[n], padded[n], out)
            compiled[n] = runtime.get_num_compiled_functions()
            for b in range(batch):
                expected = bayes.measurement_likelihood(local[n][b], coarse_map)
                np.testing.assert_allclose(out.to_numpy()[b], expected, atol=1e-6, err_msg=f"{n}")
    assert not caught, [str(w.message) for w in caught]
    assert compiled[7] == compiled[9] == compiled[11]  # one kernel serves every large n


def test_kernels_compile_without_warnings_in_a_fresh_process():
    """Kernels compile once per process, at first call: a fresh one makes sure this test sees
    every compilation, whatever ran earlier in the session. Importing the kernels must not
    import torch."""
    script = textwrap.dedent(
        """
        import sys, warnings
        import numpy as np
        from cmn_taichi.filter.kernels import BatchBayesFilter
        assert "torch" not in sys.modules, "the kernels module imports torch"
        from cmn_taichi.runtime import init_taichi
        init_taichi("cpu", num_threads=1)
        warnings.simplefilter("error")
        taichi_filter = BatchBayesFilter(np.zeros((6, 9), np.uint8), 2)
        for n in (3, 5, 7, 9, 11):
            taichi_filter.predict(np.array([0, 1]), np.array([0.5, 1.0]))
            taichi_filter.correct(np.ones((2, n, n), np.float32))
        taichi_filter.reset([1])
        taichi_filter.reset_to_likelihood([0])
        """
    )
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    assert "Warning" not in result.stderr, result.stderr


@pytest.mark.parametrize("n", [3, 5])
def test_taichi_kernels_match_the_numpy_reference(taichi_cpu, n):
    from cmn_taichi.filter.kernels import BatchBayesFilter

    rng = np.random.default_rng(7)
    coarse_map = _random_map(rng, (23, 31))
    batch = 6
    taichi_filter = BatchBayesFilter(coarse_map, batch)
    reference = [bayes.uniform_belief(coarse_map) for _ in range(batch)]
    np.testing.assert_allclose(taichi_filter.belief(), np.stack(reference), atol=1e-7)
    for _ in range(8):
        headings = rng.integers(0, 4, size=batch)
        p = rng.uniform(0, 1, size=batch) * (rng.random(batch) < 0.7)  # some turns (p = 0)
        local = (rng.random((batch, n, n)) < 0.4).astype(np.float32)
        taichi_filter.predict(headings, p)
        taichi_filter.correct(local)
        for b in range(batch):
            predicted = bayes.predictive_belief(reference[b], coarse_map, headings[b], p[b])
            lik = bayes.measurement_likelihood(local[b], coarse_map)
            np.testing.assert_allclose(taichi_filter.likelihood()[b], lik, atol=1e-6)
            reference[b] = bayes.corrected_belief(predicted, lik)
        np.testing.assert_allclose(taichi_filter.belief(), np.stack(reference), atol=2e-6)
    assert np.allclose(taichi_filter.belief().sum(axis=(1, 2)), 1.0, atol=1e-5)


@pytest.mark.parametrize("n", [3, 9])
def test_torch_tensors_give_the_same_beliefs_as_numpy(taichi_cpu, n):
    torch = pytest.importorskip("torch")
    from cmn_taichi.filter.kernels import BatchBayesFilter, _as_f32

    rng = np.random.default_rng(5)
    coarse_map = _random_map(rng, (17, 29))
    batch = 4
    from_numpy, from_torch = (
        BatchBayesFilter(coarse_map, batch),
        BatchBayesFilter(coarse_map, batch),
    )
    for step in range(3):
        headings = rng.integers(0, 4, size=batch)
        p = rng.uniform(0, 1, size=batch).astype(np.float32)
        local = (rng.random((batch, n, n)) < 0.4).astype(np.float32)
        from_numpy.predict(headings, p)
        from_numpy.correct(local)
        tensor = torch.from_numpy(local.copy())
        assert _as_f32(tensor) is tensor  # a contiguous float32 tensor reaches the kernel as is
        if step == 2:  # a float64, non-contiguous tensor is converted first
            tensor = torch.from_numpy(local.transpose(0, 2, 1).astype(np.float64)).transpose(1, 2)
        from_torch.predict(torch.from_numpy(headings), torch.from_numpy(p))
        from_torch.correct(tensor)
        np.testing.assert_array_equal(from_torch.belief(), from_numpy.belief())


def test_reset_rewrites_only_the_chosen_episodes(taichi_cpu):
    rng = np.random.default_rng(3)
    coarse_map = _random_map(rng, (21, 75))
    batch = 6
    taichi_filter = _stepped_filter(rng, coarse_map, batch)
    before = taichi_filter.belief()
    uniform = bayes.uniform_belief(coarse_map).astype(np.float32)
    chosen, others = [1, 4], [0, 2, 3, 5]
    taichi_filter.reset(np.array(chosen))
    after = taichi_filter.belief()
    np.testing.assert_array_equal(after[others], before[others])
    np.testing.assert_array_equal(after[chosen], np.stack([uniform, uniform]))
    taichi_filter.reset(np.arange(batch) == 2)  # a boolean mask works too
    np.testing.assert_array_equal(taichi_filter.belief()[2], uniform)
    taichi_filter.reset()
    np.testing.assert_array_equal(taichi_filter.belief(), np.stack([uniform] * batch))


def test_reset_to_likelihood_rewrites_only_the_chosen_episodes(taichi_cpu):
    rng = np.random.default_rng(4)
    coarse_map = _random_map(rng, (21, 75))
    batch = 6
    taichi_filter = _stepped_filter(rng, coarse_map, batch)
    local = (rng.random((batch, 3, 3)) < 0.4).astype(np.float32)
    local[2] = 2.0  # no cell explains it: the likelihood holds no mass (<= 0 everywhere)
    taichi_filter.correct(local)
    before, likelihood = taichi_filter.belief(), taichi_filter.likelihood()
    assert likelihood[2].max() <= 0.0
    taichi_filter.reset_to_likelihood(np.array([], dtype=np.int64))
    np.testing.assert_array_equal(taichi_filter.belief(), before)
    chosen, others = [0, 3], [1, 4, 5]
    taichi_filter.reset_to_likelihood(np.array([*chosen, 2]))
    after = taichi_filter.belief()
    np.testing.assert_array_equal(after[others], before[others])
    np.testing.assert_array_equal(after[2], before[2])  # no likelihood mass: kept as it is
    for b in chosen:
        np.testing.assert_allclose(after[b], likelihood[b] / likelihood[b].sum(), rtol=1e-6)
        assert after[b].sum() == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("n", [3, 9])
def test_correct_weighs_only_the_chosen_episodes(taichi_cpu, n):
    """correct(chosen) on a subset: the chosen episodes' beliefs follow eq. 3 (the NumPy
    reference) with the bits a correction of every episode gives them, one whose observation no
    cell explains keeps its prediction, and the others keep their beliefs bit for bit; indices
    choose as the boolean mask does."""
    coarse_map = _random_map(np.random.default_rng(9), (21, 75))
    batch = 6
    filters = [_stepped_filter(np.random.default_rng(10), coarse_map, batch) for _ in range(3)]
    before = filters[0].belief()
    np.testing.assert_array_equal(filters[1].belief(), before)
    local = (np.random.default_rng(11).random((batch, n, n)) < 0.4).astype(np.float32)
    local[4] = 2.0  # no cell explains it: the likelihood holds no mass
    chosen = np.array([True, False, True, False, True, False])
    filters[0].correct(local, chosen)
    filters[1].correct(local)
    filters[2].correct(local, np.flatnonzero(chosen))
    after, every = filters[0].belief(), filters[1].belief()
    np.testing.assert_array_equal(after[~chosen], before[~chosen])
    np.testing.assert_array_equal(after[chosen], every[chosen])
    np.testing.assert_array_equal(filters[2].belief(), after)
    np.testing.assert_array_equal(after[4], before[4])
    for b in (0, 2):
        lik = bayes.measurement_likelihood(local[b], coarse_map)
        np.testing.assert_allclose(after[b], bayes.corrected_belief(before[b], lik), atol=2e-6)
        assert not np.array_equal(after[b], before[b])
    np.testing.assert_array_equal(filters[0].likelihood(), filters[1].likelihood())


@pytest.mark.parametrize("n", [3, 7])
def test_exact_match_likelihood_matches_numpy(taichi_cpu, n):
    import taichi as ti

    from cmn_taichi.filter import kernels

    rng = np.random.default_rng(n)
    coarse_map = _random_map(rng, (12, 15))
    taichi_filter = kernels.BatchBayesFilter(coarse_map, 4, exact=True)
    padded = np.pad(coarse_map, n // 2, constant_values=1).astype(np.float32)
    # two observations copied from the map (each matches at least its own cell), two random
    local = np.stack(
        [padded[3 : 3 + n, 4 : 4 + n], padded[6 : 6 + n, 2 : 2 + n]]
        + [(rng.random((n, n)) < 0.4).astype(np.float32) for _ in range(2)]
    )
    out = ti.ndarray(ti.f32, (4, *coarse_map.shape))
    kernels.measurement_likelihood(local, taichi_filter.measurement.padded_map(n), out, exact=True)
    for b in range(4):
        expected = bayes.measurement_likelihood(local[b], coarse_map, exact=True)
        np.testing.assert_allclose(out.to_numpy()[b], expected, rtol=1e-6)
    first = bayes.measurement_likelihood(local[0], coarse_map, exact=True)
    assert set(np.unique(first)) <= {0.0, bayes.MISMATCH, bayes.EXACT_MATCH}
    if coarse_map[3, 4] == 0:
        assert first[3, 4] == pytest.approx(bayes.EXACT_MATCH)


def test_predicted_maps_score_as_the_authors_cell_by_cell(taichi_cpu):
    """The lookup over the 512 crops against the plain reference: each free cell's crop
    upsampled to 32 x 32, both maps rounded, one cell at a time; a prediction that is a cell's
    own upsampled crop scores 1 there, and a corrected belief follows eq. 3."""
    from cmn_taichi.filter.kernels import BatchBayesFilter
    from cmn_taichi.filter.upsampling import upsample_labels

    rng = np.random.default_rng(21)
    coarse_map = _random_map(rng, (11, 75))  # wider than a chunk of columns
    free = np.argwhere(coarse_map == 0)
    r, c = free[len(free) // 2]
    padded = np.pad(coarse_map, 1, constant_values=1)
    own = upsample_labels(padded[r : r + 3, c : c + 3].astype(float))
    # the cell's own crop, noise, and values either side of the rounding threshold
    predictions = np.stack([own, rng.random((32, 32)), 0.45 + 0.1 * rng.random((32, 32))])
    predictions = predictions.astype(np.float32)
    taichi_filter = BatchBayesFilter(coarse_map, 3)
    prior = taichi_filter.belief()
    taichi_filter.correct(predictions)
    likelihood = taichi_filter.likelihood()
    for b in range(3):
        expected = bayes.predicted_likelihood(predictions[b], coarse_map)
        np.testing.assert_allclose(likelihood[b], expected, atol=1e-6)
        np.testing.assert_allclose(
            taichi_filter.belief()[b],
            bayes.corrected_belief(prior[b], expected, 2.0, 1.0),
            rtol=1e-4,
            atol=1e-9,
        )
    assert likelihood[0, r, c] == pytest.approx(1.0)


def test_pattern_scores_count_mismatched_pixels_as_the_plain_mean():
    """The bit-packed XOR count against every crop pattern is 1 - mean |a - b| of the rounded
    maps, pixel by pixel, for values on and about the rounding threshold (0.5 rounds to 0)."""
    from cmn_taichi.filter.kernels import crop_patterns, pattern_scores
    from cmn_taichi.filter.upsampling import upsample_labels

    rng = np.random.default_rng(5)
    predictions = np.stack(
        [rng.random((32, 32)), np.full((32, 32), 0.5), 0.49 + 0.02 * rng.random((32, 32))]
    ).astype(np.float32)
    scores = pattern_scores(predictions, crop_patterns(32))
    assert scores.shape == (3, 512) and scores.dtype == np.float32
    for code in (0, 1, 170, 511):
        crop = ((code >> np.arange(9)) & 1).reshape(3, 3).astype(float)
        pattern = np.round(upsample_labels(crop))
        for b in range(3):
            expected = 1.0 - np.abs(np.round(predictions[b]) - pattern).mean()
            assert scores[b, code] == pytest.approx(expected, abs=1e-7)


def test_a_belief_whose_mass_underflowed_to_zero_restarts_from_the_observation(taichi_cpu):
    """All the belief on one cell A of an open room (exactly 0 elsewhere, as float32 underflow
    leaves it), and an observation that A cannot give (every cell of the 3 x 3 occupied, A's
    crop all free: A's likelihood is 0): no allowed cell has mass, so the floor leaves the
    likelihood to the power w_obs alone, lik^2 / sum lik^2 (worked from eq. 3: the floored
    1e-12 ^ w_trans is the same factor on every allowed cell and cancels)."""
    from cmn_taichi.filter.kernels import BatchBayesFilter

    coarse_map = np.zeros((9, 11), np.uint8)
    coarse_map[0, :] = coarse_map[-1, :] = coarse_map[:, 0] = coarse_map[:, -1] = 1
    taichi_filter = BatchBayesFilter(coarse_map, 1)
    one_hot = np.zeros((1, *coarse_map.shape), np.float32)
    one_hot[0, 4, 5] = 1.0  # A, two cells from every wall
    taichi_filter._belief.from_numpy(one_hot.reshape(taichi_filter._belief.shape))
    observation = np.ones((1, 3, 3), np.float32)
    taichi_filter.correct(observation)
    likelihood = bayes.measurement_likelihood(observation[0], coarse_map)
    assert likelihood[4, 5] == 0.0 and likelihood.max() > 0
    expected = likelihood**2 / (likelihood**2).sum()
    np.testing.assert_allclose(taichi_filter.belief()[0], expected, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(
        bayes.corrected_belief(one_hot[0].astype(np.float64), likelihood), expected, atol=1e-12
    )


def test_predicted_maps_score_the_outside_as_occupied_on_a_map_without_a_border(taichi_cpu):
    """A user's own coarse map need not have an occupied border: its free edge cells' crops
    reach outside the map, which counts as occupied, in the kernel as in the plain reference."""
    from cmn_taichi.filter.kernels import BatchBayesFilter

    rng = np.random.default_rng(5)
    coarse_map = (rng.random((7, 40)) < 0.25).astype(np.uint8)
    coarse_map[0, :] = coarse_map[-1, :] = coarse_map[:, 0] = coarse_map[:, -1] = 0
    predictions = rng.random((2, 32, 32)).astype(np.float32)
    predictions[1] = 0.0  # all free: the edge cells, whose crops hold the outside, score less
    taichi_filter = BatchBayesFilter(coarse_map, 2)
    taichi_filter.correct(predictions)
    for b in range(2):
        expected = bayes.predicted_likelihood(predictions[b], coarse_map)
        np.testing.assert_allclose(taichi_filter.likelihood()[b], expected, atol=1e-6)
    corner, inside = (
        taichi_filter.likelihood()[1, 0, 0],
        bayes.predicted_likelihood(np.zeros((32, 32)), np.zeros((3, 3), np.uint8))[1, 1],
    )
    assert corner < inside == 1.0


def test_where_every_free_cell_scores_exactly_zero_the_prediction_is_kept(taichi_cpu):
    """One free cell, and a predicted map that is the exact complement of its upsampled crop:
    its score is 1 - 1 = 0, so no cell is allowed; the belief is the predictive one, kept
    rather than divided by a zero total (eq. 3 has no answer there)."""
    from cmn_taichi.filter.kernels import BatchBayesFilter
    from cmn_taichi.filter.upsampling import upsample_labels

    coarse_map = np.ones((3, 3), np.uint8)
    coarse_map[1, 1] = 0
    crop = upsample_labels(np.pad(coarse_map, 1, constant_values=1)[1:4, 1:4].astype(float))
    complement = (1.0 - np.round(crop)).astype(np.float32)[None]
    taichi_filter = BatchBayesFilter(coarse_map, 1)
    before = taichi_filter.belief().copy()
    taichi_filter.correct(complement)
    assert taichi_filter.likelihood()[0, 1, 1] == 0.0
    np.testing.assert_array_equal(taichi_filter.belief(), before)
    assert np.all(np.isfinite(taichi_filter.belief())) and before[0, 1, 1] == 1.0
