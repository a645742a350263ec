"""A counter-based random number generator, the same in NumPy and in Taichi: MCSE's particle
filter draws inside its kernels with it, and its NumPy reference replays the same draws.

A draw is a pure function of an episode's key and a counter: the SplitMix64 mix (Steele, Lea
and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014) of the state
``key + counter * 0x9E3779B97F4A7C15`` (mod 2^64). SplitMix64 seeded with ``key`` outputs, in
turn, the draws of counters 1, 2, 3, ... Nothing is kept between draws, so that every particle
of every episode can draw at once, in any order, on any number of threads.

The counter of a draw is laid out as ``event << 40 | particle << 8 | draw``:

- ``event`` (24 bits): the episode's random events numbered from 0, one per placement, move,
  resampling or restart that draws, counted by the filter in the episode's slot;
- ``particle`` (32 bits): the particle that draws (0 for a draw of the whole episode);
- ``draw`` (8 bits): the draw within the particle's share of the event.

Each draw's 64 bits give two float32 uniforms in [0, 1): the top 24 bits of its upper and of
its lower half, times 2^-24, exact in both versions, so that NumPy and Taichi agree bit for
bit. Normals come in pairs from two uniforms by Box-Muller, on ``1 - u`` so that the
logarithm never sees 0. Its logarithm, cosine and sine come from small tables and a short
series (:func:`_log`, :func:`_cos_sin_turns`: the normals within 1e-6 of the exact
transform), in plain float32 arithmetic that both versions share, so that their normals agree
to the last bit or so (a compiler may fuse or reorder float operations); in a kernel this is four
times faster than the library's functions, which Taichi's CPU code calls one value at a time.
The kernels take the tables as arguments (:data:`LOG_TABLE`, :data:`ANGLE_TABLE`).

The NumPy functions broadcast over arrays of keys and counters (uint64, wrapping arithmetic);
the Taichi ones (``ti_`` in front) are ``@ti.func`` for kernels. (No ``from __future__ import
annotations`` here: Taichi reads the annotations as objects.)
"""

import numpy as np
import taichi as ti

GOLDEN_GAMMA = 0x9E3779B97F4A7C15  # SplitMix64's increment of the state per draw
MIX_1 = 0xBF58476D1CE4E5B9  # the multipliers of its output mix
MIX_2 = 0x94D049BB133111EB
EVENT_SHIFT = 40
PARTICLE_SHIFT = 8
UNIFORM_BITS = 24  # float32's mantissa and its implicit bit: every such uniform is exact
LOG_2 = float(np.log(2.0))
LOG_TABLE_BITS, ANGLE_TABLE_BITS = 7, 10
_NEAREST = 1.0 + np.arange(2**LOG_TABLE_BITS + 1) / 2**LOG_TABLE_BITS
LOG_TABLE = np.stack([np.log(_NEAREST), 1.0 / _NEAREST], axis=1).astype(np.float32)
"""(2^7 + 1, 2) float32: log c and 1 / c for c = 1 + j / 2^7, for Box-Muller's logarithm."""
_ANGLES = 2.0 * np.pi * np.arange(2**ANGLE_TABLE_BITS + 1) / 2**ANGLE_TABLE_BITS
ANGLE_TABLE = np.stack([np.cos(_ANGLES), np.sin(_ANGLES)], axis=1).astype(np.float32)
"""(2^10 + 1, 2) float32: the cosine and the sine of 2 pi j / 2^10, for Box-Muller's angle."""


def counter(event, particle, draw) -> np.ndarray:
    """The counter (uint64) of a draw: ``event << 40 | particle << 8 | draw``, broadcast."""
    event, particle, draw = (np.asarray(x, dtype=np.uint64) for x in (event, particle, draw))
    return (event << EVENT_SHIFT) | (particle << PARTICLE_SHIFT) | draw


def bits(key, counters) -> np.ndarray:
    """The 64 random bits (uint64) of each counter of ``key``, broadcast."""
    z = np.asarray(key, dtype=np.uint64)
    with np.errstate(over="ignore"):  # uint64 arithmetic wraps mod 2^64, as SplitMix64's
        z = z + np.asarray(counters, dtype=np.uint64) * np.uint64(GOLDEN_GAMMA)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(MIX_1)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(MIX_2)
    return z ^ (z >> np.uint64(31))


def uniforms(key, counters) -> np.ndarray:
    """The two float32 uniforms in [0, 1) of each counter of ``key``, on a last axis of 2: the
    top 24 bits of the upper and of the lower 32 bits over 2^24."""
    word = bits(key, counters)
    halves = np.stack([word >> np.uint64(32), word & np.uint64(0xFFFFFFFF)], axis=-1)
    top = halves >> np.uint64(32 - UNIFORM_BITS)
    return top.astype(np.float32) * np.float32(2.0**-UNIFORM_BITS)


def box_muller(u0, u1) -> tuple[np.ndarray, np.ndarray]:
    """Two independent standard normals (float32) from two uniforms in [0, 1):
    ``sqrt(-2 log(1 - u0))`` times the cosine and the sine of ``2 pi u1``."""
    u0, u1 = np.asarray(u0, dtype=np.float32), np.asarray(u1, dtype=np.float32)
    radius = np.sqrt(np.float32(-2.0) * _log(np.float32(1.0) - u0))
    cos, sin = _cos_sin_turns(u1)
    return radius * cos, radius * sin


def _log(v: np.ndarray) -> np.ndarray:
    """The natural logarithm of float32 ``v > 0``: v = m 2^e with m in [1, 2), m = c (1 + r)
    for c the nearest of the table's 1 + j / 2^7, log v = e log 2 + log c + log(1 + r), the
    last by its series to r^3 (|r| < 2^-8: error below 1e-10)."""
    bits = np.asarray(v, dtype=np.float32).view(np.int32)
    mantissa_bits = bits & 0x7FFFFF
    j = (mantissa_bits + (1 << (22 - LOG_TABLE_BITS))) >> (23 - LOG_TABLE_BITS)
    mantissa = (mantissa_bits | 0x3F800000).view(np.float32)
    nearest = np.float32(1.0) + j.astype(np.float32) * np.float32(2.0**-LOG_TABLE_BITS)
    r = (mantissa - nearest) * LOG_TABLE[j, 1]
    series = r * (np.float32(1.0) + r * (np.float32(-0.5) + r * np.float32(1.0 / 3.0)))
    exponent = ((bits >> 23) - 127).astype(np.float32)
    return exponent * np.float32(LOG_2) + LOG_TABLE[j, 0] + series


def _cos_sin_turns(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cosine and the sine of ``2 pi t`` for float32 ``t`` in [0, 1): the table's nearest
    angle 2 pi j / 2^10, turned by the remainder d (|d| < pi / 2^10) with cos d = 1 - d^2 / 2
    and sin d = d (1 - d^2 / 6) (error below 1e-11)."""
    scaled = np.asarray(t, dtype=np.float32) * np.float32(2.0**ANGLE_TABLE_BITS)
    j = (scaled + np.float32(0.5)).astype(np.int32)
    d = (scaled - j.astype(np.float32)) * np.float32(2.0 * np.pi / 2.0**ANGLE_TABLE_BITS)
    d2 = d * d
    cos_d = np.float32(1.0) - np.float32(0.5) * d2
    sin_d = d * (np.float32(1.0) - d2 * np.float32(1.0 / 6.0))
    cos, sin = ANGLE_TABLE[j, 0], ANGLE_TABLE[j, 1]
    return cos * cos_d - sin * sin_d, sin * cos_d + cos * sin_d


@ti.func
def ti_counter(event: ti.u64, particle: ti.i32, draw: ti.i32) -> ti.u64:
    """:func:`counter` in a kernel."""
    # + rather than |, the same on fields that do not overlap: the compiler then turns the
    # counter's multiply in ti_bits into an addition from one particle to the next
    return (
        (event << EVENT_SHIFT)
        + (ti.cast(particle, ti.u64) << PARTICLE_SHIFT)
        + ti.cast(draw, ti.u64)
    )


@ti.func
def ti_bits(key: ti.u64, count: ti.u64) -> ti.u64:
    """:func:`bits` in a kernel (the constants above 2^63 as u64, never as signed literals)."""
    z = key + count * ti.u64(GOLDEN_GAMMA)
    z = (z ^ (z >> 30)) * ti.u64(MIX_1)
    z = (z ^ (z >> 27)) * ti.u64(MIX_2)
    return z ^ (z >> 31)


@ti.func
def ti_uniforms(key: ti.u64, count: ti.u64) -> ti.math.vec2:
    """:func:`uniforms` in a kernel."""
    word = ti_bits(key, count)
    upper = ti.cast(word >> (64 - UNIFORM_BITS), ti.i32)
    lower = ti.cast((word & ti.u64(0xFFFFFFFF)) >> (32 - UNIFORM_BITS), ti.i32)
    return ti.math.vec2(ti.cast(upper, ti.f32), ti.cast(lower, ti.f32)) * (2.0**-UNIFORM_BITS)


@ti.func
def ti_box_muller(
    u0: ti.f32,
    u1: ti.f32,
    log_table: ti.template(),
    angle_table: ti.template(),
) -> ti.math.vec2:
    """:func:`box_muller` in a kernel, given :data:`LOG_TABLE` and :data:`ANGLE_TABLE`."""
    radius = ti.sqrt(-2.0 * _ti_log(1.0 - u0, log_table))
    return radius * _ti_cos_sin_turns(u1, angle_table)


@ti.func
def _ti_log(v: ti.f32, log_table: ti.template()) -> ti.f32:
    """:func:`_log` in a kernel."""
    bits = ti.bit_cast(v, ti.i32)
    mantissa_bits = bits & 0x7FFFFF
    j = (mantissa_bits + (1 << (22 - LOG_TABLE_BITS))) >> (23 - LOG_TABLE_BITS)
    mantissa = ti.bit_cast(mantissa_bits | 0x3F800000, ti.f32)
    nearest = 1.0 + ti.cast(j, ti.f32) * (2.0**-LOG_TABLE_BITS)
    r = (mantissa - nearest) * log_table[j, 1]
    series = r * (1.0 + r * (-0.5 + r * (1.0 / 3.0)))
    return ti.cast((bits >> 23) - 127, ti.f32) * LOG_2 + log_table[j, 0] + series


@ti.func
def _ti_cos_sin_turns(t: ti.f32, angle_table: ti.template()) -> ti.math.vec2:
    """:func:`_cos_sin_turns` in a kernel."""
    scaled = t * (2.0**ANGLE_TABLE_BITS)
    j = ti.cast(scaled + 0.5, ti.i32)
    d = (scaled - ti.cast(j, ti.f32)) * ti.cast(2.0 * np.pi / 2.0**ANGLE_TABLE_BITS, ti.f32)
    d2 = d * d
    cos_d = 1.0 - 0.5 * d2
    sin_d = d * (1.0 - d2 * (1.0 / 6.0))
    cos, sin = angle_table[j, 0], angle_table[j, 1]
    return ti.math.vec2(cos * cos_d - sin * sin_d, sin * cos_d + cos * sin_d)
