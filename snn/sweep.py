"""``python -m npod.snn.sweep``: search weights and delays with the batched mode.

The authors found their weights by exhaustive search; this does the same for this
design. Every combination of the values given (``--w-drive 6,8,10`` ...) becomes one
variant of the network; all variants run at once as one big network
(:func:`.cpg.run_batch`), through a schedule that visits every ordered transition and a
re-selection::

    idle -> walk -> trot -> run -> walk -> run -> trot -> walk -> walk (again)

A variant passes if, after every gait spike, its output becomes the new gait's target
pattern (:func:`.gaits.settle_ticks`) within the paper's 23 ms, and the robot stays
statically stable (:func:`.balance.track`) all along. It is *robust* if, besides, no
neuron ever came within ``MARGIN_MV`` of the other decision (the potential after the
update at least that far above threshold when it fired, below when it did not): such a
variant does not depend on the fine points of the integration, and gives the same spikes
under Brian2. The score is the worst settle time. Results go to ``--out`` (default ``build/snn/sweep.json``); the table printed
shows, for each parameter value, how many variants with it pass.

Examples::

    python -m npod.snn.sweep                      # the default grid (~700 variants)
    python -m npod.snn.sweep --w-drive 4,5,6,7,8 --w-window 10 --w-boost 120 --window 3
"""

import argparse
import itertools
import json
import os
import sys
import time

import numpy as np

from .balance import track
from .cpg import Design, run_batch
from .gaits import fw_events, settle_ticks

__all__ = ["SCHEDULE", "TICKS", "evaluate", "sweep", "main"]

#: Gait spikes visiting all six transitions and a re-selection, 36..40 ticks apart so
#: that switches land at different phases of the old gait.
SCHEDULE = [(2, "walk"), (40, "trot"), (79, "run"), (117, "walk"), (156, "run"),
            (193, "trot"), (232, "walk"), (271, "walk")]
TICKS = 310
BOUND_MS = 23
MARGIN_MV = 5.0

#: The default grid, around the documented design.
GRID = {
    "w_drive": [4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 16.0],
    "w_window": [4.0, 6.0, 8.0, 10.0, 14.0, 20.0],
    "w_boost": [20.0, 60.0, 120.0, 250.0],
    "window": [3, 4],
    "d_window": [1, 2],
}


def evaluate(fw, ticks=TICKS, schedule=SCHEDULE):
    """Settle ticks of each gait spike and the balance margin of one variant's output
    ``{servo: FW ticks}``."""
    spikes = dict(fw)
    for s in range(12):
        spikes[12 + s] = [t + 1 for t in fw[s] if t + 1 < ticks]
    events = fw_events(spikes)
    bounds = [t for t, _ in schedule[1:]] + [ticks]
    settles = [settle_ticks(events, g, t, stop) for (t, g), stop in zip(schedule, bounds)]
    margin = track(spikes, ticks).min_margin
    ok = all(s is not None and s <= BOUND_MS for s in settles) and margin > 0
    worst = None if any(s is None for s in settles) else max(settles)
    return {"ok": ok, "worst_settle_ms": worst, "settle_ms": settles, "margin_mm": margin}


def margins(sim, n_variants):
    """Per variant, the threshold margins (mV) of the last run of a batched simulator
    made with ``record_v``: ``(fire, quiet)`` arrays (see the module docstring)."""
    va = sim.v_after
    thr = sim._uthr + sim._v_rest
    fired = np.zeros(va.shape, dtype=bool)
    rec = sim.last_record
    fired[rec.ticks, rec.neurons] = True
    over = np.where(fired, va - thr, np.inf).min(axis=0)
    under = np.where(fired, np.inf, thr - va).min(axis=0)
    return (over.reshape(n_variants, -1).min(axis=1),
            under.reshape(n_variants, -1).min(axis=1))


def sweep(grid, ticks=TICKS, schedule=SCHEDULE, chunk=400):
    """Run every combination of ``grid`` ({Design field: values}); return one row per
    variant (its parameters and :func:`evaluate`), and timing."""
    names = list(grid)
    combos = list(itertools.product(*(grid[n] for n in names)))
    rows, sim_s, updates = [], 0.0, 0
    base = Design()
    for lo in range(0, len(combos), chunk):
        part = combos[lo:lo + chunk]
        designs = []
        for values in part:
            try:
                designs.append(base.replace(**dict(zip(names, values))))
            except ValueError as e:          # e.g. a window shorter than a ring hop
                designs.append(e)
        good = [d for d in designs if isinstance(d, Design)]
        outs, sim = run_batch(good, schedule, ticks, record_v=True) if good else ([], None)
        if sim is not None:
            sim_s += sim.last_run_s
            updates += sim.network.n_neurons * ticks
            fire, quiet = margins(sim, len(good))
        it = iter(zip(outs, fire, quiet) if good else ())
        for values, d in zip(part, designs):
            row = dict(zip(names, values))
            if isinstance(d, Design):
                out, f, q = next(it)
                row.update(evaluate(out, ticks, schedule))
                row.update({"fire_margin_mV": float(f), "quiet_margin_mV": float(q),
                            "robust": bool(row["ok"] and min(f, q) >= MARGIN_MV)})
            else:
                row.update({"ok": False, "robust": False, "error": str(d)})
            rows.append(row)
    return rows, {"variants": len(rows), "simulated_s": sim_s,
                  "neuron_updates_per_s": updates / sim_s if sim_s else None}


def _values(text, kind):
    try:
        vals = [kind(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of {kind.__name__}: "
                                         f"{text!r}") from None
    if not vals:
        raise argparse.ArgumentTypeError("empty list")
    return vals


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m npod.snn.sweep",
                                 description="Search weights/delays of the NeuroPod network.")
    for name, kind in (("w_drive", float), ("w_window", float), ("w_boost", float),
                       ("w_input", float), ("window", int), ("d_window", int),
                       ("d_input", int)):
        ap.add_argument("--" + name.replace("_", "-"), dest=name,
                        type=lambda t, k=kind: _values(t, k),
                        help=f"comma-separated values (default grid: {GRID.get(name)})")
    ap.add_argument("--out", default=os.path.join("build", "snn", "sweep.json"))
    args = ap.parse_args(argv)
    grid = dict(GRID)
    for name in ("w_drive", "w_window", "w_boost", "w_input", "window", "d_window",
                 "d_input"):
        if getattr(args, name) is not None:
            grid[name] = getattr(args, name)
    t = time.perf_counter()
    rows, info = sweep(grid)
    wall = time.perf_counter() - t
    passing = [r for r in rows if r["ok"]]
    robust = [r for r in rows if r["robust"]]
    best = sorted(robust, key=lambda r: (r["worst_settle_ms"],
                                         -min(r["fire_margin_mV"], r["quiet_margin_mV"])))
    print(f"{info['variants']} variants in {wall:.1f} s "
          f"({info['neuron_updates_per_s'] / 1e6:.1f} M neuron-updates/s while "
          f"simulating); {len(passing)} pass, {len(robust)} with margins >= "
          f"{MARGIN_MV:g} mV")
    for name, values in grid.items():
        counts = ", ".join(f"{v:g}: {sum(1 for r in robust if r[name] == v)}/"
                           f"{sum(1 for r in passing if r[name] == v)}/"
                           f"{sum(1 for r in rows if r[name] == v)}" for v in values)
        print(f"  {name:9s} robust/pass/tried  {counts}")
    for r in best[:5]:
        print("  best:", {k: r[k] for k in grid}, "worst settle", r["worst_settle_ms"],
              f"ms, margins {r['fire_margin_mV']:.1f} / {r['quiet_margin_mV']:.1f} mV")
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as f:
        json.dump({"grid": grid, "schedule": SCHEDULE, "ticks": TICKS, "info": info,
                   "wall_s": wall, "rows": rows}, f, indent=1)
    print("wrote", args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
