"""Data readers: IDX (gzip and plain), the embedded digits, MNIST folders, fetch
with SHA-256 (offline: a local HTTP server on 127.0.0.1 and a file:// URL)."""

from __future__ import annotations

import functools
import hashlib
import http.server
import threading

import numpy as np
import pytest

from xbar.data import load_dataset, load_digits, load_mnist, read_idx
from xbar.data.fetch import fetch_files
from xbar.data.idx import write_idx
from xbar.errors import DataError


@pytest.mark.parametrize("compress", [False, True])
def test_idx_roundtrip(tmp_path, compress):
    a = np.arange(2 * 3 * 4, dtype=np.uint8).reshape(2, 3, 4)
    p = tmp_path / ("x.idx.gz" if compress else "x.idx")
    write_idx(p, a, compress=compress)
    b = read_idx(p)
    assert b.dtype == np.uint8 and np.array_equal(a, b)


def test_idx_errors(tmp_path):
    bad = tmp_path / "bad"
    bad.write_bytes(b"\x01\x02\x08\x01" + b"\x00" * 8)
    with pytest.raises(DataError, match="magic"):
        read_idx(bad)
    short = tmp_path / "short"
    write_idx(short, np.zeros((4, 2), np.uint8))
    short.write_bytes(short.read_bytes()[:-1])
    with pytest.raises(DataError, match="does not match header"):
        read_idx(short)
    with pytest.raises(DataError, match="not found"):
        read_idx(tmp_path / "missing")


def test_embedded_digits():
    d = load_digits()
    assert d.images.shape == (1797, 64) and d.shape == (8, 8)
    assert d.images.max() == 16 and d.max_intensity == 16
    assert np.bincount(d.labels).tolist() == [178, 182, 177, 183, 181, 182, 181, 179, 174, 180]
    assert load_dataset("digits").images.shape == (1797, 64)


def test_mnist_folder_plain_and_gzip(tmp_path):
    imgs = np.random.default_rng(0).integers(0, 256, size=(5, 28, 28)).astype(np.uint8)
    labs = np.array([3, 1, 4, 1, 5], np.uint8)
    write_idx(tmp_path / "t10k-images-idx3-ubyte", imgs)
    write_idx(tmp_path / "t10k-labels-idx1-ubyte.gz", labs, compress=True)
    d = load_mnist(tmp_path)
    assert d.images.shape == (5, 784) and d.labels.tolist() == [3, 1, 4, 1, 5]
    assert d.max_intensity == 255
    assert load_dataset(f"mnist:{tmp_path}").images.shape == (5, 784)
    with pytest.raises(DataError, match="missing MNIST train"):
        load_mnist(tmp_path, part="train")
    write_idx(tmp_path / "t10k-labels-idx1-ubyte.gz", labs[:4], compress=True)
    with pytest.raises(DataError, match="do not match"):
        load_mnist(tmp_path)


def test_data_spec_errors(tmp_path):
    with pytest.raises(DataError, match="unknown data set"):
        load_dataset("cifar")
    with pytest.raises(DataError, match="not found"):
        load_dataset(f"mnist:{tmp_path / 'nope'}")


def test_shared_mnist_test_set(shared_dir):
    d = load_mnist(shared_dir / "data" / "mnist")
    assert d.images.shape == (10000, 784)
    assert np.bincount(d.labels).tolist() == [980, 1135, 1032, 1010, 982, 892, 958, 1028, 974, 1009]
    assert d.images.mean() == pytest.approx(33.79, abs=0.01)


def _serve(folder):
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    handler.log_message = lambda *a, **k: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def _files(folder):
    folder.mkdir()
    sums = {}
    for name, payload in (("a.gz", b"first file"), ("b.gz", b"second file" * 100)):
        (folder / name).write_bytes(payload)
        sums[name] = hashlib.sha256(payload).hexdigest()
    return sums


def test_fetch_over_local_http_checks_sha256(tmp_path):
    sums = _files(tmp_path / "site")
    server = _serve(tmp_path / "site")
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/"
        paths = fetch_files(tmp_path / "dl", sums, base_url=url)
        assert [p.read_bytes() for p in paths] == [b"first file", b"second file" * 100]
        bad = dict(sums, **{"b.gz": "0" * 64})
        with pytest.raises(DataError, match="SHA-256 mismatch for b.gz"):
            fetch_files(tmp_path / "dl2", bad, base_url=url)
        assert not (tmp_path / "dl2" / "b.gz").exists()
        assert not list((tmp_path / "dl2").glob("*.part"))
        with pytest.raises(DataError, match="download of"):
            fetch_files(tmp_path / "dl3", {"missing.gz": "0" * 64}, base_url=url)
    finally:
        server.shutdown()


def test_fetch_from_file_url(tmp_path):
    sums = _files(tmp_path / "site")
    paths = fetch_files(tmp_path / "dl", sums, base_url=(tmp_path / "site").as_uri())
    assert paths[0].read_bytes() == b"first file"
    with pytest.raises(DataError, match="base URL"):
        fetch_files(tmp_path / "dl", sums, base_url="ftp://example.org/")
