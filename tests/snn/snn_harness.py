"""Hand-built runs of the compiled network kernel for the unit tests."""

from __future__ import annotations

import numpy as np

from xbar.learning import hooks
from xbar.snn import kernels as K
from xbar.snn.network import NetworkState, rule_constants
from xbar.snn.neurons import neuron_constants
from xbar.snn.params import NetworkParams
from xbar.synapses import IdealWeights, seam
from xbar.synapses.ideal import IdealState


def events(n_steps: int, spikes: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """CSR events from ``(step, input)`` pairs."""
    spikes = sorted(spikes)
    ptr = np.zeros(n_steps + 1, dtype=np.int64)
    for s, _ in spikes:
        ptr[s + 1] += 1
    ptr = np.cumsum(ptr)
    inp = np.array([i for _, i in spikes], dtype=np.int64)
    return ptr, inp


class Proxy:
    """A store without the compiled capability (as a custom store may be) that counts calls."""

    def __init__(self, inner: IdealWeights):
        self.inner = inner
        self.n_inputs, self.n_outputs = inner.n_inputs, inner.n_outputs
        self.calls = {"forward": 0, "update": 0, "decay": 0, "normalise": 0, "weights": 0}

    def forward(self, spikes):
        self.calls["forward"] += 1
        return self.inner.forward(spikes)

    def update(self, dw, *, t_s=0.0):
        self.calls["update"] += 1
        self.inner.update(dw, t_s=t_s)

    def decay(self, duration_s, leak, *, w_base, rows=None, t_s=0.0):
        self.calls["decay"] += 1
        self.inner.decay(duration_s, leak, w_base=w_base, rows=rows, t_s=t_s)

    def normalise(self, total, *, t_s=0.0):
        self.calls["normalise"] += 1
        self.inner.normalise(total, t_s=t_s)

    def weights(self):
        self.calls["weights"] += 1
        return self.inner.weights()


class Hand:
    """A network with hand-set weights and state, stepped through the real kernel."""

    def __init__(
        self,
        w,
        params: NetworkParams | None = None,
        rule=None,
        learn=False,
        adapt=True,
        gain: float = 1.0,
    ):
        self.w = np.ascontiguousarray(np.asarray(w, dtype=np.float64))
        n_in, n_exc = self.w.shape
        p = (params or NetworkParams(n_exc=n_exc)).resolve(n_in)
        if p.n_exc != n_exc:
            raise ValueError("n_exc mismatch")
        if params is None or params.input_gain is None:
            import dataclasses

            p = dataclasses.replace(p, input_gain=gain)
        self.p = p
        self.nc = neuron_constants(p)
        self.rc, traces = rule_constants(rule, p, n_in)
        self.s = NetworkState.rested(p, n_in, traces)
        self.learn = learn
        self.adapt = adapt

    def run(self, n_steps: int, spikes=(), s0: int | None = None) -> np.ndarray:
        """Run ``n_steps`` with input spikes ``[(step, input), ...]``.

        Returns the ``(n_steps, n_exc)`` raster: 1 where a neuron spiked at that step.
        """
        ptr, inp = events(n_steps, list(spikes))
        s = self.s
        raster = np.zeros((n_steps, self.w.shape[1]), dtype=np.int64)
        scratch = K.new_scratch(*self.w.shape)
        store = IdealState(self.w, getattr(self.rc, "w_max", 1.0))  # the hand-set weights, live
        # one step at a time so the test sees the raster
        for n in range(n_steps):
            sub_ptr = np.array([0, ptr[n + 1] - ptr[n]], dtype=np.int64)
            sub_inp = inp[ptr[n] : ptr[n + 1]]
            K.run_image(
                sub_ptr,
                sub_inp,
                0,
                s.step,
                self.nc,
                self.rc,
                s.traces,
                s.neurons,
                store,
                scratch,
                self.learn,
                self.adapt,
            )
            raster[n] = scratch.counts
            s.step += 1
        return raster

    def present(self, ptr: np.ndarray, inp: np.ndarray) -> np.ndarray:
        """One whole image of events ``(ptr, inp)`` through the kernel (its decay phase
        included); returns the excitatory spike counts."""
        scratch = K.new_scratch(*self.w.shape)
        store = IdealState(self.w, getattr(self.rc, "w_max", 1.0))
        K.run_image(
            ptr,
            inp,
            0,
            self.s.step,
            self.nc,
            self.rc,
            self.s.traces,
            self.s.neurons,
            store,
            scratch,
            self.learn,
            self.adapt,
        )
        self.s.step += len(ptr) - 1
        return scratch.counts

    def rest(self, duration_s: float) -> None:
        """A rest as the network takes it: the rule's decay phase on the hand-set weights,
        then the neurons and traces in closed form."""
        s = self.s
        lam = np.zeros(self.w.shape[1])
        if self.learn and hooks.rest_leak(self.rc, s.traces, s.theta, duration_s, lam):
            store = IdealState(self.w, getattr(self.rc, "w_max", 1.0))
            every_row = np.ones(self.w.shape[0], dtype=np.bool_)
            base = hooks.decay_baseline(self.rc)
            seam.decay(store, lam, base, 0.0, duration_s, every_row, True)
            hooks.forget(self.rc, s.theta, lam)
        K.rest(self.nc, self.rc, s.traces, s.neurons, duration_s, self.learn, self.adapt)
