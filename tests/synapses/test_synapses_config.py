"""The [synapses] table's device-to-device spread override."""

from __future__ import annotations

import numpy as np
import pytest

from xbar.errors import ConfigError


@pytest.mark.parametrize(
    "card,paths",
    [
        (
            "sno_synapse",
            {
                "sno.g_pristine_S",
                "sno.conditions.dope.k_fast_per_s",
                "sno.conditions.dope.k_slow_per_s",
                "sno.conditions.undope.k_fast_per_s",
                "sno.conditions.undope.k_slow_per_s",
            },
        ),
        ("sno_gated", {"sno.g_pristine_S", "sno.gate.k0_fast_per_s", "sno.gate.k0_slow_per_s"}),
        ("rram", {"rram.g_min_S", "rram.g_max_S", "rram.dg_pot_S", "rram.dg_dep_S"}),
        ("spin_dw", {"spin.g_p_S", "spin.g_ap_S", "spin.v_c_V"}),
    ],
)
def test_d2d_sigma_spreads_the_window_and_rates_of_each_model(card, paths):
    from xbar.devices import CellArray
    from xbar.synapses.config import synapse_config

    cfg = synapse_config({"card": card, "d2d_sigma": 0.05}, source="t.toml", base_dir=None)
    spread = cfg.card_record.variability.spread
    assert set(spread) == paths and all(s.sigma == 0.05 for s in spread.values())
    cells = CellArray.create(cfg.card_record, (200,), rng=0)
    g = cells.conductance().ravel()
    assert g.std() > 0  # the cells differ
    nominal = synapse_config({"card": card, "d2d_sigma": 0.0}, source="t.toml", base_dir=None)
    g0 = CellArray.create(nominal.card_record, (200,), rng=0).conductance().ravel()
    assert np.all(g0 == g0[0])  # zero spread: the nominal cell everywhere
    with pytest.raises(ConfigError, match=r"synapses\.d2d_sigma"):
        synapse_config({"card": card, "d2d_sigma": -0.1}, source="t.toml", base_dir=None)


@pytest.mark.parametrize(
    "table,field",
    [
        ({"card": "sno_synapse", "g_max_S": 8e-6}, "synapses.g_max_S"),
        ({"card": "rram", "g_min_S": 2e-5}, "synapses.g_min_S"),
    ],
)
def test_a_window_that_leaves_out_weight_zero_is_refused(table, field):
    """Weight 0 is where the cells relax to (SNO undoped at g_max, RRAM g_min): a mapping
    window without it would read relaxed cells as negative weights."""
    from xbar.synapses.config import synapse_config

    with pytest.raises(ConfigError, match="weight 0") as e:
        synapse_config(table, source="t.toml", base_dir=None)
    assert e.value.field == field
    # narrowing the other end is fine
    other = {"g_min_S": 3e-6} if table["card"] == "sno_synapse" else {"g_max_S": 5e-5}
    synapse_config({"card": table["card"], **other}, source="t.toml", base_dir=None)
