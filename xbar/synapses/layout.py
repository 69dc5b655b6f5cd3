"""A device crossbar's state in compiled code: one named record of arrays.

:class:`DeviceState` is what :class:`~xbar.synapses.DeviceSynapses` hands the network's loop
and its own compiled kernels.  A *mapping* ties the network's weights ``W[i, j]`` (input ``i``
-> neuron ``j``, in ``[0, w_max]``) to the cells: ``differential`` (cell ``(i, j)`` is ``G+``,
cell ``(i, j + n)`` is ``G-``) or ``reference`` (cell ``(i, j)`` against the reference cell
``(i, n + ct)`` of its tile's column ``ct``, :mod:`xbar.synapses.tiles`); either way
``w = (G - G_other) / scale_S``.  ``w = 0`` is the conductance
``G_other`` a cell relaxes to (:func:`zero_weight_conductance`): an SNO cell's undoped state,
``g_max`` (so ``scale_S = -(g_max - g_min) / w_max``: a weight is the conductance its dopant
took away), an RRAM or spin cell's ``g_min`` (``scale_S = (g_max - g_min) / w_max``); the
``G-`` and reference cells sit there.  So relaxation, and a decay phase's leak pulses, take
a weight toward 0, as ASP's Eq. 5.  Cells are stored column by column: cell ``(r, col)`` is
``cells[col * rows + r]``, so a column's cells are contiguous.

A *controller* programs the cells.  It knows what a real one would: the nominal card, each
cell's initial state, the pulses it applied and the clock; it keeps a believed state per cell
(``belief``), advanced by the nominal kinetics, and decides from it.  The ``oracle``
controller decides from the cells' true states instead, an upper bound.

Each cell keeps an *anchor*: its state just after its last change and that time
(``t_anchor_s``).  Between changes it relaxes under the card's hold regime; its state at a
later time is computed from the anchor in one closed-form step, so a read changes nothing and
a replay of the recorded pulses reproduces every conductance bit for bit.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from xbar.compiled import record_loader
from xbar.devices.packed import CARD
from xbar.devices.sno import conductance_cell

#: The crossbar's settings (one record): the card's (:data:`xbar.devices.packed.CARD`), then
#: the mapping, programming and read of the ``[synapses]`` table.
SETTINGS = np.dtype(
    [(name, CARD[name]) for name in CARD.names]
    + [
        ("differential", np.bool_),
        ("rows", np.int64),
        ("n_out", np.int64),
        ("cols", np.int64),
        # tiles (:mod:`xbar.synapses.tiles`): rows and weight columns per tile, as used
        ("tile_rows", np.int64),
        ("tile_cols", np.int64),
        ("n_row_tiles", np.int64),
        ("n_col_tiles", np.int64),
        ("param_stride", np.int64),  # 1: a parameter record per cell (spread); 0: one for all
        ("any_stuck", np.bool_),
        # the controller decides from the cells' own states: the oracle, or a model controller
        # whose belief nothing can part from them (then ``belief`` is ``cells``)
        ("belief_is_cells", np.bool_),
        ("verify", np.bool_),
        ("verify_iterations", np.int64),
        ("v_half", np.bool_),
        ("max_pulses", np.int64),
        ("record", np.bool_),
        ("step_room", np.int64),  # records one time step can make at most
        ("nodal", np.bool_),
        ("noisy_read", np.bool_),
        ("adc_bits", np.int64),
        ("dac_bits", np.int64),
        ("stop_on_update", np.bool_),
        ("scale_S", np.float64),  # conductance per weight unit before any digital gain
        ("w_max", np.float64),
        ("amplitude_V", np.float64),
        ("width_s", np.float64),
        ("v_read_V", np.float64),
        ("read_width_s", np.float64),
        ("verify_tol", np.float64),
        ("adc_full_scale", np.float64),
        ("g_other_S", np.float64),
        ("dac_v_max_V", np.float64),
        ("g_leak_S", np.float64),
        ("pulse_decay", np.bool_),  # a decay phase is leak-pulse trains (else commanded)
    ],
    align=True,
)

#: The settings as plain values in compiled code (a kernel loads them once), and their loader.
Settings, load_settings = record_loader(SETTINGS, "Settings")

#: What a crossbar counts (one record): records waiting in the buffer, pulses by phase,
#: energy, capped counts and failed verifies, updates; the image being presented (for the
#: records) and whether a conductance changed since the loop last asked.
COUNTERS = np.dtype(
    [
        ("n_records", np.int64),
        ("pulses_program", np.int64),
        ("pulses_decay", np.int64),
        ("pulses_verify", np.int64),
        ("pulses_disturb", np.int64),
        ("e_program_J", np.float64),
        ("e_read_J", np.float64),
        ("capped", np.int64),
        ("verify_failed", np.int64),
        ("updates", np.int64),
        ("image", np.int64),
        ("updated", np.bool_),
    ],
    align=True,
)

#: One cell: its anchored state (``x0, x1`` at ``t_anchor_s``), its last pulse, the
#: conductance it presents (``g_S``, kept current by every change), the pulses it has taken
#: and its fault (:data:`xbar.devices.packed.STUCK_NONE` ...).
CELL = np.dtype(
    [
        ("x0", np.float64),
        ("x1", np.float64),
        ("t_anchor_s", np.float64),
        ("t_pulse_s", np.float64),
        ("g_S", np.float64),
        ("pulses", np.int64),
        ("stuck", np.int64),
    ],
    align=True,
)


class DeviceState(NamedTuple):
    """A device crossbar in compiled code (see the module notes).

    Attributes
    ----------
    settings
        ``(1,)`` :data:`SETTINGS`.
    counters
        ``(1,)`` :data:`COUNTERS`.
    cells
        ``(cols * rows,)`` :data:`CELL`, column by column.
    belief
        ``(cols * rows,)`` :data:`CELL`: the controller's model of each cell, advanced by the
        nominal card through every pulse it applied and every hold (``pulses`` and ``stuck``
        unused).  ``cells`` itself where ``belief_is_cells`` (the oracle, or a card on which
        nothing could part the two).
    params
        The cells' parameters, :data:`xbar.devices.packed.PARAMS`: one record per cell where a
        device-to-device spread makes them differ, else one record (``param_stride`` 0).
    nominal
        ``(1,)`` :data:`~xbar.devices.packed.PARAMS`: the nominal card, all a controller knows.
    w
        ``(rows, n_out)``: the programmed weights, the cells' true ones (what an ideal read
        sees).
    w_belief
        ``(rows, n_out)``: the weights the controller believes it programmed, from ``belief``
        (what the rules see and the normalisation scales); ``w`` itself where
        ``belief_is_cells``.
    w_read
        ``(rows, n_out)``: what a read sees (``w`` itself for an ideal read; the nodal read's
        weights, refreshed from each tile's transfer matrix and corrected by its
        calibration, otherwise).
    col_scale_S
        ``(n_out,)``: conductance per weight unit of each weight column, ``scale_S`` over the
        column's digital gain (``normalise = "gain"``; else ``scale_S``).  Weights ``w``,
        ``w_belief`` and ``w_read`` are in these (effective) units.
    cal_gain, cal_offset
        ``(n_row_tiles, n_out)``: each tile's column calibration (gain 1, offset 0 when
        uncalibrated): a tile's raw output ``x`` (weight units of ``scale_S``) of ``k`` driven
        rows reads as ``(x - offset k) / gain``.
    noise_var
        ``(rows, n_out)``: the read noise variance of each weight's cell(s), raw weight units²
        (``scale_S``).
    ref_var
        ``(rows, n_col_tiles)``: the read noise variance of each row's reference cell in each
        column tile, raw weight units².

    row_g_S
        ``(rows,)``: each row's conductance as a read sees it (for the read energy), S.
    records
        ``(capacity,)`` :data:`xbar.synapses.records.RECORD`: the record buffer.
    rng_round, rng_cycle, rng_switch, rng_read
        ``(4,)`` uint64 :mod:`xbar.xoshiro` streams: stochastic rounding of pulse counts,
        cycle-to-cycle noise, stochastic switching, read noise.
    col_t_s
        ``(cols,)``: per physical column, the latest time at which all its cells were made
        current (a whole-column leak, a sync), so a sync can pass over it.
    col_carry
        ``(n_row_tiles, cols)``: per tile's physical column, the fraction of a leak pulse the
        decay phases owe it (a count is whole; the remainder carries to its next decay).
    """

    settings: np.ndarray
    counters: np.ndarray
    cells: np.ndarray
    belief: np.ndarray
    params: np.ndarray
    nominal: np.ndarray
    w: np.ndarray
    w_belief: np.ndarray
    w_read: np.ndarray
    col_scale_S: np.ndarray
    cal_gain: np.ndarray
    cal_offset: np.ndarray
    noise_var: np.ndarray
    ref_var: np.ndarray
    row_g_S: np.ndarray
    records: np.ndarray
    rng_round: np.ndarray
    rng_cycle: np.ndarray
    rng_switch: np.ndarray
    rng_read: np.ndarray
    col_t_s: np.ndarray
    col_carry: np.ndarray


def zero_weight_conductance(card, g_min_S: float, g_max_S: float) -> float:
    """The conductance of weight 0: where a cell of ``card`` relaxes to, of the mapping window
    ``[g_min_S, g_max_S]`` -- an SNO cell's rest condition (the undoped ``g_max`` for every
    shipped card), an RRAM cell's ``g_min`` (retention), a spin cell's ``g_min``."""
    if card.model == "sno":
        s = card.sno
        rest = s.conditions[s.rest_condition]
        g_rest = conductance_cell(
            s.g_pristine_S, s.amp_fast, s.amp_slow, rest.target_fast, rest.target_slow
        )
        return g_max_S if g_rest >= 0.5 * (g_min_S + g_max_S) else g_min_S
    return g_min_S
