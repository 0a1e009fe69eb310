"""``python -m npod.snn.bench`` (``make bench``): how fast the engine runs.

Writes ``build/bench/snn.json`` (``--out`` to change the folder) and prints:

* ``realtime_factor`` -- one NeuroPod network (walk), 60 s of network time: network
  time / wall time, and ticks per second. Goal: >= 200 (60 s in < 0.3 s).
* ``neuron_updates_per_s`` -- the batched mode: many variants of the NeuroPod network
  (different weights, as a sweep would try) stepped as one network
  (:meth:`.network.Network.union`). Goal: >= 10 million per second on one core.
* ``scaling`` -- a random network of 100 to 100,000 neurons with 100 synapses per
  neuron (so 1 million at 10,000 neurons), delays 1..16 ms, 80 % excitatory: ticks per
  second and the realtime factor. Goal: >= 1 (real time) at 10,000 neurons.

Wall times are the best of ``--repeats`` runs, simulation only (building the network
is timed separately). Single thread: numpy here runs its element-wise loops on one
core; the script pins BLAS to one thread as well.
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse       # noqa: E402
import json           # noqa: E402
import platform       # noqa: E402
import sys            # noqa: E402
import time           # noqa: E402

import numpy as np    # noqa: E402

from .cpg import Design, NeuroPodSNN, build_network      # noqa: E402
from .network import Network                              # noqa: E402
from .neuron import IFCurrExp                             # noqa: E402

__all__ = ["neuropod_realtime", "batched", "random_network", "scaling", "main"]

SIZES = (100, 300, 1_000, 3_000, 10_000, 30_000, 100_000)


def neuropod_realtime(seconds=60.0, repeats=3, gait="walk"):
    """One NeuroPod network running ``gait`` for ``seconds`` of network time."""
    ticks = int(round(seconds * 1000))
    best = float("inf")
    for _ in range(repeats):
        snn = NeuroPodSNN()
        t = time.perf_counter()
        out = snn.run([(0, gait)], ticks)
        best = min(best, time.perf_counter() - t)
    spikes = sum(len(v) for a, v in out.items() if a < 12)
    return {"network_seconds": seconds, "ticks": ticks, "wall_s": best,
            "ticks_per_s": ticks / best, "realtime_factor": seconds / best,
            "neurons": snn.network.n_neurons, "synapses": snn.network.n_synapses,
            "output_spikes": spikes, "delivery": snn._sim.delivery}


def variants(n, seed=0):
    """``n`` designs around the default, as a sweep would try them."""
    rng = np.random.default_rng(seed)
    base = Design()
    return [base.replace(w_drive=float(rng.uniform(6.0, 11.0)),
                         w_window=float(rng.uniform(7.0, 16.0)),
                         w_boost=float(rng.uniform(60.0, 200.0))) for _ in range(n)]


def batched(n_variants=500, ticks=400, repeats=3):
    """``n_variants`` NeuroPod networks stepped as one, with a walk -> run switch."""
    t = time.perf_counter()
    big = Network.union(build_network(d) for d in variants(n_variants))
    build_s = time.perf_counter() - t
    inputs = [(5, f"{k}/input", 0) for k in range(n_variants)] + \
             [(200, f"{k}/input", 2) for k in range(n_variants)]
    best = float("inf")
    for _ in range(repeats):
        sim = big.build()
        t = time.perf_counter()
        rec = sim.run(ticks, inputs)
        best = min(best, time.perf_counter() - t)
    return {"variants": n_variants, "neurons": big.n_neurons, "synapses": big.n_synapses,
            "ticks": ticks, "wall_s": best, "build_s": build_s,
            "neuron_updates_per_s": big.n_neurons * ticks / best,
            "spikes_per_tick": len(rec) / ticks, "delivery": sim.delivery}


def random_network(n, fanout=100, seed=0, d_max=16):
    """A random network of ``n`` neurons (80 % excitatory), each with ``fanout``
    outgoing synapses, delays uniform in 1..``d_max`` ms. A bias current of 0.2 nA
    makes every neuron fire on its own (about 16 Hz alone); the excitatory and
    inhibitory weights balance on average."""
    rng = np.random.default_rng(seed)
    net = Network()
    n_e = int(round(0.8 * n))
    params = IFCurrExp(i_offset=0.2)
    pops = [net.population("exc", n_e, params, v_init=rng.uniform(-68, -50, n_e)),
            net.population("inh", n - n_e, params, v_init=rng.uniform(-68, -50, n - n_e))]
    w = {"exc": 0.02, "inh": 0.08}
    for pre in pops:
        m = pre.size * fanout
        i = np.repeat(np.arange(pre.size), fanout)
        j = rng.integers(0, n, m)
        d = rng.integers(1, d_max + 1, m).astype(float)
        to_e = j < n_e
        rec = "excitatory" if pre.name == "exc" else "inhibitory"
        net.connect(pre, "exc", i[to_e], j[to_e], w[pre.name], d[to_e], rec)
        net.connect(pre, "inh", i[~to_e], j[~to_e] - n_e, w[pre.name], d[~to_e], rec)
    return net


def scaling(sizes=SIZES, fanout=100, budget_s=2.0, repeats=2):
    """Ticks per second of :func:`random_network` at each size."""
    rows = []
    for n in sizes:
        t = time.perf_counter()
        net = random_network(n, fanout)
        sim = net.build()
        build_s = time.perf_counter() - t
        # warm up (and size the run to about budget_s)
        t = time.perf_counter()
        sim.run(20)
        per_tick = (time.perf_counter() - t) / 20
        ticks = int(max(50, min(5000, budget_s / max(per_tick, 1e-7))))
        best = float("inf")
        for _ in range(repeats):
            t = time.perf_counter()
            rec = sim.run(ticks)
            best = min(best, time.perf_counter() - t)
        rows.append({"neurons": n, "synapses": net.n_synapses, "ticks": ticks,
                     "wall_s": best, "ticks_per_s": ticks / best,
                     "realtime_factor": ticks / best / 1000.0,
                     "neuron_updates_per_s": n * ticks / best,
                     "rate_hz": len(rec) / n / (ticks / 1000.0),
                     "synaptic_events_per_s": len(rec) * fanout / best,
                     "build_s": build_s, "delivery": sim.delivery})
        print(f"  {n:>7} neurons {net.n_synapses:>10} synapses: {ticks / best:10.0f} "
              f"ticks/s = {ticks / best / 1000:8.2f} x real time, "
              f"{rows[-1]['rate_hz']:.1f} Hz, {sim.delivery}", flush=True)
        del net, sim
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m npod.snn.bench",
                                 description="Benchmark the SNN engine; write snn.json.")
    ap.add_argument("--out", default=os.path.join("build", "bench"),
                    help="output directory (default: build/bench)")
    ap.add_argument("--quick", action="store_true",
                    help="smaller runs (for tests): 10 s of network time, 100 variants, "
                         "up to 10,000 neurons")
    args = ap.parse_args(argv)
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        ap.error(f"--out {args.out!r} exists and is not a directory")
    os.makedirs(args.out, exist_ok=True)
    quick = args.quick
    print("one NeuroPod network:", flush=True)
    rt = neuropod_realtime(10.0 if quick else 60.0, repeats=1 if quick else 3)
    print(f"  {rt['network_seconds']:g} s of network time in {rt['wall_s']:.3f} s: "
          f"{rt['realtime_factor']:.0f} x real time ({rt['ticks_per_s']:.0f} ticks/s)")
    print("batched mode:", flush=True)
    bt = batched(100 if quick else 500, repeats=1 if quick else 3)
    print(f"  {bt['variants']} variants ({bt['neurons']} neurons): "
          f"{bt['neuron_updates_per_s'] / 1e6:.1f} M neuron-updates/s")
    print("random network:", flush=True)
    sc = scaling(SIZES[:5] if quick else SIZES, budget_s=0.3 if quick else 2.0,
                 repeats=1 if quick else 2)
    at_10k = next((r for r in sc if r["neurons"] == 10_000), None)
    result = {
        "realtime_factor": rt["realtime_factor"],
        "ticks_per_s": rt["ticks_per_s"],
        "neuron_updates_per_s": bt["neuron_updates_per_s"],
        "realtime_factor_10k_1M": at_10k["realtime_factor"] if at_10k else None,
        "goals": {"realtime_factor": 200, "neuron_updates_per_s": 10e6,
                  "realtime_factor_10k_1M": 1.0},
        "neuropod": rt, "batched": bt, "scaling": sc, "quick": quick,
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count()},
    }
    path = os.path.join(args.out, "snn.json")
    with open(path, "w") as f:
        json.dump(result, f, indent=1)
    print("wrote", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
