"""Bad input is one line, exit 2, no traceback and no output folder: a table of cases.

Each case writes its input files, runs one command and checks the exit code, a fragment of
the message, that stderr is one line, and that the refused command left no ``out`` folder.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from xbar.cli import main

TASKS = "[[tasks]]\nclasses = [0]\ncount = 2\n"
ARRAY = (
    "[array]\nrows = 4\ncols = 3\nr_wire_row = WIRE\nr_wire_col = 1.0\n"
    '[cells]\ncard = "rram"\nstate = "random"\nseed = 0\n[read]\nvoltage_V = 0.2\n'
)


def _utf16(text: str) -> bytes:
    return text.encode("utf-16")


def _cut_gzip() -> bytes:
    import gzip

    return gzip.compress(b"\x00\x00\x08\x03" + bytes(1000))[:40]


CASES = [
    # (id, {file: content}, command (OUT = the output folder), fragment)
    (
        "config-utf16",
        {"c.toml": _utf16("[network]\nn_exc = 3\n" + TASKS)},
        ["run", "c.toml", "--out", "OUT"],
        "is UTF-16 text; save it as UTF-8",
    ),
    (
        "config-latin1",
        {"c.toml": ("[network]\nn_exc = 3\n" + TASKS + "# caf\xe9\n").encode("latin-1")},
        ["run", "c.toml", "--out", "OUT"],
        "is not UTF-8 text (byte 0xe9",
    ),
    (
        "config-bad-toml",
        {"c.toml": "[network\n"},
        ["run", "c.toml", "--out", "OUT"],
        "is not valid TOML",
    ),
    (
        "table-given-a-scalar",
        {"c.toml": "experiment = 5\n" + TASKS},
        ["run", "c.toml", "--out", "OUT"],
        "experiment must be a table",
    ),
    (
        "tasks-given-numbers",
        {"c.toml": "tasks = [1, 2]\n"},
        ["run", "c.toml", "--out", "OUT"],
        "tasks must be an array of tables",
    ),
    (
        "t-present-inf",
        {"c.toml": "[network]\nt_present_s = inf\n" + TASKS},
        ["run", "c.toml", "--out", "OUT"],
        "network.t_present_s must be finite and > 0 s",
    ),
    (
        "n-exc-float",
        {"c.toml": "[network]\nn_exc = 1e10\n" + TASKS},
        ["run", "c.toml", "--out", "OUT"],
        "network.n_exc must be an integer >= 1",
    ),
    (
        "n-exc-huge",
        {"c.toml": "[network]\nn_exc = 10000000000\n" + TASKS},
        ["run", "c.toml", "--out", "OUT"],
        "network.n_exc = 10000000000 is too large",
    ),
    (
        "unknown-field",
        {"c.toml": "[network]\nn_ex = 3\n" + TASKS},
        ["run", "c.toml", "--out", "OUT"],
        "did you mean 'n_exc'",
    ),
    (
        "unknown-rule",
        {"c.toml": "[experiment]\nrules = ['stpd']\n" + TASKS},
        ["run", "c.toml", "--out", "OUT"],
        "did you mean 'stdp'",
    ),
    (
        "duplicate-seeds",
        {"c.toml": "[experiment]\nseeds = [1, 1]\n" + TASKS},
        ["run", "c.toml", "--out", "OUT"],
        "experiment.seeds lists 1 more than once",
    ),
    (
        "array-utf16",
        {"a.toml": _utf16("[array]\nrows = 2\ncols = 2\n")},
        ["array", "solve", "a.toml", "--out", "OUT"],
        "is UTF-16 text",
    ),
    (
        "array-missing-table",
        {"a.toml": "[array]\nrows = 2\ncols = 2\n"},
        ["array", "solve", "a.toml", "--out", "OUT"],
        "cells is required: a table [cells]",
    ),
    (
        "array-wire-1e-300",
        {"a.toml": ARRAY.replace("WIRE", "1e-300")},
        ["array", "solve", "a.toml", "--out", "OUT"],
        "array.r_wire_row = 1e-300 ohm is outside the supported range",
    ),
    (
        "array-wire-1e-20",
        {"a.toml": ARRAY.replace("WIRE", "1e-20")},
        ["array", "solve", "a.toml", "--out", "OUT"],
        "outside the supported range",
    ),
    (
        "array-volts-1e300",
        {"a.toml": ARRAY.replace("WIRE", "1.0").replace("0.2", "1e300")},
        ["array", "solve", "a.toml", "--out", "OUT"],
        "= 1e+300 V at [0, 0] is outside",
    ),
    (
        "array-huge",
        {
            "a.toml": ARRAY.replace("WIRE", "1.0")
            .replace("rows = 4", "rows = 1000000")
            .replace("cols = 3", "cols = 1000000")
        },
        ["array", "solve", "a.toml", "--out", "OUT"],
        "array.rows rows x cols = 1000000 x 1000000",
    ),
    (
        "card-utf16",
        {"k.toml": _utf16('[card]\nname = "x"\n')},
        ["device", "simulate", "k.toml", "--protocol", "h2:1s", "--out", "OUT"],
        "is UTF-16 text",
    ),
    (
        "card-unknown",
        {},
        ["device", "simulate", "no_such_card", "--protocol", "h2:1s", "--out", "OUT"],
        "no_such_card",
    ),
    (
        "device-cells-huge",
        {},
        [
            "device",
            "simulate",
            "sno_gas",
            "--protocol",
            "h2:1s",
            "--cells",
            "1000000000",
            "--out",
            "OUT",
        ],
        "--cells: simulating 1000000000 cells needs about",
    ),
    (
        "device-points-huge",
        {},
        [
            "device",
            "simulate",
            "sno_gas",
            "--protocol",
            "h2:1s",
            "--points",
            "1000000000",
            "--out",
            "OUT",
        ],
        "1000000000 points needs about",
    ),
    (
        "device-pulses-huge",
        {},
        [
            "device",
            "pulses",
            "rram",
            "--potentiate",
            "1000000000",
            "--depress",
            "1",
            "--out",
            "OUT",
        ],
        "pulses needs about",
    ),
    (
        "mnist-cut-gzip",
        {
            "mn/t10k-images-idx3-ubyte.gz": _cut_gzip(),
            "mn/t10k-labels-idx1-ubyte.gz": _cut_gzip(),
            "c.toml": '[data]\nsource = "mnist:mn"\n' + TASKS,
        },
        ["run", "c.toml", "--out", "OUT"],
        "t10k-",
    ),
    (
        "fetch-malformed-url",
        {},
        ["data", "fetch", "mnist", "OUT", "--base-url", "http://[::1"],
        "base URL is malformed",
    ),
    (
        "fetch-refused",
        {},
        ["data", "fetch", "mnist", "OUT", "--base-url", "http://127.0.0.1:1/"],
        "Connection refused",
    ),
    (
        "protocol-nested-2000",
        {},
        [
            "device",
            "simulate",
            "sno_gas",
            "--protocol",
            "1*(" * 2000 + "h2:1s" + ")" * 2000,
            "--out",
            "OUT",
        ],
        "nests repetitions more than 50 deep",
    ),
    (
        "sweep-bad-axis",
        {
            "b.toml": "[network]\nn_exc = 3\n" + TASKS,
            "s.toml": '[sweep]\nbase = "b.toml"\n[axes]\n"network.n_exx" = [3]\n',
        },
        ["sweep", "s.toml", "--out", "OUT"],
        "axes.network.n_exx",
    ),
    (
        "sweep-bad-scheduler",
        {
            "b.toml": "[network]\nn_exc = 3\n" + TASKS,
            "s.toml": '[sweep]\nbase = "b.toml"\n[axes]\nseed = [0]\n',
        },
        ["sweep", "s.toml", "--out", "OUT", "--scheduler", "http://x"],
        "must be 'local' or tcp://HOST:PORT",
    ),
]


@pytest.mark.parametrize(
    "files,command,fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input_is_one_line_and_writes_nothing(
    tmp_path, capsys, monkeypatch, files, command, fragment
):
    monkeypatch.chdir(tmp_path)
    for name, content in files.items():
        path = Path(name)
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    out = tmp_path / "out"
    argv = [str(out) if a == "OUT" else a for a in command]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_a_device_run_into_a_used_folder_needs_overwrite(tmp_path, capsys):
    out = tmp_path / "d"
    cmd = ["device", "simulate", "sno_gas", "--protocol", "h2:10s", "--out", str(out)]
    assert main(cmd) == 0
    first = (out / "trace.csv").read_bytes()
    capsys.readouterr()
    assert main(cmd) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (out / "trace.csv").read_bytes() == first
    assert main(cmd + ["--overwrite"]) == 0


def test_a_huge_cell_conductance_is_refused_by_the_solver():
    import numpy as np

    from xbar.array import CrossbarSolver
    from xbar.array.params import CrossbarParams
    from xbar.errors import DataError

    p = CrossbarParams(rows=2, cols=2, r_wire_row_ohm=1.0, r_wire_col_ohm=1.0)
    g = np.full((2, 2), 1e-5)
    g[0, 0] = 1e16
    with pytest.raises(DataError, match=r"= 1e\+16 S at \[0, 0\] is outside the supported range"):
        CrossbarSolver(p, g)


def test_messages_stay_on_one_line_whatever_a_value_holds():
    from xbar.errors import ConfigError

    text = str(ConfigError("unknown rule\nrm -rf /", source="c.toml", field="rules"))
    assert "\n" not in text and "\\n" in text


def test_messages_show_numbers_not_numpy_reprs():
    import numpy as np

    from xbar.errors import DataError

    text = str(DataError(f"got {np.float64(0.18)!r} after {np.int64(3)!r}", source="t.csv"))
    assert text == "t.csv: got 0.18 after 3"


def test_an_interrupted_fetch_leaves_no_part_file_and_no_empty_folder(tmp_path, monkeypatch):
    import urllib.request

    from xbar.data import fetch

    class Stalled:
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def read(self, n):
            raise KeyboardInterrupt  # the user presses ^C mid-download

    monkeypatch.setattr(urllib.request, "urlopen", lambda url, timeout: Stalled())
    dest = tmp_path / "mnist"
    with pytest.raises(KeyboardInterrupt):
        fetch.fetch_mnist(dest, base_url="http://127.0.0.1:9/")
    assert not dest.exists()
    assert not list(tmp_path.rglob("*.part"))


def test_a_max_pulses_no_schedule_needs_is_refused(tmp_path, capsys):
    from xbar.ranges import MAX_PULSES_PER_UPDATE

    cfg = tmp_path / "c.toml"
    cfg.write_text(
        '[experiment]\nrules = ["stdp"]\nseeds = [0]\n[network]\nn_exc = 3\n'
        '[synapses]\ncard = "sno_synapse"\nmax_pulses = 10000000000000\n'
        "[[tasks]]\nclasses = [0]\ncount = 2\n"
    )
    assert main(["config", "check", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "synapses.max_pulses" in err and f"{MAX_PULSES_PER_UPDATE}" in err.replace(",", "")


@pytest.mark.parametrize(
    ("where", "text", "field"),
    [
        ("synapses", "pulse_amplitude_V = 1e7", "synapses.pulse_amplitude_V"),
        ("synapses", "r_wire_row = 1e13", "synapses.r_wire_row"),
    ],
)
def test_synapses_values_share_the_one_range_table(tmp_path, capsys, where, text, field):
    # the bounds of xbar.ranges: the same quantity has the same limits in every config
    from xbar.ranges import MAX_RESISTANCE_OHM, MAX_VOLTAGE_V

    cfg = tmp_path / "c.toml"
    cfg.write_text(
        '[experiment]\nrules = ["stdp"]\nseeds = [0]\n[network]\nn_exc = 3\n'
        f'[{where}]\ncard = "sno_synapse"\n{text}\n'
        "[[tasks]]\nclasses = [0]\ncount = 2\n"
    )
    assert main(["config", "check", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    bound = MAX_VOLTAGE_V if "amplitude" in field else MAX_RESISTANCE_OHM
    assert field.split(".")[1] in err and f"{bound:g}" in err


def test_a_card_pulse_amplitude_beyond_the_voltage_range_is_refused(tmp_path):
    from xbar.devices.cards import load_card
    from xbar.errors import CardError
    from xbar.resources import device_models_dir

    text = (device_models_dir() / "sno_synapse.toml").read_text()
    assert "[pulse]" in text
    head, tail = text.split("[pulse]", 1)
    lines = tail.split("\n")
    lines = ["amplitude_V = 1e9" if ln.strip().startswith("amplitude_V") else ln for ln in lines]
    bad = tmp_path / "card.toml"
    bad.write_text(head + "[pulse]" + "\n".join(lines))
    with pytest.raises(CardError, match="amplitude_V"):
        load_card(str(bad))


def test_a_schedule_amplitude_beyond_the_voltage_range_is_refused():
    import pandas as pd

    from xbar.errors import DataError
    from xbar.synapses.records import check_schedule

    table = pd.DataFrame(
        {
            "rule": ["stdp"],
            "seed": [0],
            "task": [0],
            "image": [0],
            "tile": [0],
            "row": [0],
            "col": [0],
            "polarity": [1],
            "count": [1],
            "amplitude_V": [1e9],
            "width_s": [1e-6],
            "time_s": [0.0],
            "phase": ["recovery"],
        }
    )
    with pytest.raises(DataError, match="amplitude_V"):
        check_schedule(table)


def test_a_device_file_or_a_huge_file_is_not_read_as_a_config(tmp_path, capsys):
    assert main(["config", "check", "/dev/zero"]) == 2
    assert "is not a regular file" in capsys.readouterr().err
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(17 << 20)  # sparse: larger than a config may be, no disk used
    assert main(["config", "check", str(big)]) == 2
    assert "above the" in capsys.readouterr().err


def test_a_corrupt_gzip_names_the_file(tmp_path):
    import gzip

    from xbar.data.idx import read_idx
    from xbar.errors import DataError

    good = gzip.compress(bytes(range(256)) * 64, mtime=0)
    bad = tmp_path / "t10k-labels-idx1-ubyte.gz"
    bad.write_bytes(good[:20] + bytes(200) + good[220:])  # a damaged deflate stream
    with pytest.raises(DataError, match=r"t10k-labels-idx1-ubyte\.gz: is a damaged gzip file"):
        read_idx(bad)
