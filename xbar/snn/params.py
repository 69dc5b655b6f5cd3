"""Parameters of the Diehl & Cook network, as a frozen dataclass.

Defaults follow Diehl & Cook 2015 and the paper's Supp. III, with the values that
``docs/design.md`` records where the paper leaves them open ("Model values the paper
leaves open"), in SI units.  The input-dependent values are given for MNIST (784
inputs, pixels 0-255) and scaled by :meth:`NetworkParams.resolve` to any other input
count and intensity range; see ``docs/network.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from xbar import schema
from xbar.errors import ConfigError
from xbar.schema import param
from xbar.schemadoc import documented

#: The reference input count of the defaults (MNIST, 28 x 28).
REFERENCE_INPUTS = 784

#: Mean pixel intensity of MNIST as a fraction of full scale (33.79 / 255, the
#: 10,000 test images); the input gain default scales with it.
REFERENCE_FILL = 33.79 / 255.0


@documented
@dataclass(frozen=True)
class NetworkParams:
    """Neuron, synapse and presentation parameters (SI units): the ``[network]`` table.

    Every field's meaning, unit and allowed range live in its metadata
    (:func:`xbar.schema.spec`); ``docs/config-reference.md`` is generated from them.
    """

    n_exc: int = param(100, "Number of excitatory (and of inhibitory) neurons.", lo=1)
    dt_s: float = param(0.5e-3, "Time step.", unit="s", lo=0, lo_open=True)
    t_present_s: float = param(
        0.350, "Presentation time of one image.", unit="s", lo=0, lo_open=True
    )
    t_rest_s: float = param(0.150, "Rest between images, advanced in closed form.", unit="s", lo=0)
    max_rate_Hz: float = param(
        63.75,
        "Poisson rate of a pixel at the data set's maximum intensity (MNIST: 255/4 Hz).",
        unit="Hz",
        lo=0,
        lo_open=True,
    )
    boost_rate_Hz: float = param(
        31.875,
        "Rate added at maximum intensity each time an image is shown again (MNIST: 255/8 Hz).",
        unit="Hz",
        lo=0,
    )
    min_spikes: int = param(
        5, "Show an image again, boosted, while it drew fewer excitatory spikes than this.", lo=0
    )
    max_boosts: int = param(10, "At most this many boosted repetitions of one image.", lo=0)
    # excitatory neurons
    tau_exc_s: float = param(
        0.100, "Excitatory membrane time constant.", unit="s", lo=0, lo_open=True
    )
    e_rest_exc_V: float = param(-0.065, "Excitatory resting potential.", unit="V")
    e_exc_V: float = param(0.0, "Reversal potential of excitatory synapses, both layers.", unit="V")
    e_inh_exc_V: float = param(
        -0.100, "Reversal potential of inhibitory synapses onto excitatory neurons.", unit="V"
    )
    v_thresh_exc_V: float = param(-0.052, "Excitatory threshold before adaptation.", unit="V")
    v_reset_exc_V: float = param(-0.065, "Excitatory reset potential.", unit="V")
    t_ref_exc_s: float = param(
        0.005,
        "Excitatory refractory period; the membrane is clamped at reset.",
        unit="s",
        lo=0,
        lo_open=True,
    )
    tau_ge_s: float = param(
        0.001, "Excitatory conductance time constant, both layers.", unit="s", lo=0, lo_open=True
    )
    tau_gi_s: float = param(
        0.002, "Inhibitory conductance time constant, both layers.", unit="s", lo=0, lo_open=True
    )
    theta_plus_V: float = param(0.05e-3, "Adaptive threshold increment per spike.", unit="V", lo=0)
    tau_theta_s: float = param(
        1e4, "Adaptive threshold decay time constant (1e7 ms).", unit="s", lo=0, lo_open=True
    )
    # inhibitory neurons
    tau_inh_s: float = param(
        0.010, "Inhibitory membrane time constant.", unit="s", lo=0, lo_open=True
    )
    e_rest_inh_V: float = param(-0.060, "Inhibitory resting potential.", unit="V")
    e_inh_inh_V: float = param(
        -0.085,
        "Reversal potential of inhibitory synapses onto inhibitory neurons (none are connected).",
        unit="V",
    )
    v_thresh_inh_V: float = param(-0.040, "Inhibitory threshold.", unit="V")
    v_reset_inh_V: float = param(-0.045, "Inhibitory reset potential.", unit="V")
    t_ref_inh_s: float = param(0.002, "Inhibitory refractory period.", unit="s", lo=0, lo_open=True)
    # connections
    w_ei: float = param(
        10.4,
        "Excitatory -> inhibitory weight (one-to-one), in units of the leak conductance.",
        lo=0,
    )
    w_ie: float = param(17.0, "Inhibitory -> every other excitatory weight.", lo=0)
    w_init_scale: float = param(
        0.3, "Initial input weights are ``(U[0,1) + w_init_offset) * w_init_scale``.", lo=0
    )
    w_init_offset: float = param(0.01, "See ``w_init_scale``.", lo=0)
    column_total: float | None = param(
        None,
        "Sum each excitatory neuron's input weights are normalised to before each "
        "training image; left out: 0.1 per input.",
        lo=0,
        lo_open=True,
        default_text="78 × n_inputs / 784",
    )
    input_gain: float | None = param(
        None,
        "Conductance per unit weight at an input spike; left out, it is chosen so that a "
        "normalised column delivers the same mean drive per image as at 784 MNIST inputs "
        "(mean_fill: the data's mean intensity over its maximum; 1 on MNIST).",
        lo=0,
        lo_open=True,
        default_text="(784 / n_inputs) × (33.79/255 / mean_fill)",
    )
    normalise: bool = param(True, "Normalise the input weight columns before each training image.")

    def check(self) -> list[tuple[str, str]]:
        """Rules that tie fields together, as ``(field, message)`` problems (see xbar.schema)."""
        problems = []
        steps = self.t_present_s / self.dt_s
        if steps > 1e9:
            problems.append(
                (
                    "t_present_s",
                    f"t_present_s / dt_s = {steps:.3g} steps a presentation; at most 1e9",
                )
            )
        if self.max_rate_Hz * self.dt_s > 0.5:
            p_spike = self.max_rate_Hz * self.dt_s
            problems.append(
                (
                    "max_rate_Hz",
                    "max_rate_Hz * dt_s must be <= 0.5 (at most one "
                    f"spike per step; got {p_spike:g})",
                )
            )
        for layer in ("exc", "inh"):
            reset, thresh = f"v_reset_{layer}_V", f"v_thresh_{layer}_V"
            if not getattr(self, reset) < getattr(self, thresh):
                problems.append(
                    (
                        reset,
                        f"{reset} must be below {thresh} "
                        f"(got {getattr(self, reset)} >= {getattr(self, thresh)})",
                    )
                )
        return problems

    def validate(self, source: str | None = None) -> None:
        """Raise :class:`ConfigError` naming the first field (``network.<name>``) out of range."""
        schema.validate(self, source=source, prefix="network", error=ConfigError)

    @property
    def n_steps(self) -> int:
        """Time steps per presentation."""
        return int(round(self.t_present_s / self.dt_s))

    def resolve(self, n_inputs: int, mean_fill: float | None = None) -> NetworkParams:
        """These parameters with the input-dependent ``None`` defaults filled in.

        Parameters
        ----------
        n_inputs
            Number of inputs (pixels).
        mean_fill
            Mean pixel intensity of the data as a fraction of its maximum; ``None``
            takes MNIST's (:data:`REFERENCE_FILL`).
        """
        if mean_fill is not None and not 0 < mean_fill <= 1:
            raise ConfigError(f"mean_fill must be in (0, 1] (got {mean_fill})", field="mean_fill")
        if n_inputs < 1:
            raise ConfigError(f"n_inputs must be >= 1 (got {n_inputs})", field="n_inputs")
        total = self.column_total
        if total is None:
            total = 78.0 * n_inputs / REFERENCE_INPUTS
        gain = self.input_gain
        if gain is None:
            fill = REFERENCE_FILL if mean_fill is None else mean_fill
            gain = REFERENCE_INPUTS / n_inputs * (REFERENCE_FILL / fill)
        return dataclasses.replace(self, column_total=float(total), input_gain=float(gain))

    @classmethod
    def from_dict(cls, values: dict, *, source: str | None = None) -> NetworkParams:
        """Build and validate from a ``[network]`` table (unknown keys get a close-match hint)."""
        return schema.build(
            cls, values, source=source or "<network>", prefix="network", error=ConfigError
        )
