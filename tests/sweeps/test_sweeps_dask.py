"""Sweeps on a real Dask cluster on 127.0.0.1: a scheduler and two worker processes, one of
them killed mid-sweep; every point ends up in the table exactly once."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="Dask is an optional extra: pip install '.[dask]'")

from xbar.sweeps import load_sweep, run_sweep  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_sweeps import RUN, _write  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask_cli() -> list[str]:
    exe = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    return [exe] if exe else [sys.executable, "-m", "dask"]


def _wait_port(port: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise RuntimeError("the Dask scheduler did not start")


@pytest.fixture
def cluster(tmp_path):
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": str(REPO), "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    cli = _dask_cli()
    procs = [
        subprocess.Popen(
            cli + ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env,
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    _wait_port(port)
    addr = f"tcp://127.0.0.1:{port}"
    workers = [
        subprocess.Popen(
            cli
            + [
                "worker",
                addr,
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
                "--name",
                f"w{k}",
            ],
            env=env,
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for k in range(2)
    ]
    procs += workers
    try:
        from distributed import Client

        with Client(addr, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield addr, workers
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.slow
def test_a_killed_worker_loses_no_point_and_duplicates_none(tmp_path, cluster):
    addr, workers = cluster
    path = _write(
        tmp_path,
        '[sweep]\nbase = "base.toml"\nkind = "run"\n[axes]\n'
        'seed = [0, 1, 2, 3, 4, 5]\n"network.n_exc" = [3, 4]\n',
        RUN,
    )
    spec = load_sweep(path)
    first = threading.Event()
    table, failed = None, None

    def go():
        nonlocal table, failed
        table, failed = run_sweep(
            spec, tmp_path / "o", scheduler=addr, progress=False, on_record=lambda rec: first.set()
        )

    t = threading.Thread(target=go)
    t.start()
    assert first.wait(180), "no point finished"
    os.kill(workers[0].pid, signal.SIGKILL)  # mid-sweep: later points are queued or running
    t.join(600)
    assert not t.is_alive()
    assert failed == 0
    per_point = table.groupby("point_id").size()
    assert set(per_point.index) == {p.point_id for p in spec.points}
    assert (per_point == 2).all()  # two rules a point, each exactly once
    records = list((tmp_path / "o" / "points").glob("*.json"))
    assert len(records) == len(spec.points)
