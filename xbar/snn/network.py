"""The Diehl & Cook network: training image by image, batched inference.

Topology: Poisson inputs -> (plastic weights) -> excitatory LIF with adaptive
threshold -> one-to-one -> inhibitory LIF -> every other excitatory neuron.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from xbar.errors import ConfigError, DataError
from xbar.learning import hooks
from xbar.learning.rules import RuleParams, kernel_rule
from xbar.learning.terms import NetworkTerms
from xbar.snn import kernels as K
from xbar.snn.encoding import poisson_events, poisson_events_batch, rates_Hz
from xbar.snn.neurons import Neurons, neuron_constants, rested_neurons
from xbar.snn.params import NetworkParams
from xbar.synapses.ideal import IdealWeights
from xbar.synapses.interface import WeightStore


def rule_constants(rule: RuleParams | None, p: NetworkParams, n_inputs: int) -> tuple[Any, Any]:
    """The compiled constants and the traces factory of ``rule`` in this network
    (:func:`xbar.learning.rules.kernel_rule` with the network's terms).

    Parameters
    ----------
    rule
        The rule's parameters, or ``None`` for no learning.
    p
        Resolved network parameters (``column_total`` set).
    n_inputs
        Number of inputs.

    Returns
    -------
    tuple
        ``(rc, traces)``: the rule's constants and ``traces(n_inputs, n_neurons)``.
    """
    net = NetworkTerms(
        w_flat=p.column_total / n_inputs, v_th_rel_V=p.v_thresh_exc_V - p.e_rest_exc_V
    )
    return kernel_rule(rule, net)


@dataclass
class NetworkState:
    """Mutable state of the network: the neurons, the rule's traces and the clock.

    Attributes
    ----------
    neurons
        The two populations (:class:`~xbar.snn.neurons.Neurons`).
    traces
        The learning rule's traces (a NamedTuple of its module: ``STDPTraces``,
        ``PowerLawTraces``, ``ASPTraces``; ``NoTraces`` without learning).
    step
        The network's clock in time steps (presentations and rests alike).
    """

    neurons: Neurons
    traces: Any
    step: int = 0

    @property
    def theta(self) -> np.ndarray:
        """The excitatory neurons' adaptive thresholds (V), ``(n_exc,)`` (live)."""
        return self.neurons.theta

    @classmethod
    def rested(cls, p: NetworkParams, n_inputs: int, traces=hooks.no_traces) -> NetworkState:
        """All neurons at rest, no spikes, thresholds zero, the traces ``traces(n_inputs,
        n_exc)`` makes (default: none)."""
        return cls(rested_neurons(p), traces(n_inputs, p.n_exc))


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
        Learning rule parameters, or ``None`` for a frozen network.  A rule record with
        ``network_overrides()`` sets those network values (ASP's ``homeostasis = "paper"``:
        the paper's adaptive threshold); ``self.params`` holds the values used.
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
            raise DataError(f"must be > 0 (got {max_intensity})", field="max_intensity")
        # a rule may bring network values of its own (ASP's paper homeostasis)
        overrides = rule.network_overrides() if hasattr(rule, "network_overrides") else {}
        if overrides:
            params = dataclasses.replace(params, **overrides)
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
        self._nc = neuron_constants(self.params)
        self._rc, traces = rule_constants(rule, self.params, n_inputs)
        self.state = NetworkState.rested(self.params, n_inputs, traces)
        self._scratch = K.new_scratch(n_inputs, self.params.n_exc)
        self._leak = np.zeros(self.params.n_exc)
        #: Training images presented so far (a boosted repetition is the same image).
        self.images_trained = 0

    # -- helpers ------------------------------------------------------------------------------
    def _check_images(self, images: np.ndarray) -> np.ndarray:
        return check_images(images, self.n_inputs)

    def _rates(self, images: np.ndarray, boost: int) -> np.ndarray:
        p = self.params
        return rates_Hz(images, self.max_intensity, p.max_rate_Hz + boost * p.boost_rate_Hz)

    # -- training -----------------------------------------------------------------------------
    def _present(self, ptr, inp, learn, rest_steps) -> np.ndarray:
        """One presentation (columns normalised first when learning) and the rest after it;
        returns the presentation's excitatory spike counts (live scratch)."""
        p = self.params
        s = self.state
        store = self.store
        t0_s = s.step * p.dt_s
        rc = self._rc if learn else hooks.NoRule()
        if self._compiled:
            store.begin_image(t0_s, learn=learn, image=self.images_trained)
            if learn and p.normalise:
                store.normalise(p.column_total, t_s=t0_s)
            n = 0
            while n < p.n_steps:
                n = K.run_image(
                    ptr,
                    inp,
                    n,
                    s.step,
                    self._nc,
                    rc,
                    s.traces,
                    s.neurons,
                    store.kernel_state(),
                    self._scratch,
                    learn,
                    True,
                )
                if n < p.n_steps:
                    store.resume((s.step + n) * p.dt_s)
        else:
            from xbar.snn import reference as R

            if learn and p.normalise:
                store.normalise(p.column_total, t_s=t0_s)
            R.run_image(
                store,
                ptr,
                inp,
                s.step,
                self._nc,
                rc,
                s,
                self._scratch.counts,
                learn,
                True,
                tally=self._scratch,
            )
        s.step += p.n_steps
        self._rest(learn)
        s.step += rest_steps
        return self._scratch.counts

    def _rest(self, learn: bool) -> None:
        """The rest after a presentation: the decay phase through the store, then the
        neurons and traces in closed form."""
        p = self.params
        s = self.state
        rc = self._rc if learn else hooks.NoRule()
        if learn and hooks.rest_leak(rc, s.traces, s.theta, p.t_rest_s, self._leak):
            base = hooks.decay_baseline(rc)
            tally = self._scratch
            self._distances(base, tally.dist_before)
            self.store.decay(p.t_rest_s, self._leak, w_base=base, t_s=s.step * p.dt_s)
            self._distances(base, tally.dist_after)
            K.tally_decay(tally, self._leak)
            hooks.forget(rc, s.theta, self._leak)
        K.rest(self._nc, rc, s.traces, s.neurons, p.t_rest_s, learn, True)

    def _distances(self, w_base: float, out: np.ndarray) -> None:
        """Each column's distance from ``w_base`` of the weights the network reads."""
        if self._compiled:
            from xbar.synapses import seam

            seam.pattern_distance(self.store.kernel_state(), w_base, out)
        else:
            out[:] = np.abs(self.store.weights() - w_base).sum(axis=0)

    def decay_tally(self, *, reset: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """What the decay phases did to each neuron's synapses since the tally was last reset
        (or since the network was built).

        Parameters
        ----------
        reset
            Zero the tally after reading it (e.g. at a task's start).

        Returns
        -------
        tuple of numpy.ndarray
            ``(exponent, removed)``, each ``(n_exc,)``: the decay exponent the neuron's
            synapses received, ``Lambda = sum of integral alpha / tau_leak dt`` over the decay
            phases (a presentation's acts on its silent inputs only), and the fraction of the
            pattern's distance from the baseline, ``sum_i |w_ij - w_base|``, that the decay
            phases removed, ``1 - prod(d_after / d_before)`` (on ideal weights, a rest's decay
            removes exactly ``1 - exp(-Lambda)``; a device's realised removal is its cells').
        """
        t = self._scratch
        out = t.lam_total.copy(), -np.expm1(t.log_keep)
        if reset:
            t.lam_total[:] = 0.0
            t.log_keep[:] = 0.0
        return out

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
        for b in range(images.shape[0]):
            boost = 0
            while True:
                ptr, inp = poisson_events(self._rates(images[b], boost), n_steps, p.dt_s, rng=rng)
                counts = self._present(ptr, inp, learn, rest_steps)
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
            out[b] = self._present(ptr, inp, learn, rest_steps)
            self.images_trained += 1
        return out

    # -- inference ----------------------------------------------------------------------------
    def respond(
        self,
        images: np.ndarray,
        *,
        rng: np.random.Generator,
        batch_size: int = 1000,
        on_batch: Callable | None = None,
    ) -> np.ndarray:
        """Excitatory spike counts for ``images`` with learning and thresholds frozen.

        Images run independently and in parallel, each from rest; one with
        fewer than ``min_spikes`` spikes is run again with a boosted rate (as in
        training).

        Parameters
        ----------
        images
            ``(n_images, n_inputs)`` pixel values in ``[0, max_intensity]`` (or one image).
        rng
            The generator of the input spikes.
        batch_size
            Images per compiled batch (>= 1).
        on_batch
            Called after each compiled batch as ``on_batch(idx, ptr, inp, counts)`` (see
            :func:`respond`).

        Returns
        -------
        numpy.ndarray
            ``(n_images, n_exc)`` int64 spike counts.

        Raises
        ------
        DataError
            Images of the wrong shape or not finite and >= 0, or a batch size below 1.
        """
        return respond(
            self.store,
            self.state.theta.copy(),
            images,
            self.params,
            self.max_intensity,
            rng=rng,
            batch_size=batch_size,
            t_s=self.state.step * self.params.dt_s,
            on_batch=on_batch,
        )

    def weights(self) -> np.ndarray:
        """A copy of the input -> excitatory weights, ``(n_inputs, n_exc)``."""
        return self.store.weights()


def check_images(images: np.ndarray, n_inputs: int) -> np.ndarray:
    """``images`` as a ``(n, n_inputs)`` float64 array (one image may be 1-D).

    Parameters
    ----------
    images
        Pixel values.
    n_inputs
        Pixels per image.

    Returns
    -------
    numpy.ndarray
        ``(n, n_inputs)`` float64.

    Raises
    ------
    DataError
        Another shape, or a value that is not finite and >= 0.
    """
    images = np.asarray(images, dtype=np.float64)
    if images.ndim == 1:
        images = images[None, :]
    if images.ndim != 2 or images.shape[1] != n_inputs:
        raise DataError(f"must be (n, {n_inputs}) (got shape {images.shape})", field="images")
    if not (np.isfinite(images).all() and (images >= 0).all()):
        raise DataError("must be finite and >= 0", field="images")
    return images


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
    on_batch: Callable | None = None,
) -> np.ndarray:
    """Batched, frozen-network spike counts (see :meth:`Network.respond`).

    Images run independently, each from rest (in parallel when the reads draw no random
    numbers); one with fewer than ``params.min_spikes`` spikes is run again with a boosted
    rate.

    Parameters
    ----------
    store
        A :class:`~xbar.synapses.WeightStore` (every read goes through it: a device
        crossbar's IR drop, read noise and ADC act on these reads) or, for a quick look at a
        weight matrix, an ``(n_inputs, n_exc)`` array (read ideally).
    theta
        ``(n_exc,)`` the excitatory neurons' adaptive thresholds, V (frozen).
    images
        ``(n_images, n_inputs)`` pixel values (or one image).
    params
        Network parameters resolved for the input count (:meth:`NetworkParams.resolve`).
    max_intensity
        The pixel value of the full input rate (> 0).
    rng
        The generator of the input spikes.
    batch_size
        Images per compiled batch (>= 1).
    t_s
        The time of the reads on the store's clock, s (``None``: the store's present time).
    on_batch
        Called after each compiled batch as ``on_batch(idx, ptr, inp, counts)``: the
        batch's image indices into ``images``, its input events (the layout of
        :func:`~xbar.snn.encoding.poisson_events`) and its spike counts.  An image shown
        again, boosted, comes again in a later batch; its last presentation is the one
        counted.

    Returns
    -------
    numpy.ndarray
        ``(n_images, n_exc)`` int64 spike counts.

    Raises
    ------
    DataError
        Images, thresholds, a batch size or an intensity that do not fit.
    ConfigError
        Unresolved parameters, or a store of another size.
    """
    if isinstance(store, np.ndarray):
        if store.ndim != 2:
            raise DataError(f"must be 2-D (got shape {store.shape})", field="store")
        store = IdealWeights(store, w_max=max(1.0, float(np.max(store, initial=0.0))))
    if not isinstance(store, WeightStore):
        raise ConfigError(f"store {type(store).__name__} does not implement WeightStore")
    if store.n_outputs != params.n_exc:
        raise ConfigError(
            f"store has {store.n_outputs} outputs, the network {params.n_exc} neurons",
            field="store",
        )
    images = check_images(images, store.n_inputs)
    theta = np.asarray(theta, dtype=np.float64)
    if theta.shape != (params.n_exc,) or not np.isfinite(theta).all():
        raise DataError(
            f"must be ({params.n_exc},) and finite (got shape {theta.shape})", field="theta"
        )
    if isinstance(batch_size, bool) or not isinstance(batch_size, int | np.integer):
        raise DataError(f"must be an integer (got {batch_size!r})", field="batch_size")
    if batch_size < 1:
        raise DataError(f"must be >= 1 (got {batch_size})", field="batch_size")
    if not (math.isfinite(max_intensity) and max_intensity > 0):
        raise DataError(f"must be > 0 (got {max_intensity})", field="max_intensity")
    p = params
    nc = neuron_constants(p)
    if callable(getattr(store, "kernel_state", None)):
        store.begin_image(t_s, learn=False)
        ks = store.kernel_state()
        infer = K.infer_serial if store.random_reads else K.infer_batch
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
                infer(ks, ptr, inp, idx.size, p.n_steps, nc, theta, counts)
            else:
                _respond_reference(store, ptr, inp, idx.size, p, nc, theta, counts)
            out[idx] = counts
            if on_batch is not None:
                on_batch(idx, ptr, inp, counts)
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
        st = NetworkState(rested_neurons(p, theta), hooks.no_traces(store.n_inputs, p.n_exc))
        lo = b * p.n_steps
        sub = ptr[lo : lo + p.n_steps + 1] - ptr[lo]
        R.run_image(
            store,
            sub,
            inp[ptr[lo] : ptr[lo + p.n_steps]],
            0,
            nc,
            hooks.NoRule(),
            st,
            c,
            False,
            False,
        )
        counts[b] = c
