"""Export a crossbar read as a SPICE netlist that ngspice runs unmodified.

Node names: word node of cell (i, j) ``wl_<i>_<j>``, bit node ``bl_<i>_<j>``,
internal 1T1R node ``m_<i>_<j>``, driver source node ``drv_<i>``, sense node
``sa_<j>``, TIA input ``tin_<j>`` and output ``out_<j>``.  Column j's output
current flows through the zero-volt source ``vsense_<j>`` (from ``sa_<j>``
into the TIA), so ``i(vsense_<j>)`` is that current in A.  A zero wire,
driver, sense or access on-resistance merges the nodes it would join (a
1T1R array with ``r_access_on_ohm = 0`` has ideal switches and no ``xa_``
elements, as in the nodal solver).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from xbar import __version__
from xbar.array.checks import check_conductances, check_voltages
from xbar.array.params import CrossbarParams
from xbar.resources import circuits_dir
from xbar.spice.netlist import Netlist

#: Simulator options that make ngspice's answer exact to well below 1e-9.
TIGHT_OPTIONS: dict[str, float] = {
    "reltol": 1e-12,
    "abstol": 1e-18,
    "vntol": 1e-15,
    "gmin": 1e-30,
    "itl1": 500,
}

#: Libraries of ``circuits/`` copied into every crossbar netlist.
LIBRARIES: tuple[str, ...] = ("xbar_cells.lib", "xbar_tia.lib")


def node_names(params: CrossbarParams) -> tuple[np.ndarray, np.ndarray]:
    """The word-side and bit-side node name of each cell of a netlist.

    Parameters
    ----------
    params
        The array.

    Returns
    -------
    tuple of numpy.ndarray
        ``(word, bit)``, each ``(rows, cols)`` of str.
    """
    R, C = params.shape
    ii, jj = np.meshgrid(np.arange(R), np.arange(C), indexing="ij")
    if params.r_wire_row_ohm > 0:
        word = np.char.add(np.char.add(np.char.add("wl_", ii.astype(str)), "_"), jj.astype(str))
        if params.r_driver_ohm == 0:
            word[:, 0] = np.char.add("drv_", np.arange(R).astype(str))
    else:
        base = "drv_" if params.r_driver_ohm == 0 else "wl_"
        word = np.char.add(base, ii.astype(str))
    if params.r_wire_col_ohm > 0:
        bit = np.char.add(np.char.add(np.char.add("bl_", ii.astype(str)), "_"), jj.astype(str))
        if params.r_sense_ohm == 0:
            bit[R - 1, :] = np.char.add("sa_", np.arange(C).astype(str))
    else:
        base = "sa_" if params.r_sense_ohm == 0 else "bl_"
        bit = np.char.add(base, jj.astype(str))
    return word, bit


def crossbar_netlist(
    params: CrossbarParams,
    g_S: np.ndarray,
    v_V: np.ndarray,
    *,
    iv=None,
    r_feedback_ohm: float = 1e4,
    title: str | None = None,
    sources: dict[int, str] | None = None,
    analysis: str = ".op",
) -> Netlist:
    """The netlist of one vector–matrix read (all word lines driven, all bit lines sensed).

    Parameters
    ----------
    params
        The array.
    g_S
        ``(rows, cols)`` cell conductances, S (finite, >= 0; a zero cell is left open).
    v_V
        ``(rows,)`` word-line driver voltages, V.
    iv
        Cell law: ohmic (default) or :class:`~xbar.array.iv.SinhIV`.
    r_feedback_ohm
        Feedback resistance of each TIA, ohm.
    title
        First line of the netlist.
    sources
        Word line -> the value field of its driver source (e.g. ``"pwl(0 0 1e-05 1.2)"``),
        replacing ``dc v_V[i]`` for those rows (a transient netlist).
    analysis
        The analysis line (default ``.op``; e.g. ``.tran 1e-07 0.001``).

    Returns
    -------
    Netlist
    """
    g = check_conductances(params, g_S)
    v = check_voltages(params, v_V)
    if v.shape[0] != 1:
        raise ValueError(f"crossbar_netlist writes one read; got {v.shape[0]} reads")
    v = v[0]
    R, C = params.shape
    nonlinear = iv is not None and not getattr(iv, "linear", True)
    net = Netlist(title or f"xbar crossbar {R}x{C} {params.topology} read")
    net.comments += [
        f"written by xbar {__version__}",
        f"rows={R} cols={C} topology={params.topology} "
        f"r_wire_row={params.r_wire_row_ohm!r} r_wire_col={params.r_wire_col_ohm!r} "
        f"r_driver={params.r_driver_ohm!r} r_sense={params.r_sense_ohm!r} "
        f"r_access_on={params.r_access_on_ohm!r}",
        "column j current: i(vsense_<j>) in A (0-based j)",
        "run: ngspice -b -r out.raw THIS_FILE",
    ]
    for lib in LIBRARIES:
        net.add_library(f"circuits/{lib}", (circuits_dir() / lib).read_text())
    net.options.update(TIGHT_OPTIONS)
    sources = sources or {}
    drives = {i: sources.get(i, f"dc {_num(v[i])}") for i in range(R)}

    def sense_amplifier(j: int, node: str) -> None:
        net.add(f"vsense_{j}", (node, f"tin_{j}"), "dc 0")
        net.add(f"xtia_{j}", (f"tin_{j}", f"out_{j}"), "xbar_tia", (("rf", r_feedback_ohm),))

    add_array(net, params, g, drives, iv=iv if nonlinear else None, on_column=sense_amplifier)
    net.analyses.append(analysis)
    return net


def add_array(
    net: Netlist,
    params: CrossbarParams,
    g_S: np.ndarray,
    drives: dict[int, str],
    *,
    iv=None,
    prefix: str = "",
    on_column: Callable[[int, str], None] | None = None,
) -> list[str]:
    """Add one array's drivers, wires, cells and sense resistors to ``net``.

    Parameters
    ----------
    net
        The netlist (it must carry ``xbar_cells.lib``).
    params
        The array.
    g_S
        ``(rows, cols)`` checked cell conductances, S (a zero cell is left open).
    drives
        Word line -> its driver source's value field (``"dc 0.1"``, ``"pwl(...)"``); a row
        without one is not driven (its source is written at 0 V).
    iv
        A nonlinear cell law (:class:`~xbar.array.iv.SinhIV`), or ``None`` for ohmic cells.
    prefix
        Put before every node name and after each element's type letter (``"t3_"``:
        ``vin_t3_0``, node ``t3_drv_0``), so that several arrays share a netlist.
    on_column
        Called as ``on_column(j, node)`` right after column ``j``'s sense resistor, to add
        what senses it (its elements then follow the column's in the netlist).

    Returns
    -------
    list of str
        Each column's sense node (``<prefix>sa_<j>``), where its current leaves the array
        into a virtual ground the caller adds.
    """
    R, C = params.shape
    p = prefix
    word, bit = node_names(params)
    word, bit = np.char.add(p, word), np.char.add(p, bit)
    for i in range(R):
        _add_driver(net, i, drives, p)
        if params.r_driver_ohm > 0:
            net.add(f"rdrv_{p}{i}", (f"{p}drv_{i}", word[i, 0]), params.r_driver_ohm)
    if params.r_wire_row_ohm > 0:
        for i in range(R):
            for j in range(C - 1):
                net.add(f"rw_{p}{i}_{j}", (word[i, j], word[i, j + 1]), params.r_wire_row_ohm)
    if params.r_wire_col_ohm > 0:
        for j in range(C):
            for i in range(R - 1):
                net.add(f"rb_{p}{i}_{j}", (bit[i, j], bit[i + 1, j]), params.r_wire_col_ohm)
    one_t = params.topology == "1T1R"
    for i in range(R):
        for j in range(C):
            if g_S[i, j] == 0:
                continue
            top = word[i, j]
            if one_t and params.r_access_on_ohm > 0:
                mid = f"{p}m_{i}_{j}"
                net.add(
                    f"xa_{p}{i}_{j}", (top, mid), "xbar_access", (("ron", params.r_access_on_ohm),)
                )
                top = mid
            if iv is not None:
                net.add(
                    f"xc_{p}{i}_{j}",
                    (top, bit[i, j]),
                    "xbar_cell_sinh",
                    (("g", g_S[i, j]), ("vnl", iv.v_nl_V)),
                )
            else:
                net.add(f"xc_{p}{i}_{j}", (top, bit[i, j]), "xbar_cell", (("r", 1.0 / g_S[i, j]),))
    sense = []
    for j in range(C):
        if params.r_sense_ohm > 0:
            net.add(f"rsense_{p}{j}", (bit[R - 1, j], f"{p}sa_{j}"), params.r_sense_ohm)
        sense.append(f"{p}sa_{j}")
        if on_column is not None:
            on_column(j, sense[j])
    return sense


def add_transfer(
    net: Netlist, transfer_S: np.ndarray, drives: dict[int, str], *, prefix: str = ""
) -> list[str]:
    """Add one ohmic array as its exact linear reduction: its word-line driver sources and, per
    cell, a voltage-controlled current source from the driver's node into the column's sense
    node (``g_<prefix><i>_<j>``, transconductance ``T[i, j]``).

    With every sense node held at a virtual ground, an ohmic array's column currents are
    ``V_drive @ T`` exactly (:meth:`xbar.array.CrossbarSolver.transfer_matrix`: wires,
    drivers, sense resistors and access transistors included), so this block and
    :func:`add_array`'s give the same currents; it has no internal nodes, so a large network
    stays small for the simulator.  A zero entry is left out.

    Parameters
    ----------
    net
        The netlist.
    transfer_S
        ``(rows, cols)`` transfer matrix, S.
    drives, prefix
        As for :func:`add_array` (the same source and node names).

    Returns
    -------
    list of str
        Each column's sense node (``<prefix>sa_<j>``), which the caller holds at a virtual
        ground.
    """
    R, C = transfer_S.shape
    p = prefix
    for i in range(R):
        _add_driver(net, i, drives, p)
    for j in range(C):
        for i in np.flatnonzero(transfer_S[:, j]):
            net.add(f"g_{p}{i}_{j}", ("0", f"{p}sa_{j}", f"{p}drv_{i}", "0"), transfer_S[i, j])
    return [f"{p}sa_{j}" for j in range(C)]


def _add_driver(net: Netlist, row: int, drives: dict[int, str], prefix: str) -> None:
    """Word line ``row``'s driver source ``vin_<prefix><row>`` into node ``<prefix>drv_<row>``
    (its ``drives`` value; ``dc 0`` when it has none): the same for a circuit and a reduction."""
    net.add(f"vin_{prefix}{row}", (f"{prefix}drv_{row}", "0"), drives.get(row, "dc 0"))


def _num(x: float) -> str:
    from xbar.spice.netlist import format_value

    return format_value(x, what="voltage")
