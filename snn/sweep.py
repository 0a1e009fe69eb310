"""``python -m npod.snn.sweep``: search the weights with the batched mode.

The authors found their weights by exhaustive search; this does the same for this
design. Every combination of the values given (``--w-drive 6,8,10`` ...) becomes one
variant of the network; all variants run at once as one big network
(:func:`.cpg.run_batch`), through two schedules:

* ``switches``: every ordered transition and a repeat, spikes 36..40 ticks apart::

      idle -> walk -> trot -> run -> walk -> run -> trot -> walk -> walk (again)

* ``bursts``: bursts of gait spikes 0..3 ticks apart (several in one tick among them),
  each burst's last spike 30 or more ticks before the next burst.

A variant passes if, after every spike of ``switches`` and after the last spike of
every burst, its output becomes the requested gait's pattern (:func:`.gaits.settle_ticks`)
within :data:`BOUND_MS` and is then exactly that pattern, FW and BW
(:func:`.gaits.strict_gait`), and the robot stays statically stable
(:func:`.balance.track`) all along. It is *robust* if, besides, no neuron ever came
within ``MARGIN_MV`` of the other decision (the potential after the update at least
that far above threshold when it fired, below when it did not). The score is the worst
settle time. Results go to ``--out`` (default ``build/snn/sweep.json``); the table printed
shows, for each parameter value, how many variants with it pass.

Examples::

    python -m npod.snn.sweep                          # the default grid
    python -m npod.snn.sweep --w-drive 5,6,8,12 --w-phase 2.83 --w-request 2.83
"""

import argparse
import itertools
import json
import os
import sys
import time

import numpy as np

from .balance import track
from .cpg import Design, _per_tick, run_batch
from .gaits import GAITS, fw_events, settle_ticks, strict_gait

__all__ = ["SCHEDULES", "TICKS", "evaluate", "sweep", "main"]

#: Gait spikes visiting all six transitions and a repeat, 36..40 ticks apart so that
#: switches land at different phases of the old gait.
SWITCHES = [(2, "walk"), (40, "trot"), (79, "run"), (117, "walk"), (156, "run"),
            (193, "trot"), (232, "walk"), (271, "walk")]
#: Bursts of quick changes; several spikes in one tick: the last counts.
BURSTS = [(2, "run"), (30, "walk"), (31, "trot"), (33, "run"), (36, "walk"),
          (70, "trot"), (70, "run"), (72, "trot"), (73, "walk"), (110, "run"),
          (111, "walk"), (112, "trot"), (115, "run"), (150, "walk"), (152, "walk"),
          (153, "run"), (190, "trot"), (193, "walk"), (194, "trot"), (230, "walk"),
          (271, "run")]
SCHEDULES = {"switches": SWITCHES, "bursts": BURSTS}
TICKS = 310
BOUND_MS = 8
MARGIN_MV = 4.0

#: The default grid, around the documented design.
GRID = {
    "w_drive": [5.0, 6.0, 8.0, 10.0, 12.0],
    "w_phase": [2.2, 2.5, 2.83, 3.2, 3.6],
    "w_request": [2.2, 2.5, 2.83, 3.2, 3.6],
    "w_block": [8.0, 16.0, 32.0],
}


def _moments(schedule, gap=20):
    """The spikes after which the output must settle: each spike followed by no other
    within ``gap`` ticks (the last of a burst), with the gait asked for."""
    per = sorted(_per_tick(schedule, 0, 1 << 30).items())
    out = []
    for k, (t, g) in enumerate(per):
        if k + 1 == len(per) or per[k + 1][0] - t >= gap:
            out.append((t, GAITS[g], per[k + 1][0] if k + 1 < len(per) else None))
    return out


def evaluate(spikes, schedule, ticks=TICKS):
    """Settle ticks after each moment of ``schedule``, whether the output is then
    strictly the gait, and the balance margin, of one variant's 24-address output."""
    events = fw_events(spikes)
    settles, strict = [], True
    for t, g, nxt in _moments(schedule):
        stop = ticks if nxt is None else nxt
        s = settle_ticks(events, g, t, stop)
        settles.append(s)
        seen = strict_gait(spikes, t + s, stop) if s is not None else None
        strict = strict and seen is not None and seen[0] == g
    margin = track(spikes, ticks).min_margin
    ok = all(s is not None and s <= BOUND_MS for s in settles) and strict and margin > 0
    worst = None if any(s is None for s in settles) else max(settles)
    return {"ok": ok, "worst_settle_ms": worst, "settle_ms": settles, "strict": strict,
            "margin_mm": margin}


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


def sweep(grid, ticks=TICKS, schedules=SCHEDULES, chunk=200):
    """Run every combination of ``grid`` ({Design field: values}) through every
    schedule; return one row per variant (its parameters and :func:`evaluate` per
    schedule), and timing."""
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
            except ValueError as e:
                designs.append(e)
        good = [d for d in designs if isinstance(d, Design)]
        per_schedule = {}
        for key, sched in schedules.items():
            if not good:
                break
            outs, sim = run_batch(good, sched, ticks, record_v=True)
            sim_s += sim.last_run_s
            updates += sim.network.n_neurons * ticks
            per_schedule[key] = (outs, *margins(sim, len(good)))
        it = 0
        for values, d in zip(part, designs):
            row = dict(zip(names, values))
            if isinstance(d, Design):
                fire = quiet = np.inf
                row["ok"], row["worst_settle_ms"] = True, 0
                for key, (outs, f, q) in per_schedule.items():
                    ev = evaluate(outs[it], schedules[key], ticks)
                    row[key] = ev
                    row["ok"] = row["ok"] and ev["ok"]
                    row["worst_settle_ms"] = None if ev["worst_settle_ms"] is None or \
                        row["worst_settle_ms"] is None else \
                        max(row["worst_settle_ms"], ev["worst_settle_ms"])
                    fire, quiet = min(fire, float(f[it])), min(quiet, float(q[it]))
                row.update({"fire_margin_mV": fire, "quiet_margin_mV": quiet,
                            "robust": bool(row["ok"] and min(fire, quiet) >= MARGIN_MV)})
                it += 1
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


FIELDS = ("w_drive", "w_phase", "w_request", "w_start", "w_block")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m npod.snn.sweep",
                                 description="Search the weights of the NeuroPod network.")
    for name in FIELDS:
        ap.add_argument("--" + name.replace("_", "-"), dest=name,
                        type=lambda t: _values(t, float),
                        help=f"comma-separated values, nA (default grid: {GRID.get(name)})")
    ap.add_argument("--out", default=os.path.join("build", "snn", "sweep.json"))
    args = ap.parse_args(argv)
    grid = dict(GRID)
    for name in FIELDS:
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
          f"({(info['neuron_updates_per_s'] or 0) / 1e6:.1f} M neuron-updates/s while "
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
        json.dump({"grid": grid, "schedules": SCHEDULES, "ticks": TICKS, "info": info,
                   "wall_s": wall, "rows": rows}, f, indent=1)
    print("wrote", args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
