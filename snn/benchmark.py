"""``python -m npod.snn.benchmark`` (``make bench``): how fast the engine runs, beside NEST
and Brian2.

Writes ``build/bench/snn.json`` (``--out`` to change the folder) and prints:

* ``side_by_side`` -- the same NeuroPod network, the same 60 s of network time (a gait
  change every 2 s), on the engine, ``pyNN.nest`` and ``pyNN.brian2``. Every run is a
  fresh Python process, and what counts is its CPU time (user + system, from the
  operating system), from start to exit: interpreter, imports, building the network,
  Brian2's code generation or compilation, the run, reading the spikes back. The
  simulators take turns (engine, nest, brian2, engine, ...) for ``--rounds`` rounds,
  and the medians are reported, with the time of each phase as the process measured
  it. All of them must give the same spikes.
* ``realtime_factor`` -- the engine alone, in this process: network time / CPU time of
  the run.
* ``neuron_updates_per_s`` -- the batched mode: many variants of the NeuroPod network
  (different weights, as a sweep would try) stepped as one network
  (:meth:`.network.Network.union`).
* ``scaling`` -- a random network of 100 to 100,000 neurons with 100 synapses per
  neuron (so 1 million at 10,000 neurons), delays 1..16 ms, 80 % excitatory: ticks per
  second and the realtime factor.

Single thread: numpy here runs its element-wise loops on one core; the script pins BLAS
(and NEST) to one thread as well.
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse       # noqa: E402
import hashlib        # noqa: E402
import json           # noqa: E402
import platform       # noqa: E402
import resource       # noqa: E402
import statistics     # noqa: E402
import subprocess     # noqa: E402
import sys            # noqa: E402
import time           # noqa: E402

import numpy as np    # noqa: E402

from ..cli import ArgumentParser  # noqa: E402

__all__ = ["side_by_side", "child", "neuropod_realtime", "batched", "random_network",
           "scaling", "main", "SIDE_BY_SIDE"]

SIZES = (100, 300, 1_000, 3_000, 10_000, 30_000, 100_000)
#: What runs side by side: name -> (backend, Brian2 code generation target).
SIDE_BY_SIDE = {"engine": ("engine", None), "pyNN.nest": ("nest", None),
                "pyNN.brian2": ("brian2", "numpy")}


def bench_schedule(seconds):
    """A gait change every 2 s of network time, walk -> trot -> run -> walk ..."""
    ticks = int(round(seconds * 1000))
    return [(t, ("walk", "trot", "run")[k % 3]) for k, t in enumerate(range(5, ticks, 2000))]


def _cpu():
    return time.process_time()


def child(backend, seconds, codegen=None):
    """One side-by-side run, in this (fresh) process: ``{phase: CPU s}``, the spike
    count and a digest of the spikes."""
    t0 = _cpu()
    ticks = int(round(seconds * 1000))
    sched = bench_schedule(seconds)
    if backend == "engine":
        from .cpg import NeuroPodSNN
        t1 = _cpu()
        snn = NeuroPodSNN()
        t2 = _cpu()
        out = snn.run(sched, ticks)
        t3 = _cpu()
        spikes = {a: [int(x) for x in out[a]] for a in range(24)}
        t4 = _cpu()
    else:
        from .cpg import _per_tick
        from .pynn_export import _trains, build_pynn, import_backend, quiet
        sim = import_backend(backend, codegen=codegen or "numpy")
        t1 = _cpu()
        pops = build_pynn(sim, backend, schedules=[sorted(_per_tick(sched, 0, ticks).items())],
                          ticks=ticks)
        t2 = _cpu()
        with quiet(backend):
            sim.run(ticks * 1.0)
            t3 = _cpu()
            out = _trains(pops["output"], 24, 1, 1.0, ticks)[0]
            sim.end()
        spikes = {a: [int(x) for x in out[a]] for a in range(24)}
        t4 = _cpu()
    digest = hashlib.sha256(json.dumps(spikes, sort_keys=True).encode()).hexdigest()[:16]
    return {"import_s": t1 - t0, "build_s": t2 - t1, "run_s": t3 - t2, "read_s": t4 - t3,
            "spikes": sum(len(v) for v in spikes.values()), "digest": digest}


def _run_child(name, backend, codegen, seconds):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    cmd = [sys.executable, "-m", "npod.snn.benchmark", "--child", backend,
           "--seconds", str(seconds)]
    if codegen:
        cmd += ["--codegen", codegen]
    env = dict(os.environ, PYNEST_QUIET="1")
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"{name} failed: {tail}")
    line = [x for x in r.stdout.splitlines() if x.startswith("{")][-1]
    res = json.loads(line)
    res["process_cpu_s"] = (after.ru_utime - before.ru_utime) + \
        (after.ru_stime - before.ru_stime)
    return res


def side_by_side(seconds=60.0, rounds=3, which=SIDE_BY_SIDE, log=print):
    """Interleaved fresh-process runs of every simulator in ``which``; medians."""
    runs = {name: [] for name in which}
    for k in range(rounds):
        for name, (backend, codegen) in which.items():
            res = _run_child(name, backend, codegen, seconds)
            runs[name].append(res)
            log(f"  round {k + 1}: {name:12s} {res['process_cpu_s']:7.3f} s CPU "
                f"(run {res['run_s']:.3f} s)")
    table = {}
    for name, rs in runs.items():
        table[name] = {key: statistics.median(r[key] for r in rs)
                       for key in ("process_cpu_s", "import_s", "build_s", "run_s", "read_s")}
        table[name]["runs"] = [round(r["process_cpu_s"], 3) for r in rs]
        table[name]["spikes"] = rs[0]["spikes"]
        table[name]["digest"] = rs[0]["digest"]
    digests = {t["digest"] for t in table.values()}
    return {"network_seconds": seconds, "rounds": rounds, "table": table,
            "same_spikes": len(digests) == 1,
            "schedule": "a gait change every 2 s: walk, trot, run, walk, ...",
            "measure": "CPU time (user + system) of a fresh process per run, from start "
                       "to exit; medians of interleaved rounds"}


def neuropod_realtime(seconds=60.0, repeats=3):
    """The engine on 60 s of network time, in this process (CPU time of the run)."""
    from .cpg import NeuroPodSNN
    ticks = int(round(seconds * 1000))
    sched = bench_schedule(seconds)
    times = []
    for _ in range(repeats):
        snn = NeuroPodSNN()
        t = _cpu()
        out = snn.run(sched, ticks)
        times.append(_cpu() - t)
    best = statistics.median(times)
    spikes = sum(len(v) for v in out.values())
    return {"network_seconds": seconds, "ticks": ticks, "cpu_s": best,
            "ticks_per_s": ticks / best, "realtime_factor": seconds / best,
            "neurons": snn.network.n_neurons, "synapses": snn.network.n_synapses,
            "output_spikes": spikes, "delivery": snn._sim.delivery}


def variants(n, seed=0):
    """``n`` designs around the default, as a sweep would try them."""
    from .cpg import Design
    rng = np.random.default_rng(seed)
    base = Design()
    return [base.replace(w_drive=float(rng.uniform(7.0, 11.0)),
                         w_phase=float(rng.uniform(2.7, 2.95)),
                         w_block=float(rng.uniform(12.0, 24.0))) for _ in range(n)]


def batched(n_variants=500, ticks=400, repeats=3):
    """``n_variants`` NeuroPod networks stepped as one, with a walk -> run switch."""
    from .cpg import build_network
    from .network import Network
    t = _cpu()
    big = Network.union(build_network(d) for d in variants(n_variants))
    build_s = _cpu() - t
    inputs = [(5, f"{k}/input", 0) for k in range(n_variants)] + \
             [(200, f"{k}/input", 2) for k in range(n_variants)]
    times = []
    for _ in range(repeats):
        sim = big.build()
        t = _cpu()
        rec = sim.run(ticks, inputs)
        times.append(_cpu() - t)
    best = statistics.median(times)
    return {"variants": n_variants, "neurons": big.n_neurons, "synapses": big.n_synapses,
            "ticks": ticks, "cpu_s": best, "build_s": build_s,
            "neuron_updates_per_s": big.n_neurons * ticks / best,
            "spikes_per_tick": len(rec) / ticks, "delivery": sim.delivery}


def random_network(n, fanout=100, seed=0, d_max=16):
    """A random network of ``n`` neurons (80 % excitatory), each with ``fanout``
    outgoing synapses, delays uniform in 1..``d_max`` ms. A bias current of 0.2 nA
    makes every neuron fire on its own (about 16 Hz alone); the excitatory and
    inhibitory weights balance on average."""
    from .network import Network
    from .neuron import IFCurrExp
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
        t = _cpu()
        net = random_network(n, fanout)
        sim = net.build()
        build_s = _cpu() - t
        # warm up (and size the run to about budget_s)
        t = _cpu()
        sim.run(20)
        per_tick = (_cpu() - t) / 20
        ticks = int(max(50, min(5000, budget_s / max(per_tick, 1e-7))))
        best = float("inf")
        for _ in range(repeats):
            t = _cpu()
            rec = sim.run(ticks)
            best = min(best, _cpu() - t)
        rows.append({"neurons": n, "synapses": net.n_synapses, "ticks": ticks,
                     "cpu_s": best, "ticks_per_s": ticks / best,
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


def _which(text):
    names = [x.strip() for x in text.split(",") if x.strip()]
    for n in names:
        if n not in SIDE_BY_SIDE:
            raise argparse.ArgumentTypeError(
                f"unknown simulator {n!r}; choose from {', '.join(SIDE_BY_SIDE)}")
    return {n: SIDE_BY_SIDE[n] for n in names}


def main(argv=None):
    ap = ArgumentParser(prog="python -m npod.snn.benchmark",
                                 description="Benchmark the SNN engine; write snn.json.")
    ap.add_argument("--out", default=os.path.join("build", "bench"),
                    help="output directory (default: build/bench)")
    ap.add_argument("--quick", action="store_true",
                    help="smaller runs (for tests): 0.5 s of network time, one round, 100 "
                         "variants, up to 10,000 neurons")
    ap.add_argument("--seconds", type=float, default=60.0,
                    help="network time of the side-by-side runs (default 60)")
    ap.add_argument("--rounds", type=int, default=3,
                    help="interleaved rounds of the side-by-side runs (default 3)")
    ap.add_argument("--simulators", type=_which, default=dict(SIDE_BY_SIDE),
                    help="side by side: comma-separated of engine, pyNN.nest, pyNN.brian2")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--codegen", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.seconds <= 0 or args.rounds < 1:
        ap.error("--seconds must be > 0 and --rounds >= 1")
    if args.child:
        print(json.dumps(child(args.child, args.seconds, args.codegen)))
        return 0
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        ap.error(f"--out {args.out!r} exists and is not a directory")
    os.makedirs(args.out, exist_ok=True)
    quick = args.quick
    seconds, rounds = (0.5, 1) if quick else (args.seconds, args.rounds)
    print(f"side by side, {seconds:g} s of network time, {rounds} interleaved rounds:",
          flush=True)
    sbs = side_by_side(seconds, rounds, args.simulators)
    for name, row in sbs["table"].items():
        print(f"  {name:12s} median {row['process_cpu_s']:7.3f} s CPU per process "
              f"(import {row['import_s']:.3f}, build {row['build_s']:.3f}, run "
              f"{row['run_s']:.3f}, read {row['read_s']:.3f})")
    print(f"  same spikes on all: {sbs['same_spikes']}")
    print("engine in this process:", flush=True)
    rt = neuropod_realtime(10.0 if quick else 60.0, repeats=1 if quick else 3)
    print(f"  {rt['network_seconds']:g} s of network time in {rt['cpu_s']:.3f} s CPU: "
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
        "side_by_side": sbs,
        "realtime_factor": rt["realtime_factor"],
        "ticks_per_s": rt["ticks_per_s"],
        "neuron_updates_per_s": bt["neuron_updates_per_s"],
        "realtime_factor_10k_1M": at_10k["realtime_factor"] if at_10k else None,
        "neuropod": rt, "batched": bt, "scaling": sc, "quick": quick,
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "load_average": os.getloadavg()},
    }
    path = os.path.join(args.out, "snn.json")
    with open(path, "w") as f:
        json.dump(result, f, indent=1)
    print("wrote", path)
    return 0 if sbs["same_spikes"] else 1


if __name__ == "__main__":
    sys.exit(main())
