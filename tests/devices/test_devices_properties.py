"""Property tests: bounds and exactness hold for any pulse sequence and any time split."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from xbar.devices import CellArray

CARDS = st.sampled_from(["rram", "sno_gated", "spin_dw"])
STEPS = st.lists(
    st.tuples(st.integers(0, 6), st.sampled_from([-1, 1]), st.floats(0.5, 1.5)),
    min_size=1,
    max_size=12,
)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(CARDS, STEPS, st.integers(0, 2**31 - 1))
def test_any_pulse_sequence_stays_in_the_window(name, steps, seed):
    cells = CellArray.create(name, (5,), rng=seed)
    amp0 = cells.card.pulse.amplitude_V
    for count, pol, amp_scale in steps:
        cells.apply_pulses(count, pol, amplitude_V=amp0 * amp_scale)
        g = cells.conductance()
        assert np.all(np.isfinite(g))
        assert np.all(g >= cells.g_min_S * (1 - 1e-12)) and np.all(g <= cells.g_max_S * (1 + 1e-12))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 5000.0), min_size=1, max_size=8), st.sampled_from(["h2", "air"]))
def test_sno_relaxation_does_not_depend_on_how_time_is_split(durations, condition):
    split = CellArray.create("sno_gas", (2,), rng=0)
    whole = CellArray.create("sno_gas", (2,), rng=0)
    split.relax(1200.0, "h2")
    whole.relax(1200.0, "h2")
    for d in durations:
        split.relax(d, condition)
    whole.relax(float(sum(durations)), condition)
    np.testing.assert_allclose(split.conductance(), whole.conductance(), rtol=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from(["rram", "spin_dw"]))
def test_pulses_are_counted_the_same_in_one_call_or_many(tmp_path_factory, seed, name):
    """Stochastic switching and per-pulse cycle noise draw the same way, however pulses are
    batched."""
    from helpers_devices import shipped_text, write_card

    from xbar.devices import load_card

    text = shipped_text(name).replace("[variability]", "[variability]\ncycle_noise = 0.2")
    card = load_card(write_card(tmp_path_factory.mktemp("c"), "noisy.toml", text))
    one = CellArray.create(card, (4,), rng=seed)
    many = CellArray.create(card, (4,), rng=seed)
    counts = np.random.default_rng(seed).integers(0, 8, 4)
    one.apply_pulses(counts, +1)
    for k in range(counts.max()):
        many.apply_pulses((counts > k).astype(int), +1)
    np.testing.assert_allclose(one.conductance(), many.conductance(), rtol=1e-13)
