"""Poisson encoding of images into input spike events.

Each pixel drives one input neuron firing as a Bernoulli process per time step
with probability ``rate * dt``, ``rate = intensity / max_intensity * max_rate``
(Brian2's ``PoissonGroup``).  It is drawn exactly as that process: a binomial
spike count ``k`` per input, then ``k`` *distinct* steps chosen uniformly (a
step drawn twice for one input is drawn again until it is new), then sorted by
step into a compressed row layout (``ptr``, ``inputs``).  So an input spikes at
most once per step, as in Brian2.
"""

from __future__ import annotations

import numba
import numpy as np

from xbar.errors import DataError


@numba.njit(cache=True)
def _bucket(cells, counts, steps, n_in, n_steps, n_keys):
    """Counting sort of the spikes by (image, step): returns ``ptr`` and ``inputs``."""
    ptr = np.zeros(n_keys + 1, dtype=np.int64)
    keys = np.empty(steps.size, dtype=np.int64)
    q = 0
    for c in range(cells.size):
        img = cells[c] // n_in
        for _ in range(counts[c]):
            k = img * n_steps + steps[q]
            keys[q] = k
            ptr[k + 1] += 1
            q += 1
    for k in range(n_keys):
        ptr[k + 1] += ptr[k]
    fill = ptr[:-1].copy()
    inputs = np.empty(steps.size, dtype=np.int64)
    q = 0
    for c in range(cells.size):
        i = cells[c] % n_in
        for _ in range(counts[c]):
            k = keys[q]
            inputs[fill[k]] = i
            fill[k] += 1
            q += 1
    return ptr, inputs


@numba.njit(cache=True)
def _repeats(counts, steps, n_steps):
    """Mask of the spikes whose step an earlier spike of the same input already has."""
    owner = np.full(n_steps, -1, dtype=np.int64)
    rep = np.zeros(steps.size, dtype=np.bool_)
    q = 0
    for c in range(counts.size):
        for _ in range(counts[c]):
            st = steps[q]
            if owner[st] == c:
                rep[q] = True
            else:
                owner[st] = c
            q += 1
    return rep


def _distinct_steps(counts: np.ndarray, n_steps: int, rng: np.random.Generator) -> np.ndarray:
    """For each group of ``counts[c]`` spikes, distinct uniform steps in ``[0, n_steps)``.

    Every step is drawn uniformly and a repeat within its group drawn again;
    the procedure commutes with any relabelling of the steps, so each group's
    set of steps is a uniformly random ``counts[c]``-subset.
    """
    steps = rng.integers(0, n_steps, size=int(counts.sum()))
    rep = _repeats(counts, steps, n_steps)
    while rep.any():
        steps[rep] = rng.integers(0, n_steps, size=int(rep.sum()))
        rep = _repeats(counts, steps, n_steps)
    return steps


def rates_Hz(images: np.ndarray, max_intensity: float, max_rate_Hz: float) -> np.ndarray:
    """Poisson rates (Hz) of the input neurons for ``images`` (``(..., n_pixels)``)."""
    return np.clip(np.asarray(images, dtype=np.float64), 0.0, None) * (max_rate_Hz / max_intensity)


def poisson_events(
    rates: np.ndarray, n_steps: int, dt_s: float, *, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Draw Poisson input spike events for one or many images.

    Parameters
    ----------
    rates
        ``(n_inputs,)`` or ``(n_images, n_inputs)`` rates in Hz.
    n_steps
        Steps of the presentation.
    dt_s
        Time step (s).
    rng
        The random generator (keyword-only).

    Returns
    -------
    ptr : numpy.ndarray
        ``(n_images * n_steps + 1,)`` int64 offsets; the events of image ``b``
        at step ``n`` are ``inputs[ptr[b*n_steps + n] : ptr[b*n_steps + n + 1]]``.
    inputs : numpy.ndarray
        int64 input indices.
    """
    rates = np.asarray(rates, dtype=np.float64)
    if rates.ndim == 1:
        rates = rates[None, :]
    if rates.ndim != 2:
        raise DataError(f"rates must be 1-D or 2-D (got shape {rates.shape})", field="rates")
    p = rates * dt_s
    if np.any(p < 0) or np.any(p > 1) or not np.all(np.isfinite(p)):
        raise DataError("rate * dt must lie in [0, 1]", field="rates")
    n_img, n_in = p.shape
    flat = p.ravel()
    cells = np.flatnonzero(flat > 0)  # only active pixels draw (most MNIST pixels are 0)
    counts = rng.binomial(n_steps, flat[cells]).astype(np.int64)
    steps = _distinct_steps(counts, n_steps, rng)
    return _bucket(
        cells.astype(np.int64), counts, steps.astype(np.int64), n_in, n_steps, n_img * n_steps
    )


@numba.njit(cache=True, parallel=True)
def _events_parallel(p, n_steps, seeds):
    # np.random.* inside a numba kernel is numba's own per-thread generator (numba has no
    # Generator objects in parallel loops); each image seeds it from the run's SeedSequence,
    # so the draws do not depend on thread scheduling.
    n_img, n_in = p.shape
    counts = np.zeros(n_img, dtype=np.int64)
    for b in numba.prange(n_img):
        np.random.seed(seeds[b])  # noqa: NPY002 (numba's in-kernel generator)
        c = 0
        for i in range(n_in):
            if p[b, i] > 0.0:
                c += np.random.binomial(n_steps, p[b, i])  # noqa: NPY002
        counts[b] = c
    start = np.zeros(n_img + 1, dtype=np.int64)
    for b in range(n_img):
        start[b + 1] = start[b] + counts[b]
    ptr = np.zeros(n_img * n_steps + 1, dtype=np.int64)
    inputs = np.empty(start[n_img], dtype=np.int64)
    for b in numba.prange(n_img):
        # the same stream again: the same counts, then the steps
        np.random.seed(seeds[b])  # noqa: NPY002 (numba's in-kernel generator)
        k_in = np.empty(counts[b], dtype=np.int64)
        q = 0
        for i in range(n_in):
            if p[b, i] > 0.0:
                k = np.random.binomial(n_steps, p[b, i])  # noqa: NPY002
                for _ in range(k):
                    k_in[q] = i
                    q += 1
        steps = np.empty(counts[b], dtype=np.int64)
        hist = np.zeros(n_steps + 1, dtype=np.int64)
        owner = np.full(n_steps, -1, dtype=np.int64)  # input that last took each step
        for q in range(counts[b]):
            st = np.random.randint(0, n_steps)  # noqa: NPY002
            while owner[st] == k_in[q]:  # one spike per input and step
                st = np.random.randint(0, n_steps)  # noqa: NPY002
            owner[st] = k_in[q]
            steps[q] = st
            hist[st + 1] += 1
        for n in range(n_steps):
            hist[n + 1] += hist[n]
        base = b * n_steps
        for n in range(n_steps):
            ptr[base + n + 1] = start[b] + hist[n + 1]
        fill = hist[:-1].copy()
        for q in range(counts[b]):
            st = steps[q]
            inputs[start[b] + fill[st]] = k_in[q]
            fill[st] += 1
    return ptr, inputs


def poisson_events_batch(
    rates: np.ndarray, n_steps: int, dt_s: float, *, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`poisson_events` for many images, drawn in parallel (compiled).

    Each image gets its own stream, seeded from ``rng``, so the events do not
    depend on the number of threads.  Same layout and distribution as
    :func:`poisson_events` (not the same draws).
    """
    rates = np.atleast_2d(np.asarray(rates, dtype=np.float64))
    p = rates * dt_s
    if np.any(p < 0) or np.any(p > 1) or not np.all(np.isfinite(p)):
        raise DataError("rate * dt must lie in [0, 1]", field="rates")
    seeds = rng.integers(0, 2**31 - 1, size=p.shape[0])
    return _events_parallel(np.ascontiguousarray(p), n_steps, seeds)
