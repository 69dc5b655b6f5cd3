"""Run netlists in ngspice: the shared library through PySpice, or ``ngspice -b``.

The shared library (``libngspice.so.0`` on Debian, package ``libngspice0``) is
used when it loads; vectors are then read from ngspice's memory at full double
precision.  Otherwise the ``ngspice`` program (package ``ngspice``) runs the
netlist in batch mode and its binary raw file is read.  Both return vectors
keyed as in a raw file: ``v(node)`` and ``i(source)``.
"""

from __future__ import annotations

import contextlib
import ctypes.util
import glob
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from xbar.array.checks import check_conductances, check_rows_on, check_voltages
from xbar.array.errors import SolverError
from xbar.array.nodal import NodalResult
from xbar.array.params import CrossbarParams
from xbar.spice.crossbar import crossbar_netlist, node_names
from xbar.spice.raw import read_raw

#: What to install when ngspice is missing.
INSTALL_HINT = (
    "install ngspice: on Debian/Ubuntu `apt-get install ngspice libngspice0` "
    "(the program for `ngspice -b`, the shared library for the faster in-process backend)"
)

_SHARED = None  # the PySpice NgSpiceShared instance, once loaded
_SHARED_FAILED: str | None = None


class NgspiceNotFoundError(SolverError):
    """Neither the ngspice shared library nor the ngspice program can be found."""


class NgspiceError(SolverError):
    """ngspice ran but reported an error or produced no result."""


def find_library() -> Path | None:
    """Path of the ngspice shared library, or None.

    Looked up in ``$XBAR_NGSPICE_LIBRARY``, ``$NGSPICE_LIBRARY_PATH``, the
    linker's search path, then the usual Debian/Ubuntu, Fedora and local places
    (Debian ships only the versioned ``libngspice.so.0``).

    Returns
    -------
    pathlib.Path or None
        The library.
    """
    for var in ("XBAR_NGSPICE_LIBRARY", "NGSPICE_LIBRARY_PATH"):
        val = os.environ.get(var)
        if val and Path(val).is_file():
            return Path(val)
    candidates = []
    found = ctypes.util.find_library("ngspice")
    if found:
        candidates.append(found)
    for pattern in (
        "/usr/lib/*-linux-gnu/libngspice.so*",
        "/usr/lib64/libngspice.so*",
        "/usr/lib/libngspice.so*",
        "/usr/local/lib/libngspice.so*",
        "/opt/homebrew/lib/libngspice*.dylib",
        "/usr/local/lib/libngspice*.dylib",
    ):
        candidates += sorted(glob.glob(pattern))
    for cand in candidates:
        p = Path(cand)
        if not p.is_absolute():
            for d in ("/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib", "/usr/local/lib"):
                if (Path(d) / cand).is_file():
                    return Path(d) / cand
            continue
        if p.is_file():
            return p
    return None


def find_program() -> Path | None:
    """Path of the ``ngspice`` program, or None (``$XBAR_NGSPICE`` overrides the search).

    Returns
    -------
    pathlib.Path or None
        The program.
    """
    val = os.environ.get("XBAR_NGSPICE")
    if val:
        return Path(val) if Path(val).is_file() else None
    exe = shutil.which("ngspice")
    return Path(exe) if exe else None


def available() -> bool:
    """Whether any ngspice backend can run.

    Returns
    -------
    bool
        True when the shared library or the program is found.
    """
    return find_program() is not None or _shared() is not None


def _shared():
    """The PySpice shared-library instance, or None when it does not load."""
    global _SHARED, _SHARED_FAILED
    if _SHARED is not None or _SHARED_FAILED is not None:
        return _SHARED
    lib = find_library()
    if lib is None:
        _SHARED_FAILED = "libngspice not found"
        return None
    try:
        logging.getLogger("PySpice").setLevel(logging.CRITICAL)
        from PySpice.Spice.NgSpice.Shared import NgSpiceShared

        NgSpiceShared.LIBRARY_PATH = str(lib)
        _SHARED = NgSpiceShared.new_instance()
    except Exception as exc:  # noqa: BLE001 - any failure means: use the program instead
        _SHARED_FAILED = f"{type(exc).__name__}: {exc}"
        _SHARED = None
    return _SHARED


def run_netlist(
    text: str, *, backend: str = "auto", timeout_s: float | None = None
) -> dict[str, np.ndarray]:
    """Run a netlist and return its vectors.

    Parameters
    ----------
    text
        The netlist (with its analysis and ``.end``).
    backend
        ``"auto"`` (shared library if it loads, else the program), ``"shared"`` or
        ``"subprocess"``.
    timeout_s
        Limit for the subprocess backend, s.

    Returns
    -------
    dict
        ``{"v(node)": values, "i(source)": values}``, lower-case names,
        ``(points,)`` arrays of the last plot.

    Raises
    ------
    NgspiceNotFoundError
        When no backend is available (the message says what to install).
    NgspiceError
        When ngspice fails on the netlist.
    """
    if backend not in ("auto", "shared", "subprocess"):
        raise ValueError(f"backend must be 'auto', 'shared' or 'subprocess' (got {backend!r})")
    if backend in ("auto", "shared"):
        ng = _shared()
        if ng is not None:
            return _run_shared(ng, text)
        if backend == "shared":
            raise NgspiceNotFoundError(
                f"the ngspice shared library did not load ({_SHARED_FAILED}); {INSTALL_HINT}"
            )
    return _run_subprocess(text, timeout_s)


def _run_shared(ng, text: str) -> dict[str, np.ndarray]:
    from PySpice.Spice.NgSpice.Shared import ffi

    with contextlib.suppress(Exception):
        ng.destroy()
        ng.remove_circuit()
    try:
        ng.load_circuit(text)
        ng.run()
    except Exception as exc:  # noqa: BLE001
        raise NgspiceError(
            f"ngspice (shared library) failed: {exc}; output: {ng.stdout[-500:]}"
        ) from exc
    plot = ng.last_plot
    lib = ng._ngspice_shared
    vecs = lib.ngSpice_AllVecs(plot.encode())
    out: dict[str, np.ndarray] = {}
    k = 0
    while vecs[k] != ffi.NULL:
        name = ffi.string(vecs[k]).decode()
        k += 1
        info = lib.ngGet_Vec_Info(f"{plot}.{name}".encode())
        if info == ffi.NULL or info.v_realdata == ffi.NULL:
            continue
        arr = np.frombuffer(ffi.buffer(info.v_realdata, info.v_length * 8), dtype=np.float64).copy()
        low = name.lower()
        if low.endswith("#branch"):
            key = f"i({low[: -len('#branch')]})"
        elif low.startswith(("v(", "i(")):
            key = low
        else:
            key = f"v({low})"
        out[key] = arr
    if not out:
        raise NgspiceError(
            f"ngspice (shared library) produced no vectors; output: {ng.stdout[-500:]}"
        )
    return out


def _run_subprocess(text: str, timeout_s: float | None) -> dict[str, np.ndarray]:
    exe = find_program()
    if exe is None:
        raise NgspiceNotFoundError(f"ngspice was not found on PATH; {INSTALL_HINT}")
    with tempfile.TemporaryDirectory(prefix="xbar-ngspice-") as tmp:
        cir = Path(tmp) / "netlist.cir"
        raw = Path(tmp) / "out.raw"
        cir.write_text(text)
        try:
            proc = subprocess.run(
                [str(exe), "-b", "-r", str(raw), str(cir)],
                capture_output=True,
                text=True,
                timeout=timeout_s,
                cwd=tmp,
                check=False,
            )
        except subprocess.TimeoutExpired as exc:
            raise NgspiceError(f"ngspice did not finish within {timeout_s} s") from exc
        if proc.returncode != 0 or not raw.is_file():
            tail = (proc.stderr or proc.stdout)[-800:]
            raise NgspiceError(f"ngspice -b failed (exit {proc.returncode}): {tail.strip()}")
        plot = read_raw(raw)[-1]
        return plot.as_dict()


def solve_ngspice(
    params: CrossbarParams,
    g_S: np.ndarray,
    v_V: np.ndarray,
    *,
    iv=None,
    backend: str = "auto",
    timeout_s: float | None = None,
    rows_on: np.ndarray | None = None,
) -> NodalResult:
    """Solve reads with ngspice, one netlist per read; the arrays of the nodal backend.

    Parameters
    ----------
    params, g_S, v_V, iv
        As :class:`~xbar.array.nodal.CrossbarSolver` and its ``solve``.
    backend
        See :func:`run_netlist`.
    rows_on
        1T1R only: rows whose access transistors are on; an off row's cells are
        left out of the netlist (open).

    Returns
    -------
    NodalResult
        ``currents_A`` from ``i(vsense_<j>)``, node voltages from ``v(wl_…)``, ``v(bl_…)``.
    """
    g = check_conductances(params, g_S).copy()
    g[~check_rows_on(params, rows_on)] = 0.0
    v = check_voltages(params, v_V)
    R, C = params.shape
    word, bit = node_names(params)
    n = v.shape[0]
    cur = np.empty((n, C))
    W = np.empty((n, R, C))
    B = np.empty((n, R, C))
    for k in range(n):
        text = crossbar_netlist(params, g, v[k], iv=iv).render()
        vec = run_netlist(text, backend=backend, timeout_s=timeout_s)
        try:
            for j in range(C):
                cur[k, j] = vec[f"i(vsense_{j})"][-1]
            W[k] = _lookup(vec, word)
            B[k] = _lookup(vec, bit)
        except KeyError as exc:
            raise NgspiceError(f"ngspice result lacks the vector {exc}") from None
    from xbar.array.reads import cell_voltage, element_law

    law = element_law(params, iv)
    return NodalResult(currents_A=cur, w_V=W, b_V=B, cell_v_V=cell_voltage(law, g, W - B))


def _lookup(vec: dict[str, np.ndarray], names: np.ndarray) -> np.ndarray:
    flat = [vec[f"v({n})"][-1] for n in names.ravel()]
    return np.array(flat).reshape(names.shape)
