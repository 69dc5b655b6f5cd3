"""The learnt network as one netlist (xbar netlist --network, xbar netlist compare).

The circuit's numbers are checked against the store they come from (closed form: one spike's
conductance increment through the sense amplifier is the read weight times the input gain),
the replay against the run's own spike counts, and -- with ngspice -- the netlist's spikes
against xbar's on the Fig. 3 digits run (64 inputs, 9 neurons, SNO cells).
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from xbar.cli import main
from xbar.experiments.config import load_config
from xbar.experiments.netexport import learnt_images
from xbar.spice import INSTALL_HINT, find_program
from xbar.spice.network import network_netlist, pulse_train, spike_times
from xbar.spice.raw import read_raw

REPO = Path(__file__).resolve().parents[2]

#: The main job's Fig. 3 run on SNO cells, one rule and seed, without the ideal comparison.
FIG3_TOML = (REPO / "examples" / "sequential_digits_sno.toml").read_text()
FIG3_TOML = (
    FIG3_TOML.replace('rules = ["stdp", "powerlaw", "asp"]', 'rules = ["asp"]')
    .replace("seeds = [0, 1, 2, 3, 4]", "seeds = [0]")
    .replace("compare_ideal = true", "compare_ideal = false")
)


@pytest.fixture(scope="module")
def fig3_config(tmp_path_factory) -> Path:
    assert 'rules = ["asp"]' in FIG3_TOML and "seeds = [0]" in FIG3_TOML
    path = tmp_path_factory.mktemp("fig3") / "config.toml"
    path.write_text(FIG3_TOML)
    return path


@pytest.fixture(scope="module")
def fig3_images(fig3_config):
    return learnt_images(load_config(fig3_config), list(range(20)))


def test_replay_gives_the_runs_own_spike_counts(fig3_images):
    for im in fig3_images:
        assert np.array_equal(im.replay_counts, im.counts), im.image
        assert [t.size for t in im.spike_times_s] == im.counts.tolist()


def test_one_spike_through_the_sense_amplifier_adds_input_gain_times_the_read_weight(
    fig3_config, fig3_images
):
    from xbar.experiments.runner import iter_tasks, prepare_data

    cfg = load_config(fig3_config)
    for res in iter_tasks(cfg, prepare_data(cfg), ("asp", 0, cfg.synapses.card_name)):
        if res.task == len(cfg.tasks) - 1:
            store, gain_in = res.network.store, res.network.params.input_gain
            break
    c = fig3_images[0].circuit
    (tile,) = c.tiles
    # an ideal read: the column currents of one read pulse, V G, for v_read t_read
    charge = c.v_read_V * c.t_read_s * (tile.g_S[:, : tile.neurons.size] - tile.g_S[:, tile.other])
    increment = tile.gain * charge
    np.testing.assert_allclose(increment, gain_in * store.read_weights(), rtol=1e-12, atol=1e-15)


def test_pulse_train_area_and_timing():
    steps = np.array([0, 3, 10])
    text = pulse_train(steps, 5e-4, 0.1, 1e-6)
    nums = np.array([float(x) for x in re.findall(r"[-+0-9.e]+", text[4:-1])]).reshape(-1, 2)
    t, v = nums[:, 0], nums[:, 1]
    assert np.all(np.diff(t) > 0)
    area = np.sum(np.diff(t) * (v[1:] + v[:-1]) / 2)
    assert area == pytest.approx(3 * 0.1 * 1e-6, rel=1e-9)
    assert t[np.flatnonzero(v > 0)[0] - 1] == pytest.approx(0.0)
    assert pulse_train(np.zeros(0, dtype=int), 5e-4, 0.1, 1e-6) == "dc 0"


def test_spike_times_interpolate_the_latch_crossing():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    q = np.array([0.0, 0.25, 0.75, 0.0, 1.0])
    np.testing.assert_allclose(spike_times(t, q), [1.5, 3.5])


def test_netlist_names_every_neuron_and_the_clock(fig3_images):
    text = network_netlist(fig3_images[0].circuit).render()
    assert text.splitlines()[0] == fig3_images[0].circuit.title
    for j in range(9):
        assert f"xe_{j} " in text and f"xi_{j} " in text and f"v(spk_e_{j})" in text
    assert "\nvclk clk 0 pulse(" in text and ".subckt xbar_lif" in text
    assert ".tran " in text and text.rstrip().endswith(".end")


@pytest.mark.parametrize(
    "extra,field",
    [
        (["--rule", "stdp"], "--rule"),
        (["--seed", "7"], "--seed"),
        (["--task", "3"], "--task"),
        (["--image", "100000"], "--image"),
        (["--tile", "1"], "--tile"),  # the digits run has one array
    ],
)
def test_bad_selectors_exit_2_naming_the_option(fig3_config, tmp_path, capsys, extra, field):
    args = ["netlist", str(fig3_config), "--network", "--out", str(tmp_path / "n.cir")]
    if "--image" not in extra:
        args += ["--image", "0"]
    assert main(args + extra) == 2
    err = capsys.readouterr().err
    assert err.startswith("xbar: error:") and field in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "n.cir").exists()


def _tiled_nodal(fig3_config: Path, tmp_path: Path) -> Path:
    """The digits run over two 32-row tiles read by nodal analysis with 2.5 ohm wires."""
    text = fig3_config.read_text()
    assert 'read = "ideal"' in text
    text = text.replace(
        'read = "ideal"',
        'read = "nodal"\ntile_rows = 32\nr_wire_row = 2.5\nr_wire_col = 2.5\nr_driver = 1.0\n'
        "r_sense = 1.0",
    )
    path = tmp_path / "tiled.toml"
    path.write_text(text)
    return path


@pytest.mark.slow
def test_tile_k_at_circuit_level_and_the_others_as_exact_transfer_matrices(
    fig3_config, tmp_path, capsys
):
    from xbar.array import CrossbarSolver

    cfg = load_config(_tiled_nodal(fig3_config, tmp_path))
    (full,) = learnt_images(cfg, [0])
    (one,) = learnt_images(cfg, [0], tile=0)
    assert [t.transfer_S is None for t in full.circuit.tiles] == [True, True]
    t0, t1 = one.circuit.tiles
    assert t0.transfer_S is None
    # tile 1 is its nodal transfer matrix: wires make it differ from the cells themselves
    T = CrossbarSolver(t1.params, t1.g_S).transfer_matrix()
    np.testing.assert_array_equal(t1.transfer_S, T)
    assert np.max(np.abs(T - t1.g_S)) > 1e-3 * np.max(t1.g_S)
    # the same network, the same xbar spikes; the netlists differ in how tile 1 is written
    assert np.array_equal(one.counts, full.counts)
    assert one.circuit.title != full.circuit.title
    text = network_netlist(one.circuit).render()
    assert "\nxc_t0_0_0 " in text and "\nxc_t1_" not in text and "\nrw_t1_" not in text
    assert text.count("\ng_t1_") == np.count_nonzero(T)
    assert "\ng_t0_" not in text
    # --arrays transfer without --tile: every tile reduced, no wire node left
    (both,) = learnt_images(cfg, [0], reduce=True)
    assert all(t.transfer_S is not None for t in both.circuit.tiles)
    text = network_netlist(both.circuit).render()
    assert "\nxc_" not in text and "\nrw_" not in text and "\ng_t0_" in text
    # a tile the run does not have: exit 2 naming --tile and the tiles there are
    args = ["netlist", str(tmp_path / "tiled.toml"), "--network", "--image", "0"]
    assert main([*args, "--tile", "2", "--out", str(tmp_path / "n.cir")]) == 2
    err = capsys.readouterr().err
    assert "--tile" in err and "0 .. 1" in err and len(err.strip().splitlines()) == 1
    assert main([*args, "--tile", "0", "--arrays", "circuit", "--out", "n.cir"]) == 2
    assert "--arrays" in capsys.readouterr().err


@pytest.mark.ngspice
def test_a_tile_as_its_transfer_matrix_gives_the_circuits_column_currents_in_ngspice():
    from xbar.array import CrossbarParams, CrossbarSolver
    from xbar.resources import circuits_dir
    from xbar.spice import available
    from xbar.spice.crossbar import TIGHT_OPTIONS, add_array, add_transfer
    from xbar.spice.netlist import Netlist
    from xbar.spice.ngspice import run_netlist

    if not available():
        _ngspice()
    rng = np.random.default_rng(3)
    p = CrossbarParams(12, 7, "1T1R", 2.5, 2.5, 1.0, 1.0, 1000.0)
    g = rng.uniform(1e-6, 1e-3, (12, 7))
    g[3, 4] = 0.0  # an open cell
    v = rng.uniform(0.0, 0.3, 12)
    drives = {i: f"dc {float(v[i])!r}" for i in range(12)}
    currents = []
    for reduced in (False, True):
        net = Netlist("transfer check")
        net.add_library("circuits/xbar_cells.lib", (circuits_dir() / "xbar_cells.lib").read_text())
        net.options.update(TIGHT_OPTIONS)
        if reduced:
            sense = add_transfer(net, CrossbarSolver(p, g).transfer_matrix(), drives, prefix="t0_")
        else:
            sense = add_array(net, p, g, drives, prefix="t0_")
        for j, node in enumerate(sense):
            net.add(f"vsense_t0_{j}", (node, "0"), "dc 0")
        net.analyses.append(".op")
        vec = run_netlist(net.render())
        currents.append(np.array([vec[f"i(vsense_t0_{j})"][0] for j in range(7)]))
    ref = CrossbarSolver(p, g).read(v)
    np.testing.assert_allclose(currents[0], ref, rtol=1e-9)
    np.testing.assert_allclose(currents[1], currents[0], rtol=1e-9)


def test_network_needs_a_device_config(tmp_path, capsys):
    cfg = tmp_path / "ideal.toml"
    cfg.write_text(re.sub(r"\[synapses\].*?(?=\[\[tasks\]\])", "", FIG3_TOML, flags=re.S))
    assert main(["netlist", str(cfg), "--network", "--image", "0", "--out", "x.cir"]) == 2
    assert "synapses" in capsys.readouterr().err


def _ngspice() -> str:
    path = find_program()
    if path is None:
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail(f"XBAR_REQUIRE_NGSPICE=1 but ngspice is not available: {INSTALL_HINT}")
        pytest.skip(f"ngspice is not available: {INSTALL_HINT}")
    return str(path)


@pytest.mark.slow
@pytest.mark.ngspice
def test_ngspice_runs_the_learnt_network_spike_for_spike(fig3_images, tmp_path):
    """20 test images: the same winner on >= 19, counts within 1 on >= 90 % of neurons."""
    from xbar.commands.netnetwork import compare_spikes

    ngspice = _ngspice()
    same = near = total = 0
    for im in fig3_images:
        cir, raw = tmp_path / f"n{im.image}.cir", tmp_path / f"n{im.image}.raw"
        cir.write_text(network_netlist(im.circuit).render())
        subprocess.run([ngspice, "-b", "-r", str(raw), str(cir)], check=True, capture_output=True)
        (plot,) = [p for p in read_raw(raw) if "transient" in p.plotname.lower()]
        r = compare_spikes(im, plot)
        same += r["winner_xbar"] == r["winner_spice"]
        near += int(np.sum(np.abs(r["spice"] - r["xbar"]) <= 1))
        total += r["xbar"].size
    assert same >= 19, same
    assert near >= 0.9 * total, (near, total)


@pytest.mark.slow
@pytest.mark.ngspice
def test_cli_round_trip_and_a_raw_file_of_another_netlist(fig3_config, tmp_path, capsys):
    ngspice = _ngspice()
    cir, raw = tmp_path / "n.cir", tmp_path / "n.raw"
    base = ["--network", "--image", "3"]
    assert main(["netlist", str(fig3_config), *base, "--out", str(cir)]) == 0
    assert "wrote" in capsys.readouterr().out
    subprocess.run([ngspice, "-b", "-r", str(raw), str(cir)], check=True, capture_output=True)
    assert main(["netlist", "compare", str(fig3_config), *base, "--raw", str(raw)]) == 0
    line = capsys.readouterr().out.strip()
    assert re.fullmatch(
        r"spikes xbar=\[[0-9, ]+\] spice=\[[0-9, ]+\] winner_xbar=-?\d winner_spice=-?\d "
        r"max_dt_ms=([0-9.]+|nan)",
        line,
    ), line
    other = ["--network", "--image", "4", "--raw", str(raw)]
    assert main(["netlist", "compare", str(fig3_config), *other]) == 2
    assert "another netlist" in capsys.readouterr().err


def test_network_options_without_network_and_a_file_that_is_no_raw_exit_2(
    fig3_config, tmp_path, capsys
):
    array = REPO / "examples" / "arrays" / "small_1r.toml"
    assert main(["netlist", str(array), "--task", "1", "--out", str(tmp_path / "x.cir")]) == 2
    assert "--task" in capsys.readouterr().err
    fake = tmp_path / "fake.raw"
    fake.write_text("not a raw file\n")
    args = ["netlist", "compare", str(fig3_config), "--network", "--image", "0", "--raw"]
    assert main([*args, str(fake)]) == 2
    assert "not an ngspice raw file" in capsys.readouterr().err
    assert main([*args, str(tmp_path / "missing.raw")]) == 2
    assert "not found" in capsys.readouterr().err


def _benchmark():
    import importlib.util

    path = REPO / "benchmarks" / "network_spice.py"
    spec = importlib.util.spec_from_file_location("network_spice", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_benchmark_image_ranges():
    import argparse

    bench = _benchmark()
    assert bench.image_range("0-3,7") == [0, 1, 2, 3, 7]
    assert bench.image_range("0-2,1") == [0, 1, 2]  # each image once
    for bad in ("3-1", "x", "1-"):
        with pytest.raises(argparse.ArgumentTypeError, match="--images"):
            bench.image_range(bad)


@pytest.mark.slow
@pytest.mark.ngspice
def test_benchmark_prints_the_tally_line(capsys):
    _ngspice()
    assert _benchmark().main(["--images", "3", "--workers", "1"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0].startswith("image=3 spikes xbar=[")
    assert re.fullmatch(
        r"images=1 same_winner=[01] counts_equal=\d/9 counts_within_1=\d/9 netlist_kB=\d+ "
        r"ngspice_s_per_image=[0-9.]+",
        out[-1],
    ), out[-1]
