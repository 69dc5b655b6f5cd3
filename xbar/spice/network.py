"""A learnt network as one transient netlist: its arrays, sense amplifiers and LIF neurons.

:func:`network_netlist` writes what :class:`NetworkCircuit` describes -- numbers only, built
from a run by :mod:`xbar.experiments.netexport`:

* every array (tile) with its conductances, wires, drivers and sense resistors
  (:func:`~xbar.spice.crossbar.add_array`), or, where the circuit says so, as its exact
  transfer matrix (:func:`~xbar.spice.crossbar.add_transfer`); its word lines driven by the
  image's input spikes as PWL pulses at the read voltage (one trapezoid per spike, its area
  ``v_read t_read``); each column's current sensed at a virtual ground (``vsense_t<k>_<c>``);
* per excitatory neuron an ideal sense amplifier ``bsa_<j>``: the output voltage
  ``v(sa_out_<j>)`` is the rate its neuron's excitatory conductance rises at, the sum over
  the neuron's tiles of ``gain (I_col - I_ref)`` (``I_ref`` the tile's reference column, or
  the column's ``G-`` partner) less each tile's calibration offset times its driven rows;
* the excitatory and inhibitory LIF neurons as ``xbar_lif`` subcircuits
  (``circuits/xbar_lif.lib``; the excitatory thresholds include each neuron's adaptive
  threshold), excitatory ``j`` driving inhibitory ``j`` and every inhibitory neuron every
  other excitatory one.

Time step: xbar's neurons step at ``dt`` (exponential Euler: a step's conductances held
over it), so the neurons here are clocked at ``dt`` too: a clock ``clk`` pulses
:data:`CLOCK_DELAY_S` (or 1.5 read pulses) after each step's start (after that step's
input pulses), and each
neuron's membrane sees its conductances as they were at the step's start (the sample scaled
back over the delay), and tests its threshold during the pulse: a spike's reset and its
increments to other neurons land within the pulse, before the sample ends, as xbar's land in
the step.  With continuous
conductances instead, a spike's increment ``w`` would act for ``w tau_g`` rather than xbar's
``w dt / (1 - exp(-dt/tau_g))`` (27 % more at ``dt = 0.5`` ms, ``tau_g = 1`` ms), and a network
whose neurons sit near threshold would fire differently.  xbar's spike at step ``s`` is at
``s dt``; here it is the latch's rise a few microseconds later.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xbar import __version__
from xbar.array.params import CrossbarParams
from xbar.resources import circuits_dir
from xbar.spice.crossbar import add_array, add_transfer
from xbar.spice.netlist import Netlist, format_value

#: Libraries of ``circuits/`` copied into every network netlist.
NETWORK_LIBRARIES: tuple[str, ...] = ("xbar_cells.lib", "xbar_lif.lib")

#: Simulator options of the network's transient (the cells' currents are nA to uA; the
#: neurons' state variables order one).
NETWORK_OPTIONS: dict[str, float] = {"reltol": 1e-6, "abstol": 1e-15, "vntol": 1e-9}

#: Time a spike's latch and kick take (the ``tfire`` of ``xbar_lif``), s; the refractory
#: clamp's time constant is the same.
T_FIRE_S = 1e-6
#: The clock's pulse: its delay after each step's start (after the step's read pulses) and
#: its width, s; the neurons' ``tsample`` is their sum.
CLOCK_DELAY_S = 1.5e-6
CLOCK_WIDTH_S = 4e-6


@dataclass(frozen=True)
class LIFParams:
    """One population's neuron constants (SI units; conductances in leak units)."""

    e_rest_V: float
    e_exc_V: float
    e_inh_V: float
    tau_s: float
    v_thresh_V: float
    v_reset_V: float
    t_ref_s: float
    tau_ge_s: float
    tau_gi_s: float


@dataclass(frozen=True)
class TileCircuit:
    """One physical array of the network.

    Attributes
    ----------
    params
        Its geometry and parasitics (zero wires and resistances: an ideal read).
    g_S
        ``(rows, cols)`` cell conductances, S.
    inputs
        ``(rows,)`` the network input each word line carries.
    neurons
        ``(n_w,)`` the excitatory neuron of each of its first ``n_w`` (weight) columns.
    other
        ``(n_w,)`` each weight column's subtracted column (its reference or ``G-``), local.
    gain
        ``(n_w,)`` conductance increment of the neuron per coulomb of ``I_col - I_other``
        (leak units per A s).
    offset
        ``(n_w,)`` conductance increment taken off per V s of drive on each of the tile's
        word lines (a calibration offset; zero without one).
    transfer_S
        ``None``: the tile is written at circuit level (cells, wires, drivers, sense
        resistors: :func:`~xbar.spice.crossbar.add_array`); else its exact ``(rows, cols)``
        transfer matrix, S, and the tile is written as that linear reduction
        (:func:`~xbar.spice.crossbar.add_transfer`: the same column currents, no internal
        nodes).
    """

    params: CrossbarParams
    g_S: np.ndarray
    inputs: np.ndarray
    neurons: np.ndarray
    other: np.ndarray
    gain: np.ndarray
    offset: np.ndarray
    transfer_S: np.ndarray | None = None


@dataclass(frozen=True)
class NetworkCircuit:
    """Everything :func:`network_netlist` writes.

    Attributes
    ----------
    title
        The netlist's title line (a raw file carries it: :func:`check_raw_title`).
    comments
        Lines written after the title.
    tiles
        The arrays.
    n_inputs, n_exc
        Inputs and excitatory (and inhibitory) neurons.
    input_steps
        Per input, the steps of its spikes (sorted, distinct).
    dt_s, t_present_s
        xbar's step and the presentation's length.
    v_read_V, t_read_s
        A read pulse's amplitude and length (its area ``v_read t_read``).
    exc, inh
        The two populations' constants.
    theta_V
        ``(n_exc,)`` the excitatory neurons' adaptive thresholds (added to ``v_thresh``).
    w_ei, w_ie
        Excitatory -> inhibitory and inhibitory -> other excitatory increments.
    """

    title: str
    comments: tuple[str, ...]
    tiles: tuple[TileCircuit, ...]
    n_inputs: int
    n_exc: int
    input_steps: tuple[np.ndarray, ...]
    dt_s: float
    t_present_s: float
    v_read_V: float
    t_read_s: float
    exc: LIFParams
    inh: LIFParams
    theta_V: np.ndarray
    w_ei: float
    w_ie: float

    @property
    def reduced_tiles(self) -> list[int]:
        """The tiles written as their transfer matrices (``transfer_S`` given)."""
        return [k for k, t in enumerate(self.tiles) if t.transfer_S is not None]


def pulse_train(steps: np.ndarray, dt_s: float, v_V: float, t_read_s: float) -> str:
    """A word line's PWL source: one trapezoid per spike step (rise and fall ``t_read/10``,
    flat ``0.9 t_read``: area ``v t_read``), starting at ``step * dt``."""
    if steps.size == 0:
        return "dc 0"
    rise = t_read_s / 10.0
    t0 = steps.astype(np.float64) * dt_s
    pts = np.stack([t0, t0 + rise, t0 + t_read_s, t0 + t_read_s + rise], axis=1).ravel()
    vals = np.tile([0.0, v_V, v_V, 0.0], steps.size)
    if pts[0] > 0:
        pts, vals = np.concatenate([[0.0], pts]), np.concatenate([[0.0], vals])
    body = " ".join(f"{format_value(t)} {format_value(v)}" for t, v in zip(pts, vals, strict=True))
    return f"pwl({body})"


def clamp_time(t_ref_s: float, dt_s: float) -> float:
    """The ``tref`` of ``xbar_lif`` for xbar's refractory period: xbar freezes a neuron that
    fired at step ``s`` for its next ``round(t_ref/dt) - 1`` steps (it tests the threshold
    again ``round(t_ref/dt)`` steps on), and the subcircuit's clamp lasts 0.99 ``tref``."""
    steps = max(1, round(t_ref_s / dt_s))
    return max(steps - 1, 0.5) * dt_s / 0.99


def _lif_params(
    p: LIFParams, vth: float, t_sample: float, dt_s: float
) -> tuple[tuple[str, float], ...]:
    return (
        ("erest", p.e_rest_V),
        ("eexc", p.e_exc_V),
        ("einh", p.e_inh_V),
        ("tau", p.tau_s),
        ("vth", vth),
        ("vreset", p.v_reset_V),
        ("tref", clamp_time(p.t_ref_s, dt_s)),
        ("tauge", p.tau_ge_s),
        ("taugi", p.tau_gi_s),
        ("tfire", T_FIRE_S),
        ("tclamp", T_FIRE_S),
        ("tsample", t_sample),
    )


def network_netlist(c: NetworkCircuit) -> Netlist:
    """The transient netlist of one presentation of the learnt network ``c``.

    Node names: excitatory neuron ``j``'s membrane ``v_e_<j>``, spike latch ``spk_e_<j>``,
    conductances ``ge_e_<j>``, ``gi_e_<j>``; the inhibitory ones ``v_i_<j>``, ...; tile ``k``'s
    nodes carry the prefix ``t<k>_``.  Every membrane and spike latch is saved.

    Parameters
    ----------
    c
        The network.

    Returns
    -------
    Netlist
    """
    net = Netlist(c.title)
    net.comments += [
        f"written by xbar {__version__}",
        *c.comments,
        f"{len(c.tiles)} array(s), {c.n_inputs} inputs, {c.n_exc} excitatory and "
        f"{c.n_exc} inhibitory LIF neurons",
        f"neurons clocked at xbar's step dt = {c.dt_s!r} s (clk): each step's conductances "
        "held over the step",
        "spike of excitatory neuron j: v(spk_e_<j>) rises through 0.5",
        "run: ngspice -b -r NET.raw THIS_FILE",
    ]
    reduced = c.reduced_tiles
    if reduced:
        net.comments.append(
            f"tile(s) {', '.join(map(str, reduced))} as their exact transfer matrices (one "
            "VCCS g_t<k>_<i>_<j> a cell); the others at circuit level"
        )
    for lib in NETWORK_LIBRARIES:
        net.add_library(f"circuits/{lib}", (circuits_dir() / lib).read_text())
    net.options.update(NETWORK_OPTIONS)
    trains = {}
    terms: list[list[str]] = [[] for _ in range(c.n_exc)]
    for k, tile in enumerate(c.tiles):
        p = f"t{k}_"
        drives = {}
        for r, i in enumerate(tile.inputs):
            if int(i) not in trains:
                trains[int(i)] = pulse_train(c.input_steps[i], c.dt_s, c.v_read_V, c.t_read_s)
            drives[r] = trains[int(i)]
        if tile.transfer_S is None:
            sense = add_array(net, tile.params, tile.g_S, drives, prefix=p)
        else:
            sense = add_transfer(net, tile.transfer_S, drives, prefix=p)
        for col, node in enumerate(sense):
            net.add(f"vsense_{p}{col}", (node, "0"), "dc 0")
        if np.any(tile.offset != 0):
            rows = " + ".join(f"v({p}drv_{r})" for r in range(tile.inputs.size))
            net.add(f"bdrv_{p}sum", (f"{p}drive_sum", "0"), f"v = {rows}")
        for col, j in enumerate(tile.neurons):
            term = (
                f"{format_value(tile.gain[col])} * "
                f"(i(vsense_{p}{col}) - i(vsense_{p}{tile.other[col]}))"
            )
            if tile.offset[col] != 0:
                term += f" - {format_value(tile.offset[col])} * v({p}drive_sum)"
            terms[int(j)].append(term)
    delay = max(CLOCK_DELAY_S, 1.5 * c.t_read_s)  # after the read pulses (1.1 t_read)
    t_sample = delay + CLOCK_WIDTH_S
    edge = CLOCK_WIDTH_S / 10.0
    net.add(
        "vclk",
        ("clk", "0"),
        f"pulse(0 1 {format_value(delay)} {format_value(edge)} {format_value(edge)} "
        f"{format_value(CLOCK_WIDTH_S - edge)} {format_value(c.dt_s)})",
    )
    for j in range(c.n_exc):
        expr = " + ".join(f"({t})" for t in terms[j]) if terms[j] else "0"
        net.add(f"bsa_{j}", (f"sa_out_{j}", "0"), f"v = {expr}")
        net.add(f"bin_{j}", ("0", f"ge_e_{j}"), f"i = v(sa_out_{j})")
    for j in range(c.n_exc):
        vth = c.exc.v_thresh_V + float(c.theta_V[j])
        net.add(
            f"xe_{j}",
            (f"ge_e_{j}", f"gi_e_{j}", f"v_e_{j}", f"spk_e_{j}", f"f_e_{j}", "clk"),
            "xbar_lif",
            _lif_params(c.exc, vth, t_sample, c.dt_s),
        )
        net.add(
            f"xi_{j}",
            (f"ge_i_{j}", f"gi_i_{j}", f"v_i_{j}", f"spk_i_{j}", f"f_i_{j}", "clk"),
            "xbar_lif",
            _lif_params(c.inh, c.inh.v_thresh_V, t_sample, c.dt_s),
        )
        net.add(f"bei_{j}", ("0", f"ge_i_{j}"), f"i = {format_value(c.w_ei)} * v(f_e_{j})")
    total = " + ".join(f"v(f_i_{j})" for j in range(c.n_exc))
    net.add("binh_sum", ("inh_sum", "0"), f"v = {total}")
    for j in range(c.n_exc):
        net.add(
            f"bie_{j}",
            ("0", f"gi_e_{j}"),
            f"i = {format_value(c.w_ie)} * (v(inh_sum) - v(f_i_{j}))",
        )
    saves = [f"v(v_e_{j}) v(spk_e_{j}) v(v_i_{j}) v(spk_i_{j})" for j in range(c.n_exc)]
    net.analyses.append(".save " + " ".join(saves))
    t_max = min(c.dt_s / 5.0, c.exc.tau_ge_s / 10.0)
    net.analyses.append(
        f".tran {format_value(c.dt_s / 10.0)} {format_value(c.t_present_s)} 0 "
        f"{format_value(t_max)} uic"
    )
    return net


def spike_times(time_s: np.ndarray, latch: np.ndarray) -> np.ndarray:
    """The times a spike latch rises through 0.5 (linear between the simulator's points), s."""
    up = np.flatnonzero((latch[1:] > 0.5) & (latch[:-1] <= 0.5))
    t0, t1 = time_s[up], time_s[up + 1]
    y0, y1 = latch[up], latch[up + 1]
    return t0 + (0.5 - y0) / (y1 - y0) * (t1 - t0)
