"""Fit measured SNO relaxation data to the two-reservoir kinetics and write a card.

Two stages:

1. **Per phase** (each run of one condition), the paper's form
   ``r(t) = C - A1 exp(-k1 t) - A2 exp(-k2 t)`` with ``r = (G0 - G)/G0``,
   ``G0`` the first measured conductance of the whole trace (as in
   ``trace.csv``, so C and A of later phases include the carried-over
   response) and ``t`` the time since the phase began (the last sample of the
   previous phase).  Solved by variable
   projection: for given rates the amplitudes are a linear least-squares
   problem, so only ``log k1, log k2`` are searched (a grid, then
   ``scipy.optimize.least_squares``); ``k1`` is the faster rate.
2. **Whole trace**: the card's model (pristine conductance, amplitudes
   ``amp_fast, amp_slow`` and per-condition rates, the template's targets and
   initial doping) fitted to all conductance samples at once with relative
   residuals, from several starts (the per-phase rates, the same with the
   reservoirs swapped, the template's values).  The standard error of each
   rate comes from the Jacobian at the optimum; rates the data cannot pin
   down (e.g. a slow rate seen only over short phases) are reported.  This is what the
   written card contains, so the card reproduces the whole measurement,
   carry-over between phases included.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from xbar.devices.cards import Card, SnoCondition, card_from_mapping, load_card
from xbar.devices.sno import relax_reservoir
from xbar.errors import DataError
from xbar.schema import to_mapping
from xbar.tomlwrite import dumps

MIN_POINTS_PER_PHASE = 8
MIN_WHOLE_TRACE_R2 = 0.9
#: A fitted rate whose relative standard error exceeds this is reported as poorly determined.
WELL_DETERMINED = 0.10
REQUIRED_COLUMNS = ("time_s", "condition", "conductance_S")


@dataclass(frozen=True)
class PhaseFit:
    """Double-exponential fit of one phase (``k1 > k2``)."""

    phase: int
    condition: str
    C: float
    A1: float
    k1_per_s: float
    A2: float
    k2_per_s: float
    r2: float


@dataclass(frozen=True)
class FitResult:
    """Per-phase fits and the fitted card."""

    phases: list[PhaseFit]
    card: Card
    rms_residual: float
    rate_rel_errors: dict[str, float]

    @property
    def poorly_determined(self) -> dict[str, float]:
        """Rates whose relative standard error exceeds :data:`WELL_DETERMINED`."""
        return {k: v for k, v in self.rate_rel_errors.items() if not v <= WELL_DETERMINED}


def _show(value) -> str:
    """A cell of the user's table as text, without NumPy's type wrappers."""
    return repr(value.item()) if hasattr(value, "item") else repr(value)


def read_relaxation_csv(path: str | Path, *, conditions: tuple[str, ...]) -> pd.DataFrame:
    """Read and check a measurement CSV (``time_s,condition,conductance_S``).

    Raises
    ------
    DataError
        Missing columns, non-numeric or non-finite values, time not strictly
        increasing, non-positive conductance, or a condition not in ``conditions``.
    """
    return check_relaxation_frame(read_table(path), conditions=conditions, source=str(path))


def read_table(path: str | Path) -> pd.DataFrame:
    """The CSV as read (memory and format checked, contents not)."""
    source = str(path)
    from xbar.resources import memory_limit_bytes

    try:
        size = Path(path).stat().st_size
    except OSError:
        size = 0
    if 6 * size > memory_limit_bytes():  # a parsed row takes a few times its text
        raise DataError(
            f"is {size / 2**30:.3g} GiB: reading it would need about "
            f"{6 * size / 2**30:.3g} GiB, over the limit of "
            f"{memory_limit_bytes() / 2**30:.3g} GiB (half this machine's memory)",
            source=source,
        )
    try:
        return pd.read_csv(path, index_col=False, dtype={"condition": str})
    except OSError as exc:
        raise DataError(f"cannot be read ({exc.strerror or exc})", source=source) from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise DataError(f"is not a readable CSV ({exc})", source=source) from None


def header_columns(path: str | Path) -> set[str]:
    """The column names of a CSV's header (empty if it cannot be read)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            header = fh.readline()
    except OSError:
        return set()
    return {c.strip() for c in header.strip().split(",")}


def has_cell_column(path: str | Path) -> bool:
    """Whether the CSV's header names a ``cell`` column (a multi-cell trace)."""
    return "cell" in header_columns(path)


def finite_columns(df: pd.DataFrame, columns, *, source: str) -> pd.DataFrame:
    """``df`` with ``columns`` as floats; a copy.

    Raises
    ------
    DataError
        A value of one of them is not a finite number (naming the column and the row).
    """
    df = df.copy()
    for col in columns:
        values = pd.to_numeric(df[col], errors="coerce")
        bad = ~np.isfinite(values.to_numpy(dtype=float))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise DataError(
                f"must be finite numbers (row {row + 2} has {_show(df[col].iloc[row])})",
                source=source,
                field=col,
            )
        df[col] = values.astype(float)
    return df


def split_cells(df: pd.DataFrame, *, source: str = "<data>") -> dict[int, pd.DataFrame]:
    """The rows of each cell of a multi-cell trace (column ``cell``, integers >= 0), in the
    order of the file, keyed by cell."""
    cells = pd.to_numeric(df["cell"], errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(cells) | (cells < 0) | (cells != np.round(cells))
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise DataError(
            f"must be integers >= 0 (row {row + 2} has {_show(df['cell'].iloc[row])})",
            source=source,
            field="cell",
        )
    keys = cells.astype(np.int64)
    return {
        int(c): df[keys == c].drop(columns="cell").reset_index(drop=True) for c in np.unique(keys)
    }


def check_relaxation_frame(
    df: pd.DataFrame, *, conditions: tuple[str, ...], source: str = "<data>"
) -> pd.DataFrame:
    """Check measured relaxation data (the rules of :func:`read_relaxation_csv`); returns a copy."""
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise DataError(
            f"lacks column(s) {', '.join(missing)}; need {', '.join(REQUIRED_COLUMNS)} "
            f"(found {', '.join(map(str, df.columns))})",
            source=source,
        )
    df = finite_columns(df, ("time_s", "conductance_S"), source=source)
    if len(df) < MIN_POINTS_PER_PHASE:
        raise DataError(
            f"has {len(df)} rows; need at least {MIN_POINTS_PER_PHASE} per phase", source=source
        )
    dt = np.diff(df["time_s"].to_numpy())
    if np.any(dt <= 0):
        row = int(np.flatnonzero(dt <= 0)[0]) + 1
        raise DataError(
            f"must increase strictly (row {row + 2}: {_show(df['time_s'].iloc[row])} after "
            f"{_show(df['time_s'].iloc[row - 1])})",
            source=source,
            field="time_s",
        )
    if np.any(df["conductance_S"].to_numpy() <= 0):
        raise DataError("must be > 0", source=source, field="conductance_S")
    cond = df["condition"]
    empty = cond.isna() | (cond.astype(str).str.strip() == "")
    if empty.any():
        raise DataError(
            f"is empty in row {int(np.flatnonzero(empty)[0]) + 2}", source=source, field="condition"
        )
    df["condition"] = cond.astype(str).str.strip()
    unknown = sorted(set(df["condition"]) - set(conditions))
    if unknown:
        raise DataError(
            f"has condition(s) {', '.join(map(repr, unknown))} that the template card does not "
            f"define (defined: {', '.join(conditions)})",
            source=source,
            field="condition",
        )
    return df


def split_phases(df: pd.DataFrame) -> list[tuple[str, np.ndarray]]:
    """Row indices of each run of one condition, in time order."""
    cond = df["condition"].to_numpy()
    starts = np.flatnonzero(np.r_[True, cond[1:] != cond[:-1]])
    ends = np.r_[starts[1:], len(cond)]
    return [(str(cond[s]), np.arange(s, e)) for s, e in zip(starts, ends, strict=True)]


def _basis(t: np.ndarray, k1: float, k2: float) -> np.ndarray:
    return np.column_stack([np.ones_like(t), -np.exp(-k1 * t), -np.exp(-k2 * t)])


def fit_double_exponential(t_s: np.ndarray, r: np.ndarray) -> tuple[float, ...]:
    """Fit ``r = C - A1 exp(-k1 t) - A2 exp(-k2 t)``; returns ``(C, A1, k1, A2, k2, r2)``.

    Raises
    ------
    DataError
        If the fit does not converge to finite, distinct positive rates.
    """
    span = float(t_s[-1] - t_s[0]) if t_s[-1] > t_s[0] else float(t_s[-1])
    dt_min = float(np.min(np.diff(t_s))) if t_s.size > 1 else span
    k_lo, k_hi = 0.05 / span, 3.0 / max(dt_min, span * 1e-6)
    grid = np.geomspace(k_lo, k_hi, 28)

    def linear(k1, k2):
        basis = _basis(t_s, k1, k2)
        coef, *_ = np.linalg.lstsq(basis, r, rcond=None)
        return coef, r - basis @ coef

    best = (np.inf, None)
    for i, k1 in enumerate(grid):
        for k2 in grid[:i]:
            _, res = linear(k1, k2)
            ss = float(res @ res)
            if ss < best[0]:
                best = (ss, (k1, k2))
    if best[1] is None:
        raise DataError("the double-exponential fit found no starting point")
    bounds = (np.log([k_lo / 10, k_lo / 10]), np.log([10 * k_hi, 10 * k_hi]))
    x0 = np.clip(np.log(best[1]), bounds[0] + 1e-9, bounds[1] - 1e-9)
    sol = least_squares(
        lambda lk: linear(np.exp(lk[0]), np.exp(lk[1]))[1],
        x0=x0,
        bounds=bounds,
        method="trf",
        x_scale="jac",
        xtol=1e-10,
        ftol=1e-10,
        max_nfev=10000,
    )
    k1, k2 = np.exp(sol.x)
    if sol.status < 1 or not np.isfinite([k1, k2]).all() or np.isclose(k1, k2, rtol=1e-6):
        raise DataError(f"the double-exponential fit did not converge ({sol.message})")
    if k1 < k2:
        k1, k2 = k2, k1
    coef, res = linear(k1, k2)
    ss_tot = float(np.sum((r - r.mean()) ** 2))
    r2 = 1.0 - float(res @ res) / ss_tot if ss_tot > 0 else 1.0
    c, a1, a2 = (float(x) for x in coef)
    return c, a1, float(k1), a2, float(k2), r2


def fit_relaxation(
    data: str | Path | pd.DataFrame,
    *,
    template: Card | str = "sno_gas",
    name: str = "fitted",
    progress: bool = False,
) -> FitResult:
    """Fit relaxation data and return per-phase fits and a fitted card.

    Parameters
    ----------
    data
        A CSV path or a DataFrame with ``time_s, condition, conductance_S`` in time order.
    template
        The card whose structure, targets and untouched conditions the result keeps.
    name
        ``card.name`` of the result.
    progress
        Show a progress bar over the phases (tqdm, on stderr).

    Raises
    ------
    DataError
        For unusable data (see :func:`read_relaxation_csv`; fewer than
        8 points in a phase) or a fit that does not converge.
    """
    tmpl = template if isinstance(template, Card) else load_card(template)
    if tmpl.model != "sno":
        raise DataError(
            f"template card {tmpl.name!r} is a {tmpl.model!r} card; fitting needs an 'sno' card",
            source=tmpl.source,
        )
    conditions = tuple(tmpl.sno.conditions)
    if isinstance(data, pd.DataFrame):
        source = "<data>"
        df = check_relaxation_frame(data, conditions=conditions, source=source)
    else:
        source = str(data)
        df = read_relaxation_csv(data, conditions=conditions)
    t = df["time_s"].to_numpy(float)
    g = df["conductance_S"].to_numpy(float)
    g0 = g[0]
    r = (g0 - g) / g0
    if np.ptp(r) < 1e-9:
        raise DataError(
            "shows no conductance change: there is no relaxation to fit",
            source=source,
            field="conductance_S",
        )
    runs = split_phases(df)
    phase_fits: list[PhaseFit] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(runs), unit="phase", desc="fit", leave=False)
    for i, (cond, idx) in enumerate(runs):
        if bar is not None:
            bar.update(1)
        if idx.size < MIN_POINTS_PER_PHASE:
            raise DataError(
                f"phase {i} ({cond!r}, rows {idx[0] + 2}-{idx[-1] + 2}) has {idx.size} points; "
                f"need at least {MIN_POINTS_PER_PHASE}",
                source=source,
            )
        t_start = t[idx[0] - 1] if idx[0] > 0 else t[idx[0]]
        try:
            fit = fit_double_exponential(t[idx] - t_start, r[idx])
        except DataError as exc:
            raise DataError(f"phase {i} ({cond!r}): {exc.message}", source=source) from None
        phase_fits.append(PhaseFit(i, cond, *fit))
    if bar is not None:
        bar.close()
    card, rms, rel_err = _fit_card(tmpl, t, g, runs, phase_fits, name=name, source=source)
    return FitResult(phase_fits, card, rms, rel_err)


def fit_relaxation_cells(
    data: str | Path | pd.DataFrame,
    *,
    template: Card | str = "sno_gas",
    name: str = "fitted",
    progress: bool = False,
) -> dict[int, FitResult]:
    """Fit each cell of a multi-cell trace on its own (one fitted card per cell).

    Each cell is one device, so each gets its own :func:`fit_relaxation`; the mean
    trace of cells with different rates follows no one device's kinetics and is not fitted.

    Parameters
    ----------
    data
        A CSV path or a DataFrame with ``time_s, condition, conductance_S, cell``: each
        cell's rows in time order (as ``xbar device simulate --cells N`` writes them,
        the cells interleaved).
    template, progress
        As for :func:`fit_relaxation`.
    name
        Stem of the cards' names: cell ``k``'s card is ``{name}.cell{k}``.

    Returns
    -------
    dict
        The fit of each cell, keyed by cell, in increasing order.

    Raises
    ------
    DataError
        No ``cell`` column, a cell that is not an integer >= 0, or a cell's data
        unusable (the message names the cell).
    """
    source = "<data>" if isinstance(data, pd.DataFrame) else str(data)
    df = data if isinstance(data, pd.DataFrame) else read_table(data)
    if "cell" not in df.columns:
        raise DataError("has no cell column: fit it with fit_relaxation", source=source)
    results = {}
    for cell, rows in split_cells(df, source=source).items():
        try:
            results[cell] = fit_relaxation(
                rows, template=template, name=f"{name}.cell{cell}", progress=progress
            )
        except DataError as exc:
            raise DataError(exc.message, source=f"{source}, cell {cell}", field=exc.field) from None
    return results


def cell_table(results: dict[int, FitResult]) -> pd.DataFrame:
    """One row per cell of :func:`fit_relaxation_cells`: ``cell, rms_residual,
    g_pristine_S, amp_fast, amp_slow`` and each condition's ``<c>.k_fast_per_s``,
    ``<c>.k_slow_per_s``."""
    rows = []
    for cell, res in results.items():
        sno = res.card.sno
        row = {
            "cell": cell,
            "rms_residual": res.rms_residual,
            "g_pristine_S": sno.g_pristine_S,
            "amp_fast": sno.amp_fast,
            "amp_slow": sno.amp_slow,
        }
        for cond, c in sno.conditions.items():
            row[f"{cond}.k_fast_per_s"] = c.k_fast_per_s
            row[f"{cond}.k_slow_per_s"] = c.k_slow_per_s
        rows.append(row)
    return pd.DataFrame(rows)


# Whole-trace parameter vector: [amp_fast, amp_slow, log g_pristine, log k_fast(c0), log k_slow(c0),
# log k_fast(c1), ...] over the conditions in the order they first appear in the data.
_RATES = 3


def _swapped(x: np.ndarray) -> np.ndarray:
    """The same parameters with the two reservoirs' labels exchanged."""
    k = x[_RATES:].reshape(-1, 2)[:, ::-1].reshape(-1)
    return np.r_[x[1], x[0], x[2], k]


def _reservoirs_symmetric(p) -> bool:
    """Whether exchanging the reservoirs' labels leaves the model unchanged."""
    return p.initial_fast == p.initial_slow and all(
        c.target_fast == c.target_slow for c in p.conditions.values()
    )


def _relative_rate_errors(sol, used: list[str]) -> dict[str, float]:
    """Relative standard error of each fitted rate, from the Jacobian at the optimum."""
    jac = sol.jac
    dof = max(len(sol.fun) - jac.shape[1], 1)
    cov = np.linalg.pinv(jac.T @ jac) * (2.0 * sol.cost / dof)
    # the rates are fitted as log k, whose standard error is the relative error of k
    err = np.sqrt(np.clip(np.diag(cov)[_RATES:], 0, np.inf))
    names = [f"{c}.k_{r}_per_s" for c in used for r in ("fast", "slow")]
    return dict(zip(names, (float(e) for e in err), strict=True))


def _fit_card(tmpl, t, g, runs, phase_fits, *, name, source):
    """Fit the card's model to the whole conductance trace (relative residuals)."""
    p = tmpl.sno
    used = list(dict.fromkeys(cond for cond, _ in runs))
    init_k = []
    for cond in used:
        init_k += [
            np.log(np.median([f.k1_per_s for f in phase_fits if f.condition == cond])),
            np.log(np.median([f.k2_per_s for f in phase_fits if f.condition == cond])),
        ]
    first = phase_fits[0]
    tgt = p.conditions[first.condition]
    a_f0 = abs(first.A1) / max(abs(tgt.target_fast - p.initial_fast), 1e-3)
    a_s0 = abs(first.A2) / max(abs(tgt.target_slow - p.initial_slow), 1e-3)
    amps0 = np.clip([a_f0, a_s0], 1e-3, 0.49)
    rho0 = amps0[0] * p.initial_fast + amps0[1] * p.initial_slow
    log_gp0 = np.log(g[0] / (1.0 - rho0))
    seg_t0 = np.array([t[idx[0] - 1] if idx[0] > 0 else t[idx[0]] for _, idx in runs])
    seg_cond = [used.index(cond) for cond, _ in runs]
    targets = np.array([[p.conditions[c].target_fast, p.conditions[c].target_slow] for c in used])

    def predict(x):
        k = np.exp(x[_RATES:]).reshape(-1, 2)
        xf, xs = p.initial_fast, p.initial_slow
        rho = np.empty_like(g)
        for (_, idx), ts, ci in zip(runs, seg_t0, seg_cond, strict=True):
            dt = t[idx] - ts
            tf, tsl = targets[ci]
            # the card's own kinetics (sno.relax's per-reservoir law), on the phase's times
            xf_t = relax_reservoir(xf, tf, k[ci, 0], dt)
            xs_t = relax_reservoir(xs, tsl, k[ci, 1], dt)
            rho[idx] = x[0] * xf_t + x[1] * xs_t
            xf, xs = xf_t[-1], xs_t[-1]
        return np.exp(x[2]) * (1.0 - rho)

    def residual(x):
        return predict(x) / g - 1.0  # relative: measurement noise scales with G

    span = float(t[-1] - t[0])
    k_lo, k_hi = np.log(1e-3 / span), np.log(1e3 / float(np.min(np.diff(t))))
    lo = np.r_[0.0, 0.0, log_gp0 - 1.0, np.full(len(init_k), k_lo)]
    hi = np.r_[1.0, 1.0, log_gp0 + 1.0, np.full(len(init_k), k_hi)]
    x0 = np.r_[amps0, log_gp0, init_k]
    tmpl_k = [
        np.log(getattr(p.conditions[c], f"k_{r}_per_s")) for c in used for r in ("fast", "slow")
    ]
    starts = [x0, _swapped(x0), np.r_[p.amp_fast, p.amp_slow, log_gp0, tmpl_k]]
    sol, trial = None, None
    for start in starts:
        trial = least_squares(
            residual,
            x0=np.clip(start, lo + 1e-9, hi - 1e-9),
            bounds=(lo, hi),
            x_scale="jac",
            xtol=1e-12,
            ftol=1e-12,
            max_nfev=5000,
        )
        if (
            trial.status >= 1
            and np.all(np.isfinite(trial.x))
            and (sol is None or trial.cost < sol.cost)
        ):
            sol = trial
    if sol is None:
        raise DataError(f"the whole-trace fit did not converge ({trial.message})", source=source)
    rate_err = _relative_rate_errors(sol, used)
    stim = used.index(p.stimulus) if p.stimulus in used else 0
    if sol.x[_RATES + 2 * stim] < sol.x[_RATES + 2 * stim + 1] and _reservoirs_symmetric(p):
        sol.x = _swapped(sol.x)  # the same fit with the labels swapped: "fast" is the faster
        rate_err = {
            f"{c}.k_{r}_per_s": rate_err[f"{c}.k_{o}_per_s"]
            for c in used
            for r, o in (("fast", "slow"), ("slow", "fast"))
        }
    rel = g / g[0]
    r2 = 1.0 - float(np.sum((predict(sol.x) / g[0] - rel) ** 2)) / float(
        np.sum((rel - rel.mean()) ** 2)
    )
    if r2 < MIN_WHOLE_TRACE_R2:
        raise DataError(
            f"the data do not follow the template's two-reservoir kinetics (whole-trace "
            f"R^2 = {r2:.3f} < {MIN_WHOLE_TRACE_R2}); check the conditions and their targets "
            f"in the template card",
            source=source,
        )
    a_f, a_s = (float(v) for v in sol.x[:2])
    if a_f + a_s >= 1:
        raise DataError(
            "the whole-trace fit gives amp_fast + amp_slow >= 1 (conductance would "
            "reach zero); the data do not fit the two-reservoir model",
            source=source,
        )
    k = np.exp(sol.x[_RATES:]).reshape(-1, 2)
    conditions = dict(p.conditions)
    for ci, cond in enumerate(used):
        conditions[cond] = SnoCondition(
            float(k[ci, 0]),
            float(k[ci, 1]),
            p.conditions[cond].target_fast,
            p.conditions[cond].target_slow,
        )
    sno = dataclasses.replace(
        p, g_pristine_S=float(np.exp(sol.x[2])), amp_fast=a_f, amp_slow=a_s, conditions=conditions
    )
    info = dataclasses.replace(
        tmpl.card,
        name=name,
        description=f"fitted by `xbar device fit` from {Path(source).name} (template {tmpl.name})",
    )
    card = card_from_mapping(
        to_mapping(dataclasses.replace(tmpl, card=info, sno=sno)), source=f"{name}.toml"
    )
    rms = float(np.sqrt(np.mean(sol.fun**2)))
    return card, rms, rate_err


def write_fit(result: FitResult, out_card: str | Path, *, data_name: str) -> tuple[Path, Path]:
    """Write the fitted card and ``<card>.fit.csv`` (one row per phase) beside it."""
    out_card = Path(out_card)
    out_card.parent.mkdir(parents=True, exist_ok=True)
    errors = ", ".join(f"{k} +-{100 * v:.2g}%" for k, v in result.rate_rel_errors.items())
    header = (
        f"Fitted by `xbar device fit` from {data_name}: these values are fits to that data,\n"
        f"not the shipped representative card. RMS relative residual of the conductance: "
        f"{result.rms_residual:.3g}.\nRelative standard errors of the rates: {errors}.\n"
        f"Per-phase double-exponential fits: {out_card.stem}.fit.csv"
    )
    out_card.write_text(dumps(to_mapping(result.card), header=header), encoding="utf-8")
    load_card(out_card)  # the written card must load as it is
    table = pd.DataFrame([dataclasses.asdict(f) for f in result.phases])
    fit_csv = out_card.with_name(out_card.stem + ".fit.csv")
    table.to_csv(fit_csv, index=False, float_format="%.10g")
    return out_card, fit_csv
