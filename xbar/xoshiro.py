"""Random streams for compiled code: xoshiro256** generators with their state in an array.

Compiled kernels that draw random numbers one cell at a time (cycle-to-cycle noise,
stochastic switching, read noise, stochastic rounding) keep each stream's state as a
``(4,)`` uint64 array: a NumPy :class:`numpy.random.Generator` object is costly to pass
into compiled code, an array is not.  Every state is seeded from a Generator
(:func:`stream_from`), so one seed still fixes every draw.

The generator is xoshiro256** (Blackman and Vigna, "Scrambled linear pseudorandom
number generators", ACM TOMS 2021): period 2^256 - 1, 53-bit uniform doubles from the
top bits, normals by the Box-Muller transform.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_MASK = (1 << 64) - 1


def stream_from(rng: np.random.Generator) -> np.ndarray:
    """A xoshiro256** state seeded from ``rng``: ``(4,)`` uint64, never all zero."""
    state = rng.integers(0, 2**64, size=4, dtype=np.uint64)
    if not state.any():
        state[0] = 1
    return state


@numba.njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << numba.uint64(k)) | (x >> numba.uint64(64 - k))


@numba.njit(cache=True)
def next_u64(st):
    """The next 64-bit output of the stream whose state is ``st`` (advanced in place)."""
    s0 = st[0]
    s1 = st[1]
    s2 = st[2]
    s3 = st[3]
    result = _rotl(s1 * numba.uint64(5), 7) * numba.uint64(9)
    t = s1 << numba.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    st[0] = s0
    st[1] = s1
    st[2] = s2
    st[3] = s3
    return result


@numba.njit(cache=True)
def uniform(st):
    """A uniform double in ``[0, 1)`` from the stream ``st``."""
    return float(next_u64(st) >> numba.uint64(11)) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True)
def normal(st):
    """A standard normal draw from the stream ``st`` (Box-Muller, two uniforms)."""
    u1 = 1.0 - uniform(st)  # in (0, 1]
    u2 = uniform(st)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
