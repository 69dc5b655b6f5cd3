"""A crossbar of device cells as the network's weight store.

:class:`DeviceSynapses` implements :class:`xbar.snn.synapses.WeightStore` and the
compiled loop's ``kernel_state`` capability on a crossbar of device cells:

* **reads** -- a time step's input spikes drive their word lines at ``v_read``;
  the column currents, through the mapping, are the neurons' conductance
  increments.  With ``read = "ideal"`` the currents are ``G^T V`` of the present
  conductances; with ``read = "nodal"`` they come from the exact transfer matrix
  of the array with its wire, driver and sense resistances
  (:class:`xbar.array.CrossbarSolver`), recomputed by the ``refresh`` policy.  The
  card's read noise acts on every read, then the ADC;
* **updates** -- the rules' weight changes become pulse trains through the card's
  own response (:mod:`xbar.learning.programming`);
* **decay** -- ASP's decay phase is the cells' leak (an SNO gate leak regime, or
  leak pulses), and between updates every cell relaxes by its card;
* **records** -- every applied pulse train is buffered and handed out by
  :meth:`take_records`; counters give pulses and energy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
import pandas as pd

from xbar import xoshiro
from xbar.array.params import CrossbarParams
from xbar.devices import CellArray
from xbar.devices import packed as D
from xbar.errors import ConfigError, InputError
from xbar.learning import programming as P
from xbar.synapses import seam
from xbar.synapses.config import SynapseConfig

#: Times closer than this are the same instant (the network's clock adds steps and rests).
TIME_RESOLUTION_S = 1e-9

#: Largest record buffer (pulse trains) a store allocates.
MAX_RECORD_BUFFER = 1 << 22

RECORD_COLUMNS = [
    "time_s",
    "image",
    "row",
    "col",
    "polarity",
    "count",
    "amplitude_V",
    "width_s",
    "phase",
]


class DeviceState(NamedTuple):
    """A device crossbar in compiled code: the synapse state of
    :mod:`xbar.learning.programming` (``SYN_*`` order) and the matrix the reads see."""

    si: np.ndarray
    sf: np.ndarray
    cell: np.ndarray
    par: np.ndarray
    w: np.ndarray
    wv: np.ndarray
    rr: np.ndarray
    rec: np.ndarray
    rng: np.ndarray
    colt: np.ndarray
    w_read: np.ndarray


@dataclass(frozen=True)
class Counters:
    """Pulses and energy of a store since it was built."""

    pulses_program: int
    pulses_decay: int
    pulses_verify: int
    pulses_disturb: int
    e_program_J: float
    e_read_J: float
    capped: int
    verify_failed: int

    def minus(self, other: Counters) -> Counters:
        """The counts between ``other`` (earlier) and these."""
        return Counters(*(a - b for a, b in zip(self.as_tuple(), other.as_tuple(), strict=True)))

    def as_tuple(self) -> tuple:
        """The fields in order."""
        return (
            self.pulses_program,
            self.pulses_decay,
            self.pulses_verify,
            self.pulses_disturb,
            self.e_program_J,
            self.e_read_J,
            self.capped,
            self.verify_failed,
        )


class DeviceSynapses:
    """Weights ``(n_inputs, n_outputs)`` in ``[0, w_max]`` held by a crossbar of device cells.

    Parameters
    ----------
    config
        The ``[synapses]`` table (:func:`xbar.synapses.config.synapse_config`).
    w0
        Initial weights; each cell starts at its weight's conductance, at equilibrium
        (not part of the pulse schedule).
    w_max
        The weight of a full-window conductance difference (the rule's upper bound).
    w_base
        The baseline ASP's decay phase leaks toward (its conductance is where an SNO
        leak regime relaxes to).
    rng
        Seed, :class:`numpy.random.SeedSequence` or Generator for every draw: the
        cells' device-to-device spread and faults, cycle noise, stochastic switching,
        read noise and stochastic rounding, each on its own stream.
    """

    def __init__(
        self,
        config: SynapseConfig,
        w0: np.ndarray,
        *,
        w_max: float = 1.0,
        w_base: float = 0.0,
        rng=None,
    ) -> None:
        w0 = np.ascontiguousarray(w0, dtype=np.float64)
        if w0.ndim != 2:
            raise InputError(f"initial weights must be 2-D (got shape {w0.shape})", field="w0")
        self.config = config
        self.n_inputs, self.n_outputs = w0.shape
        n_in, n = w0.shape
        differential = config.mapping == "differential"
        self.n_cols = 2 * n if differential else n + 1
        card = config.card_record
        ss = (
            rng
            if isinstance(rng, np.random.SeedSequence)
            else np.random.SeedSequence(int(np.random.default_rng(rng).integers(2**63)))
        )
        cell_ss, round_ss = ss.spawn(2)
        # cells column by column: (cols, rows) flattens to index col * rows + r, the layout of
        # the compiled kernels (a column's cells contiguous)
        self.cells = CellArray.create(card, (self.n_cols, n_in), rng=np.random.default_rng(cell_ss))
        pk = D.pack(self.cells)
        g_min = config.g_min_S or self.cells.g_min_S
        g_max = config.g_max_S or self.cells.g_max_S
        self.w_max = float(w_max)
        self.scale_S = (g_max - g_min) / self.w_max
        self.g_min_S, self.g_max_S = float(g_min), float(g_max)
        self.w_base = float(w_base)
        si = np.zeros(P.N_I, dtype=np.int64)
        si[P.CI0 :] = pk.card_ints
        si[P.SI_MAPPING] = P.MAPPING_DIFFERENTIAL if differential else P.MAPPING_REFERENCE
        si[P.SI_N_OUT] = n
        si[P.SI_COLS] = self.n_cols
        si[P.SI_ROWS] = n_in
        si[P.SI_PROGRAMMING] = (
            P.PROGRAM_VERIFY if config.programming == "verify" else P.PROGRAM_OPEN_LOOP
        )
        si[P.SI_SCHEME] = P.SCHEME_V_HALF if config.scheme == "v_half" else P.SCHEME_NONE
        si[P.SI_VERIFY_ITER] = config.verify_iterations
        si[P.SI_RECORD] = int(config.record_pulses)
        si[P.SI_READ] = P.READ_NODAL if config.read == "nodal" else P.READ_IDEAL
        si[P.SI_ADC_BITS] = config.adc_bits
        si[P.SI_NOISY_READ] = int(card.variability.read_noise > 0)
        si[P.SI_STOP_ON_UPDATE] = int(config.read == "nodal" and config.refresh == "update")
        si[P.SI_MAX_PULSES] = config.max_pulses
        si[P.SI_DAC_BITS] = config.dac_bits
        sf = P.new_floats()
        sf[P.CF0 : P.CF0 + D.N_CF] = pk.card_floats
        sf[P.PN0 : P.PN0 + D.N_PARAMS] = pk.nominal
        sf[P.SF_SCALE] = self.scale_S
        sf[P.SF_W_MAX] = self.w_max
        sf[P.SF_AMPLITUDE] = config.amplitude_V
        sf[P.SF_WIDTH] = config.width_s
        sf[P.SF_V_READ] = card.read.v_read_V
        sf[P.SF_READ_WIDTH] = config.read_width_s
        sf[P.SF_VERIFY_TOL] = config.verify_tol
        sf[P.SF_ADC_FULL_SCALE] = config.adc_full_scale
        sf[P.SF_G_OTHER] = g_min
        # the leak-bias DAC spans [0, v_ref] of the gate: at v_ref the leak rate is k_leak
        sf[P.SF_DAC_V_MAX] = card.sno.gate.v_ref_V if card.model == "sno" else config.amplitude_V
        sf[P.SF_G_LEAK] = g_min + self.w_base * self.scale_S
        room = self._step_room(config, n_in, n)
        si[P.SI_STEP_ROOM] = room
        if config.record_pulses and room > MAX_RECORD_BUFFER // 4:
            raise ConfigError(
                f"record_pulses: one time step of this {n_in}x{self.n_cols} array could record up "
                f"to {room:,} pulse trains (scheme {config.scheme!r}); set record_pulses = false",
                source=config.source,
                field="synapses.record_pulses",
            )
        cap = int(min(MAX_RECORD_BUFFER, max(1 << 16, 4 * room))) if config.record_pulses else 1
        n_cells = n_in * self.n_cols
        spread = bool(np.any(pk.params != pk.params[:1]))
        si[P.SI_PSTRIDE] = int(spread)
        si[P.SI_ANY_STUCK] = int(bool(pk.stuck.any()))
        par = np.ascontiguousarray(pk.params if spread else pk.params[:1])
        cell = np.zeros((n_cells, P.N_CELL))
        cell[:, P.CELL_X0] = pk.state[:, 0]
        cell[:, P.CELL_X1] = pk.state[:, 1]
        cell[:, P.CELL_STUCK] = pk.stuck
        streams = self.cells.streams
        rng_states = xoshiro.streams_from(
            [np.random.default_rng(round_ss), streams.cycle, streams.switching, streams.read]
        )
        self._syn = (
            si,
            sf,
            cell,
            par,
            np.zeros((n_in, n)),
            np.zeros((n_in, n)),
            np.zeros((n_in, 2)),
            np.zeros((cap, P.N_REC)),
            rng_states,
            np.zeros(self.n_cols),
        )
        P.initialise(self._syn, w0, 0.0)
        self._records: list[pd.DataFrame] = []
        self._t_s = 0.0
        self._image = 0
        self._since_refresh = 0
        self._refreshed_at = -1.0
        self._last_image = -1
        self._refresh_pending = False
        self._synced_at = 0.0
        self._solver_params = None
        self.refresh_count = 0
        self._volatile = bool(si[P.CI0 + D.CI_VOLATILE])
        if config.read == "nodal":
            self._solver_params = CrossbarParams(
                rows=n_in,
                cols=self.n_cols,
                topology=config.topology,
                r_wire_row_ohm=config.r_wire_row,
                r_wire_col_ohm=config.r_wire_col,
                r_driver_ohm=config.r_driver,
                r_sense_ohm=config.r_sense,
                r_access_on_ohm=config.r_access_on,
            )
            self._w_read = np.zeros((n_in, n))
            self._refresh_nodal()
        else:
            self._w_read = self._syn[P.SYN_W]

    @staticmethod
    def _step_room(config: SynapseConfig, rows: int, n_out: int) -> int:
        """Records one time step can produce at most (post spikes on every column and a
        row update on every input)."""
        cols = 2 * n_out if config.mapping == "differential" else n_out + 1
        trains = 1 + (config.verify_iterations if config.programming == "verify" else 0)
        col_op = rows * trains
        row_op = n_out * trains
        if config.scheme == "v_half":
            col_op += 2 * rows + rows * cols
            row_op += 2 * cols + n_out * rows
        return n_out * col_op + rows * row_op + n_out * rows

    # -- reads ---------------------------------------------------------------------------
    def _refresh_nodal(self) -> None:
        """Recompute the reads from the exact transfer matrix of the present conductances."""
        from xbar.array.nodal import CrossbarSolver

        syn = self._syn
        G = syn[P.SYN_CELL][:, P.CELL_G].reshape(self.n_cols, self.n_inputs).T
        T = CrossbarSolver(self._solver_params, G).transfer_matrix()
        n = self.n_outputs
        scale = self.scale_S
        sigma2 = (self.cells.card.variability.read_noise / scale) ** 2
        wv = syn[P.SYN_WV]
        rr = syn[P.SYN_RR]
        if self.config.mapping == "differential":
            self._w_read[:] = (T[:, :n] - T[:, n:]) / scale
            wv[:] = sigma2 * (T[:, :n] ** 2 + T[:, n:] ** 2)
        else:
            self._w_read[:] = (T[:, :n] - T[:, n:]) / scale
            wv[:] = sigma2 * T[:, :n] ** 2
            rr[:, 0] = sigma2 * T[:, n] ** 2
        rr[:, 1] = T.sum(axis=1)
        self._refreshed_updates = syn[P.SYN_F][P.A_UPDATES]
        self._refreshed_at = self._t_s
        self._since_refresh = 0
        self.refresh_count += 1

    def _stale(self) -> bool:
        syn = self._syn
        moved = syn[P.SYN_F][P.A_UPDATES] != self._refreshed_updates
        aged = self._volatile and self._t_s != self._refreshed_at
        return moved or aged

    def forward(self, spikes: np.ndarray) -> np.ndarray:
        """One read per spike vector: ``spikes @ W_read`` (weight units) with the card's read
        noise and the ADC."""
        spikes = np.asarray(spikes, dtype=np.float64)
        if spikes.shape[-1] != self.n_inputs:
            raise InputError(
                f"spike vector has {spikes.shape[-1]} inputs, store has {self.n_inputs}",
                field="spikes",
            )
        syn = self._syn
        self._carry_out_refresh()
        out = spikes @ self._w_read
        if syn[P.SYN_I][P.SI_NOISY_READ]:
            var = spikes @ syn[P.SYN_WV]
            noise = np.sqrt(var) * _normals(syn[P.SYN_RNG], P.ST_READ, var.size).reshape(var.shape)
            if self.config.mapping == "reference":
                ref_var = np.asarray(spikes @ syn[P.SYN_RR][:, 0])
                ref = np.sqrt(ref_var) * _normals(syn[P.SYN_RNG], P.ST_READ, ref_var.size).reshape(
                    ref_var.shape
                )
                noise -= ref[..., None]
            out = out + noise
        bits = self.config.adc_bits
        if bits:
            lsb = self.config.adc_full_scale / (2.0**bits - 1)
            out = np.clip(np.rint(out / lsb), 0, 2**bits - 1) * lsb
        return out

    def read_weights(self) -> np.ndarray:
        """What a noise-free read sees, ``(n_inputs, n_outputs)`` (IR drop for a nodal read)."""
        self._carry_out_refresh()
        return self._w_read.copy()

    # -- learning --------------------------------------------------------------------------
    def _after_update(self) -> None:
        self._flush_if_needed(force=False)
        if self.config.read == "nodal" and self.config.refresh == "update" and self._stale():
            self._refresh_nodal()

    def update(self, dw: np.ndarray, *, t_s: float = 0.0) -> None:
        """Program the weight change ``dw`` column by column at ``t_s``."""
        dw = np.asarray(dw, dtype=np.float64)
        if dw.shape != (self.n_inputs, self.n_outputs):
            raise InputError(
                f"dw has shape {dw.shape}, store has {(self.n_inputs, self.n_outputs)}", field="dw"
            )
        self._t_s = t_s
        room = int(self._syn[P.SYN_I][P.SI_STEP_ROOM])
        for j in np.flatnonzero(np.any(dw != 0, axis=0)):
            self._make_room(room)
            P.program_column(
                self._syn, int(j), np.ascontiguousarray(dw[:, j]), t_s, P.PHASE_RECOVERY
            )
        self._after_update()

    def decay(
        self,
        duration_s: float,
        leak: np.ndarray,
        *,
        w_base: float,
        rows: np.ndarray | None = None,
        t_s: float = 0.0,
    ) -> None:
        """ASP's decay phase over ``[t_s, t_s + duration_s]`` (see the module notes)."""
        if not math.isclose(w_base, self.w_base, rel_tol=1e-12, abs_tol=1e-15):
            raise InputError(
                f"this store leaks toward w_base = {self.w_base:g}, built for its "
                f"rule (asked {w_base:g})",
                field="w_base",
            )
        leak = np.ascontiguousarray(np.broadcast_to(np.asarray(leak, float), (self.n_outputs,)))
        whole = rows is None
        mask = np.ones(self.n_inputs, bool) if whole else np.asarray(rows, dtype=np.bool_)
        self._make_room(self.n_outputs * self.n_inputs * 2)
        P.decay_cells(self._syn, leak, t_s, duration_s, mask, whole)
        self._t_s = t_s + duration_s
        self._syn[P.SYN_F][P.A_UPDATES] += 1
        self._after_update()

    def normalise(self, total: float, *, t_s: float = 0.0) -> None:
        """Scale each column to sum to ``total``, programmed as a recovery update."""
        sums = self._syn[P.SYN_W].sum(axis=0)
        factors = np.where(sums > 0, total / np.where(sums > 0, sums, 1.0), 1.0)
        factors[np.abs(factors - 1.0) <= self.config.normalise_tol] = 1.0
        self._t_s = t_s
        self._make_room(int(self._syn[P.SYN_I][P.SI_STEP_ROOM]))
        P.scale_columns(self._syn, factors, t_s)
        self._after_update()

    def weights(self) -> np.ndarray:
        """The programmed weights (noise-free conductances through the mapping)."""
        return self._syn[P.SYN_W].copy()

    def conductances(self, t_s: float | None = None) -> np.ndarray:
        """Every cell's presented conductance ``(n_inputs, n_cols)`` at ``t_s`` (default: the
        store's present time), S."""
        out = np.empty((self.n_inputs, self.n_cols))
        P.conductances_at(self._syn, self._t_s if t_s is None else t_s, out)
        return out

    def pulse_counts(self) -> np.ndarray:
        """Pulses each cell has taken (programming, verify, decay and disturb),
        ``(n_inputs, n_cols)``."""
        return self._syn[P.SYN_CELL][:, P.CELL_PULSES].reshape(self.n_cols, self.n_inputs).T.copy()

    @property
    def time_s(self) -> float:
        """The store's present time (the latest operation), s."""
        return self._t_s

    # -- compiled capability ---------------------------------------------------------------
    def _carry_out_refresh(self) -> None:
        """A nodal read's refresh that :meth:`begin_image` scheduled, if any."""
        if self._refresh_pending:
            self._refresh_pending = False
            if self._stale():
                self._refresh_nodal()

    def kernel_state(self) -> DeviceState:
        """The state record for the compiled loop (a nodal read's refresh that
        :meth:`begin_image` scheduled is carried out first)."""
        self._carry_out_refresh()
        return DeviceState(*self._syn, self._w_read)

    @property
    def random_reads(self) -> bool:
        """Whether a read draws random numbers (the card's read noise)."""
        return bool(self._syn[P.SYN_I][P.SI_NOISY_READ])

    def begin_image(self, t_s: float | None, *, learn: bool, image: int | None = None) -> None:
        """Bring the conductances to ``t_s`` (``None``: the store's present time; never back)
        and refresh the reads as the policy says."""
        syn = self._syn
        t_s = self._t_s if t_s is None else max(float(t_s), self._t_s)
        if image is not None:
            self._image = int(image)
            syn[P.SYN_I][P.SI_IMAGE] = self._image
        if self._volatile and t_s - self._synced_at > TIME_RESOLUTION_S:
            P.sync(syn, t_s)  # cells changed since (programmed, leaked) are skipped: current
            self._synced_at = t_s
        self._t_s = max(self._t_s, t_s)
        self._flush_if_needed(force=False)
        if self.config.read != "nodal":
            return
        if not learn:
            if self._stale():
                self._refresh_nodal()
            return
        if self.config.refresh == "update":
            if self._stale():
                self._refresh_nodal()
            return
        # once per training image (a boosted repetition of an image is the same image), after
        # the image's column normalisation: kernel_state() carries out a pending refresh
        if image is not None and image != self._last_image:
            self._last_image = image
            self._since_refresh += 1
            if self._since_refresh >= self.config.refresh_images:
                self._refresh_pending = True

    def resume(self, t_s: float) -> None:
        """The compiled loop paused: flush the records, refresh the reads if the policy says."""
        self._t_s = t_s
        self._flush_if_needed(force=False)
        if self.config.read == "nodal" and self.config.refresh == "update" and self._stale():
            self._refresh_nodal()

    # -- records and counters --------------------------------------------------------------
    def _make_room(self, n: int) -> None:
        if self.config.record_pulses and (
            self._syn[P.SYN_F][P.A_N_REC] + n > self._syn[P.SYN_REC].shape[0]
        ):
            self._flush()

    def _flush_if_needed(self, *, force: bool) -> None:
        if not self.config.record_pulses:
            return
        syn = self._syn
        free = syn[P.SYN_REC].shape[0] - syn[P.SYN_F][P.A_N_REC]
        if force or free < 2 * syn[P.SYN_I][P.SI_STEP_ROOM]:
            self._flush()

    def _flush(self) -> None:
        syn = self._syn
        k = int(syn[P.SYN_F][P.A_N_REC])
        if k == 0:
            return
        rec = syn[P.SYN_REC][:k]
        self._records.append(
            pd.DataFrame(
                {
                    "time_s": rec[:, P.REC_TIME].copy(),
                    "image": rec[:, P.REC_IMAGE].astype(np.int64),
                    "row": rec[:, P.REC_ROW].astype(np.int64),
                    "col": rec[:, P.REC_COL].astype(np.int64),
                    "polarity": rec[:, P.REC_POLARITY].astype(np.int64),
                    "count": rec[:, P.REC_COUNT].astype(np.int64),
                    "amplitude_V": rec[:, P.REC_AMPLITUDE].copy(),
                    "width_s": rec[:, P.REC_WIDTH].copy(),
                    "phase": pd.Categorical.from_codes(
                        rec[:, P.REC_PHASE].astype(np.int64), categories=list(P.PHASES)
                    ),
                }
            )
        )
        syn[P.SYN_F][P.A_N_REC] = 0

    def take_records(self) -> pd.DataFrame:
        """Every pulse train recorded since the last call, in order (then forgotten)."""
        self._flush()
        parts, self._records = self._records, []
        if not parts:
            return empty_records()
        return pd.concat(parts, ignore_index=True)

    def counters(self) -> Counters:
        """Pulses and energy so far."""
        a = self._syn[P.SYN_F]
        return Counters(
            int(a[P.A_PULSES_PROGRAM] + a[P.A_PULSES_VERIFY]),
            int(a[P.A_PULSES_DECAY]),
            int(a[P.A_PULSES_VERIFY]),
            int(a[P.A_PULSES_DISTURB]),
            float(a[P.A_E_PROGRAM]),
            float(a[P.A_E_READ]),
            int(a[P.A_CAPPED]),
            int(a[P.A_VERIFY_FAILED]),
        )

    # -- replay ------------------------------------------------------------------------------
    def replay(self, records: pd.DataFrame) -> None:
        """Apply recorded pulse trains (from a store built the same way) to this fresh store."""
        rec = np.zeros((len(records), P.N_REC))
        rec[:, P.REC_TIME] = records["time_s"].to_numpy(float)
        rec[:, P.REC_AMPLITUDE] = records["amplitude_V"].to_numpy(float)
        rec[:, P.REC_WIDTH] = records["width_s"].to_numpy(float)
        for name, col in (
            ("image", P.REC_IMAGE),
            ("row", P.REC_ROW),
            ("col", P.REC_COL),
            ("polarity", P.REC_POLARITY),
            ("count", P.REC_COUNT),
        ):
            rec[:, col] = records[name].to_numpy(np.int64)
        rec[:, P.REC_PHASE] = (
            records["phase"]
            .astype(str)
            .map({p: k for k, p in enumerate(P.PHASES)})
            .to_numpy(np.int64)
        )
        si = self._syn[P.SYN_I]
        record = si[P.SI_RECORD]
        si[P.SI_RECORD] = 0
        try:
            P.replay_records(self._syn, rec)
        finally:
            si[P.SI_RECORD] = record
        if len(rec):
            self._t_s = max(self._t_s, float(rec[:, P.REC_TIME].max()))


@numba.njit(cache=True)
def _normals(states, k, n):
    out = np.empty(n)
    for i in range(n):
        out[i] = xoshiro.normal(states, k)
    return out


def empty_records() -> pd.DataFrame:
    """A records table with no rows and the columns of :meth:`DeviceSynapses.take_records`."""
    return pd.DataFrame(
        {
            "time_s": np.zeros(0),
            "image": np.zeros(0, np.int64),
            "row": np.zeros(0, np.int64),
            "col": np.zeros(0, np.int64),
            "polarity": np.zeros(0, np.int64),
            "count": np.zeros(0, np.int64),
            "amplitude_V": np.zeros(0),
            "width_s": np.zeros(0),
            "phase": pd.Categorical.from_codes(np.zeros(0, np.int64), categories=list(P.PHASES)),
        }
    )


# -- the compiled entry points (xbar.synapses.seam) -------------------------------------------


@seam.read_row.register(DeviceState)
@numba.njit(cache=True)
def _read_row(store, i, gain, ge, held, learn):
    syn = store
    si = syn[P.SYN_I]
    sf = syn[P.SYN_F]
    row = store.w_read[i]
    if si[P.SI_NOISY_READ] != 0 or si[P.SI_ADC_BITS] > 0:
        for j in range(ge.size):
            held[j] += row[j]
    else:
        for j in range(ge.size):
            ge[j] += gain * row[j]
    if learn:
        sf[P.A_E_READ] += sf[P.SF_V_READ] ** 2 * sf[P.SF_READ_WIDTH] * syn[P.SYN_RR][i, 1]


@seam.finish_read.register(DeviceState)
@numba.njit(cache=True)
def _finish_read(store, ev_inp, lo, hi, gain, ge, held):
    syn = store
    si = syn[P.SYN_I]
    if hi > lo and (si[P.SI_NOISY_READ] != 0 or si[P.SI_ADC_BITS] > 0):
        P._device_read(
            si, syn[P.SYN_F], syn[P.SYN_WV], syn[P.SYN_RR], syn[P.SYN_RNG], ev_inp, lo, hi, held
        )
        for j in range(ge.size):
            ge[j] += gain * held[j]
            held[j] = 0.0


@seam.apply_row.register(DeviceState)
@numba.njit(cache=True)
def _apply_row(store, i, dw_row, t_s):
    P.program_row(store, i, dw_row, t_s, P.PHASE_RECOVERY)


@seam.apply_column.register(DeviceState)
@numba.njit(cache=True)
def _apply_column(store, j, dw_col, t_s):
    P.program_column(store, j, dw_col, t_s, P.PHASE_RECOVERY)


@seam.programmed.register(DeviceState)
@numba.njit(cache=True)
def _programmed(store):
    return store[P.SYN_W]


@seam.decay.register(DeviceState)
@numba.njit(cache=True)
def _decay(store, lam, w_base, t0_s, duration_s, rows, whole):
    P.decay_cells(store, lam, t0_s, duration_s, rows, whole)


@seam.pause_before_step.register(DeviceState)
@numba.njit(cache=True)
def _pause_before_step(store):
    syn = store
    si = syn[P.SYN_I]
    return si[P.SI_RECORD] != 0 and (
        syn[P.SYN_F][P.A_N_REC] + si[P.SI_STEP_ROOM] > syn[P.SYN_REC].shape[0]
    )


@seam.pause_after_step.register(DeviceState)
@numba.njit(cache=True)
def _pause_after_step(store):
    si = store[P.SYN_I]
    if si[P.SI_STOP_ON_UPDATE] != 0 and si[P.SI_UPDATED] != 0:
        si[P.SI_UPDATED] = 0
        return True
    return False
