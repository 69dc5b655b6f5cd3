"""Nodal solver against ngspice (and plain scipy spsolve) on random 1R crossbars.

Usage::

    python benchmarks/nodal_vs_ngspice.py --sizes 64,128

For each size in ``--sizes`` the same random 1R array (conductances uniform
in 1–100 µS, 2.5 Ω wire segments, 1 Ω driver and sense resistances, read
voltages uniform in 0–0.2 V) is solved by ngspice (the netlist the exporter
writes, run through the shared library or ``ngspice -b``; parsing and the
operating point are timed, writing the text is not; the shared library is
loaded by a tiny warm-up netlist before any timing, so its load time is not in
the first size's number) and by the nodal solver (set-up, factorisation and
the solve, all timed), and one line is printed::

    size=N ngspice_s=… nodal_s=… speedup=… max_rel_diff=…

Then nodal-only timings of the ``--big`` sizes (with peak resident memory),
the transfer matrix of the ``--transfer`` size, and the plain
``scipy.sparse.linalg.spsolve`` route of the ``--spsolve`` size.  Both sides
of that comparison start from the same ``(params, g, v)`` and are timed the
same way: the best of ``--repeat`` runs after one warm-up run.  The nodal time
includes building the solver (line factorisation) and the read; the spsolve
time includes building the network, the vectorised assembly and one
``spsolve`` (SuperLU).  Every nodal timing is the best of ``--repeat`` runs
after one warm-up (numba kernels are compiled and cached on first use).  The
process exits 1 if any comparison exceeds ``--tol``.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time

import numpy as np


def _array(n: int, seed: int, cols: int | None = None):
    from xbar.array import CrossbarParams

    cols = n if cols is None else cols
    rng = np.random.default_rng(seed + n + (0 if cols == n else 7919 * cols))
    p = CrossbarParams(n, cols, "1R", 2.5, 2.5, 1.0, 1.0)
    g = rng.uniform(1e-6, 1e-4, (n, cols))
    v = rng.uniform(0.0, 0.2, n)
    return p, g, v


def _best(fn, repeat: int) -> tuple[float, object]:
    fn()  # warm-up: numba kernels load from cache or compile
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _nodal(p, g, v):
    from xbar.array import CrossbarSolver

    return CrossbarSolver(p, g).read(v)


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def _sizes(text: str) -> list[int]:
    return [int(s) for s in text.split(",") if s.strip()] if text else []


def _shapes(text: str) -> list[tuple[int, int]]:
    """``"256,784x101"`` -> ``[(256, 256), (784, 101)]`` (rows x cols; one number: square)."""
    out = []
    for s in (text or "").split(","):
        if s.strip():
            r, _, c = s.strip().lower().partition("x")
            out.append((int(r), int(c or r)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--sizes", default="64,128", help="sizes compared with ngspice (default 64,128)"
    )
    ap.add_argument("--big", default="256,1024", help="nodal-only sizes (default 256,1024)")
    ap.add_argument(
        "--transfer",
        default="256,784x101",
        help="sizes of the transfer-matrix timing, N or ROWSxCOLS (default 256,784x101: "
        "the MNIST device array, 784 inputs x 100 neurons + a reference column)",
    )
    ap.add_argument("--spsolve", default="256", help="size of the plain spsolve baseline")
    ap.add_argument("--repeat", type=int, default=5, help="nodal runs per size, best taken")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--tol", type=float, default=1e-9, help="max relative column-current difference"
    )
    ap.add_argument("--ngspice-backend", default="auto", choices=("auto", "shared", "subprocess"))
    args = ap.parse_args(argv)

    import numba

    from xbar.array import CrossbarSolver, _lines
    from xbar.spice import crossbar_netlist, run_netlist

    print(
        f"# numpy {np.__version__}, numba {numba.__version__}, threads {numba.get_num_threads()}, "
        f"XBAR_PARALLEL={'1' if _lines.parallel_enabled() else '0'}"
    )
    ok = True
    if _sizes(args.sizes):
        # load the ngspice library (or start the program once) before timing anything
        p, g, v = _array(2, args.seed)
        run_netlist(crossbar_netlist(p, g, v).render(), backend=args.ngspice_backend)
    for n in _sizes(args.sizes):
        p, g, v = _array(n, args.seed)
        text = crossbar_netlist(p, g, v).render()
        t0 = time.perf_counter()
        vec = run_netlist(text, backend=args.ngspice_backend)
        t_ng = time.perf_counter() - t0
        i_ng = np.array([vec[f"i(vsense_{j})"][-1] for j in range(n)])
        t_nodal, i_nodal = _best(lambda p=p, g=g, v=v: _nodal(p, g, v), args.repeat)
        diff = _rel(i_nodal, i_ng)
        ok &= diff <= args.tol
        print(
            f"size={n} ngspice_s={t_ng:.4g} nodal_s={t_nodal:.4g} speedup={t_ng / t_nodal:.4g} "
            f"max_rel_diff={diff:.3g}",
            flush=True,
        )
    for n in _sizes(args.big):
        p, g, v = _array(n, args.seed)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t, _ = _best(lambda p=p, g=g, v=v: _nodal(p, g, v), args.repeat if n <= 512 else 2)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        s = CrossbarSolver(p, g)
        s.read(v)
        its = s._lines.last_iterations
        print(
            f"nodal size={n} unknowns={2 * n * n} nodal_s={t:.4g} cg_iterations={its} "
            f"peak_rss_GB={rss / 2**20:.3g} (grew {max(rss - rss0, 0) / 2**20:.3g})",
            flush=True,
        )
    for n, cols in _shapes(args.transfer):
        p, g, v = _array(n, args.seed, cols)

        def transfer(p=p, g=g):
            return CrossbarSolver(p, g).transfer_matrix()

        t, T = _best(transfer, max(1, min(args.repeat, 3)))
        diff = _rel(v @ T, _nodal(p, g, v))
        ok &= diff <= args.tol
        size = str(n) if cols == n else f"{n}x{cols}"
        print(f"transfer size={size} transfer_s={t:.4g} max_rel_diff={diff:.3g}", flush=True)
    for n in _sizes(args.spsolve):
        import scipy.sparse as sp
        import scipy.sparse.linalg as spl

        from xbar.array import network

        p, g, v = _array(n, args.seed)

        def plain(p=p, g=g, v=v):
            # assemble as network.SparseSystem does, then one plain spsolve (no reuse)
            net = network.build_network(p)
            m = net.cell_mask
            a = np.concatenate([net.lin_a, net.word_id[m]])
            b = np.concatenate([net.lin_b, net.bit_id[m]])
            gg = np.concatenate([net.lin_g, g[m]])
            n_all = net.n_free + net.rows + net.cols
            k = sp.coo_matrix(
                (
                    np.concatenate([gg, gg, -gg, -gg]),
                    (np.concatenate([a, b, a, b]), np.concatenate([a, b, b, a])),
                ),
                shape=(n_all, n_all),
            ).tocsr()
            kff = k[: net.n_free, : net.n_free].tocsc()
            vt = np.concatenate([v, np.zeros(p.cols)])
            rhs = -(k[: net.n_free, net.n_free :] @ vt)
            x = spl.spsolve(kff, rhs)
            return x[net.bit_id[-1]] / p.r_sense_ohm

        t_sp, i_sp = _best(plain, args.repeat)
        t_nodal, i_nodal = _best(lambda p=p, g=g, v=v: _nodal(p, g, v), args.repeat)
        diff = _rel(i_nodal, i_sp)
        ok &= diff <= args.tol
        print(
            f"spsolve size={n} spsolve_s={t_sp:.4g} nodal_s={t_nodal:.4g} "
            f"speedup={t_sp / t_nodal:.4g} max_rel_diff={diff:.3g}",
            flush=True,
        )
    if not ok:
        print(f"FAILED: a difference exceeds --tol {args.tol:g}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
