"""Reads of a device crossbar: the column outputs, the card's read noise, the ADC, the energy.

A read drives the word lines of the inputs that spike at ``v_read``; the column currents,
through the mapping, are the neurons' conductance increments in weight units.  What a read
sees without noise is ``w_read`` (the programmed weights for an ideal read ``I = G^T V``; the
weights the exact transfer matrix of the array with its wires gives for a nodal read,
:func:`nodal_read_terms`).  On top: the card's read noise, a normal draw per column output
whose variance is the sum of its cells' (``(sigma_read G / scale)^2``; the reference column's
draw is subtracted from every output of a reference-mapped array), then the column ADC
(``adc_bits`` over ``[0, adc_full_scale]``).  A training read costs ``v_read^2 t_read G_row``
per driven row.  The compiled loop (through :mod:`xbar.synapses.seam`) and
:meth:`~xbar.synapses.DeviceSynapses.forward` read through the same functions.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar import xoshiro as X
from xbar.synapses.layout import load_settings


@numba.njit(cache=True, inline="always")
def adc(x, bits, full_scale):
    """A column output (weight units) through a ``bits``-bit ADC over ``[0, full_scale]``."""
    lsb = full_scale / (2.0**bits - 1.0)
    k = np.rint(x / lsb)
    k = 0.0 if k < 0.0 else (2.0**bits - 1.0 if k > 2.0**bits - 1.0 else k)
    return k * lsb


@numba.njit(cache=True, inline="always")
def noise_or_adc(S):
    """Whether a read's outputs need more than the sum of their rows (noise or an ADC)."""
    return S.noisy_read | (S.adc_bits > 0)


@numba.njit(cache=True, inline="always")
def noise_and_convert(S, ref_var, noise_var, rng_read, ev_inp, lo, hi, out):
    """A read with the rows ``ev_inp[lo:hi]`` driven: the card's read noise (variances
    ``noise_var``, ``ref_var``; draws from ``rng_read``) on its noise-free outputs ``out`` (the
    sum of those rows), then the ADC, in place.  ``S`` is the settings record."""
    if S.noisy_read:
        ref = 0.0
        if not S.differential:
            var_ref = 0.0
            for q in range(lo, hi):
                var_ref += ref_var[ev_inp[q]]
            ref = math.sqrt(var_ref) * X.normal(rng_read)
        for j in range(out.size):
            var = 0.0
            for q in range(lo, hi):
                var += noise_var[ev_inp[q], j]
            out[j] += math.sqrt(var) * X.normal(rng_read) - ref
    if S.adc_bits > 0:
        for j in range(out.size):
            out[j] = adc(out[j], S.adc_bits, S.adc_full_scale)


@numba.njit(cache=True)
def read_batch(D, ev_ptr, ev_inp, out):
    """Reads ``b = 0 .. n-1`` with the rows ``ev_inp[ev_ptr[b]:ev_ptr[b+1]]`` driven, each
    into ``out[b]`` ``(n, n_out)`` (zeroed first): their rows, noise and ADC."""
    S = load_settings(D.settings[0])
    w_read = D.w_read
    ref_var = D.ref_var
    noise_var = D.noise_var
    rng = D.rng_read
    for b in range(out.shape[0]):
        o = out[b]
        for j in range(o.size):
            o[j] = 0.0
        lo = ev_ptr[b]
        hi = ev_ptr[b + 1]
        for q in range(lo, hi):
            row = w_read[ev_inp[q]]
            for j in range(o.size):
                o[j] += row[j]
        if noise_or_adc(S):
            noise_and_convert(S, ref_var, noise_var, rng, ev_inp, lo, hi, o)


def nodal_read_terms(
    T: np.ndarray, *, n_out: int, differential: bool, scale_S: float, read_noise: float
) -> tuple[np.ndarray, ...]:
    """What a nodal read sees, from the transfer matrix of the array with its wires.

    Parameters
    ----------
    T
        ``(rows, cols)`` transfer matrix: column currents per volt on each word line, S.
    n_out
        Weight columns (the first ``n_out`` physical columns).
    differential
        The mapping: ``G+/G-`` column pairs, or one reference column (``n_out``).
    scale_S
        Conductance per weight unit.
    read_noise
        The card's relative read noise.

    Returns
    -------
    w_read, noise_var, ref_var, row_g_S : numpy.ndarray
        ``(rows, n_out)`` weights read, ``(rows, n_out)`` and ``(rows,)`` read noise variances
        (weight units²), ``(rows,)`` each row's effective conductance (S).
    """
    sigma2 = (read_noise / scale_S) ** 2
    w_read = (T[:, :n_out] - T[:, n_out:]) / scale_S
    if differential:
        noise_var = sigma2 * (T[:, :n_out] ** 2 + T[:, n_out:] ** 2)
        ref_var = np.zeros(T.shape[0])
    else:
        noise_var = sigma2 * T[:, :n_out] ** 2
        ref_var = sigma2 * T[:, n_out] ** 2
    return w_read, noise_var, ref_var, T.sum(axis=1)
