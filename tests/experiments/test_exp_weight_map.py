"""Weight maps state their scale: a colour bar, and a title line saying each tile is scaled
to its own maximum."""

from __future__ import annotations

import numpy as np
import pytest

from xbar.experiments.plots import TILE_SCALE_LABEL, save_weight_map, weight_map_figure


def test_weight_map_has_a_colour_bar_and_states_the_per_tile_scale():
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(0)
    w = rng.uniform(0, 0.7, (16, 9))
    fig = weight_map_figure(w, (4, 4), title="stdp, seed 0", labels=np.arange(9) - 1)
    try:
        assert len(fig.axes) == 2, "the map and its colour bar"
        bar = fig.axes[1]
        assert bar.get_ylabel() == TILE_SCALE_LABEL
        assert bar.get_ylim() == pytest.approx((0.0, 1.0))
        title = fig.axes[0].get_title()
        assert title.startswith("stdp, seed 0\n")
        assert "each tile scaled to its own maximum" in title
        assert f"largest weight {w.max():.3g}" in title
        texts = [t.get_text() for t in fig.axes[0].texts]
        assert texts == ["-"] + [str(k) for k in range(8)]
        assert all(t.get_fontsize() >= 9 for t in fig.axes[0].texts)
        # each tile's brightest pixel is 1 on the shared colour scale
        grid = fig.axes[0].images[0].get_array()
        assert np.nanmax(grid[:4, :4]) == pytest.approx(1.0)
    finally:
        plt.close(fig)


def test_weight_map_rejects_weights_of_the_wrong_shape():
    with pytest.raises(ValueError, match=r"n_inputs = 4 x 4; got shape \(15, 3\)"):
        weight_map_figure(np.ones((15, 3)), (4, 4))


def test_saved_weight_map_is_a_png(tmp_path):
    save_weight_map(np.eye(4), (2, 2), tmp_path / "w.png")
    assert (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"
