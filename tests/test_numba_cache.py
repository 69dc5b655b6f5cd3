"""Cached kernels never outlive a change to code or constants they were built from."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from xbar import numba_cache

RUN = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    sys.path.insert(0, sys.argv[1])
    if sys.argv[2] == "guard":
        from xbar.numba_cache import clear_stale
        clear_stale(Path(sys.argv[1]) / "pkg")
    import numpy as np
    from pkg import b
    print(b.f(np.array([10.0, 20.0])))
    """
)


def _package(root: Path, c: int) -> None:
    """``pkg.a.C = c``; ``pkg.b.f`` (cached) reads it.  Only the first call writes b.py,
    so that numba's own check of b.py's stamp sees no change."""
    pkg = root / "pkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "a.py").write_text(f"C = {c}\n")
    if (pkg / "b.py").exists():
        return
    (pkg / "__init__.py").write_text("")
    (pkg / "b.py").write_text(
        "import numba\nfrom pkg import a\n\n\n@numba.njit(cache=True)\ndef f(x):\n"
        "    return x[a.C]\n"
    )


def _run(root: Path, mode: str, cache_dir: Path | None = None) -> float:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", RUN, str(root), mode],
        capture_output=True,
        text=True,
        check=True,
        env=env,
        timeout=300,
    ).stdout
    return float(out.split()[-1])


@pytest.mark.slow
def test_a_constant_of_another_module_is_not_served_stale(tmp_path):
    # numba alone (mode "bare") loads b.f's first build after a.C changes: it checks only
    # b.py's own stamp, and a.C is a constant built into that build
    _package(tmp_path, 0)
    bare = tmp_path / "bare"
    bare.mkdir()
    _package(bare, 0)
    assert _run(bare, "bare") == 10.0
    _package(bare, 1)
    assert _run(bare, "bare") == 10.0  # the hazard the guard exists for
    assert _run(tmp_path, "guard") == 10.0
    _package(tmp_path, 1)  # only a.py changes
    assert _run(tmp_path, "guard") == 20.0


@pytest.mark.slow
def test_the_same_under_numba_cache_dir(tmp_path):
    # numba's own layout under NUMBA_CACHE_DIR (<parent>_<sha1 of its path>), and a digest of
    # its own: the in-tree run above must not make this location's old builds look current
    root, cache = tmp_path / "src", tmp_path / "numba_cache"
    root.mkdir()
    _package(root, 0)
    assert _run(root, "guard", cache) == 10.0
    assert any(cache.rglob("b.f-*.nbi"))
    assert _run(root, "guard") == 10.0  # in-tree caches, their own digest
    _package(root, 1)
    assert _run(root, "guard") == 20.0
    assert _run(root, "guard", cache) == 20.0


def test_clear_stale_removes_only_the_kernel_modules_caches_and_only_after_a_change(
    tmp_path, monkeypatch
):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)  # the in-tree layout (__pycache__)
    pkg = tmp_path / "pkg"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "k.py").write_text("import numba\n")
    (pkg / "plain.py").write_text("x = 1\n")
    cached = [pkg / "__pycache__" / n for n in ("k.f-1.py311.nbi", "k.f-1.py311.1.nbc")]
    other = pkg / "__pycache__" / "plain.cpython-311.pyc"
    for f in (*cached, other):
        f.write_bytes(b"x")
    assert numba_cache.clear_stale(pkg) == 2  # no digest yet: the cache is not trusted
    assert not any(f.exists() for f in cached) and other.exists()
    for f in cached:
        f.write_bytes(b"x")
    assert numba_cache.clear_stale(pkg) == 0  # nothing changed
    (pkg / "plain.py").write_text("x = 2\n")  # a kernel may read any module's constants
    assert numba_cache.clear_stale(pkg) == 2
    assert other.exists()  # only kernel caches go


def test_the_parts_left_out_of_the_digest_compile_nothing():
    """An edit of the parts above the network leaves the kernels cached: they define no
    compiled function (and tests/test_layers.py holds that nothing below imports them)."""
    package = Path(numba_cache.__file__).resolve().parent
    left_out = [
        p
        for p in package.rglob("*.py")
        if "__pycache__" not in p.parts
        and p.relative_to(package).parts[0] in numba_cache.ABOVE_KERNELS
    ]
    assert left_out, "ABOVE_KERNELS names no part of the package"
    for path in left_out:
        text = path.read_text()
        for word in ("njit", "vectorize", "@numba.jit", "generated_jit"):
            assert word not in text, f"{path.relative_to(package)} compiles ({word})"
    kept = {p.relative_to(package).parts[0] for p in numba_cache.kernel_sources(package)}
    assert not kept & set(numba_cache.ABOVE_KERNELS)
    assert {"snn", "synapses", "devices", "learning", "array"} <= kept
