"""Parameters of the Diehl & Cook network, as a frozen dataclass.

Defaults are those of DESIGN.md (Diehl & Cook 2015; the paper's Supp. III), in
SI units.  The input-dependent values are given for MNIST (784 inputs, pixels
0-255) and scaled by :meth:`NetworkParams.resolve` to any other input count and
intensity range; see ``docs/network.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from xbar.errors import ConfigError

#: The reference input count of the defaults (MNIST, 28 x 28).
REFERENCE_INPUTS = 784

#: Mean pixel intensity of MNIST as a fraction of full scale (33.79 / 255, the
#: 10,000 test images); the input gain default scales with it.
REFERENCE_FILL = 33.79 / 255.0


@dataclass(frozen=True)
class NetworkParams:
    """Neuron, synapse and presentation parameters (SI units)."""

    n_exc: int = 100
    """Number of excitatory (and of inhibitory) neurons, >= 1."""
    dt_s: float = 0.5e-3
    """Time step (s)."""
    t_present_s: float = 0.350
    """Presentation time of one image (s)."""
    t_rest_s: float = 0.150
    """Rest between images, advanced in closed form (s)."""
    max_rate_Hz: float = 63.75
    """Poisson rate of a pixel at the data set's maximum intensity (MNIST: 255/4 Hz)."""
    boost_rate_Hz: float = 31.875
    """Rate added at maximum intensity each time an image is shown again (MNIST: 255/8 Hz)."""
    min_spikes: int = 5
    """Show an image again, boosted, while it drew fewer excitatory spikes than this."""
    max_boosts: int = 10
    """At most this many boosted repetitions of one image."""
    # excitatory neurons
    tau_exc_s: float = 0.100
    """Excitatory membrane time constant (s)."""
    e_rest_exc_V: float = -0.065
    """Excitatory resting potential (V)."""
    e_exc_V: float = 0.0
    """Reversal potential of excitatory synapses, both layers (V)."""
    e_inh_exc_V: float = -0.100
    """Reversal potential of inhibitory synapses onto excitatory neurons (V)."""
    v_thresh_exc_V: float = -0.052
    """Excitatory threshold before adaptation (V)."""
    v_reset_exc_V: float = -0.065
    """Excitatory reset potential (V)."""
    t_ref_exc_s: float = 0.005
    """Excitatory refractory period (s); the membrane is clamped at reset."""
    tau_ge_s: float = 0.001
    """Excitatory conductance time constant, both layers (s)."""
    tau_gi_s: float = 0.002
    """Inhibitory conductance time constant, both layers (s)."""
    theta_plus_V: float = 0.05e-3
    """Adaptive threshold increment per spike (V)."""
    tau_theta_s: float = 1e4
    """Adaptive threshold decay time constant (s) (1e7 ms)."""
    # inhibitory neurons
    tau_inh_s: float = 0.010
    """Inhibitory membrane time constant (s)."""
    e_rest_inh_V: float = -0.060
    """Inhibitory resting potential (V)."""
    e_inh_inh_V: float = -0.085
    """Reversal potential of inhibitory synapses onto inhibitory neurons (V) (none are connected)."""
    v_thresh_inh_V: float = -0.040
    """Inhibitory threshold (V)."""
    v_reset_inh_V: float = -0.045
    """Inhibitory reset potential (V)."""
    t_ref_inh_s: float = 0.002
    """Inhibitory refractory period (s)."""
    # connections
    w_ei: float = 10.4
    """Excitatory -> inhibitory weight (one-to-one), in units of the leak conductance."""
    w_ie: float = 17.0
    """Inhibitory -> every other excitatory weight."""
    w_init_scale: float = 0.3
    """Initial input weights are ``(U[0,1) + w_init_offset) * w_init_scale``."""
    w_init_offset: float = 0.01
    """See ``w_init_scale``."""
    column_total: float | None = None
    """Sum each excitatory neuron's input weights are normalised to before each
    training image; ``None``: ``78 * n_inputs / 784`` (0.1 per input)."""
    input_gain: float | None = None
    """Conductance per unit weight at an input spike; ``None``:
    ``(784 / n_inputs) * (REFERENCE_FILL / mean_fill)``, so that a normalised
    column delivers the same mean drive per image as at 784 MNIST inputs
    (``mean_fill``: the data's mean intensity over its maximum; 1 on MNIST)."""
    normalise: bool = True
    """Normalise the input weight columns before each training image."""

    def validate(self, source: str | None = None) -> None:
        """Raise :class:`ConfigError` naming the first out-of-range field."""
        positive = ["dt_s", "t_present_s", "max_rate_Hz", "tau_exc_s", "t_ref_exc_s",
                    "tau_ge_s", "tau_gi_s", "tau_theta_s", "tau_inh_s", "t_ref_inh_s"]
        for f in positive:
            if not 0 < getattr(self, f) < math.inf:
                raise ConfigError(f"must be > 0 and finite (got {getattr(self, f)})",
                                  source=source, field=f"network.{f}", value=getattr(self, f))
        nonneg = ["t_rest_s", "boost_rate_Hz", "theta_plus_V", "w_ei", "w_ie", "w_init_scale",
                  "w_init_offset"]
        for f in nonneg:
            if not 0 <= getattr(self, f) < math.inf:
                raise ConfigError(f"must be >= 0 and finite (got {getattr(self, f)})",
                                  source=source, field=f"network.{f}", value=getattr(self, f))
        steps = self.t_present_s / self.dt_s
        if steps > 1e9:
            raise ConfigError(f"t_present_s / dt_s = {steps:.3g} steps a presentation; at most "
                              "1e9", source=source, field="network.t_present_s",
                              value=self.t_present_s)
        for f in ("n_exc", "min_spikes", "max_boosts"):
            v = getattr(self, f)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < (1 if f == "n_exc" else 0):
                raise ConfigError(f"must be an integer >= {1 if f == 'n_exc' else 0} (got {v!r})",
                                  source=source, field=f"network.{f}", value=v)
        for f in ("column_total", "input_gain"):
            v = getattr(self, f)
            if v is not None and not v > 0:
                raise ConfigError(f"must be > 0 or omitted (got {v})", source=source,
                                  field=f"network.{f}", value=v)
        if self.max_rate_Hz * self.dt_s > 0.5:
            raise ConfigError("max_rate_Hz * dt_s must be <= 0.5 (at most one spike per step)",
                              source=source, field="network.max_rate_Hz", value=self.max_rate_Hz)
        if not self.v_reset_exc_V < self.v_thresh_exc_V:
            raise ConfigError("v_reset_exc_V must be below v_thresh_exc_V", source=source,
                              field="network.v_reset_exc_V", value=self.v_reset_exc_V)
        if not self.v_reset_inh_V < self.v_thresh_inh_V:
            raise ConfigError("v_reset_inh_V must be below v_thresh_inh_V", source=source,
                              field="network.v_reset_inh_V", value=self.v_reset_inh_V)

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
        """Build and validate from a config table, rejecting unknown keys with a hint."""
        import difflib

        fields = {f.name for f in dataclasses.fields(cls)}
        for key in values:
            if key not in fields:
                hint = difflib.get_close_matches(key, fields, n=1)
                raise ConfigError(
                    "unknown field" + (f" (did you mean {hint[0]!r}?)" if hint else ""),
                    source=source, field=f"network.{key}", value=values[key])
        params = cls(**values)
        params.validate(source)
        return params
