"""A device crossbar's compiled entry points for the network's loop (:mod:`xbar.synapses.seam`).

Registered for :class:`~xbar.synapses.layout.DeviceState`: a read of one spiking row (the
crossbar's ideal or nodal read matrix; the read energy of a training read), the step's read
noise and ADC, the programming of a row or a column (:mod:`xbar.synapses.programming`), the
weights the controller believes it programmed, a decay phase (:mod:`xbar.synapses.decay`),
and the pauses a full record buffer or a read refreshed after every update asks for.
"""

from __future__ import annotations

from xbar.synapses import decay as K
from xbar.synapses import programming as G
from xbar.synapses import reads as R
from xbar.synapses import seam
from xbar.synapses.layout import DeviceState, load_settings
from xbar.synapses.records import PHASE_RECOVERY

# Each entry point reads what it needs of the state record in its first lines and never
# touches the record again: numba counts references to the record's sixteen arrays where a
# compiled function holds it across a branch or loop, which per spike would cost more than
# the read.


@seam.held_size.implement(DeviceState)
def _held_size(store, n_out):
    return n_out + R.scratch_size(load_settings(store.settings[0]))


@seam.read_row.implement(DeviceState)
def _read_row(store, i, gain, ge, held, learn):
    S = load_settings(store.settings[0])
    cnt = store.counters[0]
    row = store.w_read[i]
    row_g = store.row_g_S[i]
    if R.noise_or_adc(S):  # summed per tile; finish_read takes them through the periphery
        R.accumulate_row(S, held, ge.size, row, i)
    else:
        for j in range(ge.size):
            ge[j] += gain * row[j]
    if learn:
        cnt.e_read_J += S.v_read_V**2 * S.read_width_s * row_g


@seam.finish_read.implement(DeviceState)
def _finish_read(store, ev_inp, lo, hi, gain, ge, held):
    S = load_settings(store.settings[0])
    col_scale = store.col_scale_S
    cal_gain = store.cal_gain
    cal_offset = store.cal_offset
    noise_var = store.noise_var
    ref_var = store.ref_var
    rng = store.rng_read
    if hi > lo:
        if R.noise_or_adc(S):
            n = ge.size
            out = held[:n]
            R.tile_outputs(
                S,
                col_scale,
                cal_gain,
                cal_offset,
                noise_var,
                ref_var,
                held,
                n,
                rng,
                ev_inp,
                lo,
                hi,
                out,
            )
            for j in range(n):
                ge[j] += gain * held[j]
                held[j] = 0.0


@seam.apply_row.implement(DeviceState)
def _apply_row(store, i, dw_row, t_s):
    G.program_row(store, i, dw_row, t_s, PHASE_RECOVERY)


@seam.apply_column.implement(DeviceState)
def _apply_column(store, j, dw_col, t_s):
    G.program_column(store, j, dw_col, t_s, PHASE_RECOVERY)


@seam.programmed.implement(DeviceState)
def _programmed(store):
    return store.w_belief


@seam.pattern_distance.implement(DeviceState)
def _pattern_distance(store, w_base, out):
    seam.column_distances(store.w, w_base, out)


@seam.decay.implement(DeviceState)
def _decay(store, lam, w_base, t0_s, duration_s, rows, whole):
    K.decay_cells(store, lam, t0_s, duration_s, rows, whole)


@seam.pause_before_step.implement(DeviceState)
def _pause_before_step(store):
    S = load_settings(store.settings[0])
    full = store.counters[0].n_records + S.step_room > store.records.size
    return S.record & full


@seam.pause_after_step.implement(DeviceState)
def _pause_after_step(store):
    cnt = store.counters[0]
    pause = load_settings(store.settings[0]).stop_on_update & cnt.updated
    cnt.updated = cnt.updated ^ pause  # a pause consumes the flag
    return pause
