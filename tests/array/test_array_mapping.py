"""Weight <-> conductance mappings, DAC and ADC."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from xbar.array.mapping import ADC, DAC, DifferentialMapping, ReferenceMapping, quantize
from xbar.errors import ConfigError

G_MIN, G_MAX = 1e-6, 1e-4
weights = arrays(
    np.float64, st.tuples(st.integers(1, 6), st.integers(1, 6)), elements=st.floats(-1.0, 1.0)
)


@settings(max_examples=50, deadline=None)
@given(w=weights)
@pytest.mark.parametrize("cls", [DifferentialMapping, ReferenceMapping])
def test_continuous_mapping_is_invertible_and_in_window(cls, w):
    m = cls(G_MIN, G_MAX, w_max=1.0)
    g = m.to_conductance(w)
    assert np.all(g >= G_MIN) and np.all(g <= G_MAX)
    np.testing.assert_allclose(m.to_weight(g), w, atol=1e-12)
    # an ideal read through the mapping computes V @ W
    v = np.linspace(0.05, 0.2, w.shape[0])
    np.testing.assert_allclose(m.output_weighted(v @ g), v @ w, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(w=weights, levels=st.integers(2, 64))
@pytest.mark.parametrize("cls", [DifferentialMapping, ReferenceMapping])
def test_levelled_mapping_uses_only_levels(cls, w, levels):
    if cls is ReferenceMapping and levels == 2:
        levels = 3  # refused (see test_reference_mapping_refuses_two_levels)
    m = cls(G_MIN, G_MAX, levels=levels)
    g = m.to_conductance(w)
    step = (G_MAX - G_MIN) / (levels - 1)
    k = (g - G_MIN) / step
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    # mapping back and forth again is a fixed point
    np.testing.assert_allclose(m.to_conductance(m.to_weight(g)), g, rtol=1e-12)


def test_weights_are_clipped_to_w_max():
    m = DifferentialMapping(G_MIN, G_MAX, w_max=0.5)
    g = m.to_conductance(np.array([[2.0, -3.0]]))
    np.testing.assert_allclose(m.to_weight(g), [[0.5, -0.5]])
    assert g.shape == (1, 4)


def test_bad_windows_and_levels_are_refused():
    with pytest.raises(ConfigError, match="g_min_S < g_max_S"):
        DifferentialMapping(1e-4, 1e-6)
    with pytest.raises(ConfigError, match="levels"):
        ReferenceMapping(G_MIN, G_MAX, levels=1)
    with pytest.raises(ConfigError, match="w_max"):
        DifferentialMapping(G_MIN, G_MAX, w_max=0.0)


def test_dac_codes_and_inverse():
    dac = DAC(bits=4, v_min_V=0.0, v_max_V=0.15)
    x = np.array([0.0, 0.5, 1.0, 1.7, -1.0])
    assert dac.code(x).tolist() == [0, 8, 15, 15, 0]
    v = dac.to_voltage(x)
    assert v[2] == pytest.approx(0.15) and v[0] == 0.0
    np.testing.assert_allclose(dac.to_voltage(dac.to_input(v)), v, rtol=1e-15)
    with pytest.raises(ConfigError, match="dac.bits"):
        DAC(bits=0)


def test_adc_range_clipping_and_noise():
    adc = ADC(bits=8, i_min_A=0.0, i_max_A=255e-6)
    assert adc.convert(np.array([0.0, 1e-6, 1.4e-6, 1e-3, -1.0])).tolist() == [0, 1, 1, 255, 0]
    np.testing.assert_allclose(adc.to_current(adc.convert(np.array([100e-6]))), [100e-6])
    noisy = ADC(bits=8, i_min_A=0.0, i_max_A=255e-6, noise_A=2e-6)
    a = noisy.convert(np.full(1000, 100e-6), rng=1)
    b = noisy.convert(np.full(1000, 100e-6), rng=1)
    np.testing.assert_array_equal(a, b)
    assert 1.0 < a.std() < 3.0
    with pytest.raises(ConfigError, match="adc.noise_A"):
        ADC(noise_A=-1.0)


def test_noisy_adc_requires_an_explicit_rng():
    noisy = ADC(bits=8, i_min_A=0.0, i_max_A=255e-6, noise_A=2e-6)
    with pytest.raises(ConfigError, match="rng"):
        noisy.convert(np.full(3, 100e-6))
    # without noise no rng is needed
    assert ADC(bits=8, i_min_A=0.0, i_max_A=255e-6).convert(np.array([1e-6])).tolist() == [1]


def test_quantize_continuous_only_clips():
    np.testing.assert_array_equal(
        quantize(np.array([0.0, 5e-5, 1.0]), G_MIN, G_MAX, 0), [G_MIN, 5e-5, G_MAX]
    )


def test_mapping_from_a_device_array():
    from xbar.devices import CellArray, load_card

    cells = CellArray.create(load_card("rram"), shape=(4, 3), rng=np.random.default_rng(0))
    m = DifferentialMapping.from_cells(cells, w_max=2.0)
    assert (m.g_min_S, m.g_max_S, m.levels) == (cells.g_min_S, cells.g_max_S, cells.levels or 0)
    g = m.to_conductance(np.array([[1.0, -2.0, 0.0]] * 4))
    assert g.min() >= cells.g_min_S and g.max() <= cells.g_max_S


@pytest.mark.parametrize("levels", range(3, 10))
def test_reference_mapping_round_trips_w_max_for_every_level_count(levels):
    m = ReferenceMapping(G_MIN, G_MAX, w_max=1.0, levels=levels)
    w = np.array([[-1.0, -0.6, 0.0, 0.6, 1.0]])
    g = m.to_conductance(w)
    step = (G_MAX - G_MIN) / (levels - 1)
    k = (g - G_MIN) / step
    # every cell, the reference included, sits on a level
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    back = m.to_weight(g)
    np.testing.assert_allclose(back[0, [0, 2, 4]], [-1.0, 0.0, 1.0], atol=1e-12)
    assert np.all(np.abs(back) <= 1.0 + 1e-12)
    assert np.all(np.sign(back[0, [1, 3]]) == [-1.0, 1.0])  # +-0.6 keep their sign


def test_reference_mapping_refuses_two_levels():
    with pytest.raises(ConfigError, match="levels"):
        ReferenceMapping(G_MIN, G_MAX, levels=2)
