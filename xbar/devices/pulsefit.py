"""Fit pulse-response data -- conductance against pulse number -- to a card's pulse law.

The data are what ``xbar device pulses`` writes (``pulse, polarity, conductance_S`` and, for
many cells, ``cell``): per cell, pulse 0 is the state before the train (polarity 0) and
each later row the conductance after one pulse of that polarity, at the template card's
``[pulse]`` amplitude and width.  Each cell is fitted on its own, by the model's own step
law:

* **RRAM** -- a step ``dG = s dg_pot exp(-nl_pot x)`` up, ``-s dg_dep exp(-nl_dep (1 - x))``
  down, ``x`` the position in the template's window and ``s`` the pulse strength of the
  template's amplitude and width: ``log |dG|`` is linear in ``x``, so each polarity is one
  least-squares line (steps that end on a bound of the window are left out; a slope of the
  wrong sign, steps growing toward the bound, fits as ``nl = 0``);
* **SNO** -- each gate pulse moves both reservoirs a fixed fraction of their distance to the
  polarity's target, ``x -> t + (x - t) q``; the factors ``q`` (and the cell's starting
  doping) are fitted to the whole train by least squares and turned into rates
  ``k = -ln q / (f w)`` at the template's field factor ``f``: one pair for both polarities
  (``sno.gate.k0_*``), or, where the gate names a doping and an undoping condition (a
  derived synapse card), a pair per polarity (those conditions' rates);
* **spin** -- a pulse moves the wall one position with probability ``P``; ``P`` is the
  fraction of the pulses that moved it (those not stopped at an end), turned into the
  attempt time ``tau0_s`` of the template's switching law.

With many cells the written card holds the nominal values (the cells' median) and the
device-to-device spread of each fitted parameter as ``[variability.spread."<path>"]``
(lognormal, ``sigma`` the robust -- 1.4826 MAD -- spread of the logarithms); the cycle-to-cycle
noise comes from the residuals of the steps (RRAM, SNO; spin's steps are whole positions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from xbar.devices.cards import Card, parameter_table
from xbar.devices.fit import finite_columns, split_cells
from xbar.errors import DataError
from xbar.schema import to_mapping
from xbar.tomlwrite import dumps

#: The columns of pulse-response data (``cell`` optional).
PULSE_COLUMNS = ("pulse", "polarity", "conductance_S")
#: Fewest steps of a polarity a fit uses.
MIN_STEPS = 5
#: How far outside the template's window a conductance may lie, relative to the window.
WINDOW_MARGIN = 0.05
#: The fitted parameters of each model, by card path.
FITTED = {
    "rram": ("rram.dg_pot_S", "rram.dg_dep_S", "rram.nl_pot", "rram.nl_dep"),
    "sno": ("sno.gate.k0_fast_per_s", "sno.gate.k0_slow_per_s"),
    "spin": ("spin.tau0_s",),
}


def fitted_paths(template: Card) -> tuple[str, ...]:
    """The card paths a fit of pulse data to ``template`` gives: :data:`FITTED`, or an SNO
    gate's doping and undoping conditions' rates where it names them."""
    if template.model == "sno" and template.sno.gate is not None and template.sno.gate.dope:
        from xbar.devices.sno import gate_law

        law = gate_law(template)
        return tuple(law[w][f"k_{r}"] for w in ("up", "down") for r in ("fast", "slow"))
    return FITTED[template.model]


@dataclass(frozen=True)
class CellFit:
    """One cell's fitted parameters (card path -> value), its relative step residuals and
    the fitted conductance of every row (for the figure)."""

    cell: int
    values: dict[str, float]
    step_residuals: np.ndarray
    g_fit_S: np.ndarray


@dataclass(frozen=True)
class PulseFit:
    """The cells' fits, the nominal values (median), the spread (robust sigma of the logs)
    and the cycle noise (``nan`` where the model has none to show)."""

    model: str
    cells: tuple[CellFit, ...]
    nominal: dict[str, float]
    spread: dict[str, float]
    cycle_noise: float


def _cells(frame: pd.DataFrame, source: str) -> dict[int, pd.DataFrame]:
    """Each cell's rows (checked), keyed by cell (one cell 0 without a ``cell`` column)."""
    missing = [c for c in PULSE_COLUMNS if c not in frame.columns]
    if missing:
        raise DataError(
            f"pulse data need the columns {', '.join(PULSE_COLUMNS)} (missing "
            f"{', '.join(missing)})",
            source=source,
        )
    frame = finite_columns(frame, PULSE_COLUMNS, source=source)
    for c in ("pulse", "polarity"):
        v = frame[c].to_numpy()
        if not np.all(v == np.rint(v)):
            row = int(np.flatnonzero(v != np.rint(v))[0])
            raise DataError(f"must be integers (row {row + 2})", source=source, field=c)
    pol = frame["polarity"].to_numpy()
    if not np.isin(pol, (-1, 0, 1)).all():
        row = int(np.flatnonzero(~np.isin(pol, (-1, 0, 1)))[0])
        raise DataError(
            f"must be -1, 0 or +1 (row {row + 2} has {pol[row]:g})", source=source, field="polarity"
        )
    if (frame["conductance_S"] <= 0).any():
        row = int(np.flatnonzero((frame["conductance_S"] <= 0).to_numpy())[0])
        raise DataError(f"must be > 0 (row {row + 2})", source=source, field="conductance_S")
    cells = split_cells(frame, source=source) if "cell" in frame.columns else {0: frame}
    for cell, rows in cells.items():
        pulse = rows["pulse"].to_numpy()
        if np.any(np.diff(pulse) <= 0):
            k = int(np.flatnonzero(np.diff(pulse) <= 0)[0]) + 1
            raise DataError(
                f"cell {cell}: the pulse index is not increasing (pulse {int(pulse[k])} after "
                f"{int(pulse[k - 1])})",
                source=source,
            )
    return cells


def _window(card: Card) -> tuple[float, float]:
    """The nominal card's conductance window ``(g_min, g_max)``, S."""
    if card.model == "rram":
        return card.rram.g_min_S, card.rram.g_max_S
    if card.model == "spin":
        return card.spin.g_ap_S, card.spin.g_p_S
    s = card.sno
    return s.g_pristine_S * (1.0 - s.amp_fast - s.amp_slow), s.g_pristine_S


def _check_window(card: Card, g: np.ndarray, cell: int, source: str) -> tuple[float, float]:
    lo, hi = _window(card)
    margin = WINDOW_MARGIN * (hi - lo)
    outside = (g < lo - margin) | (g > hi + margin)
    if outside.any():
        k = int(np.flatnonzero(outside)[0])
        raise DataError(
            f"cell {cell}: conductance {g[k]:.4g} S (the cell's row {k + 1}) is outside the "
            f"template's window [{lo:.4g}, {hi:.4g}] S",
            source=source,
        )
    return lo, hi


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Least-squares ``y = a + b x``: ``(a, b, residuals)``."""
    A = np.column_stack([np.ones_like(x), x])
    (a, b), *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(a), float(b), y - (a + b * x)


def _too_few(cell: int, what: str, n: int, source: str) -> DataError:
    return DataError(
        f"cell {cell}: {n} usable {what} step(s), at least {MIN_STEPS} are needed (more "
        "pulses, or steps that do not end on a bound of the window)",
        source=source,
    )


def _fit_rram(card: Card, cell: int, rows: pd.DataFrame, source: str) -> CellFit:
    from xbar.devices.rram import strength_cell

    g = rows["conductance_S"].to_numpy(dtype=float)
    pol = rows["polarity"].to_numpy()[1:]
    lo, hi = _check_window(card, g, cell, source)
    r = card.rram
    s = strength_cell(
        card.pulse.amplitude_V, card.pulse.width_s, r.v_ref_V, r.v_slope_V, r.width_ref_s
    )
    x = (g[:-1] - lo) / (hi - lo)
    step = np.diff(g)
    inside = (g[1:] > lo) & (g[1:] < hi)
    values = {}
    residuals = []
    for sign, name in ((1, "pot"), (-1, "dep")):
        use = (pol == sign) & inside & (step * sign > 0)
        if use.sum() < MIN_STEPS:
            raise _too_few(
                cell, "potentiating" if sign > 0 else "depressing", int(use.sum()), source
            )
        xx = x[use] if sign > 0 else 1.0 - x[use]
        a, b, res = _line(xx, np.log(np.abs(step[use])))
        values[f"rram.dg_{name}_S"] = math.exp(a) / s
        values[f"rram.nl_{name}"] = max(-b, 0.0)  # the card's law has no negative curvature
        residuals.append(res)
    g_fit = g.copy()
    for k, p in enumerate(pol):
        xk = (g[k] - lo) / (hi - lo)
        if p > 0:
            d = s * values["rram.dg_pot_S"] * math.exp(-values["rram.nl_pot"] * xk)
        elif p < 0:
            d = -s * values["rram.dg_dep_S"] * math.exp(-values["rram.nl_dep"] * (1.0 - xk))
        else:
            d = 0.0
        g_fit[k + 1] = min(max(g[k] + d, lo), hi)
    return CellFit(cell, values, np.concatenate(residuals), g_fit)


def _sno_train(q, x0, pol, g0, a, targets=None):
    """Conductances of an SNO train (polarities ``pol``, 0 for none) from the doping ``x0``
    of the two reservoirs with per-pulse factors ``q`` (``(2,)``, or ``{+1: (2,), -1: (2,)}``
    per polarity): within a run of one polarity ``x_n = t + (x - t) q^n`` (``t`` from
    ``targets`` ``{+1: (2,), -1: (2,)}``, else 0 for +1 and 1 for -1)."""
    x = np.array(x0, dtype=float)
    states = np.empty((pol.size + 1, 2))
    states[0] = x
    k = 0
    while k < pol.size:
        end = k
        while end < pol.size and pol[end] == pol[k]:
            end += 1
        n = np.arange(1, end - k + 1)[:, None]
        if pol[k] == 0:
            states[k + 1 : end + 1] = x
        else:
            sign = 1 if pol[k] > 0 else -1
            t = targets[sign] if targets is not None else (0.0 if sign > 0 else 1.0)
            qk = q[sign] if isinstance(q, dict) else q
            states[k + 1 : end + 1] = t + (x - t) * qk**n
        x = states[end]
        k = end
    return g0 * (1.0 - states @ a)


def _logit(v: np.ndarray) -> np.ndarray:
    v = np.clip(v, 1e-12, 1.0 - 1e-12)
    return np.log(v / (1.0 - v))


def _fit_sno(card: Card, cell: int, rows: pd.DataFrame, source: str) -> CellFit:
    from xbar.devices.sno import gate_field

    g = rows["conductance_S"].to_numpy(dtype=float)
    pol = rows["polarity"].to_numpy()[1:]
    _check_window(card, g, cell, source)
    moving = int((pol != 0).sum())
    if moving < MIN_STEPS:
        raise _too_few(cell, "gate", moving, source)
    s = card.sno
    g0 = s.g_pristine_S
    a = np.array([s.amp_fast, s.amp_slow])
    x_eq = min(max((1.0 - g[0] / g0) / a.sum(), 0.0), 1.0)

    f = gate_field(card.pulse.amplitude_V, s.gate.v_ref_V, s.gate.v_slope_V)
    w = card.pulse.width_s
    paths = fitted_paths(card)
    nominal = parameter_table(card)
    per_polarity = len(paths) == 4
    if per_polarity:
        from xbar.devices.sno import gate_law

        law = gate_law(card)

        def target(v):
            return nominal[v] if isinstance(v, str) else v

        targets = {
            sign: np.array([target(rule["target_fast"]), target(rule["target_slow"])])
            for sign, rule in ((1, law["up"]), (-1, law["down"]))
        }
        for sign in (1, -1):
            if int((pol == sign).sum()) < MIN_STEPS:
                raise _too_few(cell, "up" if sign > 0 else "down", int((pol == sign).sum()), source)
    else:
        targets = None
    nq = len(paths)
    k_guess = np.array([nominal[path] for path in paths])

    def factors(z):
        q = 1.0 / (1.0 + np.exp(-z[:nq]))  # factors in (0, 1)
        return {1: q[:2], -1: q[2:]} if per_polarity else q

    def residual(z):
        x0 = 1.0 / (1.0 + np.exp(-z[nq:]))
        return _sno_train(factors(z), x0, pol, g0, a, targets) / g - 1.0

    q_guess = np.exp(-k_guess * f * w)
    best = None
    for scale in (1.0, 0.3, 3.0):
        qs = np.exp(np.log(q_guess) * scale)
        z0 = np.concatenate([_logit(qs), _logit(np.array([x_eq, x_eq]))])
        sol = least_squares(residual, z0, x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14)
        if best is None or sol.cost < best.cost:
            best = sol
    q = 1.0 / (1.0 + np.exp(-best.x[:nq]))
    if not per_polarity:
        q = np.sort(q)  # the faster reservoir has the smaller q
    k = -np.log(q) / (f * w)
    g_fit = _sno_train(factors(best.x), 1.0 / (1.0 + np.exp(-best.x[nq:])), pol, g0, a, targets)
    steps_obs = np.diff(g)
    steps_fit = g_fit[1:] - g[:-1]
    use = (pol != 0) & (np.abs(steps_fit) > 0)
    res = steps_obs[use] / steps_fit[use] - 1.0
    values = {path: float(v) for path, v in zip(paths, k, strict=True)}
    return CellFit(cell, values, res, g_fit)


def _fit_spin(card: Card, cell: int, rows: pd.DataFrame, source: str) -> CellFit:
    g = rows["conductance_S"].to_numpy(dtype=float)
    pol = rows["polarity"].to_numpy()[1:]
    lo, hi = _check_window(card, g, cell, source)
    sp = card.spin
    last = sp.positions - 1
    pos = np.rint((g - lo) / (hi - lo) * last)
    can = ((pol > 0) & (pos[:-1] < last)) | ((pol < 0) & (pos[:-1] > 0))
    if can.sum() < MIN_STEPS:
        raise _too_few(cell, "switching", int(can.sum()), source)
    moved = (np.diff(pos) != 0) & can
    p = float(np.clip(moved.sum() / can.sum(), 0.5 / can.sum(), 1.0 - 0.5 / can.sum()))
    tau = -card.pulse.width_s / math.log1p(-p)
    tau0 = tau / math.exp(sp.delta * (1.0 - card.pulse.amplitude_V / sp.v_c_V))
    return CellFit(cell, {"spin.tau0_s": tau0}, np.zeros(0), g.copy())


_FITS = {"rram": _fit_rram, "sno": _fit_sno, "spin": _fit_spin}


def fit_pulses(frame: pd.DataFrame, template: Card, *, source: str = "<data>") -> PulseFit:
    """Fit every cell of pulse-response data to ``template``'s pulse law (module notes).

    Parameters
    ----------
    frame
        The data (:data:`PULSE_COLUMNS`, optionally ``cell``).
    template
        The card whose model, window, pulse and other parameters the fit keeps.
    source
        The data's name, for messages.

    Returns
    -------
    PulseFit

    Raises
    ------
    DataError
        Missing or non-numeric columns, a pulse index not increasing, a polarity other than
        -1, 0, +1, conductances outside the template's window, too few usable steps (RRAM
        needs both polarities), or a template whose levels hide the step law.
    """
    model = template.model
    if model == "sno" and template.sno.gate is None:
        raise DataError(
            f"template {template.name!r} has no [sno.gate] table: no pulse law to fit",
            source=source,
        )
    if template.variability.levels:
        raise DataError(
            f"template {template.name!r} has {template.variability.levels} levels: quantised "
            "steps hide the pulse law (fit with a template without levels)",
            source=source,
        )
    cells = tuple(
        _FITS[model](template, cell, rows, source) for cell, rows in _cells(frame, source).items()
    )
    paths = fitted_paths(template)
    nominal, spread = {}, {}
    for path in paths:
        v = np.array([c.values[path] for c in cells])
        if not np.all(np.isfinite(v)) or (
            not path.split(".")[-1].startswith("nl") and np.any(v <= 0)
        ):
            raise DataError(
                f"the fitted {path} is not a positive number for every cell", source=source
            )
        nominal[path] = float(np.median(v))
        if len(cells) > 1:
            if np.all(v > 0):
                logv = np.log(v)
                spread[path] = float(1.4826 * np.median(np.abs(logv - np.median(logv))))
    res = np.concatenate([c.step_residuals for c in cells]) if model != "spin" else np.zeros(0)
    cycle = float(np.sqrt(np.mean(res**2))) if res.size else math.nan
    cycle = 0.0 if cycle < 1e-9 else cycle  # rounding, not noise
    return PulseFit(model, cells, nominal, spread, cycle)


def _set(mapping: dict, path: str, value: float) -> None:
    *head, last = path.split(".")
    node = mapping
    for key in head:
        node = node[key]
    node[last] = value


def fitted_card(result: PulseFit, template: Card, *, name: str) -> Card:
    """``template`` with the fitted nominal values, the spread of each fitted parameter
    (many cells) and the cycle noise (where the model shows one)."""
    from xbar.devices.cards import card_from_mapping

    doc = to_mapping(template)
    doc["card"]["name"] = name
    doc["card"]["description"] = f"fitted to pulse-response data ({len(result.cells)} cell(s))"
    for path, value in result.nominal.items():
        _set(doc, path, value)
    var = doc.setdefault("variability", {})
    spread = var.setdefault("spread", {})
    for path, sigma in result.spread.items():
        spread[path] = {"sigma": sigma, "distribution": "lognormal"}
    if math.isfinite(result.cycle_noise):
        var["cycle_noise"] = result.cycle_noise
    return card_from_mapping(doc, source=name)


def cell_frame(result: PulseFit) -> pd.DataFrame:
    """One row per cell: its fitted values and the RMS of its relative step residuals."""
    rows = []
    for c in result.cells:
        rms = float(np.sqrt(np.mean(c.step_residuals**2))) if c.step_residuals.size else math.nan
        rows.append({"cell": c.cell, **c.values, "rms_step_residual": rms})
    return pd.DataFrame(rows)


def write_pulse_fit(
    result: PulseFit, template: Card, frame: pd.DataFrame, out_card: str | Path, *, data_name: str
) -> tuple[Path, Path, Path]:
    """Write the fitted card, ``<card>.cells.csv`` (per cell) and ``<card>.png`` (data and
    fit of up to six cells); returns the three paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from xbar.devices.cards import load_card

    out_card = Path(out_card)
    out_card.parent.mkdir(parents=True, exist_ok=True)
    card = fitted_card(result, template, name=out_card.stem)
    spread = ", ".join(f"{k} sigma {v:.3g}" for k, v in result.spread.items()) or "none (one cell)"
    header = (
        f"Fitted by `xbar device fit` from the pulse-response data {data_name} "
        f"({len(result.cells)} cell(s)): nominal values are the cells' medians.\n"
        f"Device-to-device spread (robust sigma of the logarithms): {spread}.\n"
        f"Cycle noise from the step residuals: {result.cycle_noise:.3g}.\n"
        f"Per-cell values: {out_card.stem}.cells.csv"
    )
    out_card.write_text(dumps(to_mapping(card), header=header), encoding="utf-8")
    load_card(out_card)  # the written card must load as it is
    cells_csv = out_card.with_name(out_card.stem + ".cells.csv")
    cell_frame(result).to_csv(cells_csv, index=False, float_format="%.10g")
    fig, ax = plt.subplots(figsize=(7, 4))
    cells = _cells(frame, data_name)
    for k, c in enumerate(result.cells[:6]):
        g = cells[c.cell]["conductance_S"].to_numpy(dtype=float)
        n = np.arange(g.size)
        ax.plot(n, g, ".", ms=3, color=f"C{k}", label=f"cell {c.cell}")
        ax.plot(n, c.g_fit_S, "-", lw=1, color=f"C{k}")
    ax.set_xlabel("pulse")
    ax.set_ylabel("conductance (S)")
    ax.set_title(f"{out_card.stem}: data (dots) and fit (lines)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    png = out_card.with_suffix(".png")
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return out_card, cells_csv, png
