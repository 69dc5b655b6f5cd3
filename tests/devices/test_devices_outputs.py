"""The device commands' output writers: CSV through pyarrow, the trace figure's envelope."""

import numpy as np
import pandas as pd

from xbar.commands.csvout import write_csv
from xbar.devices.plots import envelope


def test_csv_reads_back_every_double_exactly_with_pandas_header(tmp_path):
    rng = np.random.default_rng(0)
    x = rng.random(1000) * 10.0 ** rng.integers(-12, 6, 1000)
    frame = pd.DataFrame(
        {"time_s": x, "condition": ["h2", "air"] * 500, "cell": np.arange(1000), "g_S": x / 3}
    )
    frame.loc[3, "g_S"] = np.nan
    path = tmp_path / "t.csv"
    write_csv(frame, path)
    text = path.read_text()
    assert text.splitlines()[0] == "time_s,condition,cell,g_S"
    assert '"' not in text
    back = pd.read_csv(path)
    assert back["time_s"].to_numpy().tobytes() == x.tobytes()
    assert np.isnan(back.loc[3, "g_S"])
    assert back["condition"].tolist() == frame["condition"].tolist()
    assert back["cell"].dtype.kind == "i"


def test_csv_quotes_a_string_that_needs_it(tmp_path):
    frame = pd.DataFrame({"name": ["a,b", "c"], "v": [0.1, 0.2]})
    write_csv(frame, tmp_path / "q.csv")
    back = pd.read_csv(tmp_path / "q.csv")
    assert back["name"].tolist() == ["a,b", "c"]
    assert back["v"].tolist() == [0.1, 0.2]


def test_csv_in_chunks_by_threads_is_the_same_bytes_as_one_call(tmp_path, monkeypatch):
    import xbar.commands.csvout as csvout

    rng = np.random.default_rng(1)
    n = 1037
    frame = pd.DataFrame(
        {"time_s": rng.random(n) * 1e5, "phase": np.arange(n) // 7, "g_S": rng.random(n) * 1e-5}
    )
    write_csv(frame, tmp_path / "one.csv")  # shorter than a chunk: one call
    monkeypatch.setattr(csvout, "CHUNK_ROWS", 100)  # 11 chunks, threads, a window of 4
    monkeypatch.setattr(csvout, "_cpus", lambda: 2)
    write_csv(frame, tmp_path / "chunks.csv")
    assert (tmp_path / "chunks.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()
    monkeypatch.setattr(csvout, "CHUNK_ROWS", 1)  # a quoted string in a later chunk: pandas
    quoted = pd.DataFrame({"name": ["a", "b", "c,d"], "v": [1.0, 2.0, 3.0]})
    write_csv(quoted, tmp_path / "q.csv")
    assert pd.read_csv(tmp_path / "q.csv")["name"].tolist() == ["a", "b", "c,d"]


def test_envelope_keeps_each_bins_extremes_in_order():
    rng = np.random.default_rng(1)
    x = np.arange(100_000.0)
    y = rng.normal(size=x.size)
    xs, ys = envelope(x, y, max_points=1000)
    assert xs.size <= 1002 and np.all(np.diff(xs) > 0)
    assert xs[0] == x[0] and xs[-1] == x[-1]
    edges = np.linspace(0, x.size, 501).astype(int)
    for k in range(500):
        inside = (xs >= edges[k]) & (xs < edges[k + 1])
        assert ys[inside].max() == y[edges[k] : edges[k + 1]].max()
        assert ys[inside].min() == y[edges[k] : edges[k + 1]].min()
    assert np.array_equal(ys, y[xs.astype(int)])  # drawn points are samples


def test_envelope_leaves_a_short_series_alone():
    x, y = np.arange(10.0), np.arange(10.0) ** 2
    xs, ys = envelope(x, y, max_points=100)
    assert xs is x and ys is y


def test_many_shaded_phases_merge_below_the_figures_resolution():
    from xbar.devices.plots import merged_spans

    few = [(0.0, 1.0), (2.0, 1.0)]
    assert merged_spans(few, 10.0, max_spans=5) == few
    many = [(3.0 * k, 2.0) for k in range(100)]  # gaps of 1 on an axis of 300
    out = merged_spans(many, 300.0, max_spans=10)  # gaps under 30 join: one span
    assert out == [(0.0, 299.0)]
    apart = [(0.0, 1.0), (50.0, 1.0), (51.5, 1.0), (200.0, 1.0)]
    assert merged_spans(apart, 30.0, max_spans=3) == [(0.0, 1.0), (50.0, 2.5), (200.0, 1.0)]
