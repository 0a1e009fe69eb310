"""``python -m npod.snn`` (``make snn``): run the network, measure it, write the results.

Writes, into ``--out`` (default ``build/snn``):

* ``spikes.json`` -- for ``walk``, ``trot``, ``run`` and ``switch`` (walk -> trot -> run
  -> walk): ``spikes``, a map from output address ``"0"``..``"23"`` to spike ticks, the
  ``schedule`` of gait spikes as ``[tick, gait]`` pairs, and ``ticks``.
* ``summary.json`` -- per gait: period, whether it matches the target (and strictly, FW
  and BW); per transition (the six, from idle, and repeats): settle time in ms,
  measured from every phase of the old gait, worst case; ``worst_settle_ms``; the
  rapid-change table of the engine and of each PyNN backend (per spacing: cases,
  failures, worst settle) and how many cases gave the engine's spikes exactly; random
  sequences; repeated spikes; the threshold margins; the stability margin.
* ``raster_walk.png``, ``raster_trot.png``, ``raster_run.png``, ``raster_switch.png``.
* ``neuropod_pynn.py`` -- the network as a standalone PyNN script (sPyNNaker, NEST,
  Brian2).
"""

import argparse
import json
import os
import sys
import time

from .. import paths
from ..cli import ArgumentParser

from .balance import Geometry, track
from .cpg import Design, run, run_cases
from .gaits import GAITS, fw_events, settle_ticks, strict_gait
from .pynn_export import BACKENDS, import_backend, run_pynn, write_script
from .raster import POPULATION_ORDER, network_raster, raster
from .transitions import (SETTLE_BOUND, evaluate, gait_table, handover, random_cases,
                          rapid_cases, refresh_cases, spacing_table, threshold_margins,
                          transition_table)

__all__ = ["main", "SWITCH_SCHEDULE", "GAIT_TICKS", "SWITCH_TICKS", "same_spikes",
           "backend_results"]

#: The switch run, like the paper's figure: walk, trot, run, and back to walk.
SWITCH_SCHEDULE = [(5, "walk"), (65, "trot"), (125, "run"), (185, "walk")]
SWITCH_TICKS = 245
GAIT_TICKS = 60

#: The paper's worst settle time, ms.
PAPER_SETTLE_MS = 23
#: Copies of the network per backend simulation (memory: Brian2 keeps every synapse).
CHUNK = 500


def _name(old):
    return "idle" if old is None else old


def _jsonable(spikes):
    return {str(a): [int(t) for t in spikes[a]] for a in sorted(spikes)}


def same_spikes(a, b):
    """Whether two ``{address: ticks}`` maps have the same ticks at all 24 addresses."""
    return all(list(map(int, a[k])) == list(map(int, b[k])) for k in range(24))


def backend_results(backend, schedules, ticks, design=Design(), chunk=CHUNK):
    """The 24 output trains of each schedule on PyNN ``backend``, ``chunk`` copies of
    the network per simulation."""
    sim = import_backend(backend)
    out = []
    for lo in range(0, len(schedules), chunk):
        out += run_pynn(sim, backend, schedules[lo:lo + chunk], ticks, design)
    return out


def _rapid(design, backends, log):
    cases = rapid_cases()
    scheds = [c[-1] for c in cases]
    ticks = max(max(t for t, _ in s) for s in scheds) + 40
    engine = run_cases(scheds, ticks, design, populations=("output",) + GAITS)
    judged = evaluate(scheds, ticks, design, results=engine)
    tables = {"engine": spacing_table(cases, judged)}
    identical, seconds = {}, {}
    for b in backends:
        log(f"  rapid gait changes on {b} ({len(scheds)} cases) ...")
        t = time.process_time()
        theirs = backend_results(b, scheds, ticks, design)
        seconds[b] = round(time.process_time() - t, 1)
        tables[b] = spacing_table(cases, evaluate(
            scheds, ticks, design,
            results=[{"output": [o[a] for a in range(24)]} for o in theirs]))
        identical[b] = sum(same_spikes({a: e["output"][a] for a in range(24)}, o)
                           for e, o in zip(engine, theirs))
    return {
        "what": "two gait spikes D ticks apart, 153 cases per D: idle or a gait running, "
                "the first spike at every phase of it, then every ordered pair of gaits "
                "(D = 0: two in one tick, the last counts); a case fails unless, within "
                f"{SETTLE_BOUND} ms of the last spike and from then on, the output is "
                "exactly (FW and BW) the last gait's pattern, only its sCPG is active, and "
                "the robot stays balanced",
        "cases": len(scheds),
        "tables": {k: {str(d): row for d, row in t.items()} for k, t in tables.items()},
        "identical_to_engine": identical,
        "backend_cpu_s": seconds,
    }


def _random(design, backends, log, n=1000):
    scheds = random_cases(n)
    ticks = max(max(t for t, _ in s) for s in scheds) + 40
    engine = run_cases(scheds, ticks, design, populations=("output",) + GAITS)
    judged = evaluate(scheds, ticks, design, results=engine)
    settles = [r["settle"] for r in judged if r["settle"] is not None]
    res = {"what": "seeded random sequences: idle or a gait running, then 2..6 gait "
                   "spikes of random gaits, spacings 0..15 ticks",
           "cases": n, "failures": sum(not r["ok"] for r in judged),
           "worst_settle_ms": max(settles) if settles else None, "identical_to_engine": {}}
    for b in backends:
        log(f"  random sequences on {b} ({n} cases) ...")
        theirs = backend_results(b, scheds, ticks, design)
        res["identical_to_engine"][b] = sum(
            same_spikes({a: e["output"][a] for a in range(24)}, o)
            for e, o in zip(engine, theirs))
    return res


def network_trains(schedule, ticks, design=Design()):
    """Every population's spikes in one run, ``{population: [ticks of neuron i]}``: the
    input's are the schedule's gait spikes (the last of a tick, as the network sees
    them)."""
    pops = tuple(n for n in POPULATION_ORDER if n != "input")
    trains = run_cases([schedule], ticks, design, populations=pops)[0]
    last = {}
    for t, g in schedule:
        last[int(t)] = g
    trains["input"] = [[t for t, g in sorted(last.items()) if g == name] for name in GAITS]
    return trains


def collect(design=Design(), backends=("nest", "brian2"), log=print):
    """Everything ``make snn`` writes, as Python data: ``(spikes, summary)``."""
    dt = 1.0
    runs = {}
    for g in GAITS:
        sched = [(2, g)]
        runs[g] = {"ticks": GAIT_TICKS, "schedule": [list(x) for x in sched],
                   "spikes": run(sched, GAIT_TICKS, design)}
    sw = run(SWITCH_SCHEDULE, SWITCH_TICKS, design)
    runs["switch"] = {"ticks": SWITCH_TICKS,
                      "schedule": [list(x) for x in SWITCH_SCHEDULE], "spikes": sw,
                      "populations": network_trains(SWITCH_SCHEDULE, SWITCH_TICKS, design)}

    gaits = gait_table(design)
    table = transition_table(design)
    transitions = {f"{_name(o)}->{n}": {"settle_ms": None if s is None else s * dt,
                                       "margin_mm": round(m, 3)}
                   for (o, n), (s, m) in table.items()}
    required = {k: v for k, v in transitions.items() if k.split("->")[0] != k.split("->")[1]}
    settles = [v["settle_ms"] for v in required.values()]
    worst = None if None in settles else max(settles)
    worst_at = [k for k, v in required.items() if v["settle_ms"] == worst]

    events = fw_events(sw)
    bounds = [t for t, _ in SWITCH_SCHEDULE[1:]] + [SWITCH_TICKS]
    switch_settle = []
    for (t, g), stop in zip(SWITCH_SCHEDULE, bounds):
        s = settle_ticks(events, g, t, stop)
        strict = strict_gait(sw, t + s, stop) if s is not None else None
        switch_settle.append({"tick": t, "gait": g, "settle_ms": None if s is None else s * dt,
                              "strict": strict is not None and strict[0] == g})
    sw_track = track(sw, SWITCH_TICKS, Geometry())

    log("  rapid gait changes on the engine ...")
    rapid = _rapid(design, backends, log)
    log("  random sequences ...")
    rnd = _random(design, backends, log)
    rf = refresh_cases()
    a = run_cases([x[0] for x in rf], 160, design)
    b = run_cases([x[1] for x in rf], 160, design)
    refresh = {"what": "a gait started, then 1..25 repeated spikes of it from two ticks "
                       "after the start on; none may change an output spike",
               "cases": len(rf),
               "changed": sum(not same_spikes(x["output"], y["output"]) for x, y in zip(a, b))}
    log("  threshold margins ...")
    tm = threshold_margins(design=design)

    margins = [v["margin_mm"] for v in transitions.values()] + \
        [gaits[g]["margin_mm"] for g in GAITS] + [sw_track.min_margin]
    geo = Geometry()
    summary = {
        "dt_ms": dt,
        "time_scale_factor": 100,
        "gaits": {g: {"period_ticks": r["period"], "period_ms": r["period"] * dt,
                      "matches_target": bool(r["matches_target"]),
                      "strict": bool(r["strict"]), "seen_as": r["seen_as"],
                      "leg_phase": r["leg_phase"], "coxa_lag_ticks": r["coxa_lag"],
                      "bw_follows_fw": bool(r["bw_follows_fw"]),
                      "margin_mm": round(r["margin_mm"], 3)}
                  for g, r in gaits.items()},
        "transitions": transitions,
        "worst_settle_ms": worst,
        "worst_settle_transitions": worst_at,
        "paper_settle_ms": PAPER_SETTLE_MS,
        "goal_settle_ms": SETTLE_BOUND,
        "switch_run": switch_settle,
        "handover_ticks_after_spike": handover(design),
        "rapid_gait_changes": rapid,
        "random_sequences": rnd,
        "repeated_spikes": refresh,
        "threshold_margins_mV": {"fire": tm["fire_mV"], "quiet": tm["quiet_mV"],
                                 "inputs_while_held": tm["inputs_while_held"],
                                 "cases": tm["cases"]},
        "stability_margin_mm": round(min(margins), 3),
        "stable_everywhere": min(margins) > 0,
        "settle_definition": "ticks from the gait spike to the tick after the last one at "
                             "which the FW outputs differ from the new gait's target "
                             "pattern (phase fitted on the last three periods); worst over "
                             "every phase of the old gait",
        "geometry_mm_deg": {f: getattr(geo, f) for f in geo.__dataclass_fields__},
        "design": {f: getattr(design, f) for f in design.__dataclass_fields__
                   if f not in ("params", "control")},
    }
    return runs, summary


def write(out_dir, design=Design(), backends=("nest", "brian2"), log=print):
    """Run everything and write the files into ``out_dir``; return their paths."""
    os.makedirs(out_dir, exist_ok=True)
    runs, summary = collect(design, backends, log)
    paths = []
    spikes_json = {"dt_ms": 1.0, "gait_codes": {g: k for k, g in enumerate(GAITS)},
                   "addresses": "0..11 FW of servo 0..11 (docs/spec.md §3 joint order), "
                                "12..23 BW of the same servos; output neuron s fires "
                                "address s",
                   "runs": {name: {"ticks": r["ticks"], "schedule": r["schedule"],
                                   "spikes": _jsonable(r["spikes"])}
                            for name, r in runs.items()}}
    p = os.path.join(out_dir, "spikes.json")
    with open(p, "w") as f:
        json.dump(spikes_json, f, indent=1)
    paths.append(p)
    p = os.path.join(out_dir, "summary.json")
    with open(p, "w") as f:
        json.dump(summary, f, indent=1)
    paths.append(p)
    for g in GAITS:
        r = runs[g]
        per = summary["gaits"][g]["period_ms"]
        paths.append(raster(os.path.join(out_dir, f"raster_{g}.png"), r["spikes"], r["ticks"],
                            f"{g}: output spikes (period {per:g} ms)", switches=r["schedule"]))
    sw = runs["switch"]
    settles = [(x["tick"], x["settle_ms"]) for x in summary["switch_run"]]
    paths.append(raster(os.path.join(out_dir, "raster_switch.png"), sw["spikes"], sw["ticks"],
                        "walk -> trot -> run -> walk: output spikes, settle time shaded",
                        switches=sw["schedule"], settles=settles))
    paths.append(network_raster(os.path.join(out_dir, "raster_network.png"), sw["populations"],
                                sw["ticks"], "walk -> trot -> run -> walk: every population "
                                "(gait spikes dashed)", switches=sw["schedule"]))
    paths.append(write_script(os.path.join(out_dir, "neuropod_pynn.py"), design,
                              schedule=SWITCH_SCHEDULE, ticks=SWITCH_TICKS))
    return paths, summary


def rapid_table_text(rapid):
    """The rapid-change table as text: one row per spacing, ``failures / worst settle``
    per simulator."""
    names = list(rapid["tables"])
    lines = ["D (ticks)  cases  " + "  ".join(f"{n:>12s}" for n in names)]
    for d in rapid["tables"]["engine"]:
        cells = []
        for n in names:
            row = rapid["tables"][n][d]
            cells.append(f"{row['failures']:>4d} / {row['worst_settle']!s:>2} ms")
        lines.append(f"{d:>9s}  {rapid['tables']['engine'][d]['cases']:>5d}  " +
                     "  ".join(f"{c:>12s}" for c in cells))
    return "\n".join(lines)


def _backends(text):
    if text in ("", "none"):
        return ()
    names = tuple(x.strip() for x in text.split(",") if x.strip())
    for n in names:
        if n not in BACKENDS or n == "spiNNaker":
            raise argparse.ArgumentTypeError(
                f"unknown backend {n!r}; choose from nest, brian2 (or none)")
    return names


def main(argv=None):
    ap = ArgumentParser(
        prog="python -m npod.snn",
        description="Run the NeuroPod spiking CPG and write spikes, summary and rasters.")
    ap.add_argument("--out", default=os.path.join("build", "snn"),
                    help="output directory (default: build/snn)")
    ap.add_argument("--backends", type=_backends, default=("nest", "brian2"),
                    help="PyNN backends that run the rapid-change cases and random "
                         "sequences too: comma-separated, of nest, brian2; or none "
                         "(default: nest,brian2)")
    args = ap.parse_args(argv)
    try:
        out = paths.check_output_dir(args.out)
    except paths.OutputDirError as exc:
        ap.error(str(exc))
    # The folder is written whole or not at all: a failed or interrupted run leaves the
    # last results as they were.
    try:
        with paths.staged_dir(out) as stage:
            written, s = write(stage, backends=args.backends)
    except (OSError, RuntimeError, ValueError) as exc:
        line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        print(f"python -m npod.snn: the run failed, {out} is as it was: {line}",
              file=sys.stderr)
        return 1
    for p in written:
        print("wrote", os.path.join(out, os.path.relpath(p, stage)))
    rapid, rnd = s["rapid_gait_changes"], s["random_sequences"]
    print(f"worst settle {s['worst_settle_ms']} ms over the switches (paper "
          f"{PAPER_SETTLE_MS} ms, goal {SETTLE_BOUND} ms); stability margin "
          f"{s['stability_margin_mm']} mm; gaits "
          + ", ".join(f"{g} {'ok' if s['gaits'][g]['strict'] else 'MISMATCH'}"
                      for g in GAITS))
    print("rapid gait changes, failing cases / worst settle:")
    print(rapid_table_text(rapid))
    for b, n in rapid["identical_to_engine"].items():
        print(f"  {b}: {n}/{rapid['cases']} rapid-change cases and "
              f"{rnd['identical_to_engine'][b]}/{rnd['cases']} random sequences with the "
              f"engine's spikes exactly")
    print(f"random sequences: {rnd['failures']} of {rnd['cases']} fail, worst settle "
          f"{rnd['worst_settle_ms']} ms; repeated spikes: {s['repeated_spikes']['changed']} "
          f"of {s['repeated_spikes']['cases']} runs changed")
    failures = sum(row["failures"] for t in rapid["tables"].values() for row in t.values())
    ok = all(s["gaits"][g]["strict"] for g in GAITS) and s["stable_everywhere"] \
        and s["worst_settle_ms"] is not None and s["worst_settle_ms"] <= SETTLE_BOUND \
        and failures == 0 and rnd["failures"] == 0 and s["repeated_spikes"]["changed"] == 0 \
        and all(n == rapid["cases"] for n in rapid["identical_to_engine"].values()) \
        and all(n == rnd["cases"] for n in rnd["identical_to_engine"].values())
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
