"""The counter-based generator (:mod:`cmn_taichi.filter.counter_rng`): SplitMix64's published
outputs, a plain-Python oracle, the Taichi functions against the NumPy ones, and Box-Muller's
normals against the closed form."""

import numpy as np
import pytest

from cmn_taichi.filter import counter_rng

MASK = 2**64 - 1
# SplitMix64 seeded with 1234567: its first five outputs, as published with the reference code
SEED, PUBLISHED = (
    1234567,
    [
        6457827717110365317,
        3203168211198807973,
        9817491932198370423,
        4593380528125082431,
        16408922859458223821,
    ],
)


def _splitmix64(state: int) -> tuple[int, int]:
    """One step of SplitMix64 in Python integers: (next state, output)."""
    state = (state + 0x9E3779B97F4A7C15) & MASK
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return state, z ^ (z >> 31)


def _python_bits(key: int, count: int) -> int:
    """Counter ``count`` of ``key``: the state after ``count`` increments, mixed."""
    return _splitmix64((key + (count - 1) * 0x9E3779B97F4A7C15) & MASK)[1]


def _random_pairs(n, seed=0):
    """(key, counter) pairs, uint64, half the keys above 2^63."""
    rng = np.random.default_rng(seed)
    return rng.integers(2**64, size=n, dtype=np.uint64), rng.integers(
        2**64, size=n, dtype=np.uint64
    )


def test_the_python_oracle_gives_the_published_outputs():
    state, outputs = SEED, []
    for _ in range(5):
        state, output = _splitmix64(state)
        outputs.append(output)
    assert outputs == PUBLISHED


def test_counters_one_to_five_of_a_key_are_splitmix64_seeded_with_it():
    np.testing.assert_array_equal(
        counter_rng.bits(SEED, np.arange(1, 6)), np.array(PUBLISHED, dtype=np.uint64)
    )


def test_numpy_bits_match_python_integers_for_any_key_and_counter():
    keys, counters = _random_pairs(200)
    expected = [_python_bits(int(k), int(c)) for k, c in zip(keys, counters, strict=True)]
    np.testing.assert_array_equal(counter_rng.bits(keys, counters), np.array(expected, np.uint64))


def test_the_counter_layout():
    assert int(counter_rng.counter(3, 5, 7)) == 3 * 2**40 + 5 * 2**8 + 7
    events, particles, draws = np.meshgrid(np.arange(3), np.arange(300), np.arange(4))
    counters = counter_rng.counter(events, particles, draws).ravel()
    assert np.unique(counters).size == counters.size  # every draw its own counter
    # the largest fields fit: a particle index up to 2^32 - 1 does not reach the event's bits
    assert int(counter_rng.counter(1, 2**32 - 1, 255)) == 2**40 + (2**32 - 1) * 2**8 + 255


def test_uniforms_are_the_top_24_bits_of_each_half():
    keys, counters = _random_pairs(100, seed=1)
    got = counter_rng.uniforms(keys, counters)
    assert got.dtype == np.float32 and got.shape == (100, 2)
    for (k, c), (upper, lower) in zip(zip(keys, counters, strict=True), got, strict=True):
        word = _python_bits(int(k), int(c))
        assert upper == (word >> 40) / 2**24
        assert lower == ((word & 0xFFFFFFFF) >> 8) / 2**24
    many = counter_rng.uniforms(SEED, np.arange(100_000))
    assert many.min() >= 0.0 and many.max() < 1.0
    assert many.mean() == pytest.approx(0.5, abs=0.005)
    assert np.corrcoef(many[:, 0], many[:, 1])[0, 1] == pytest.approx(0.0, abs=0.01)


def test_box_muller_matches_the_closed_form_and_is_standard_normal():
    u = counter_rng.uniforms(SEED, np.arange(200_000))
    z0, z1 = counter_rng.box_muller(u[:, 0], u[:, 1])
    u64 = u.astype(np.float64)
    radius = np.sqrt(-2.0 * np.log(1.0 - u64[:, 0]))
    angle = 2.0 * np.pi * u64[:, 1]
    np.testing.assert_allclose(z0, radius * np.cos(angle), rtol=0, atol=1e-6)
    np.testing.assert_allclose(z1, radius * np.sin(angle), rtol=0, atol=1e-6)
    for z in (z0, z1):
        assert z.dtype == np.float32
        assert z.mean() == pytest.approx(0.0, abs=0.01)
        assert z.std() == pytest.approx(1.0, abs=0.01)
        assert np.mean(np.abs(z) < 1.0) == pytest.approx(0.6827, abs=0.005)
    assert np.corrcoef(z0, z1)[0, 1] == pytest.approx(0.0, abs=0.01)
    # u = 0 (1 - u = 1) gives the centre, the largest uniform the far tail, both finite
    centre, _ = counter_rng.box_muller(np.float32(0.0), np.float32(0.0))
    tail, _ = counter_rng.box_muller(np.float32(1.0 - 2.0**-24), np.float32(0.0))
    assert centre == 0.0 and tail == pytest.approx(np.sqrt(2.0 * 24.0 * np.log(2.0)), rel=1e-6)


def test_the_tabled_log_cos_and_sin_are_float32_accurate():
    # every 7th of all 2^24 uniforms
    u = (np.arange(0, 2**24, 7, dtype=np.float64) / 2**24).astype(np.float32)
    v = np.float32(1.0) - u
    # to float32's rounding of e log 2 (its last bit: 2e-6 at log 2^-24 = -16.6)
    np.testing.assert_allclose(counter_rng._log(v), np.log(v.astype(np.float64)), atol=2e-6)
    cos, sin = counter_rng._cos_sin_turns(u)
    angle = 2.0 * np.pi * u.astype(np.float64)
    np.testing.assert_allclose(cos, np.cos(angle), rtol=0, atol=2e-7)
    np.testing.assert_allclose(sin, np.sin(angle), rtol=0, atol=2e-7)


def test_taichi_functions_give_numpy_s_bits_uniforms_and_normals(taichi_cpu):
    import taichi as ti

    @ti.kernel
    def draw(
        keys: ti.types.ndarray(dtype=ti.u64, ndim=1),
        counters: ti.types.ndarray(dtype=ti.u64, ndim=1),
        bits: ti.types.ndarray(dtype=ti.u64, ndim=1),
        uniforms: ti.types.ndarray(dtype=ti.f32, ndim=2),
        normals: ti.types.ndarray(dtype=ti.f32, ndim=2),
        log_table: ti.types.ndarray(dtype=ti.f32, ndim=2),
        angle_table: ti.types.ndarray(dtype=ti.f32, ndim=2),
    ):
        for i in range(keys.shape[0]):
            bits[i] = counter_rng.ti_bits(keys[i], counters[i])
            u = counter_rng.ti_uniforms(keys[i], counters[i])
            uniforms[i, 0], uniforms[i, 1] = u[0], u[1]
            z = counter_rng.ti_box_muller(u[0], u[1], log_table, angle_table)
            normals[i, 0], normals[i, 1] = z[0], z[1]

    @ti.kernel
    def layout(
        events: ti.types.ndarray(dtype=ti.u64, ndim=1),
        particles: ti.types.ndarray(dtype=ti.i32, ndim=1),
        draws: ti.types.ndarray(dtype=ti.i32, ndim=1),
        out: ti.types.ndarray(dtype=ti.u64, ndim=1),
    ):
        for i in range(out.shape[0]):
            out[i] = counter_rng.ti_counter(events[i], particles[i], draws[i])

    keys, counters = _random_pairs(50_000, seed=2)
    keys[:2], counters[:2] = SEED, [1, 2]
    assert (keys >= 2**63).any()  # constants and keys above 2^63 as u64 in a kernel
    bits = np.zeros_like(keys)
    uniforms, normals = (np.zeros((keys.size, 2), np.float32) for _ in range(2))
    draw(keys, counters, bits, uniforms, normals, counter_rng.LOG_TABLE, counter_rng.ANGLE_TABLE)
    np.testing.assert_array_equal(bits, counter_rng.bits(keys, counters))
    assert bits[:2].tolist() == PUBLISHED[:2]
    np.testing.assert_array_equal(uniforms, counter_rng.uniforms(keys, counters))
    z0, z1 = counter_rng.box_muller(uniforms[:, 0], uniforms[:, 1])
    # the same float32 operations: equal but for a multiply and add a compiler may fuse
    np.testing.assert_allclose(normals[:, 0], z0, rtol=0, atol=1e-6)
    np.testing.assert_allclose(normals[:, 1], z1, rtol=0, atol=1e-6)

    rng = np.random.default_rng(3)
    events = rng.integers(2**24, size=1000, dtype=np.uint64)
    particles, draws = rng.integers(0, 2**31, 1000, np.int32), rng.integers(0, 256, 1000, np.int32)
    out = np.zeros(1000, np.uint64)
    layout(events, particles, draws, out)
    np.testing.assert_array_equal(out, counter_rng.counter(events, particles, draws))
