"""The Diehl & Cook network: training image by image, batched inference.

Topology: Poisson inputs -> (plastic weights) -> excitatory LIF with adaptive
threshold -> one-to-one -> inhibitory LIF -> every other excitatory neuron.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from xbar.errors import ConfigError, DataError
from xbar.learning import asp as A
from xbar.learning.rules import RuleParams, kernel_rule
from xbar.learning.terms import NetworkTerms
from xbar.snn import kernels as K
from xbar.snn.encoding import poisson_events, poisson_events_batch, rates_Hz
from xbar.snn.params import NetworkParams
from xbar.snn.synapses import IdealWeights, WeightStore


def neuron_constants(p: NetworkParams) -> np.ndarray:
    """Pack resolved network parameters into the compiled loop's constant vector."""
    if p.input_gain is None:
        raise ConfigError("parameters must be resolved for an input count first (resolve())")
    nc = np.zeros(K.N_NC)
    nc[K.DT] = p.dt_s
    nc[K.TAU_E], nc[K.EREST_E], nc[K.EEXC_E], nc[K.EINH_E] = (
        p.tau_exc_s,
        p.e_rest_exc_V,
        p.e_exc_V,
        p.e_inh_exc_V,
    )
    nc[K.VTH_E], nc[K.VRESET_E] = p.v_thresh_exc_V, p.v_reset_exc_V
    nc[K.REF_E] = round(p.t_ref_exc_s / p.dt_s)
    nc[K.TAU_GE], nc[K.TAU_GI] = p.tau_ge_s, p.tau_gi_s
    nc[K.THETA_PLUS], nc[K.TAU_THETA] = p.theta_plus_V, p.tau_theta_s
    nc[K.TAU_I], nc[K.EREST_I], nc[K.EEXC_I], nc[K.EINH_I] = (
        p.tau_inh_s,
        p.e_rest_inh_V,
        p.e_exc_V,
        p.e_inh_inh_V,
    )
    nc[K.VTH_I], nc[K.VRESET_I] = p.v_thresh_inh_V, p.v_reset_inh_V
    nc[K.REF_I] = round(p.t_ref_inh_s / p.dt_s)
    nc[K.W_EI], nc[K.W_IE], nc[K.GAIN] = p.w_ei, p.w_ie, p.input_gain
    return nc


def rule_constants(
    rule: RuleParams | None, p: NetworkParams, n_inputs: int
) -> tuple[int, np.ndarray]:
    """The compiled loop's rule code and constant vector for ``rule``
    (:func:`xbar.learning.rules.kernel_rule` with this network's terms).

    Parameters
    ----------
    rule
        The rule's parameters, or ``None`` for no learning.
    p
        Resolved network parameters (``column_total`` set).
    n_inputs
        Number of inputs.
    """
    net = NetworkTerms(
        w_flat=p.column_total / n_inputs, v_th_rel_V=p.v_thresh_exc_V - p.e_rest_exc_V
    )
    return kernel_rule(rule, net)


@dataclass
class NetworkState:
    """Mutable state of the neurons and traces (arrays of the excitatory/input size).

    ``pre_last`` is each input's last spike step (the set-to-1 pre traces follow
    from it).  ``pre_acc`` is an accumulating pre trace (``+= 1`` at a pre spike)
    as it was at step ``pre_acc_step`` (it is decayed when next read).  Steps count
    presentations and rests alike.  What the rule-dependent traces hold:

    ==========  ============================  ==============================  ===================
    rule        ``post1`` (per neuron)        ``post2`` (per neuron)          ``pre_acc``
    ==========  ============================  ==============================  ===================
    stdp        depression trace, set to 1    potentiation trace, set to 1    unused
                at a post spike,              at a post spike,
                ``tau_post1_s``               ``tau_post2_s``
    powerlaw    unused                        unused                          ``x_pre``,
                                                                              ``tau_pre_s``
    asp         ``Post``, ``+= 1`` at a post  the slow recency trace, ``+=    ``Pre_acc``,
                spike, ``tau_post_s``         1`` at a post spike,            ``tau_acc_s``
                                              ``tau_recency_s`` (kept only
                                              with ``recency = "slow"``)
    none        unused                        unused                          unused
    ==========  ============================  ==============================  ===================
    """

    v_e: np.ndarray
    ge_e: np.ndarray
    gi_e: np.ndarray
    theta: np.ndarray
    last_e: np.ndarray
    v_i: np.ndarray
    ge_i: np.ndarray
    gi_i: np.ndarray
    last_i: np.ndarray
    post1: np.ndarray
    post2: np.ndarray
    pre_last: np.ndarray
    pre_acc: np.ndarray
    pre_acc_step: np.ndarray
    step: int = 0

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The state arrays in the order the compiled loop takes them (``v_e`` ...
        ``pre_acc_step``: the fields' order)."""
        return tuple(getattr(self, f.name) for f in fields(self) if f.name != "step")

    @classmethod
    def rested(cls, p: NetworkParams, n_inputs: int) -> NetworkState:
        """All neurons at rest, no spikes, zero traces and thresholds."""
        n = p.n_exc
        return cls(
            v_e=np.full(n, p.e_rest_exc_V),
            ge_e=np.zeros(n),
            gi_e=np.zeros(n),
            theta=np.zeros(n),
            last_e=np.full(n, K.NEVER, dtype=np.int64),
            v_i=np.full(n, p.e_rest_inh_V),
            ge_i=np.zeros(n),
            gi_i=np.zeros(n),
            last_i=np.full(n, K.NEVER, dtype=np.int64),
            post1=np.zeros(n),
            post2=np.zeros(n),
            pre_last=np.full(n_inputs, K.NEVER, dtype=np.int64),
            pre_acc=np.zeros(n_inputs),
            pre_acc_step=np.zeros(n_inputs, dtype=np.int64),
        )


class Network:
    """A Diehl & Cook network with one learning rule.

    Parameters
    ----------
    params
        Network parameters (input-dependent defaults are resolved here).
    n_inputs
        Number of input neurons (pixels).
    max_intensity
        The pixel value that maps to ``params.max_rate_Hz``.
    rule
        Learning rule parameters, or ``None`` for a frozen network.
    rng
        Random generator for the initial weights (keyword-only).
    store
        Weight store; default: :meth:`IdealWeights.random`.
    mean_fill
        Mean intensity of the data over ``max_intensity``, for the input-gain
        default (:meth:`NetworkParams.resolve`); ``None``: MNIST's.
    """

    def __init__(
        self,
        params: NetworkParams,
        n_inputs: int,
        max_intensity: float,
        rule: RuleParams | None,
        *,
        rng: np.random.Generator,
        store: WeightStore | None = None,
        mean_fill: float | None = None,
    ) -> None:
        params.validate()
        if not max_intensity > 0:
            raise DataError(
                f"max_intensity must be > 0 (got {max_intensity})", field="max_intensity"
            )
        self.params = params.resolve(n_inputs, mean_fill)
        self.n_inputs = int(n_inputs)
        self.max_intensity = float(max_intensity)
        self.rule = rule
        w_max = getattr(rule, "w_max", 1.0)
        if store is None:
            store = IdealWeights.random(
                n_inputs,
                self.params.n_exc,
                scale=self.params.w_init_scale,
                offset=self.params.w_init_offset,
                w_max=w_max,
                rng=rng,
            )
        if not isinstance(store, WeightStore):
            raise ConfigError(
                f"store {type(store).__name__} does not implement WeightStore "
                "(n_inputs, n_outputs, forward, update, decay, normalise, "
                "weights)"
            )
        # the compiled loop serves any store that offers it (a capability, not a type)
        self._compiled = callable(getattr(store, "kernel_state", None))
        if (store.n_inputs, store.n_outputs) != (n_inputs, self.params.n_exc):
            raise ConfigError(
                f"store is {store.n_inputs}x{store.n_outputs}, network needs "
                f"{n_inputs}x{self.params.n_exc}"
            )
        self.store = store
        self.state = NetworkState.rested(self.params, n_inputs)
        self._nc = neuron_constants(self.params)
        self._rule_code, self._rc = rule_constants(rule, self.params, n_inputs)
        n = self.params.n_exc
        self._post_start = np.zeros(n)
        self._pre_active = np.zeros(n_inputs, dtype=np.bool_)
        self._leak = np.zeros(n)
        self._no_rows = np.zeros((0, n))
        #: Training images presented so far (a boosted repetition is the same image).
        self.images_trained = 0

    # -- helpers ------------------------------------------------------------------------------
    def _check_images(self, images: np.ndarray) -> np.ndarray:
        images = np.asarray(images, dtype=np.float64)
        if images.ndim == 1:
            images = images[None, :]
        if images.ndim != 2 or images.shape[1] != self.n_inputs:
            raise DataError(
                f"images must be (n, {self.n_inputs}) (got shape {images.shape})", field="images"
            )
        return images

    def _rates(self, images: np.ndarray, boost: int) -> np.ndarray:
        p = self.params
        return rates_Hz(images, self.max_intensity, p.max_rate_Hz + boost * p.boost_rate_Hz)

    # -- training -----------------------------------------------------------------------------
    def _present(self, ptr, inp, counts, learn, rest_steps) -> None:
        """One presentation (columns normalised first when learning) and the rest after it."""
        p = self.params
        s = self.state
        store = self.store
        t0_s = s.step * p.dt_s
        if self._compiled:
            store.begin_image(t0_s, learn=learn, image=self.images_trained)
            if learn and p.normalise:
                store.normalise(p.column_total, t_s=t0_s)
            ks = store.kernel_state()
            n = 0
            while n < p.n_steps:
                n = K.run_image(
                    ks.w,
                    ptr,
                    inp,
                    n,
                    p.n_steps,
                    s.step,
                    self._nc,
                    self._rule_code,
                    self._rc,
                    learn,
                    True,
                    *s.arrays(),
                    counts,
                    self._post_start,
                    self._pre_active,
                    ks.device,
                    ks.syn,
                )
                if n < p.n_steps:
                    store.resume((s.step + n) * p.dt_s)
                    ks = store.kernel_state()
            s.step += p.n_steps
            self._rest(learn)
        else:
            from xbar.snn import reference as R

            if learn and p.normalise:
                store.normalise(p.column_total, t_s=t0_s)
            R.run_image(
                store,
                ptr,
                inp,
                p.n_steps,
                s.step,
                self._nc,
                self._rule_code,
                self._rc,
                learn,
                True,
                s,
                counts,
            )
            s.step += p.n_steps
            self._rest(learn)
        s.step += rest_steps

    def _rest(self, learn: bool) -> None:
        """The rest after a presentation: the neurons in closed form, ASP's decay phase
        through the store."""
        p = self.params
        s = self.state
        if learn:
            K.rest_leak_exponents(
                self._rule_code, self._rc, s.post1, s.post2, s.theta, p.t_rest_s, self._leak
            )
            if self._leak.any():
                self.store.decay(
                    p.t_rest_s, self._leak, w_base=float(self._rc[A.RC_W_BASE]), t_s=s.step * p.dt_s
                )
        K.rest(
            self._no_rows,
            p.t_rest_s,
            self._nc,
            self._rule_code,
            self._rc,
            learn,
            True,
            s.v_e,
            s.ge_e,
            s.gi_e,
            s.theta,
            s.v_i,
            s.ge_i,
            s.gi_i,
            s.post1,
            s.post2,
        )

    def train(
        self,
        images: np.ndarray,
        *,
        rng: np.random.Generator,
        progress: Callable[[int], None] | None = None,
    ) -> np.ndarray:
        """Present ``images`` one after another with learning on.

        Each image is shown for ``t_present_s`` (columns normalised first), then
        the network rests ``t_rest_s`` (closed form); while it drew fewer than
        ``min_spikes`` excitatory spikes it is shown again with the rate raised
        by ``boost_rate_Hz``.

        Returns
        -------
        numpy.ndarray
            ``(n_images, n_exc)`` spike counts of each image's last presentation.
        """
        images = self._check_images(images)
        p = self.params
        n_steps = p.n_steps
        rest_steps = int(round(p.t_rest_s / p.dt_s))
        learn = self.rule is not None
        out = np.zeros((images.shape[0], p.n_exc), dtype=np.int64)
        counts = np.zeros(p.n_exc, dtype=np.int64)
        for b in range(images.shape[0]):
            boost = 0
            while True:
                ptr, inp = poisson_events(self._rates(images[b], boost), n_steps, p.dt_s, rng=rng)
                self._present(ptr, inp, counts, learn, rest_steps)
                if counts.sum() >= p.min_spikes or boost >= p.max_boosts:
                    break
                boost += 1
            out[b] = counts
            self.images_trained += 1
            if progress is not None:
                progress(1)
        return out

    def train_events(self, events: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        """Present pre-drawn input events (one ``(ptr, inputs)`` per image) with learning on.

        Like :meth:`train` but with the Poisson draws given (e.g. to feed the same
        inputs to another simulator) and no boosted repetition.

        Returns
        -------
        numpy.ndarray
            ``(n_images, n_exc)`` spike counts.
        """
        p = self.params
        n_steps = p.n_steps
        rest_steps = int(round(p.t_rest_s / p.dt_s))
        learn = self.rule is not None
        out = np.zeros((len(events), p.n_exc), dtype=np.int64)
        counts = np.zeros(p.n_exc, dtype=np.int64)
        for b, (ptr, inp) in enumerate(events):
            ptr = np.asarray(ptr, dtype=np.int64)
            inp = np.asarray(inp, dtype=np.int64)
            if ptr.shape != (n_steps + 1,) or (
                inp.size and (inp.min() < 0 or inp.max() >= self.n_inputs)
            ):
                raise DataError(
                    f"events of image {b} do not fit {n_steps} steps and {self.n_inputs} inputs",
                    field="events",
                )
            self._present(ptr, inp, counts, learn, rest_steps)
            out[b] = counts
            self.images_trained += 1
        return out

    # -- inference ----------------------------------------------------------------------------
    def respond(
        self, images: np.ndarray, *, rng: np.random.Generator, batch_size: int = 1000
    ) -> np.ndarray:
        """Excitatory spike counts for ``images`` with learning and thresholds frozen.

        Images run independently and in parallel, each from rest; one with
        fewer than ``min_spikes`` spikes is run again with a boosted rate (as in
        training).

        Returns
        -------
        numpy.ndarray
            ``(n_images, n_exc)`` int64 spike counts.
        """
        images = self._check_images(images)
        if batch_size < 1:
            raise DataError(f"batch_size must be >= 1 (got {batch_size})", field="batch_size")
        return respond(
            self.store,
            self.state.theta.copy(),
            images,
            self.params,
            self.max_intensity,
            rng=rng,
            batch_size=batch_size,
            t_s=self.state.step * self.params.dt_s,
        )

    def weights(self) -> np.ndarray:
        """A copy of the input -> excitatory weights, ``(n_inputs, n_exc)``."""
        return self.store.weights()


def respond(
    store,
    theta: np.ndarray,
    images: np.ndarray,
    params: NetworkParams,
    max_intensity: float,
    *,
    rng: np.random.Generator,
    batch_size: int = 1000,
    t_s: float | None = None,
) -> np.ndarray:
    """Batched, frozen-network spike counts (see :meth:`Network.respond`).

    ``store`` is a :class:`WeightStore` (every read goes through it: a device
    crossbar's IR drop, read noise and ADC act on these reads) or, for a quick look at
    a weight matrix, an ``(n_inputs, n_exc)`` array (read ideally).  ``t_s`` is the
    time of the reads on the store's clock (``None``: the store's present time).
    """
    p = params
    nc = neuron_constants(p)
    if isinstance(store, np.ndarray):
        store = IdealWeights(store, w_max=max(1.0, float(np.max(store, initial=0.0))))
    if callable(getattr(store, "kernel_state", None)):
        store.begin_image(t_s, learn=False)
        ks = store.kernel_state()
        infer = K.infer_serial if ks.random_reads else K.infer_batch
    else:
        ks = None
    n = images.shape[0]
    out = np.zeros((n, p.n_exc), dtype=np.int64)
    todo = np.arange(n)
    boost = 0
    while todo.size:
        rate_max = p.max_rate_Hz + boost * p.boost_rate_Hz
        for lo in range(0, todo.size, batch_size):
            idx = todo[lo : lo + batch_size]
            rates = rates_Hz(images[idx], max_intensity, rate_max)
            ptr, inp = poisson_events_batch(rates, p.n_steps, p.dt_s, rng=rng)
            counts = np.zeros((idx.size, p.n_exc), dtype=np.int64)
            if ks is not None:
                infer(ks.w, ptr, inp, idx.size, p.n_steps, nc, theta, counts, ks.device, ks.syn)
            else:
                _respond_reference(store, ptr, inp, idx.size, p, nc, theta, counts)
            out[idx] = counts
        if boost >= p.max_boosts:
            break
        todo = todo[out[todo].sum(axis=1) < p.min_spikes]
        boost += 1
    return out


def _respond_reference(store, ptr, inp, n_images, p: NetworkParams, nc, theta, counts) -> None:
    """Inference through a store's Python interface only (:mod:`xbar.snn.reference`)."""
    from xbar.snn import reference as R

    c = np.zeros(p.n_exc, dtype=np.int64)
    for b in range(n_images):
        st = NetworkState.rested(p, store.n_inputs)
        st.theta[:] = theta
        lo = b * p.n_steps
        sub = ptr[lo : lo + p.n_steps + 1] - ptr[lo]
        R.run_image(
            store,
            sub,
            inp[ptr[lo] : ptr[lo + p.n_steps]],
            p.n_steps,
            0,
            nc,
            0,
            np.zeros(1),
            False,
            False,
            st,
            c,
        )
        counts[b] = c
