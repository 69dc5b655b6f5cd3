"""Single-neuron dynamics against the analytic LIF solution; refractoriness;
threshold adaptation; lateral inhibition -- all on hand-built cases run through
the compiled kernel."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from snn_harness import Hand

from xbar.snn.params import NetworkParams

P = NetworkParams(n_exc=1)


def test_free_decay_matches_exponential():
    h = Hand(np.zeros((1, 1)), P)
    v0 = -0.090
    h.s.neurons.v_e[:] = v0
    h.run(200)
    t = 200 * P.dt_s
    expected = P.e_rest_exc_V + (v0 - P.e_rest_exc_V) * math.exp(-t / P.tau_exc_s)
    assert h.s.neurons.v_e[0] == pytest.approx(expected, rel=0, abs=1e-12)


def test_constant_conductance_matches_analytic_and_first_spike_time():
    # a conductance that does not decay (tau_ge huge) gives the textbook LIF with
    # v_inf = (E_rest + g E_exc) / (1 + g), rate (1 + g) / tau
    p = dataclasses.replace(P, tau_ge_s=1e12)
    g = 0.5
    h = Hand(np.zeros((1, 1)), p)
    h.s.neurons.ge_e[:] = g
    v_inf = (p.e_rest_exc_V + g * p.e_exc_V) / (1 + g)
    v0 = p.e_rest_exc_V
    # before threshold: exact solution at every step
    h.run(5)
    t = 5 * p.dt_s
    exact = v_inf + (v0 - v_inf) * math.exp(-t * (1 + g) / p.tau_exc_s)
    assert h.s.neurons.v_e[0] == pytest.approx(exact, abs=1e-9)
    # first spike: the first step at which v(t) > V_thresh
    h = Hand(np.zeros((1, 1)), p)
    h.s.neurons.ge_e[:] = g
    raster = h.run(400)
    t_star = p.tau_exc_s / (1 + g) * math.log((v_inf - v0) / (v_inf - p.v_thresh_exc_V))
    first = int(np.argmax(raster[:, 0] > 0))
    assert raster[:, 0].max() == 1
    assert first + 1 == math.ceil(t_star / p.dt_s)  # step n ends at (n+1) dt


def _isi_steps(p, g):
    v_inf = (p.e_rest_exc_V + g * p.e_exc_V) / (1 + g)
    rise = p.tau_exc_s / (1 + g) * math.log((v_inf - p.v_reset_exc_V) / (v_inf - p.v_thresh_exc_V))
    # clamped for ref_steps - 1 steps after the spike step (Brian2's timestep rule),
    # then ceil(rise / dt) integration steps to cross threshold again
    return round(p.t_ref_exc_s / p.dt_s) - 1 + math.ceil(rise / p.dt_s - 1e-9)


def test_refractory_period_and_interspike_interval():
    p = dataclasses.replace(P, tau_ge_s=1e12, theta_plus_V=0.0)
    g = 3.0  # strong drive: without refractoriness the ISI would be ~1.5 ms
    h = Hand(np.zeros((1, 1)), p)
    h.s.neurons.ge_e[:] = g
    raster = h.run(2000)
    steps = np.flatnonzero(raster[:, 0])
    isi = np.diff(steps)
    ref_steps = round(p.t_ref_exc_s / p.dt_s)
    assert isi.min() > ref_steps
    assert set(isi[1:].tolist()) == {_isi_steps(p, g)}
    # the membrane is clamped at reset during the refractory period
    h2 = Hand(np.zeros((1, 1)), p)
    h2.s.neurons.ge_e[:] = g
    h2.run(steps[0] + 1 + 3)
    assert h2.s.neurons.v_e[0] == p.v_reset_exc_V


def test_threshold_adaptation_increment_and_decay():
    p = dataclasses.replace(P, tau_ge_s=1e12, tau_theta_s=1.0)  # fast decay to see it
    h = Hand(np.zeros((1, 1)), p)
    h.s.neurons.ge_e[:] = 3.0
    raster = h.run(400)
    steps = np.flatnonzero(raster[:, 0])
    assert steps.size >= 5
    # theta(t) = sum over spikes of theta_plus * exp(-(t - t_k) / tau_theta), sampled on the grid
    t_end = 399
    expected = sum(p.theta_plus_V * math.exp(-(t_end - s) * p.dt_s / p.tau_theta_s) for s in steps)
    assert h.s.theta[0] == pytest.approx(expected, rel=1e-9)
    # adaptation off (frozen test mode): theta stays put
    h = Hand(np.zeros((1, 1)), p, adapt=False)
    h.s.neurons.ge_e[:] = 3.0
    h.s.theta[:] = 1e-3
    h.run(100)
    assert h.s.theta[0] == 1e-3


def test_raised_threshold_delays_first_spike():
    p = dataclasses.replace(P, tau_ge_s=1e12)
    first = []
    for theta in (0.0, 0.005):
        h = Hand(np.zeros((1, 1)), p)
        h.s.neurons.ge_e[:] = 0.5
        h.s.theta[:] = theta
        first.append(int(np.argmax(h.run(600)[:, 0] > 0)))
    assert first[1] > first[0]


def test_lateral_inhibition_hand_built():
    # input 0 drives excitatory neuron 0 only; its inhibitory partner fires and
    # inhibits neuron 1 (and 2), never neuron 0 itself
    p = NetworkParams(n_exc=3)
    w = np.array([[30.0, 0.0, 0.0]])
    h = Hand(w, p)
    h.run(20, spikes=[(0, 0)])
    assert h.s.neurons.last_e[0] >= 0  # exc 0 fired
    assert h.s.neurons.last_i[0] >= 0  # its inhibitory neuron fired
    assert h.s.neurons.last_i[1] < 0 and h.s.neurons.last_i[2] < 0
    assert h.s.neurons.gi_e[0] == 0.0
    assert h.s.neurons.gi_e[1] > 0 and h.s.neurons.gi_e[1] == h.s.neurons.gi_e[2]
    # the inhibitory conductance received is w_ie decayed since the inhibitory spike
    t_since = h.s.step - 1 - h.s.neurons.last_i[0]
    assert h.s.neurons.gi_e[1] == pytest.approx(
        p.w_ie * math.exp(-t_since * p.dt_s / p.tau_gi_s), rel=1e-9
    )


def test_inhibition_suppresses_a_competitor():
    p = NetworkParams(n_exc=2)
    w = np.array([[30.0, 0.0], [0.0, 0.5]])
    # neuron 1 alone, driven weakly but steadily, fires; with neuron 0 firing
    # (and inhibiting it) it fires less
    spikes_weak = [(s, 1) for s in range(0, 400, 2)]
    alone = Hand(w, p).run(400, spikes=spikes_weak)[:, 1].sum()
    both = Hand(w, p).run(400, spikes=spikes_weak + [(s, 0) for s in range(0, 400, 40)])[:, 1].sum()
    assert alone > 0
    assert both < alone
