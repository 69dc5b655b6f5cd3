"""SNO cell: the closed form within a phase, and the paper's five behaviours (Fig. 2, S2,
Supp. I)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers_devices import h2_deltas, run_cli

from xbar.devices import CellArray, load_card
from xbar.devices.protocol import parse_protocol
from xbar.devices.simulate import simulate_protocol


def _simulate(tmp_path, protocol: str) -> tuple[pd.DataFrame, list[float]]:
    out = tmp_path / "out"
    assert run_cli("device", "simulate", "sno_gas", "--protocol", protocol, "--out", out) == 0
    return pd.read_csv(out / "trace.csv"), h2_deltas(out / "cycles.csv")


def test_within_a_phase_the_response_is_the_double_exponential(tmp_path):
    """3a: (s0 - st)/s0 = C - A1 exp(-k1 t) - A2 exp(-k2 t), from the card's own numbers."""
    card = load_card("sno_gas")
    p = card.sno
    trace, _ = _simulate(tmp_path, "h2:30min,air:10min,h2:30min")
    for phase_start, cond, x_f0, x_s0 in _phase_starts(
        card, [("h2", 1800), ("air", 600), ("h2", 1800)]
    ):
        c = p.conditions[cond]
        C = p.amp_fast * c.target_fast + p.amp_slow * c.target_slow
        A1 = p.amp_fast * (c.target_fast - x_f0)
        A2 = p.amp_slow * (c.target_slow - x_s0)
        rows = trace[
            (trace.time_s > phase_start)
            & (trace.condition == cond)
            & (trace.time_s <= phase_start + {"h2": 1800, "air": 600}[cond])
        ]
        t = rows.time_s.to_numpy() - phase_start
        expected = C - A1 * np.exp(-c.k_fast_per_s * t) - A2 * np.exp(-c.k_slow_per_s * t)
        assert len(rows) > 50
        np.testing.assert_allclose(rows.response.to_numpy(), expected, rtol=0, atol=1e-12)


def _phase_starts(card, phases):
    """Reservoir doping at each phase start, by hand from the closed form."""
    p = card.sno
    x_f, x_s, t0 = p.initial_fast, p.initial_slow, 0.0
    for cond, d in phases:
        yield t0, cond, x_f, x_s
        c = p.conditions[cond]
        x_f = c.target_fast + (x_f - c.target_fast) * np.exp(-c.k_fast_per_s * d)
        x_s = c.target_slow + (x_s - c.target_slow) * np.exp(-c.k_slow_per_s * d)
        t0 += d


def test_habituation_over_15_cycles(tmp_path):
    """3b: the per-cycle response strictly decreases; the 15th is at most half the first."""
    _, d = _simulate(tmp_path, "15*(h2:30min,air:10min)")
    assert len(d) == 15
    assert all(b < a for a, b in zip(d, d[1:], strict=False))
    assert d[-1] <= 0.5 * d[0]


def test_12h_rest_partially_recovers_and_habituation_returns(tmp_path):
    """3c: after 12 h in air the first response exceeds the last before, but not the very first."""
    _, d = _simulate(tmp_path, "7*(h2:30min,air:10min),air:12h,7*(h2:30min,air:10min)")
    before, after = d[:7], d[7:]
    assert before[-1] < after[0] < before[0]
    assert all(b < a for a, b in zip(after, after[1:], strict=False)), "habituation comes back"


def test_48h_rest_recovers_fully(tmp_path):
    """3d: after 48 h in air the first response is within 2% of the very first."""
    _, d = _simulate(tmp_path, "7*(h2:30min,air:10min),air:48h,7*(h2:30min,air:10min)")
    assert abs(d[7] - d[0]) <= 0.02 * d[0]


def test_h2_saturates_within_hours(tmp_path):
    """3e: in H2 for 12 h the response changes by less than 1% between 6 h and 12 h."""
    trace, _ = _simulate(tmp_path, "h2:12h")
    r6 = np.interp(6 * 3600, trace.time_s, trace.response)
    r12 = trace.response.iloc[-1]
    assert abs(r12 - r6) < 0.01 * r12
    assert r12 > 0.5, "and the saturated response is large"


def test_relax_is_a_semigroup():
    """Relaxing 10 min then 20 min equals relaxing 30 min (exact kinetics, any split)."""
    a = CellArray.create("sno_gas", (3,), rng=0)
    b = CellArray.create("sno_gas", (3,), rng=0)
    a.relax(600, "h2")
    a.relax(1200, "h2")
    b.relax(1800, "h2")
    np.testing.assert_allclose(a.conductance(), b.conductance(), rtol=1e-13)


def test_gated_card_runs_in_milliseconds_and_habituates(tmp_path):
    cells = CellArray.create("sno_gated", (1,), rng=0)
    _, cycles = simulate_protocol(cells, parse_protocol("10*(dope:3ms,rest:1ms)"))
    d = cycles.delta.to_numpy()
    assert np.all(np.diff(d) < 0)
    assert d[0] > 0.2


def test_gated_pulses_move_conductance_both_ways_and_stay_in_window():
    cells = CellArray.create("sno_gated", (2,), rng=0)
    g0 = cells.conductance().copy()
    cells.apply_pulses([20, 0], -1)
    g1 = cells.conductance()
    assert g1[0] < g0[0] and g1[1] == g0[1]
    cells.apply_pulses(200, +1)
    g2 = cells.conductance()
    assert g2[0] > g1[0]
    assert np.all(g2 <= cells.g_max_S) and np.all(g2 >= cells.g_min_S)


def test_gated_pulse_rate_grows_with_amplitude():
    weak = CellArray.create("sno_gated", (1,), rng=0)
    strong = CellArray.create("sno_gated", (1,), rng=0)
    weak.apply_pulses(5, -1, amplitude_V=0.8)
    strong.apply_pulses(5, -1, amplitude_V=1.2)
    assert strong.conductance()[0] < weak.conductance()[0]


def test_gas_card_refuses_pulses(capsys, tmp_path):
    assert (
        run_cli(
            "device",
            "pulses",
            "sno_gas",
            "--potentiate",
            "3",
            "--depress",
            "3",
            "--out",
            tmp_path / "o",
        )
        == 2
    )
    assert "sno.gate" in capsys.readouterr().err


@pytest.mark.parametrize("condition", ["h2", "air"])
def test_relaxation_moves_toward_the_condition_target(condition):
    cells = CellArray.create("sno_gas", (1,), rng=0)
    cells.relax(3600, "h2")
    g_mid = cells.conductance()[0]
    cells.relax(3600, condition)
    g = cells.conductance()[0]
    assert (g < g_mid) if condition == "h2" else (g > g_mid)


def _sample_by_sample(cells, phases, points):
    """The reference: every sample by relaxing the cells from the previous one."""
    from xbar.devices.simulate import phase_sample_offsets_s

    out = [cells.conductance().reshape(-1).copy()]
    for ph in phases:
        prev = 0.0
        for off in phase_sample_offsets_s(ph.duration_s, points):
            cells.relax(off - prev, ph.condition)
            prev = off
            out.append(cells.conductance().reshape(-1).copy())
    return np.array(out)


@pytest.mark.parametrize(
    "card,protocol,n",
    [
        ("sno_gas", "3*(h2:30min,air:10min),air:2h,h2:5min", 1),
        ("sno_gas", "2*(h2:1h,air:20min)", 3),
        ("rram", "rest:1h,rest:10h", 2),
        ("spin_dw", "rest:1h", 2),
    ],
)
def test_a_protocol_in_closed_form_equals_relaxing_sample_by_sample(card, protocol, n):
    """Every sample of every phase from the phase's start state in closed form (and the
    phases chained as affine maps) = the cells relaxed from sample to sample."""
    from xbar.devices.protocol import parse_protocol
    from xbar.devices.simulate import simulate_protocol

    a = CellArray.create(card, (n,), rng=3)
    b = a.copy()
    phases = parse_protocol(protocol, conditions=a.conditions)
    trace, _ = simulate_protocol(a, phases, points_per_phase=7)
    want = _sample_by_sample(b, phases, 7)
    got = trace["conductance_S"].to_numpy().reshape(-1, n)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
    for k in a.state:  # the cells end where relaxing phase by phase leaves them
        np.testing.assert_allclose(a.state[k], b.state[k], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.t_since_pulse_s, b.t_since_pulse_s, rtol=1e-12)
