"""A device run's learnt network, one test image at a time, for SPICE
(:func:`xbar.spice.network.network_netlist`).

:func:`learnt_images` runs the ``(rule, seed)`` of a device config again up to the end of a
task -- the same config and seed give the same numbers, so this is the run's own network --
and takes from its evaluation after that task the test images asked for: each one's input
events (the run's own Poisson draws, of the presentation it counted), the spike counts the
run gave it, and its replay here with spike times (:func:`replay_spikes`).  With them it
builds the :class:`~xbar.spice.network.NetworkCircuit` of the network as the task left it:
every tile's conductances and read path, the calibration and digital gains of the
periphery, the neurons' constants and adaptive thresholds.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

import numpy as np

from xbar.array.nodal import CrossbarSolver
from xbar.array.params import CrossbarParams
from xbar.errors import ConfigError, DataError
from xbar.experiments.config import ExperimentConfig
from xbar.experiments.runner import iter_tasks, per_class_indices, prepare_data, seen_classes
from xbar.spice.network import LIFParams, NetworkCircuit, TileCircuit
from xbar.synapses.tiles import TileGrid


@dataclass(frozen=True)
class LearntImage:
    """One test image of a learnt network.

    Attributes
    ----------
    circuit
        What its netlist holds.
    image
        Its index among the test images evaluated after the task (the ``--image``).
    dataset_index, label
        Its index in the run's test split and its class.
    counts
        ``(n_exc,)`` the excitatory spike counts the run gave it.
    spike_times_s
        Per excitatory neuron, the times of its spikes in the replay (:func:`replay_spikes`;
        a step's spikes at the step's time), s from the presentation's start.
    replay_counts
        ``(n_exc,)`` the replay's counts (equal to ``counts`` unless the run's reads drew
        read noise, which the replay and the netlist do not have).
    """

    circuit: NetworkCircuit
    image: int
    dataset_index: int
    label: int
    counts: np.ndarray
    spike_times_s: tuple[np.ndarray, ...]
    replay_counts: np.ndarray


def selectors(
    cfg: ExperimentConfig,
    *,
    rule: str | None,
    seed: int | None,
    task: int | None,
    source: str,
) -> tuple[str, int, int]:
    """The run's ``(rule, seed, task)`` (defaults: the first rule and seed, the last task),
    checked against ``cfg``.

    Raises
    ------
    ConfigError
        ``cfg`` has no device crossbar, or a selector names what the run does not have
        (the field is the option: ``--rule``, ``--seed``, ``--task``).
    """
    if cfg.synapses is None:
        raise ConfigError(
            "has no [synapses] table: --network needs a device run's config (its weights "
            "in a crossbar)",
            source=source,
            field="synapses",
        )
    rule = cfg.rules[0] if rule is None else rule
    if rule not in cfg.rules:
        raise ConfigError(
            f"the run has no rule {rule!r} (it ran {list(cfg.rules)})",
            source=source,
            field="--rule",
        )
    seed = cfg.seeds[0] if seed is None else seed
    if seed not in cfg.seeds:
        raise ConfigError(
            f"the run has no seed {seed} (it ran {list(cfg.seeds)})", source=source, field="--seed"
        )
    n_tasks = len(cfg.tasks)
    task = n_tasks - 1 if task is None else task
    if not 0 <= task < n_tasks:
        raise ConfigError(
            f"the run has no task {task} (it has tasks 0 .. {n_tasks - 1})",
            source=source,
            field="--task",
        )
    return rule, seed, task


def _test_images(cfg: ExperimentConfig, data, task: int) -> np.ndarray:
    """The test images (indices into the test split) evaluated after ``task``, in order."""
    return per_class_indices(data.test, seen_classes(cfg.tasks, task), cfg.test_per_class)


def learnt_images(
    cfg: ExperimentConfig,
    images: list[int],
    *,
    rule: str | None = None,
    seed: int | None = None,
    task: int | None = None,
    tile: int | None = None,
    reduce: bool | None = None,
    source: str = "<config>",
) -> list[LearntImage]:
    """Run ``(rule, seed)`` of ``cfg`` up to the end of ``task`` and take test ``images``.

    Parameters
    ----------
    cfg
        A device run's config (its ``config.toml``).
    images
        Indices among the test images evaluated after ``task`` (``0 ..`` their count - 1).
    rule, seed, task
        The run (:func:`selectors`).
    tile, reduce
        Which tiles are written as their exact transfer matrices (:func:`network_tiles`):
        with ``reduce`` (default: whether ``tile`` is given) every tile but ``tile``
        (``None``: every tile); without, none.
    source
        The config's file, for messages.

    Returns
    -------
    list of LearntImage
        In the order of ``images``.

    Raises
    ------
    ConfigError
        A bad selector (:func:`selectors`), or ``tile`` with ``reduce`` false (field
        ``--arrays``).
    DataError
        An image index outside the test images (field ``--image``).
    InputError
        A tile the run's arrays do not have (field ``--tile``).
    """
    rule, seed, task = selectors(cfg, rule=rule, seed=seed, task=task, source=source)
    if reduce is None:
        reduce = tile is not None
    if tile is not None and not reduce:
        raise ConfigError(
            "--tile K writes every other tile as its transfer matrix: give --arrays transfer "
            "or leave --arrays out",
            field="--arrays",
        )
    data = prepare_data(cfg)
    if tile is not None:  # checked before the run is trained again
        grid = TileGrid.of_synapses(cfg.synapses, data.data.n_pixels, cfg.network.n_exc)
        grid.check_tile(tile, field="--tile")
    t_idx = _test_images(cfg, data, task)
    for k in images:
        if not 0 <= k < t_idx.size:
            raise DataError(
                f"--image {k} is outside the test images evaluated after task {task} "
                f"({t_idx.size} images: 0 .. {t_idx.size - 1})",
                source=source,
                field="--image",
            )
    wanted = {int(k): None for k in images}

    def grab(k_task, t_idx_run, idx, ptr, inp, counts):
        if k_task != task:
            return
        n_steps = (ptr.size - 1) // idx.size
        for b, pos in enumerate(idx):
            if int(pos) in wanted:  # a boosted presentation later replaces an earlier one
                lo = b * n_steps
                sub = ptr[lo : lo + n_steps + 1]
                wanted[int(pos)] = (sub - sub[0], inp[sub[0] : sub[-1]].copy(), counts[b].copy())

    group = (rule, seed, cfg.synapses.card_name)
    network = None
    for res in iter_tasks(cfg, data, group, on_test_batch=grab):
        if res.task == task:
            network = res.network
            break
    out = []
    w_read = network.store.read_weights()
    tiles = network_tiles(network, reduce=reduce, circuit_tile=tile)  # one network: solved once
    for k in images:
        ptr, inp, counts = wanted[int(k)]
        circuit = network_circuit(network, tiles, ptr, inp, title="", comments=())
        times, replay = replay_spikes(w_read, circuit, ptr, inp, network.params.input_gain)
        di = int(t_idx[k])
        label = int(data.test.labels[di])
        digest = circuit_digest(circuit)
        title = f"xbar network {cfg.name} rule={rule} seed={seed} task={task} image={k} [{digest}]"
        comments = (
            f"the run's network after task {task}; test image {k} (test split index {di}, "
            f"class {label}); the run's spike counts: {counts.tolist()}",
        )
        if reduce:
            title += " arrays=transfer" + ("" if tile is None else f" tile={tile}")
        circuit = dataclasses.replace(circuit, title=title, comments=comments)
        out.append(LearntImage(circuit, int(k), di, label, counts, times, replay))
    return out


def network_tiles(
    network, *, reduce: bool = False, circuit_tile: int | None = None
) -> tuple[TileCircuit, ...]:
    """The :class:`TileCircuit` of each array of ``network`` (a device-store
    :class:`~xbar.snn.Network`): what every image's netlist of the frozen network shares.

    ``reduce``: every tile but ``circuit_tile`` (``None``: every tile) is written as its exact
    transfer matrix (:meth:`xbar.array.CrossbarSolver.transfer_matrix` of its conductances,
    wires and resistances; the conductances themselves for an ideal read); without, every tile
    is at circuit level.
    """
    store = network.store
    p = network.params
    grid = store.tiles
    cal_gain, cal_offset, col_scale = store.read_chain()
    g_all = store.conductances()
    v_read = store.cells.card.read.v_read_V
    t_read = store.config.read_width_s
    nodal = store.config.read == "nodal"
    tiles = []
    for k in range(grid.n_tiles):
        rows, cols = grid.rows_of(k), grid.cols_of(k)
        wcols = grid.weight_cols_of(k)
        n_w = wcols.size
        shape = grid.shape_of(k)
        params = store.config.crossbar(*shape) if nodal else CrossbarParams(*shape)
        rt = k // grid.n_col_tiles
        a, b = cal_gain[rt, wcols], cal_offset[rt, wcols]
        gain = p.input_gain / (a * col_scale[wcols] * v_read * t_read)
        offset = p.input_gain * b * store.scale_S / (a * col_scale[wcols] * v_read * t_read)
        other = np.arange(n_w) + n_w if grid.differential else np.full(n_w, n_w)
        g_tile = np.ascontiguousarray(g_all[rows][:, cols])
        transfer = None
        if reduce and k != circuit_tile:
            transfer = CrossbarSolver(params, g_tile).transfer_matrix()
        tiles.append(
            TileCircuit(
                params=params,
                g_S=g_tile,
                transfer_S=transfer,
                inputs=np.arange(rows.start, rows.stop),
                neurons=wcols,
                other=other,
                gain=gain,
                offset=offset,
            )
        )
    return tuple(tiles)


def network_circuit(
    network,
    tiles: tuple[TileCircuit, ...],
    ptr: np.ndarray,
    inp: np.ndarray,
    *,
    title: str,
    comments,
):
    """The :class:`NetworkCircuit` of ``network`` (a device-store
    :class:`~xbar.snn.Network`), its arrays ``tiles`` (:func:`network_tiles`), presented the
    input events ``ptr, inp`` (one image)."""
    store = network.store
    p = network.params
    n_steps = ptr.size - 1
    step_of = np.repeat(np.arange(n_steps), np.diff(ptr))
    order = np.lexsort((step_of, inp))
    split = np.searchsorted(inp[order], np.arange(store.n_inputs + 1))
    steps = tuple(step_of[order][split[i] : split[i + 1]] for i in range(store.n_inputs))
    return NetworkCircuit(
        title=title,
        comments=tuple(comments),
        tiles=tiles,
        n_inputs=store.n_inputs,
        n_exc=p.n_exc,
        input_steps=steps,
        dt_s=p.dt_s,
        t_present_s=n_steps * p.dt_s,
        v_read_V=store.cells.card.read.v_read_V,
        t_read_s=store.config.read_width_s,
        exc=LIFParams(
            p.e_rest_exc_V,
            p.e_exc_V,
            p.e_inh_exc_V,
            p.tau_exc_s,
            p.v_thresh_exc_V,
            p.v_reset_exc_V,
            p.t_ref_exc_s,
            p.tau_ge_s,
            p.tau_gi_s,
        ),
        inh=LIFParams(
            p.e_rest_inh_V,
            p.e_exc_V,
            p.e_inh_inh_V,
            p.tau_inh_s,
            p.v_thresh_inh_V,
            p.v_reset_inh_V,
            p.t_ref_inh_s,
            p.tau_ge_s,
            p.tau_gi_s,
        ),
        theta_V=network.state.theta.copy(),
        w_ei=p.w_ei,
        w_ie=p.w_ie,
    )


def circuit_digest(c: NetworkCircuit) -> str:
    """12 hex digits of SHA-256 over what the circuit's behaviour depends on (conductances,
    gains, thresholds, input spikes)."""
    h = hashlib.sha256()
    for t in c.tiles:
        for a in (t.g_S, t.gain, t.offset):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(np.asarray(c.theta_V, dtype=np.float64).tobytes())
    for s in c.input_steps:
        h.update(np.asarray(s, dtype=np.int64).tobytes())
        h.update(b"|")
    return h.hexdigest()[:12]


def replay_spikes(
    w_read: np.ndarray, c: NetworkCircuit, ptr: np.ndarray, inp: np.ndarray, input_gain: float
) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """One presentation of the frozen network from rest, as xbar's time-step loop runs it
    (:func:`xbar.snn.kernels.run_image` without learning), with spike times.

    Parameters
    ----------
    w_read
        ``(n_inputs, n_exc)`` the weights a noise-free read sees.
    c
        The network (its neurons' constants and thresholds).
    ptr, inp
        The image's input events.
    input_gain
        Conductance per unit weight at an input spike (the resolved network's).

    Returns
    -------
    spike_times_s, counts
        Per excitatory neuron the times of its spikes (step ``s`` at ``s dt``); the counts.
    """
    n = c.n_exc
    dt = c.dt_s
    e, i = c.exc, c.inh
    ref_e = round(e.t_ref_s / dt)
    ref_i = round(i.t_ref_s / dt)
    dge, dgi = np.exp(-dt / e.tau_ge_s), np.exp(-dt / e.tau_gi_s)
    v_e = np.full(n, e.e_rest_V)
    v_i = np.full(n, i.e_rest_V)
    ge_e, gi_e, ge_i, gi_i = (np.zeros(n) for _ in range(4))
    never = -(10**9)
    last_e = np.full(n, never)
    last_i = np.full(n, never)
    vth_e = e.v_thresh_V + c.theta_V
    times: list[list[float]] = [[] for _ in range(n)]
    counts = np.zeros(n, dtype=np.int64)

    def v_step(v, ge, gi, p: LIFParams):
        g = 1.0 + ge + gi
        v_inf = (p.e_rest_V + ge * p.e_exc_V + gi * p.e_inh_V) / g
        return v_inf + (v - v_inf) * np.exp(-(dt / p.tau_s) * g)

    for s in range(ptr.size - 1):
        free_e = s - last_e >= ref_e
        free_i = s - last_i >= ref_i
        v_e = np.where(free_e, v_step(v_e, ge_e, gi_e, e), v_e)
        v_i = np.where(free_i, v_step(v_i, ge_i, gi_i, i), v_i)
        ge_e = np.where(ge_e > 1e-12, ge_e * dge, 0.0)
        gi_e = np.where(gi_e > 1e-12, gi_e * dgi, 0.0)
        ge_i = np.where(ge_i > 1e-12, ge_i * dge, 0.0)
        gi_i = np.where(gi_i > 1e-12, gi_i * dgi, 0.0)
        fire_e = np.flatnonzero(free_e & (v_e > vth_e))
        fire_i = np.flatnonzero(free_i & (v_i > i.v_thresh_V))
        for q in inp[ptr[s] : ptr[s + 1]]:
            ge_e += input_gain * w_read[q]
        ge_i[fire_e] += c.w_ei
        counts[fire_e] += 1
        for j in fire_e:
            times[j].append(s * dt)
        if fire_i.size:
            gi_e += c.w_ie * (fire_i.size - np.isin(np.arange(n), fire_i))
        v_e[fire_e] = e.v_reset_V
        last_e[fire_e] = s
        v_i[fire_i] = i.v_reset_V
        last_i[fire_i] = s
    return tuple(np.asarray(t) for t in times), counts
