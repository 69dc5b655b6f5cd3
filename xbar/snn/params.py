"""Parameters of the Diehl & Cook network, as a frozen dataclass.

Defaults follow Diehl & Cook 2015 and the paper's Supp. III, with the values that
``docs/design.md`` records where the paper leaves them open ("Model values the paper
leaves open"), in SI units.  The input-dependent values are given for MNIST (784
inputs, pixels 0-255) and scaled by :meth:`NetworkParams.resolve` to any other input
count and intensity range; see ``docs/network.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from xbar import schema
from xbar.errors import ConfigError
from xbar.schema import spec

#: The reference input count of the defaults (MNIST, 28 x 28).
REFERENCE_INPUTS = 784

#: Mean pixel intensity of MNIST as a fraction of full scale (33.79 / 255, the
#: 10,000 test images); the input gain default scales with it.
REFERENCE_FILL = 33.79 / 255.0


@dataclass(frozen=True)
class NetworkParams:
    """Neuron, synapse and presentation parameters (SI units): the ``[network]`` table.

    Every field's meaning, unit and allowed range live in its metadata
    (:func:`xbar.schema.spec`); ``docs/config-reference.md`` is generated from them.
    """

    n_exc: int = field(
        default=100,
        metadata=spec(
            "Number of excitatory (and of inhibitory) neurons.",
            lo=1,
        ),
    )
    dt_s: float = field(default=0.5e-3, metadata=spec("Time step.", unit="s", lo=0, lo_open=True))
    t_present_s: float = field(
        default=0.350,
        metadata=spec(
            "Presentation time of one image.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    t_rest_s: float = field(
        default=0.150,
        metadata=spec(
            "Rest between images, advanced in closed form.",
            unit="s",
            lo=0,
        ),
    )
    max_rate_Hz: float = field(
        default=63.75,
        metadata=spec(
            "Poisson rate of a pixel at the data set's maximum intensity (MNIST: 255/4 Hz).",
            unit="Hz",
            lo=0,
            lo_open=True,
        ),
    )
    boost_rate_Hz: float = field(
        default=31.875,
        metadata=spec(
            "Rate added at maximum intensity each time an image is shown again (MNIST: 255/8 Hz).",
            unit="Hz",
            lo=0,
        ),
    )
    min_spikes: int = field(
        default=5,
        metadata=spec(
            "Show an image again, boosted, while it drew fewer excitatory spikes than this.",
            lo=0,
        ),
    )
    max_boosts: int = field(
        default=10,
        metadata=spec(
            "At most this many boosted repetitions of one image.",
            lo=0,
        ),
    )
    # excitatory neurons
    tau_exc_s: float = field(
        default=0.100,
        metadata=spec(
            "Excitatory membrane time constant.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    e_rest_exc_V: float = field(
        default=-0.065,
        metadata=spec(
            "Excitatory resting potential.",
            unit="V",
        ),
    )
    e_exc_V: float = field(
        default=0.0,
        metadata=spec(
            "Reversal potential of excitatory synapses, both layers.",
            unit="V",
        ),
    )
    e_inh_exc_V: float = field(
        default=-0.100,
        metadata=spec(
            "Reversal potential of inhibitory synapses onto excitatory neurons.",
            unit="V",
        ),
    )
    v_thresh_exc_V: float = field(
        default=-0.052,
        metadata=spec(
            "Excitatory threshold before adaptation.",
            unit="V",
        ),
    )
    v_reset_exc_V: float = field(
        default=-0.065,
        metadata=spec(
            "Excitatory reset potential.",
            unit="V",
        ),
    )
    t_ref_exc_s: float = field(
        default=0.005,
        metadata=spec(
            "Excitatory refractory period; the membrane is clamped at reset.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    tau_ge_s: float = field(
        default=0.001,
        metadata=spec(
            "Excitatory conductance time constant, both layers.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    tau_gi_s: float = field(
        default=0.002,
        metadata=spec(
            "Inhibitory conductance time constant, both layers.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    theta_plus_V: float = field(
        default=0.05e-3,
        metadata=spec(
            "Adaptive threshold increment per spike.",
            unit="V",
            lo=0,
        ),
    )
    tau_theta_s: float = field(
        default=1e4,
        metadata=spec(
            "Adaptive threshold decay time constant (1e7 ms).",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    # inhibitory neurons
    tau_inh_s: float = field(
        default=0.010,
        metadata=spec(
            "Inhibitory membrane time constant.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    e_rest_inh_V: float = field(
        default=-0.060,
        metadata=spec(
            "Inhibitory resting potential.",
            unit="V",
        ),
    )
    e_inh_inh_V: float = field(
        default=-0.085,
        metadata=spec(
            "Reversal potential of inhibitory synapses onto inhibitory neurons "
            "(none are connected).",
            unit="V",
        ),
    )
    v_thresh_inh_V: float = field(default=-0.040, metadata=spec("Inhibitory threshold.", unit="V"))
    v_reset_inh_V: float = field(
        default=-0.045,
        metadata=spec(
            "Inhibitory reset potential.",
            unit="V",
        ),
    )
    t_ref_inh_s: float = field(
        default=0.002,
        metadata=spec(
            "Inhibitory refractory period.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    # connections
    w_ei: float = field(
        default=10.4,
        metadata=spec(
            "Excitatory -> inhibitory weight (one-to-one), in units of the leak conductance.",
            lo=0,
        ),
    )
    w_ie: float = field(
        default=17.0,
        metadata=spec(
            "Inhibitory -> every other excitatory weight.",
            lo=0,
        ),
    )
    w_init_scale: float = field(
        default=0.3,
        metadata=spec(
            "Initial input weights are ``(U[0,1) + w_init_offset) * w_init_scale``.",
            lo=0,
        ),
    )
    w_init_offset: float = field(default=0.01, metadata=spec("See ``w_init_scale``.", lo=0))
    column_total: float | None = field(
        default=None,
        metadata=spec(
            "Sum each excitatory neuron's input weights are normalised to before each "
            "training image; left out: 0.1 per input.",
            lo=0,
            lo_open=True,
            default_text="78 × n_inputs / 784",
        ),
    )
    input_gain: float | None = field(
        default=None,
        metadata=spec(
            "Conductance per unit weight at an input spike; left out, it is chosen so that a "
            "normalised column delivers the same mean drive per image as at 784 MNIST inputs "
            "(mean_fill: the data's mean intensity over its maximum; 1 on MNIST).",
            lo=0,
            lo_open=True,
            default_text="(784 / n_inputs) × (33.79/255 / mean_fill)",
        ),
    )
    normalise: bool = field(
        default=True,
        metadata=spec(
            "Normalise the input weight columns before each training image.",
        ),
    )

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
