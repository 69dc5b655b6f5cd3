"""Benchmark: xbar's Diehl & Cook network against Brian2 (cpp_standalone and runtime).

    python benchmarks/snn_vs_brian2.py [--n-train 200] [--n-runtime 20] [--n-exc 100]

Trains the same network (N excitatory neurons, 784 MNIST inputs from
../shared/data/mnist, the same initial weights, parameters, dt, presentation
and the *same pre-drawn Poisson input spikes*) in xbar and in Brian2, and
prints the mean excitatory spike count per image of each and one line ending
``images_per_s xbar=... brian2_standalone=... brian2_runtime=... ratio_standalone=...``.

Timings: xbar's rate is its full training path (Poisson encoding included,
numba compilation excluded by a warm-up); Brian2 standalone's is the run of
the compiled binary (code generation and C++ compilation excluded, reported
separately); Brian2 runtime's is ``Network.run`` (Cython code generation
included; it is cached between runs).  Brian2 takes the per-image column sums
for the normalisation from a summed variable, which it updates every time step
(its only way in cpp_standalone); ``--no-normalise`` switches normalisation off
in both simulators to compare the rest of the model alone.  The boosted repetition of images with
fewer than 5 spikes is off in both (inputs are fixed in advance).  Brian2 runs
in its own virtual environment, created on first use under
benchmarks/.venv-brian2 (Brian2 2.9 needs numpy < 2.4; it is not a dependency
of xbar).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))

from xbar.data import load_mnist  # noqa: E402
from xbar.learning import STDPParams  # noqa: E402
from xbar.snn import Network, NetworkParams  # noqa: E402
from xbar.snn.encoding import poisson_events, rates_Hz  # noqa: E402


def brian2_python(venv: Path) -> Path:
    py = venv / "bin" / "python"
    if not py.exists():
        print(f"creating {venv} with brian2 (numpy<2.4) ...", file=sys.stderr, flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run(
            [str(py), "-m", "pip", "install", "-q", "brian2>=2.9", "numpy<2.4"], check=True
        )
    return py


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-train", type=int, default=200, help="training images (xbar, standalone)")
    ap.add_argument("--n-runtime", type=int, default=20, help="training images for Brian2 runtime")
    ap.add_argument("--n-exc", type=int, default=100)
    ap.add_argument("--n-infer", type=int, default=2000, help="images for batched inference")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--venv", type=Path, default=HERE / ".venv-brian2")
    ap.add_argument("--mnist", type=Path, default=REPO.parent / "shared" / "data" / "mnist")
    ap.add_argument("--skip-brian2", action="store_true", help="time xbar only")
    ap.add_argument(
        "--no-normalise",
        action="store_true",
        help="switch the per-image column normalisation off in both simulators "
        "(Brian2's summed variable behind it is updated every step and "
        "dominates its run time)",
    )
    a = ap.parse_args(argv)

    data = load_mnist(a.mnist)
    imgs = data.images[: a.n_train]
    params = NetworkParams(n_exc=a.n_exc, min_spikes=0, normalise=not a.no_normalise)
    rule = STDPParams()
    ss = np.random.SeedSequence(a.seed)
    init_ss, spike_ss, enc_ss, inf_ss = ss.spawn(4)

    def new_net():
        return Network(
            params, data.n_pixels, data.max_intensity, rule, rng=np.random.default_rng(init_ss)
        )

    p = new_net().params
    # the shared input spikes
    rng = np.random.default_rng(spike_ss)
    events, sp_i, sp_t = [], [], []
    period = p.t_present_s + p.t_rest_s
    for b in range(a.n_train):
        ptr, inp = poisson_events(
            rates_Hz(imgs[b], data.max_intensity, p.max_rate_Hz), p.n_steps, p.dt_s, rng=rng
        )
        events.append((ptr, inp))
        steps = np.repeat(np.arange(p.n_steps), np.diff(ptr))
        # Brian2's SpikeGeneratorGroup allows one spike per input and step: merge repeats
        key = np.unique(steps * data.n_pixels + inp)
        sp_i.append(key % data.n_pixels)
        sp_t.append(b * period + (key // data.n_pixels) * p.dt_s)
    w0 = new_net().weights()

    # xbar on the shared inputs (spike agreement) and on its own encoding (speed)
    warm = new_net()
    warm.train(imgs[:3], rng=np.random.default_rng(1))
    warm.respond(data.images[:50], rng=np.random.default_rng(1))
    net = new_net()
    t0 = time.perf_counter()
    counts_shared = net.train_events(events)
    t_shared = time.perf_counter() - t0
    net2 = new_net()
    t0 = time.perf_counter()
    net2.train(imgs, rng=np.random.default_rng(enc_ss))
    t_xbar = time.perf_counter() - t0
    inf_imgs = data.images[-a.n_infer :]
    t0 = time.perf_counter()
    net2.respond(inf_imgs, rng=np.random.default_rng(inf_ss))
    t_inf = time.perf_counter() - t0
    xbar_rate = a.n_train / t_xbar
    spikes_xbar = counts_shared.sum(axis=1)
    print(
        f"xbar: {a.n_train} images, N={a.n_exc}: {xbar_rate:.0f} img/s training "
        f"(on the shared inputs: {a.n_train / t_shared:.0f} img/s), "
        f"{a.n_infer / t_inf:.0f} img/s batched inference; "
        f"mean excitatory spikes per image {spikes_xbar.mean():.2f}"
    )
    if a.skip_brian2:
        print(
            f"images_per_s xbar={xbar_rate:.1f} brian2_standalone=nan brian2_runtime=nan "
            f"ratio_standalone=nan"
        )
        return 0

    py = brian2_python(a.venv)
    pdict = dataclasses.asdict(p) | dataclasses.asdict(rule)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode, n in (("standalone", a.n_train), ("runtime", min(a.n_runtime, a.n_train))):
            sel = [k for k in range(a.n_train) if k < n]
            np.savez(
                Path(tmp) / f"{mode}.npz",
                w0=w0,
                n_images=n,
                params=json.dumps(pdict),
                spike_i=np.concatenate([sp_i[k] for k in sel]).astype(np.int64),
                spike_t=np.concatenate([sp_t[k] for k in sel]),
            )
            env = dict(os.environ, OMP_NUM_THREADS="1")
            subprocess.run(
                [
                    str(py),
                    str(HERE / "brian2_dc.py"),
                    "--mode",
                    mode,
                    "--inp",
                    str(Path(tmp) / f"{mode}.npz"),
                    "--out",
                    str(Path(tmp) / f"{mode}.json"),
                ],
                check=True,
                env=env,
                cwd=tmp,
            )
            results[mode] = json.loads((Path(tmp) / f"{mode}.json").read_text())
    sa, rt = results["standalone"], results["runtime"]
    sa_rate = sa["n_images"] / sa["run_s"]
    rt_rate = rt["n_images"] / rt["run_s"]
    sa_sp = np.asarray(sa["spikes_per_image"])
    rt_sp = np.asarray(rt["spikes_per_image"])
    print(
        f"brian2 {sa['brian2']} cpp_standalone: {sa_rate:.0f} img/s (compile "
        f"{sa['compile_s']:.0f} s excluded); mean excitatory spikes per image "
        f"{sa_sp.mean():.2f} (xbar {spikes_xbar.mean():.2f} on the same inputs; "
        f"per-image correlation {np.corrcoef(sa_sp, spikes_xbar)[0, 1]:.2f}; Brian2 counting "
        f"its stepped rest too: {np.mean(sa['spikes_per_image_with_rest']):.2f})"
    )
    print(
        f"brian2 runtime: {rt_rate:.1f} img/s on {rt['n_images']} images; mean excitatory "
        f"spikes per image {rt_sp.mean():.2f} (xbar {spikes_xbar[: rt['n_images']].mean():.2f}"
        " on the same images)"
    )
    print(
        f"(column normalisation {'off' if a.no_normalise else 'on'} in both; timings on a "
        "shared 2-core machine are noisy)"
    )
    print(
        f"images_per_s xbar={xbar_rate:.1f} brian2_standalone={sa_rate:.1f} "
        f"brian2_runtime={rt_rate:.1f} ratio_standalone={xbar_rate / sa_rate:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
