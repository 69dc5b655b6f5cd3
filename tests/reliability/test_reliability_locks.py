"""One writer per output folder: a second command into a folder being written is refused,
at the same instant too, and a lock left by a killed process is no lock."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pandas as pd

from xbar.cli import main
from xbar.commands.folderlock import LOCK_NAME

REPO = Path(__file__).resolve().parents[2]
SMALL_RUN = REPO / "tests" / "small_run.toml"

HOLD = """
import sys, time
from pathlib import Path
from xbar.commands.folderlock import folder_lock
with folder_lock(Path(sys.argv[1]), "xbar run held.toml --out " + sys.argv[1]):
    print("held", flush=True)
    time.sleep(float(sys.argv[2]))
"""


def _holder(folder: Path, seconds: float) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(folder), str(seconds)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_folder_being_written_is_refused_naming_the_holder(tmp_path, capsys):
    out = tmp_path / "out"
    proc = _holder(out, 30)
    try:
        rc = main(["run", str(SMALL_RUN), "--out", str(out), "--no-progress"])
        err = capsys.readouterr().err
        assert rc == 2
        assert "is being written by `xbar run held.toml" in err
        assert f"pid {proc.pid}" in err
        assert err.count("\n") == 1  # one line
        assert not (out / "metrics.csv").exists()  # nothing written
        # a sweep and a device command into it are refused as well
        sweep = tmp_path / "s.toml"
        sweep.write_text(f'[sweep]\nbase = "{SMALL_RUN}"\n[axes]\nseed = [0, 1]\n')
        assert main(["sweep", str(sweep), "--out", str(out), "--no-progress"]) == 2
        assert "is being written by" in capsys.readouterr().err
        rc = main(["device", "simulate", "sno_gas", "--protocol", "h2:60s", "--out", str(out)])
        assert rc == 2 and "is being written by" in capsys.readouterr().err
    finally:
        proc.kill()
        proc.wait()


def test_a_lock_of_a_killed_process_is_taken_over(tmp_path, capsys):
    out = tmp_path / "out"
    proc = _holder(out, 60)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    holder = json.loads((out / LOCK_NAME).read_text())  # left behind by the kill
    assert holder["pid"] == proc.pid and holder["host"] == socket.gethostname()
    assert main(["run", str(SMALL_RUN), "--out", str(out), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert f"pid {proc.pid}" in err and "no longer runs; taken over" in err
    assert not (out / LOCK_NAME).exists()  # released at the end


def test_two_overwrites_at_once_never_mix_their_rows(tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(SMALL_RUN), "--out", str(out), "--no-progress"]) == 0
    expected = pd.read_csv(out / "metrics.csv")
    cmd = [sys.executable, "-m", "xbar.cli", "run", str(SMALL_RUN), "--out", str(out)]
    cmd += ["--overwrite", "--no-progress"]
    procs = [
        subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    results = [(p.wait(timeout=600), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in results)
    assert codes in ([0, 0], [0, 2]), results  # one after the other, or one refused
    for rc, err in results:
        if rc == 2:
            assert "is being written by `xbar run" in err
    got = pd.read_csv(out / "metrics.csv")
    assert len(got) == len(expected)  # every row once
    pd.testing.assert_frame_equal(
        got.drop(columns=["wall_s"], errors="ignore"),
        expected.drop(columns=["wall_s"], errors="ignore"),
    )


def test_a_folder_the_lock_created_is_removed_when_nothing_was_written(tmp_path):
    out = tmp_path / "new"
    bad = tmp_path / "bad.toml"
    bad.write_text("[experiment]\nrules = ['nope']\n")
    assert main(["run", str(bad), "--out", str(out), "--no-progress"]) == 2
    assert not out.exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    assert main(["run", str(bad), "--out", str(kept), "--no-progress"]) == 2
    assert kept.is_dir()  # a folder that was there stays


def test_the_holder_is_recorded_while_held_and_removed_after(tmp_path):
    from xbar.commands.folderlock import folder_lock

    out = tmp_path / "x"
    with folder_lock(out, "xbar test --out x"):
        holder = json.loads((out / LOCK_NAME).read_text())
        assert holder["command"] == "xbar test --out x" and holder["pid"] == os.getpid()
    assert not (out / LOCK_NAME).exists()
    assert not out.exists()  # the lock made it and nothing else was written
