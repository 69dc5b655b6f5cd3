"""Reads of a device crossbar: the column outputs, the card's read noise, the ADC, the energy.

A read drives the word lines of the inputs that spike at ``v_read``; the column currents,
through the mapping, are the neurons' conductance increments in weight units.  What a read
sees without noise is ``w_read`` (the programmed weights for an ideal read ``I = G^T V``; the
weights the exact transfer matrix of each tile with its wires gives for a nodal read,
:func:`nodal_read_terms`, corrected by the tile's calibration, :func:`fit_calibration`).
Each tile reads apart (:mod:`xbar.synapses.tiles`): the card's read noise, a normal draw per
column output whose variance is the sum of its cells' (``(sigma_read G / scale)^2``; the
tile's reference column's draw is subtracted from its outputs in a reference-mapped array),
then the column ADC (``adc_bits`` over ``[0, adc_full_scale]``), then the calibration and the
column's digital gain; a neuron's input is the sum over its tiles (:func:`tile_outputs`).
A training read costs ``v_read^2 t_read G_row`` per driven row.  The compiled loop (through
:mod:`xbar.synapses.seam`) and :meth:`~xbar.synapses.DeviceSynapses.forward` read through the
same functions.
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


@numba.njit(cache=True)
def scratch_size(S):
    """The length of a read's per-tile scratch (:func:`accumulate_row`, :func:`tile_outputs`):
    each row tile's ``2 n_out`` sums and variances, then its ``n_col_tiles`` reference
    variances and its count of driven rows."""
    return S.n_row_tiles * (2 * S.n_out + S.n_col_tiles + 1)


@numba.njit(cache=True)
def accumulate_row(S, acc, at, row, i):
    """A read's driven row ``i`` (its read weights ``row``) added to its tile's outputs in
    the scratch ``acc[at:]`` (:func:`scratch_size`)."""
    base = at + (i // S.tile_rows) * 2 * S.n_out
    for j in range(row.size):
        acc[base + j] += row[j]


@numba.njit(cache=True)
def tile_outputs(
    S, col_scale, cal_gain, cal_offset, noise_var, ref_var, acc, at, rng_read, ev_inp, lo, hi, out
):
    """The read of the rows ``ev_inp[lo:hi]`` (their read weights summed per tile into the
    scratch ``acc[at:]`` by :func:`accumulate_row`) through each tile's periphery, into ``out``
    ``(n_out,)`` (effective weight units, overwritten): per tile the raw column outputs
    (weight units of ``scale_S``: the sums undone of the column's calibration and digital
    gain), the card's read noise (variances ``noise_var``, ``ref_var``; the reference column's
    draw subtracted from its tile's outputs; draws from ``rng_read``), the ADC, then the
    calibration ``(x - offset k) / gain`` of ``k`` driven rows and the column's digital gain,
    summed over the row tiles.  The scratch is zeroed for the next read."""
    n = out.size
    n_ct = S.n_col_tiles
    n_rt = S.n_row_tiles
    tr = S.tile_rows
    noisy = S.noisy_read
    ra = at + n_rt * 2 * n  # the reference variances and row counts, n_ct + 1 per row tile
    for q in range(lo, hi):
        i = ev_inp[q]
        rt = i // tr
        base = at + rt * 2 * n
        racc = ra + rt * (n_ct + 1)
        acc[racc + n_ct] += 1.0
        if noisy:
            for j in range(n):
                acc[base + n + j] += noise_var[i, j]
            if not S.differential:
                for ct in range(n_ct):
                    acc[racc + ct] += ref_var[i, ct]
    for j in range(n):
        out[j] = 0.0
    for rt in range(n_rt):
        base = at + rt * 2 * n
        racc = ra + rt * (n_ct + 1)
        k = acc[racc + n_ct]
        if noisy and not S.differential:
            for ct in range(n_ct):  # the reference columns' draws, one per tile
                acc[racc + ct] = math.sqrt(acc[racc + ct]) * X.normal(rng_read)
        for j in range(n):
            gain = S.scale_S / col_scale[j]
            a = cal_gain[rt, j]
            b = cal_offset[rt, j]
            x = acc[base + j] / gain * a + b * k
            if noisy:
                ref = 0.0 if S.differential else acc[racc + j // S.tile_cols]
                x += math.sqrt(acc[base + n + j]) * X.normal(rng_read) - ref
            if S.adc_bits > 0:
                x = adc(x, S.adc_bits, S.adc_full_scale)
            out[j] += (x - b * k) / a * gain
            acc[base + j] = 0.0
            acc[base + n + j] = 0.0
        for c in range(n_ct + 1):
            acc[racc + c] = 0.0


@numba.njit(cache=True)
def read_batch(D, ev_ptr, ev_inp, out):
    """Reads ``b = 0 .. n-1`` with the rows ``ev_inp[ev_ptr[b]:ev_ptr[b+1]]`` driven, each
    into ``out[b]`` ``(n, n_out)`` (zeroed first): their rows, or through each tile's noise,
    ADC and calibration (:func:`tile_outputs`)."""
    S = load_settings(D.settings[0])
    w_read = D.w_read
    through = noise_or_adc(S)
    acc = np.zeros(scratch_size(S))
    for b in range(out.shape[0]):
        o = out[b]
        lo = ev_ptr[b]
        hi = ev_ptr[b + 1]
        if through:
            for q in range(lo, hi):
                accumulate_row(S, acc, 0, w_read[ev_inp[q]], ev_inp[q])
            tile_outputs(
                S,
                D.col_scale_S,
                D.cal_gain,
                D.cal_offset,
                D.noise_var,
                D.ref_var,
                acc,
                0,
                D.rng_read,
                ev_inp,
                lo,
                hi,
                o,
            )
            continue
        for j in range(o.size):
            o[j] = 0.0
        for q in range(lo, hi):
            row = w_read[ev_inp[q]]
            for j in range(o.size):
                o[j] += row[j]


def nodal_read_terms(
    T: np.ndarray, *, n_out: int, differential: bool, scale_S: float, read_noise: float
) -> tuple[np.ndarray, ...]:
    """What a nodal read of one tile sees, from the tile's transfer matrix.

    Parameters
    ----------
    T
        ``(rows, cols)`` transfer matrix of the tile: column currents per volt on each word
        line, S (its weight columns first, then their ``G-`` columns or its reference).
    n_out
        The tile's weight columns (its first ``n_out`` physical columns).
    differential
        The mapping: ``G+/G-`` column pairs, or one reference column (``n_out``).
    scale_S
        Conductance per raw weight unit (before any digital gain).
    read_noise
        The card's relative read noise.

    Returns
    -------
    w_raw, noise_var, ref_var, row_g_S : numpy.ndarray
        ``(rows, n_out)`` raw weights read (before calibration and gain), ``(rows, n_out)``
        and ``(rows,)`` read noise variances (raw weight units²), ``(rows,)`` each row's
        effective conductance in the tile (S).
    """
    sigma2 = (read_noise / scale_S) ** 2
    w_raw = (T[:, :n_out] - T[:, n_out:]) / scale_S
    if differential:
        noise_var = sigma2 * (T[:, :n_out] ** 2 + T[:, n_out:] ** 2)
        ref_var = np.zeros(T.shape[0])
    else:
        noise_var = sigma2 * T[:, :n_out] ** 2
        ref_var = sigma2 * T[:, n_out] ** 2
    return w_raw, noise_var, ref_var, T.sum(axis=1)


def calibration_patterns(rows: int, blocks: int = 8) -> np.ndarray:
    """The known inputs a tile of ``rows`` rows is calibrated with, ``(K, rows)`` of 0/1:
    every row; ``blocks`` contiguous blocks (rows near and far from the sense amplifiers);
    ``blocks`` combs (every ``blocks``-th row)."""
    r = np.arange(rows)
    b = min(blocks, rows)
    pats = [np.ones(rows)]
    pats += [(r * b // rows == k).astype(float) for k in range(b)]
    pats += [(r % b == k).astype(float) for k in range(b)]
    return np.array(pats)


def fit_calibration(
    w_raw: np.ndarray, w_expected: np.ndarray, patterns: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-column gain and offset of a tile's read against the weights it should read.

    With known inputs ``patterns`` ``(K, rows)`` the tile reads ``m = P w_raw`` where the
    controller expects ``e = P w_expected``; per column the least-squares fit of
    ``m = gain e + offset k`` (``k`` driven rows per read).  A column whose expected reads
    cannot separate the two (weights all alike) keeps offset 0; one that reads nothing
    keeps gain 1, offset 0.

    Returns
    -------
    gain, offset : numpy.ndarray
        ``(cols,)`` each.
    """
    m = patterns @ w_raw
    e = patterns @ w_expected
    k = patterns.sum(axis=1)[:, None]
    see = (e * e).sum(axis=0)
    sek = (e * k).sum(axis=0)
    skk = float((k * k).sum())
    sme = (m * e).sum(axis=0)
    smk = (m * k).sum(axis=0)
    det = see * skk - sek * sek
    ok = det > 1e-9 * np.maximum(see * skk, 1e-300)
    safe = np.where(ok, det, 1.0)
    alone = np.where(see > 0, sme / np.where(see > 0, see, 1.0), 1.0)  # a gain, no offset
    gain = np.where(ok, (sme * skk - smk * sek) / safe, alone)
    offset = np.where(ok, (see * smk - sek * sme) / safe, 0.0)
    bad = ~(gain > 1e-6) | ~np.isfinite(gain) | ~np.isfinite(offset)
    return np.where(bad, 1.0, gain), np.where(bad, 0.0, offset)
