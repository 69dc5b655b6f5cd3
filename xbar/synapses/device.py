"""A crossbar of device cells as the network's weight store.

:class:`DeviceSynapses` implements :class:`~xbar.synapses.interface.WeightStore` and the
compiled loop's entry points (:mod:`xbar.synapses.seam`) on a crossbar of device cells, its
state one :class:`~xbar.synapses.layout.DeviceState`:

* **reads** (:mod:`xbar.synapses.reads`) -- a time step's input spikes drive their word
  lines at ``v_read``; the column currents, through the mapping, are the neurons'
  conductance increments.  With ``read = "ideal"`` the currents are ``G^T V`` of the present
  conductances; with ``read = "nodal"`` they come from the exact transfer matrix of the array
  with its wire, driver and sense resistances (:class:`xbar.array.CrossbarSolver`),
  recomputed by the ``refresh`` policy.  The card's read noise acts on every read, then the
  ADC;
* **updates** (:mod:`xbar.synapses.programming`) -- the rules' weight changes become pulse
  trains through the card's own response;
* **decay** (:mod:`xbar.synapses.decay`) -- a decay phase is the cells' leak (an SNO gate
  leak regime, or leak pulses), and between updates every cell relaxes by its card;
* **records** (:mod:`xbar.synapses.records`) -- every applied pulse train is buffered and
  handed out by :meth:`DeviceSynapses.take_records`; counters give pulses and energy.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from xbar import xoshiro
from xbar.devices import CellArray
from xbar.devices import packed as P
from xbar.errors import ConfigError, DataError, InputError
from xbar.synapses import arraystate as A
from xbar.synapses import decay as K
from xbar.synapses import entry  # noqa: F401  (registers the loop's entry points)
from xbar.synapses import programming as G
from xbar.synapses import reads as R
from xbar.synapses import tileread as T
from xbar.synapses.config import SynapseConfig
from xbar.synapses.interface import WeightStore
from xbar.synapses.layout import CELL, COUNTERS, SETTINGS, DeviceState, zero_weight_conductance
from xbar.synapses.records import (
    PHASE_RECOVERY,
    RECORD,
    Counters,
    empty_records,
    records_array,
    records_frame,
)
from xbar.synapses.tiles import TileGrid

#: Times closer than this are the same instant (the network's clock adds steps and rests).
TIME_RESOLUTION_S = 1e-9

#: Largest record buffer (pulse trains) a store allocates.
MAX_RECORD_BUFFER = 1 << 22


def _step_room(config: SynapseConfig, rows: int, n_out: int, cols: int) -> int:
    """Records one time step can produce at most (post spikes on every column and a row
    update on every input) on an array of ``cols`` physical columns."""
    trains = 1 + (config.verify_iterations if config.programming == "verify" else 0)
    col_op = rows * trains
    row_op = n_out * trains
    if config.scheme == "v_half":
        col_op += 2 * rows + rows * cols
        row_op += 2 * cols + n_out * rows
    return n_out * col_op + rows * row_op + n_out * rows


class DeviceSynapses(WeightStore):
    """Weights ``(n_inputs, n_outputs)`` in ``[0, w_max]`` held by a crossbar of device cells.

    Parameters
    ----------
    config
        The ``[synapses]`` table (:func:`xbar.synapses.config.synapse_config`).
    w0
        Initial weights, ``(n_inputs, n_outputs)``; each cell starts at its weight's
        conductance, at equilibrium (not part of the pulse schedule).
    w_max
        The weight of a full-window conductance difference (the rule's upper bound).
    w_base
        The baseline a decay phase leaks toward (its conductance is where an SNO leak regime
        relaxes to).
    rng
        Seed, :class:`numpy.random.SeedSequence` or Generator for every draw: the cells'
        device-to-device spread and faults, cycle noise, stochastic switching, read noise and
        stochastic rounding, each on its own stream.
    track_belief
        Whether the model controller keeps its belief apart from the cells (``None``: only
        where the card has something that could part them; they are then the same numbers).
        Ignored by the oracle controller.

    Raises
    ------
    InputError
        ``w0`` is not 2-D, or ``w_max`` not positive.
    ConfigError
        Pulse records are on and one time step could overflow the record buffer.
    """

    def __init__(
        self,
        config: SynapseConfig,
        w0: np.ndarray,
        *,
        w_max: float = 1.0,
        w_base: float = 0.0,
        rng=None,
        track_belief: bool | None = None,
    ) -> None:
        w0 = np.ascontiguousarray(w0, dtype=np.float64)
        if w0.ndim != 2:
            raise InputError(f"initial weights must be 2-D (got shape {w0.shape})", field="w0")
        if not w_max > 0:
            raise InputError(f"w_max must be > 0 (got {w_max})", field="w_max")
        self.config = config
        self.n_inputs, self.n_outputs = w0.shape
        n_in, n = w0.shape
        differential = config.mapping == "differential"
        #: the grid of physical arrays the weights are split over (one, untiled)
        self.tiles = TileGrid.of_synapses(config, n_in, n)
        self.n_cols = self.tiles.n_cols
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
        pk = P.pack(self.cells)
        g_min = config.g_min_S or self.cells.g_min_S
        g_max = config.g_max_S or self.cells.g_max_S
        self.w_max = float(w_max)
        #: the conductance of weight 0 (the cells' relaxed state); ``scale_S`` is negative
        #: where that is the window's top (SNO: a weight is the conductance dopant took away)
        self.g_zero_S = zero_weight_conductance(card, g_min, g_max)
        self.scale_S = (g_max - g_min) / self.w_max * (1.0 if self.g_zero_S == g_min else -1.0)
        self.g_min_S, self.g_max_S = float(g_min), float(g_max)
        self.w_base = float(w_base)
        room = _step_room(config, n_in, n, self.n_cols)
        if config.record_pulses and room > MAX_RECORD_BUFFER // 4:
            raise ConfigError(
                f"record_pulses: one time step of this {n_in}x{self.n_cols} array could record up "
                f"to {room:,} pulse trains (scheme {config.scheme!r}); set record_pulses = false",
                source=config.source,
                field="synapses.record_pulses",
            )
        spread = bool(np.any(pk.params != pk.params[:1]))
        settings = np.zeros(1, dtype=SETTINGS)
        for name in pk.card.dtype.names:
            settings[name] = pk.card[name]
        settings["differential"] = differential
        settings["rows"] = n_in
        settings["n_out"] = n
        settings["cols"] = self.n_cols
        settings["tile_rows"] = self.tiles.tile_rows
        settings["tile_cols"] = self.tiles.tile_cols
        settings["n_row_tiles"] = self.tiles.n_row_tiles
        settings["n_col_tiles"] = self.tiles.n_col_tiles
        settings["param_stride"] = int(spread)
        settings["any_stuck"] = bool(pk.stuck.any())
        # where nothing can part a model controller's belief from the cells (every cell the
        # nominal card, no cycle noise, faults or stochastic switching, no verify read it
        # could take for its belief), the belief is the cells themselves: the same numbers
        # (tests/synapses/test_synapses_controller.py) at half the work
        var = card.variability
        belief_is_truth = (
            not spread
            and pk.params[:1].tobytes() == pk.nominal.tobytes()
            and var.cycle_noise == 0
            and not pk.stuck.any()
            and card.model != "spin"
            and not (config.programming == "verify" and (var.read_noise > 0 or config.adc_bits))
        )
        if track_belief is None:
            track_belief = not belief_is_truth
        is_cells = config.controller == "oracle" or not track_belief
        settings["belief_is_cells"] = is_cells
        settings["verify"] = config.programming == "verify"
        settings["verify_iterations"] = config.verify_iterations
        settings["v_half"] = config.scheme == "v_half"
        settings["max_pulses"] = config.max_pulses
        settings["record"] = config.record_pulses
        settings["step_room"] = room
        settings["nodal"] = config.read == "nodal"
        settings["noisy_read"] = card.variability.read_noise > 0
        settings["adc_bits"] = config.adc_bits
        settings["dac_bits"] = config.dac_bits
        settings["stop_on_update"] = config.read == "nodal" and config.refresh == "update"
        settings["scale_S"] = self.scale_S
        settings["w_max"] = self.w_max
        settings["amplitude_V"] = config.amplitude_V
        settings["width_s"] = config.width_s
        settings["v_read_V"] = card.read.v_read_V
        settings["read_width_s"] = config.read_width_s
        settings["verify_tol"] = config.verify_tol
        settings["adc_full_scale"] = config.adc_full_scale
        settings["g_other_S"] = self.g_zero_S
        # the leak-bias DAC spans [0, v_ref] of the gate: at v_ref the leak rate is k_leak
        settings["dac_v_max_V"] = (
            card.sno.gate.v_ref_V if card.model == "sno" else config.amplitude_V
        )
        settings["g_leak_S"] = self.g_zero_S + self.w_base * self.scale_S
        settings["pulse_decay"] = config.decay == "pulses"
        cap = int(min(MAX_RECORD_BUFFER, max(1 << 16, 4 * room))) if config.record_pulses else 1
        cells = np.zeros(n_in * self.n_cols, dtype=CELL)
        cells["x0"] = pk.x0
        cells["x1"] = pk.x1
        cells["stuck"] = pk.stuck
        streams = self.cells.streams
        w = np.zeros((n_in, n))
        n_rt, n_ct = self.tiles.n_row_tiles, self.tiles.n_col_tiles
        self._state = DeviceState(
            settings=settings,
            counters=np.zeros(1, dtype=COUNTERS),
            cells=cells,
            belief=cells if is_cells else np.zeros_like(cells),
            params=np.ascontiguousarray(pk.params if spread else pk.params[:1]),
            nominal=pk.nominal,
            w=w,
            w_belief=w if is_cells else np.zeros((n_in, n)),
            w_read=w if config.read != "nodal" else np.zeros((n_in, n)),
            col_scale_S=np.full(n, self.scale_S),
            cal_gain=np.ones((n_rt, n)),
            cal_offset=np.zeros((n_rt, n)),
            noise_var=np.zeros((n_in, n)),
            ref_var=np.zeros((n_in, n_ct)),
            row_g_S=np.zeros(n_in),
            records=np.zeros(cap, dtype=RECORD),
            rng_round=xoshiro.stream_from(np.random.default_rng(round_ss)),
            rng_cycle=xoshiro.stream_from(streams.cycle),
            rng_switch=xoshiro.stream_from(streams.switching),
            rng_read=xoshiro.stream_from(streams.read),
            col_t_s=np.zeros(self.n_cols),
            col_carry=np.zeros((n_rt, self.n_cols)),
        )
        A.initialise(self._state, w0, 0.0)
        self._records: list[pd.DataFrame] = []
        self._t_s = 0.0
        self._since_refresh = 0
        self._refreshed_at = -1.0
        self._refreshed_updates = -1
        self._last_image = -1
        self._refresh_pending = False
        self._synced_at = 0.0
        self._solver_params = None
        self._w_raw = None  # a nodal read's raw weights (before calibration and gain)
        self.refresh_count = 0
        #: calibrations carried out, and images since the last
        self.calibration_count = 0
        self._images_since_calibration = 0
        self._volatile = bool(settings["volatile"][0])
        if config.read == "nodal":
            self._solver_params = [
                config.crossbar(*self.tiles.shape_of(k)) for k in range(self.tiles.n_tiles)
            ]
            self._refresh_nodal(calibrate=config.calibrate != "none")

    @property
    def _settings(self):
        return self._state.settings[0]

    @property
    def _counters(self):
        return self._state.counters[0]

    # -- reads ---------------------------------------------------------------------------
    def _refresh_nodal(self, *, calibrate: bool = False) -> None:
        """Recompute the reads from the exact transfer matrix of each tile's present
        conductances; with ``calibrate``, fit each tile's column calibration first."""
        D = self._state
        self._w_raw, e_cal = T.refresh_tiles(
            D,
            self.tiles,
            self._solver_params,
            scale_S=self.scale_S,
            read_noise=self.cells.card.variability.read_noise,
            calibrate=calibrate,
            read_energy_per_S=self.cells.card.read.v_read_V**2 * self.config.read_width_s,
        )
        T.corrected_reads(D, self._w_raw, self.tiles.tile_rows, self.scale_S)
        if calibrate:
            self._counters["e_read_J"] += e_cal
            self.calibration_count += 1
            self._images_since_calibration = 0
        self._refreshed_updates = int(self._counters["updates"])
        self._refreshed_at = self._t_s
        self._since_refresh = 0
        self.refresh_count += 1

    def _calibration_due(self) -> bool:
        return (
            self.config.read == "nodal"
            and self.config.calibrate == "every"
            and self._images_since_calibration >= self.config.calibrate_images
        )

    def _stale(self) -> bool:
        moved = int(self._counters["updates"]) != self._refreshed_updates
        aged = self._volatile and self._t_s != self._refreshed_at
        return moved or aged

    def forward(self, spikes: np.ndarray) -> np.ndarray:
        """One read per spike vector: the driven rows' outputs (weight units) with the card's
        read noise and the ADC.

        Parameters
        ----------
        spikes
            ``(n_inputs,)`` or ``(B, n_inputs)`` spike counts (non-negative integers: each
            spike drives its word line once).

        Returns
        -------
        numpy.ndarray
            ``(n_outputs,)`` or ``(B, n_outputs)``.

        Raises
        ------
        InputError
            The spikes are not counts of ``n_inputs`` inputs.
        """
        spikes = np.asarray(spikes, dtype=np.float64)
        if spikes.ndim not in (1, 2) or spikes.shape[-1] != self.n_inputs:
            raise InputError(
                f"spike vector has shape {spikes.shape}, store has {self.n_inputs} inputs",
                field="spikes",
            )
        batch = np.atleast_2d(spikes)
        counts = np.rint(batch)
        if not (np.all(counts == batch) and np.all(counts >= 0)):
            raise InputError("spikes must be non-negative integer counts", field="spikes")
        self._carry_out_refresh()
        per_read = counts.astype(np.int64)
        ev_inp = np.repeat(np.tile(np.arange(self.n_inputs), len(batch)), per_read.ravel())
        ev_ptr = np.concatenate([[0], np.cumsum(per_read.sum(axis=1))]).astype(np.int64)
        out = np.zeros((len(batch), self.n_outputs))
        R.read_batch(self._state, ev_ptr, ev_inp, out)
        return out if spikes.ndim == 2 else out[0]

    def read_weights(self) -> np.ndarray:
        """What a noise-free read sees, ``(n_inputs, n_outputs)`` (IR drop for a nodal read)."""
        self._carry_out_refresh()
        return self._state.w_read.copy()

    # -- learning --------------------------------------------------------------------------
    def _after_update(self) -> None:
        self._flush_if_needed(force=False)
        if self.config.read == "nodal" and self.config.refresh == "update" and self._stale():
            self._refresh_nodal()

    def update(self, dw: np.ndarray, *, t_s: float = 0.0) -> None:
        """Program the weight change ``dw`` ``(n_inputs, n_outputs)`` column by column at
        ``t_s``."""
        dw = np.asarray(dw, dtype=np.float64)
        if dw.shape != (self.n_inputs, self.n_outputs):
            raise InputError(
                f"dw has shape {dw.shape}, store has {(self.n_inputs, self.n_outputs)}", field="dw"
            )
        self._t_s = t_s
        room = int(self._settings["step_room"])
        for j in np.flatnonzero(np.any(dw != 0, axis=0)):
            self._make_room(room)
            G.program_column(
                self._state, int(j), np.ascontiguousarray(dw[:, j]), t_s, PHASE_RECOVERY
            )
        self._after_update()

    def _decay(self, duration_s, leak, w_base, rows, whole, t_s) -> None:
        """A decay phase (see :mod:`xbar.synapses.decay`); the arguments checked by
        :meth:`WeightStore.decay <xbar.synapses.interface.WeightStore.decay>`."""
        if not math.isclose(w_base, self.w_base, rel_tol=1e-12, abs_tol=1e-15):
            raise InputError(
                f"this store leaks toward w_base = {self.w_base:g}, built for its "
                f"rule (asked {w_base:g})",
                field="w_base",
            )
        self._make_room(self.n_outputs * self.n_inputs * 2)
        K.decay_cells(self._state, leak, t_s, duration_s, rows, whole)
        self._t_s = t_s + duration_s
        self._counters["updates"] += 1
        self._after_update()

    def normalise(self, total: float, *, t_s: float = 0.0) -> None:
        """Scale each column to sum to ``total`` (the sums of the weights the controller
        believes): reprogrammed as a recovery update (``normalise = "program"``), or by the
        column's digital gain, no cell touched (``"gain"``)."""
        D = self._state
        sums = D.w_belief.sum(axis=0)
        factors = np.where(sums > 0, total / np.where(sums > 0, sums, 1.0), 1.0)
        self._t_s = t_s
        if self.config.normalise == "gain":
            moved = factors != 1.0
            if not moved.any():
                return
            D.col_scale_S[moved] /= factors[moved]
            A.derive_columns(D, moved)  # those weights in their new units (cells unchanged)
            if self._w_raw is not None:
                T.corrected_reads(D, self._w_raw, self.tiles.tile_rows, self.scale_S)
            return
        factors[np.abs(factors - 1.0) <= self.config.normalise_tol] = 1.0
        self._make_room(int(self._settings["step_room"]))
        G.scale_columns(D, factors, t_s)
        self._after_update()

    def column_gains(self) -> np.ndarray:
        """Each weight column's digital gain (1 unless ``normalise = "gain"``), ``(n_outputs,)``."""
        return self.scale_S / self._state.col_scale_S

    def weights(self) -> np.ndarray:
        """The programmed weights: the cells' true conductances through the mapping, noise
        free, ``(n_inputs, n_outputs)``."""
        return self._state.w.copy()

    def believed_weights(self) -> np.ndarray:
        """The weights the controller believes it programmed (:data:`controller
        <xbar.synapses.config.SynapseConfig>`; the oracle's are :meth:`weights`),
        ``(n_inputs, n_outputs)``."""
        return self._state.w_belief.copy()

    def conductances(self, t_s: float | None = None) -> np.ndarray:
        """Every cell's presented conductance ``(n_inputs, n_cols)`` at ``t_s`` (default: the
        store's present time), S."""
        out = np.empty((self.n_inputs, self.n_cols))
        A.conductances_at(self._state, self._t_s if t_s is None else t_s, out)
        return out

    def read_chain(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row tiles' calibration ``(gain, offset)`` (a raw read ``w`` is ``(w - offset)/gain``;
        1, 0 when ideal) and each column's ``col_scale_S`` (digital gain ``scale_S/col``)."""
        D, ideal = self._state, self.config.read != "nodal"
        return D.cal_gain ** (not ideal), D.cal_offset * (not ideal), D.col_scale_S.copy()

    def pulse_counts(self) -> np.ndarray:
        """Pulses each cell has taken (programming, verify, decay and disturb),
        ``(n_inputs, n_cols)``."""
        return self._state.cells["pulses"].reshape(self.n_cols, self.n_inputs).T.copy()

    @property
    def time_s(self) -> float:
        """The store's present time (the latest operation), s."""
        return self._t_s

    # -- compiled capability ---------------------------------------------------------------
    def _carry_out_refresh(self) -> None:
        """A nodal read's refresh that :meth:`begin_image` scheduled, if any."""
        if self._refresh_pending:
            self._refresh_pending = False
            if self._calibration_due():
                self._refresh_nodal(calibrate=True)
            elif self._stale():
                self._refresh_nodal()

    def kernel_state(self) -> DeviceState:
        """The state record for the compiled loop (a nodal read's refresh that
        :meth:`begin_image` scheduled is carried out first)."""
        self._carry_out_refresh()
        return self._state

    @property
    def random_reads(self) -> bool:
        """Whether a read draws random numbers (the card's read noise)."""
        return bool(self._settings["noisy_read"])

    def begin_image(self, t_s: float | None, *, learn: bool, image: int | None = None) -> None:
        """Bring the conductances to ``t_s`` (``None``: the store's present time; never back)
        and refresh the reads as the policy says."""
        t_s = self._t_s if t_s is None else max(float(t_s), self._t_s)
        if image is not None:
            self._counters["image"] = int(image)
        if self._volatile and t_s - self._synced_at > TIME_RESOLUTION_S:
            A.sync(self._state, t_s)  # cells changed since (programmed, leaked) are skipped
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
            if image is not None and image != self._last_image:
                self._last_image = image
                self._images_since_calibration += 1
            if self._calibration_due():
                self._refresh_nodal(calibrate=True)
            elif self._stale():
                self._refresh_nodal()
            return
        # once per training image (a boosted repetition of an image is the same image), after
        # the image's column normalisation: kernel_state() carries out a pending refresh
        if image is not None and image != self._last_image:
            self._last_image = image
            self._since_refresh += 1
            self._images_since_calibration += 1
            if self._since_refresh >= self.config.refresh_images or self._calibration_due():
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
            self._counters["n_records"] + n > self._state.records.size
        ):
            self._flush()

    def _flush_if_needed(self, *, force: bool) -> None:
        if not self.config.record_pulses:
            return
        free = self._state.records.size - self._counters["n_records"]
        if force or free < 2 * self._settings["step_room"]:
            self._flush()

    def _flush(self) -> None:
        k = int(self._counters["n_records"])
        if k == 0:
            return
        rec = self._state.records[:k].copy()
        rec["tile"], rec["row"], rec["col"] = self.tiles.to_local(rec["row"], rec["col"])
        self._records.append(records_frame(rec))
        self._counters["n_records"] = 0

    def take_records(self) -> pd.DataFrame:
        """Every pulse train recorded since the last call, in order (then forgotten); the
        columns of :func:`xbar.synapses.records.records_frame`."""
        self._flush()
        parts, self._records = self._records, []
        if not parts:
            return empty_records()
        return pd.concat(parts, ignore_index=True)

    def counters(self) -> Counters:
        """Pulses and energy so far."""
        c = self._counters
        return Counters(
            int(c["pulses_program"] + c["pulses_verify"]),
            int(c["pulses_decay"]),
            int(c["pulses_verify"]),
            int(c["pulses_disturb"]),
            float(c["e_program_J"]),
            float(c["e_read_J"]),
            int(c["capped"]),
            int(c["verify_failed"]),
        )

    # -- replay ------------------------------------------------------------------------------
    def check_records(self, records: pd.DataFrame, *, source: str | None = None) -> np.ndarray:
        """``records`` checked (:func:`~xbar.synapses.records.check_schedule`, every cell in
        its tile; :class:`DataError` naming the column and row), as global records."""
        amp = float(self._settings["amplitude_V"])
        rec = records_array(records, source=source, amplitude_max_V=amp)
        bad = np.flatnonzero(~self.tiles.local_in_range(rec["tile"], rec["row"], rec["col"]))
        if bad.size:
            k, t = int(bad[0]), int(rec["tile"][bad[0]])
            what, value = "tile", f"{t}: this store has {self.tiles.n_tiles} tile(s)"
            if 0 <= t < self.tiles.n_tiles:
                rows, cols = self.tiles.shape_of(t)
                what = "row" if not -1 <= rec["row"][k] < rows else "col"
                n = rows if what == "row" else cols
                value = f"{rec[what][k]}: outside tile {t}'s {n} {what}s (0 .. {n - 1})"
            raise DataError(f"(row {records.index[k]}) is {value}", source=source, field=what)
        rec["row"], rec["col"] = self.tiles.to_global(rec["tile"], rec["row"], rec["col"])
        return rec

    def replay(self, records: pd.DataFrame) -> None:
        """Apply recorded pulse trains (from a store built the same way) to this fresh store.

        Parameters
        ----------
        records
            A records table (:meth:`take_records`, or rows of a run's ``pulses.parquet``),
            checked first (:meth:`check_records`).
        """
        rec = self.check_records(records)
        record = bool(self._settings["record"])
        self._state.settings["record"] = False
        try:
            A.replay_records(self._state, rec)
        finally:
            self._state.settings["record"] = record
        if len(rec):
            self._t_s = max(self._t_s, float(rec["time_s"].max()))
