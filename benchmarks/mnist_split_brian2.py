"""MNIST accuracy of the Diehl & Cook network trained by xbar and by Brian2 on the same split.

    python benchmarks/mnist_split_brian2.py [--n-train 8000] [--n-exc 100] [--seed 0]

Both simulators train on the same first ``n-train`` images of ../shared/data/mnist
(in a seeded shuffled order), from the same initial weights, with the same
pre-drawn input spikes (no boosted repetition: Brian2 cannot decide it during a
standalone run); then each trained network (weights and adaptive thresholds) is
evaluated by the same frozen-network evaluator (xbar's batched inference, which
reproduces Brian2's dynamics): labels assigned from the training images'
responses, accuracy on the last 2,000 images; the evaluator shows an image
again with a boosted rate while it draws fewer than 5 spikes, as Diehl & Cook do.
Brian2 runs in cpp_standalone
mode in the benchmark's virtual environment (see snn_vs_brian2.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(HERE))

from snn_vs_brian2 import brian2_python  # noqa: E402

from xbar.data import load_mnist  # noqa: E402
from xbar.learning import STDPParams  # noqa: E402
from xbar.snn import Network, NetworkParams, respond  # noqa: E402
from xbar.snn.encoding import poisson_events, rates_Hz  # noqa: E402
from xbar.snn.evaluation import assign_labels, predict  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-train", type=int, default=8000)
    ap.add_argument("--n-exc", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--venv", type=Path, default=HERE / ".venv-brian2")
    ap.add_argument("--mnist", type=Path, default=REPO.parent / "shared" / "data" / "mnist")
    a = ap.parse_args(argv)
    data = load_mnist(a.mnist)
    n = len(data)
    train_idx = np.arange(a.n_train)
    test_idx = np.arange(n - 2000, n)
    ss = np.random.SeedSequence(a.seed)
    init_ss, order_ss, spike_ss, eval_ss = ss.spawn(4)
    order = np.random.default_rng(order_ss).permutation(train_idx)
    params = NetworkParams(n_exc=a.n_exc, min_spikes=0)
    rule = STDPParams()
    net = Network(
        params, data.n_pixels, data.max_intensity, rule, rng=np.random.default_rng(init_ss)
    )
    p = net.params
    w0 = net.weights()
    rng = np.random.default_rng(spike_ss)
    events, sp_i, sp_t = [], [], []
    period = p.t_present_s + p.t_rest_s
    for b, k in enumerate(order):
        ptr, inp = poisson_events(
            rates_Hz(data.images[k], 255.0, p.max_rate_Hz), p.n_steps, p.dt_s, rng=rng
        )
        steps = np.repeat(np.arange(p.n_steps), np.diff(ptr))
        key = np.unique(steps * data.n_pixels + inp)  # one spike per input and step, as Brian2
        ptr2 = np.zeros(p.n_steps + 1, dtype=np.int64)
        np.add.at(ptr2, key // data.n_pixels + 1, 1)
        events.append((np.cumsum(ptr2), key % data.n_pixels))
        sp_i.append((key % data.n_pixels).astype(np.int32))
        sp_t.append(b * period + (key // data.n_pixels) * p.dt_s)
    t0 = time.perf_counter()
    net.train_events(events)
    t_x = time.perf_counter() - t0
    trained = {"xbar": (net.weights(), net.state.theta.copy())}
    py = brian2_python(a.venv)
    with tempfile.TemporaryDirectory() as tmp:
        np.savez(
            Path(tmp) / "in.npz",
            w0=w0,
            n_images=a.n_train,
            params=json.dumps(dataclasses.asdict(p) | dataclasses.asdict(rule)),
            spike_i=np.concatenate(sp_i),
            spike_t=np.concatenate(sp_t),
        )
        subprocess.run(
            [
                str(py),
                str(HERE / "brian2_dc.py"),
                "--mode",
                "standalone",
                "--inp",
                str(Path(tmp) / "in.npz"),
                "--out",
                str(Path(tmp) / "out.json"),
                "--save-weights",
                str(Path(tmp) / "w.npy"),
            ],
            check=True,
            cwd=tmp,
        )
        res = json.loads((Path(tmp) / "out.json").read_text())
        trained["brian2"] = (np.load(Path(tmp) / "w.npy"), np.load(Path(tmp) / "w_theta.npy"))
    print(
        f"training: xbar {a.n_train / t_x:.0f} img/s, brian2 cpp_standalone "
        f"{res['n_images'] / res['run_s']:.0f} img/s (compile {res['compile_s']:.0f} s)"
    )
    classes = np.arange(10)
    # evaluation with Diehl & Cook's boosted repetition (fewer than 5 spikes: show again)
    p_eval = dataclasses.replace(p, min_spikes=5)
    for name, (w, theta) in trained.items():
        r = np.random.default_rng(eval_ss)
        ca = respond(w, theta, data.images[train_idx], p_eval, 255.0, rng=r)
        assign = assign_labels(ca, data.labels[train_idx], classes, rng=r)
        ct = respond(w, theta, data.images[test_idx], p_eval, 255.0, rng=r)
        acc = float(np.mean(predict(ct, assign, classes, rng=r) == data.labels[test_idx]))
        print(
            f"{name}: accuracy on the last 2000 images {acc:.3f} "
            f"(trained on the first {a.n_train}, N={a.n_exc})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
