"""The ``[synapses]`` table of an experiment config: which device crossbar holds the weights.

.. code-block:: toml

    [synapses]
    card = "sno_synapse"      # a shipped card's name, or a path relative to the config
    mapping = "reference"     # "reference" (one cell + a reference column) | "differential"
    read = "ideal"            # "ideal" (I = G^T V) | "nodal" (exact, with the wires below)
    r_wire_row = 2.5          # ohm per word-line segment (nodal read)
    r_wire_col = 2.5          # ohm per bit-line segment
    r_driver = 1.0            # ohm
    r_sense = 1.0             # ohm
    refresh = "image"         # when a nodal read's transfer matrix is recomputed
    programming = "open_loop" # "open_loop" | "verify"
    controller = "model"      # "model" (nominal card + what it applied) | "oracle"
    decay = "pulses"          # "pulses" (trains toward the relaxed state) | "commanded"

Every field is a :func:`xbar.schema.spec` record field (unit and range in its
metadata); :func:`synapse_config` validates the table, loads the card (it must
describe pulse-driven operation) and checks the mapping window, so a bad value
exits with status 2 naming ``synapses.<field>`` before any work starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from xbar.array.params import WireTable
from xbar.devices.cards import Card, load_card
from xbar.errors import CardError, ConfigError
from xbar.ranges import MAX_PULSES_PER_UPDATE, MAX_VOLTAGE_V
from xbar.schema import build, param
from xbar.schemadoc import documented
from xbar.synapses.layout import zero_weight_conductance


@documented
@dataclass(frozen=True, kw_only=True)
class SynapseConfig(WireTable):
    """A device crossbar as the input -> excitatory weight store (see the module notes). The
    topology and wire keys, first, are an array config's (WireTable); the nodal read uses them."""

    card: str = param(doc="Device card: a shipped card's name or a path to a TOML card.")
    mapping: str = param(
        "reference",
        "Weight -> conductance map: one cell per weight against a reference column at "
        "g_min ('reference', cols + 1 columns), or a G+/G- pair with G- at g_min "
        "('differential', 2 cols columns).",
        choices=("reference", "differential"),
    )
    read: str = param(
        "ideal",
        "How column currents are computed: the ideal read I = G^T V, or the exact nodal "
        "solution with the wire, driver and sense resistances below.",
        choices=("ideal", "nodal"),
    )
    refresh: str = param(
        "image",
        "When a nodal read's transfer matrix is recomputed from the conductances: at the "
        "start of every refresh_images-th training image ('image'), or after every "
        "update ('update': every read sees the present conductances exactly).",
        choices=("image", "update"),
    )
    refresh_images: int = param(
        1, "With refresh = 'image': recompute every this many images.", lo=1
    )
    dac_bits: int = param(
        0,
        "Resolution of the bias DAC (0: exact). Spikes drive a word line at v_read or 0, "
        "which any DAC represents exactly; the DAC rounds the analog SNO leak bias.",
        lo=0,
        hi=32,
    )
    adc_bits: int = param(0, "Resolution of the column ADC on every read (0: exact).", lo=0, hi=32)
    adc_full_scale: float = param(
        4.0,
        "ADC input range [0, adc_full_scale] of one read's column output, in weight units "
        "(the sum of the spiking rows' weights).",
        lo=0,
        lo_open=True,
    )
    tile_rows: int = param(
        0,
        "Rows (inputs) per physical array: the weight matrix is split over a grid of "
        "crossbars, each with its own wires, driver and sense resistances, reference "
        "column and read, and a neuron's input is the digital sum of its tiles' outputs "
        "(0, or at least the inputs: one array).",
        lo=0,
    )
    tile_cols: int = param(
        0,
        "Weight columns (neurons) per physical array; a tile's physical width is "
        "tile_cols + 1 (reference mapping) or 2 tile_cols (differential) (0, or at least "
        "the neurons: one array across).",
        lo=0,
    )
    calibrate: str = param(
        "none",
        "Per-column gain and offset calibration of each tile's read: known inputs drive "
        "the tile's rows, and each column's reads are fitted against the weights the "
        "controller believes it programmed; the fit corrects every later read digitally. "
        "'once' (when the store is built), 'every' (every calibrate_images training "
        "images, with a nodal refresh) or 'none'. Acts on a nodal read only: an ideal read "
        "has no periphery to calibrate.",
        choices=("none", "once", "every"),
    )
    calibrate_images: int = param(
        1, "With calibrate = 'every': calibrate every this many training images.", lo=1
    )
    normalise: str = param(
        "program",
        "Column normalisation (Diehl & Cook's fixed column sum): reprogram the cells so "
        "that each column's believed weights sum to the target ('program'), or set the "
        "column's digital gain after the ADC so that its effective weights do, no cell "
        "reprogrammed ('gain'; the rules then see the effective weights).",
        choices=("program", "gain"),
    )
    programming: str = param(
        "open_loop",
        "Programming: count pulses from the nominal card's response at the cell's present "
        "state ('open_loop'), or read - program - verify ('verify').",
        choices=("open_loop", "verify"),
    )
    controller: str = param(
        "model",
        "What the programming controller knows: the nominal card, each cell's initial state, "
        "the pulses it applied and the time, tracking a believed state per cell by the "
        "nominal kinetics ('model'); or each cell's true hidden state ('oracle', an upper "
        "bound no real controller reaches).",
        choices=("model", "oracle"),
    )
    decay: str = param(
        "pulses",
        "How a decay phase (ASP's forgetting) acts on the cells: 'pulses' -- per weight column "
        "one train of pulses toward the cells' relaxed state (SNO: undoping, the film's air "
        "recovery; RRAM, spin: depression), of one count for the whole column from the "
        "nominal card and what the controller applied, each cell answering by its own "
        "kinetics; 'commanded' -- each weight made to shrink by exactly exp(-lambda) toward "
        "the rule's baseline (an SNO card's gate leak regime, else pulses counted per cell): "
        "an idealisation.",
        choices=("pulses", "commanded"),
    )
    verify_tol: float = param(
        0.01, "Verify: stop when the read weight is this close to the target.", lo=0, lo_open=True
    )
    verify_iterations: int = param(5, "Verify: at most this many corrections per update.", lo=1)
    scheme: str = param(
        "none",
        "Write scheme: 'v_half' puts half the pulse amplitude on the half-selected cells of "
        "the programmed rows and column (write disturb); 'none' ignores them.",
        choices=("none", "v_half"),
    )
    pulse_amplitude_V: float = param(
        0.0,
        "Programming pulse amplitude (0: the card's [pulse] value).",
        unit="V",
        lo=0,
        hi=MAX_VOLTAGE_V,
    )
    pulse_width_s: float = param(
        0.0, "Programming pulse width (0: the card's [pulse] value).", unit="s", lo=0
    )
    normalise_tol: float = param(
        1e-3,
        "Column normalisation: a column whose weight sum is within this relative "
        "tolerance of the target is not reprogrammed (0: every column, every image).",
        lo=0,
    )
    max_pulses: int = param(
        100,
        "At most this many pulses per cell and update: near a bound the step of a "
        "saturating cell vanishes, and an open-loop count would grow without limit.",
        lo=1,
        hi=MAX_PULSES_PER_UPDATE,
    )
    read_width_s: float = param(
        1e-6, "Duration of one read pulse, for the read energy.", unit="s", lo=0, lo_open=True
    )
    g_min_S: float = param(
        0.0,
        "Lowest conductance the mapping uses (0: the card's; for RRAM and spin it is weight 0, "
        "where the cells relax to, and stays the card's).",
        unit="S",
        lo=0,
    )
    g_max_S: float = param(
        0.0,
        "Highest conductance the mapping uses (0: the card's; for SNO it is weight 0, the "
        "undoped cell, and stays the card's).",
        unit="S",
        lo=0,
    )
    record_pulses: bool = param(True, "Save every applied pulse to DIR/pulses.parquet.")
    compare_ideal: bool = param(
        False, "Also run every rule and seed on ideal synapses, for comparison."
    )
    d2d_sigma: float | None = param(
        None,
        "Device-to-device spread (relative sigma, normal) of the card's window and rate "
        "parameters (D2D_PATHS), replacing the card's own spreads; unset: the card's.",
        lo=0,
    )
    source: str = field(default="", init=False, compare=False)
    card_path: str = field(default="", init=False, compare=False)
    loaded_card: Card | None = field(default=None, init=False, compare=False, repr=False)

    @property
    def amplitude_V(self) -> float:
        """The programming amplitude used (after the card's default)."""
        return self.pulse_amplitude_V or self.card_record.pulse.amplitude_V

    @property
    def width_s(self) -> float:
        """The programming pulse width used (after the card's default)."""
        return self.pulse_width_s or self.card_record.pulse.width_s

    @property
    def card_record(self) -> Card:
        """The loaded card (with ``d2d_sigma`` applied)."""
        if self.loaded_card is None:
            card = load_card(self.card_path or self.card)
            if self.d2d_sigma is not None:
                card = with_d2d_sigma(card, self.d2d_sigma)
            object.__setattr__(self, "loaded_card", card)
        return self.loaded_card

    @property
    def card_name(self) -> str:
        """The card's own name (its ``[card] name``)."""
        return self.card_record.name

    def to_dict(self) -> dict[str, Any]:
        """The table as written to a resolved ``config.toml`` (card path made absolute)."""
        import dataclasses

        out = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.init and getattr(self, f.name) is not None
        }
        out["card"] = self.card_path or self.card
        return out


#: The parameters ``d2d_sigma`` spreads, per model: the conductance window and the rates of
#: change (those present in the card; an SNO card's pulse rates are its gate law's,
#: :func:`xbar.devices.sno.gate_law`, added by :func:`with_d2d_sigma`).
D2D_PATHS: dict[str, tuple[str, ...]] = {
    "sno": ("sno.g_pristine_S", "sno.gate.k_leak_per_s"),
    "rram": ("rram.g_min_S", "rram.g_max_S", "rram.dg_pot_S", "rram.dg_dep_S"),
    "spin": ("spin.g_p_S", "spin.g_ap_S", "spin.v_c_V"),
}


def with_d2d_sigma(card: Card, sigma: float) -> Card:
    """``card`` whose device-to-device spreads are ``sigma`` (normal) on :data:`D2D_PATHS`
    of its model (those not zero in the card) and an SNO card's pulse rates, and on nothing
    else."""
    import dataclasses

    from xbar.devices.cards import Spread, parameter_table

    table = parameter_table(card)
    paths = [p for p in D2D_PATHS.get(card.model, ()) if table.get(p, 0.0) != 0.0]
    if card.model == "sno" and card.sno.gate is not None:
        from xbar.devices.sno import gate_law

        law = gate_law(card)
        paths += sorted({law[w][f"k_{r}"] for w in law for r in ("fast", "slow")} - set(paths))
    spread = {p: Spread(sigma=float(sigma)) for p in paths}
    return dataclasses.replace(
        card, variability=dataclasses.replace(card.variability, spread=spread)
    )


def synapse_config(
    table: dict[str, Any], *, source: str | None, base_dir: Path | None
) -> SynapseConfig:
    """Validate a ``[synapses]`` table (see :class:`SynapseConfig`), load and check its card.

    Parameters
    ----------
    table
        The table as read from TOML.
    source
        The config file, for messages.
    base_dir
        The folder a relative card path is relative to (``None``: the working directory).

    Returns
    -------
    SynapseConfig
        The validated table, its card loaded.

    Raises
    ------
    ConfigError
        For an unknown field, a wrong type or range, a card that is missing or has no
        pulse-driven operation, a window outside the card's, or a read the card cannot
        support; the message names ``synapses.<field>``.
    """
    src = source or "<config>"
    cfg = build(SynapseConfig, table, source=src, prefix="synapses", error=ConfigError)
    ref = cfg.card
    candidate = (base_dir / ref) if base_dir is not None else Path(ref)
    looks_like_path = "/" in ref or ref.endswith(".toml")
    if looks_like_path and not candidate.is_file():
        raise ConfigError(
            f"card file not found: {candidate}", source=src, field="synapses.card", value=ref
        )
    path = str(candidate.resolve()) if looks_like_path else ref
    try:
        card = load_card(path)
    except CardError as exc:
        if exc.field is None and not looks_like_path:
            raise ConfigError(exc.message, source=src, field="synapses.card", value=ref) from None
        raise
    if cfg.d2d_sigma is not None:
        card = with_d2d_sigma(card, cfg.d2d_sigma)
    object.__setattr__(cfg, "source", src)
    object.__setattr__(cfg, "card_path", path)
    object.__setattr__(cfg, "loaded_card", card)
    _check_card(cfg, card, src)
    return cfg


def _check_card(cfg: SynapseConfig, card: Card, src: str) -> None:
    from xbar.devices import CellArray

    cells = CellArray.create(card, (1,), rng=0)
    try:
        cells.require_pulses()
    except CardError as exc:
        raise ConfigError(
            f"card {card.name!r} cannot be a synapse: its {exc.field} {exc.message}",
            source=src,
            field="synapses.card",
            value=cfg.card,
        ) from None
    if card.model == "sno" and not card.sno.rest_condition:
        raise ConfigError(
            f"card {card.name!r} names no rest condition: a synapse cell needs the regime it "
            "relaxes under between pulses (sno.rest_condition, e.g. 'hold')",
            source=src,
            field="synapses.card",
            value=cfg.card,
        )
    if card.pulse is None and not (cfg.pulse_amplitude_V and cfg.pulse_width_s):
        raise ConfigError(
            f"card {card.name!r} has no [pulse] table: give pulse_amplitude_V and pulse_width_s",
            source=src,
            field="synapses.pulse_amplitude_V",
        )
    if card.read.iv != "ohmic":
        raise ConfigError(
            f"card {card.name!r} has a nonlinear ({card.read.iv}) read law; synapse reads need "
            "an ohmic card (set read.iv = 'ohmic')",
            source=src,
            field="synapses.card",
            value=cfg.card,
        )
    lo, hi = cells.g_min_S, cells.g_max_S
    g_min = cfg.g_min_S or lo
    g_max = cfg.g_max_S or hi
    for name, g in (("g_min_S", g_min), ("g_max_S", g_max)):
        if not (lo * (1 - 1e-12) <= g <= hi * (1 + 1e-12)):
            raise ConfigError(
                f"must lie in the card's window [{lo:g}, {hi:g}] S (got {g:g})",
                source=src,
                field=f"synapses.{name}",
                value=g,
            )
    if not g_min < g_max:
        raise ConfigError(
            f"the mapping window is empty: g_min_S {g_min:g} S must be below g_max_S {g_max:g} S",
            source=src,
            field="synapses.g_min_S",
            value=g_min,
        )
    zero = zero_weight_conductance(card, lo, hi)
    at_top = zero == hi
    if (at_top and cfg.g_max_S and g_max < hi * (1 - 1e-12)) or (
        not at_top and cfg.g_min_S and g_min > lo * (1 + 1e-12)
    ):
        name = "g_max_S" if at_top else "g_min_S"
        raise ConfigError(
            f"would leave out the conductance of weight 0, {zero:g} S, where card "
            f"{card.name!r}'s cells relax to: relaxed cells would read as negative weights "
            f"(narrow the window at its other end, {'g_min_S' if at_top else 'g_max_S'})",
            source=src,
            field=f"synapses.{name}",
            value=g_max if at_top else g_min,
        )
    if cfg.tile_rows == 1:
        raise ConfigError(
            "a tile needs at least 2 rows (got 1; 0: one array)",
            source=src,
            field="synapses.tile_rows",
            value=1,
        )
    if cfg.read == "nodal":
        wires = (cfg.r_wire_row, cfg.r_wire_col, cfg.r_driver, cfg.r_sense)
        if not all(math.isfinite(r) for r in wires):
            raise ConfigError("resistances must be finite", source=src, field="synapses.r_wire_row")
