"""Measure the network: each gait's pattern, every switch's settle time, rapid gait
changes, random sequences of them, repeated spikes, the balance, the margins.

A switch is measured from every phase of the old gait (the gait spike can arrive at any
tick of its cycle), and the worst case is reported. "idle" is the robot at home before
its first gait spike.

Every case is judged by :func:`judge`, the one place that says what a good ending is:
after the last gait spike the output is, within :data:`SETTLE_BOUND` ticks and from
then on, exactly the last requested gait's pattern (the strict checker,
:func:`.gaits.strict_gait`, FW and BW), only that gait's sCPG has active neurons, and
the robot stays statically stable all along.
"""

import math
import random

import numpy as np

from .balance import Geometry, track
from .cpg import Design, run, run_cases
from .gaits import GAITS, TIMING, analyse, check_bw, fit_phase, fw_events, settle_ticks, \
    strict_gait

__all__ = ["LEAD", "TAIL", "SETTLE_BOUND", "gait_run", "switch_run", "transition_table",
           "gait_table", "judge", "rapid_cases", "random_cases", "refresh_cases",
           "evaluate", "spacing_table", "threshold_margins", "handover"]

#: Ticks the old gait runs before a switch, and ticks measured after the last spike.
LEAD, TAIL = 20, 40
#: Most ticks from the last gait spike to the new gait's pattern that a case may take
#: (the issue's goal; the paper's figure is 23).
SETTLE_BOUND = 8
#: Activity the judge looks at.
POPULATIONS = ("output",) + GAITS


def gait_run(gait, ticks=120, design=Design()):
    """One gait from a spike at tick 2: its spikes and what the checker sees in the last
    half."""
    out = run([(2, gait)], ticks, design)
    rep = analyse(out, ticks // 2, ticks)
    return out, rep


def switch_run(old, new, phase=0, design=Design(), lead=LEAD, tail=TAIL):
    """``old`` (a gait or None for idle) from tick 2, then ``new`` at ``lead + phase``.

    Returns ``(spikes, switch_tick, settle_ticks or None, balance Track)``.
    """
    switch = lead + phase
    schedule = ([(2, old)] if old is not None else []) + [(switch, new)]
    ticks = switch + tail
    out = run(schedule, ticks, design)
    settle = settle_ticks(fw_events(out), new, switch, ticks)
    return out, switch, settle, track(out, ticks, Geometry())


def transition_table(design=Design()):
    """Worst settle (ticks) and worst balance margin (mm) of every ordered switch,
    over all phases of the old gait: ``{(old, new): (settle, margin)}`` with old in
    (None, walk, trot, run) and new in (walk, trot, run) -- the six transitions, the
    three starts from idle, and the three repeats of the running gait (settle 0: they
    change nothing)."""
    cases, keys = [], []
    for old in (None,) + GAITS:
        period = TIMING[old][0] if old else 1
        for new in GAITS:
            for phase in range(period):
                cases.append(([(2, old)] if old else []) + [(LEAD + phase, new)])
                keys.append((old, new))
    table = {}
    for key, sch, res in zip(keys, cases, evaluate(cases, design=design)):
        s, m = table.get(key, (0, math.inf))
        st = res["settle"]
        table[key] = (None if st is None or s is None else max(s, st), min(m, res["margin"]))
    return table


def gait_table(design=Design(), ticks=120):
    """Per gait: ``{"period", "matches_target", "strict", "phase", "leg_phase",
    "coxa_lag", "bw_follows_fw", "margin"}`` from a run of ``ticks`` ticks."""
    table = {}
    for gait in GAITS:
        out, rep = gait_run(gait, ticks, design)
        period = TIMING[gait][0]
        strict = strict_gait(out, ticks // 2, ticks)
        table[gait] = {
            "period": rep.period,
            "matches_target": rep.gait == gait and rep.period == period and
            fit_phase(fw_events(out), gait, ticks // 2, ticks) is not None,
            "strict": strict is not None and strict[0] == gait,
            "seen_as": rep.gait,
            "leg_phase": rep.leg_phase,
            "coxa_lag": rep.coxa_lag,
            "bw_follows_fw": check_bw({a: [t for t in ts if t < ticks - 1]
                                       if a < 12 else ts for a, ts in out.items()}),
            "margin_mm": track(out, ticks).min_margin,
        }
    return table


def _last(schedule):
    """The last gait spike of a schedule (the last of its tick), as ``(tick, gait)``."""
    last = max(t for t, _ in schedule)
    g = [g for t, g in schedule if t == last][-1]
    return last, g if isinstance(g, str) else GAITS[g]


def judge(schedule, result, ticks, bound=SETTLE_BOUND):
    """Whether one run ended right: ``{"ok", "settle", "strict", "others", "margin",
    "why"}``.

    ``result`` maps "output" to the 24 address trains and each gait to its sCPG's neuron
    trains (as :func:`.cpg.run_cases` gives). The case is ok if the output settles into
    the last requested gait within ``bound`` ticks of the last spike (``settle``, FW
    based as :func:`.gaits.settle_ticks`), is *strictly* that gait from then on
    (``strict``), no neuron of another sCPG fires from then on (``others``), and the
    support margin stays positive (``margin``, mm).
    """
    last, gait = _last(schedule)
    spikes = {a: tr for a, tr in enumerate(result["output"])}
    settle = settle_ticks(fw_events(spikes), gait, last, ticks)
    margin = track(spikes, ticks).min_margin
    res = {"settle": settle, "margin": round(margin, 2), "strict": None, "others": []}
    if settle is None:
        res.update(ok=False, why=f"never settles into {gait}")
        return res
    from_tick = last + settle
    seen = strict_gait(spikes, from_tick, ticks)
    res["strict"] = seen[0] if seen else None
    if gait in result:
        res["others"] = [g for g in GAITS if g != gait and g in result and
                         any(np.any(tr >= from_tick) for tr in result[g])]
    why = []
    if settle > bound:
        why.append(f"settles in {settle} ticks (> {bound})")
    if res["strict"] != gait:
        why.append(f"output after settling is {res['strict']}, not exactly {gait}")
    if res["others"]:
        why.append(f"sCPG {', '.join(res['others'])} still active")
    if margin <= 0:
        why.append(f"loses balance ({margin:.1f} mm)")
    res.update(ok=not why, why="; ".join(why))
    return res


def _ticks(schedules):
    return max(max(t for t, _ in s) for s in schedules) + TAIL


def evaluate(schedules, ticks=None, design=Design(), results=None):
    """Run ``schedules`` (batched) and :func:`judge` each; ``results`` (from another
    backend, output trains only) are judged instead of running the engine."""
    ticks = _ticks(schedules) if ticks is None else ticks
    if results is None:
        results = run_cases(schedules, ticks, design, populations=POPULATIONS)
    return [judge(s, r, ticks) for s, r in zip(schedules, results)]


def rapid_cases(spacings=range(13), lead=LEAD):
    """Two gait spikes D ticks apart, for each D of ``spacings``: before them idle or a
    gait running (spike at tick 2), the first at every phase of it, then every ordered
    pair (first, second) of gaits -- 153 cases per D (the issue's measurement). D = 0
    is two spikes in one tick, of which the last counts (what ``step`` and ``run``
    pass on). Returns ``[(D, before, first, second, phase, schedule)]``."""
    out = []
    for d in spacings:
        for before in (None,) + GAITS:
            period = TIMING[before][0] if before else 1
            for phase in range(period):
                for first in GAITS:
                    for second in GAITS:
                        t1 = lead + phase
                        sched = ([(2, before)] if before else []) + [(t1, first)]
                        sched = sched + [(t1 + d, second)] if d else \
                            sched[:-1] + [(t1, second)]
                        out.append((d, before, first, second, phase, sched))
    return out


def random_cases(n=1000, seed=12, changes=(2, 6), spacings=range(0, 16)):
    """``n`` seeded random sequences: from idle or a running gait, ``changes`` gait
    spikes (2..6) of random gaits with random spacings (0 = in the same tick, where the
    last counts)."""
    rng = random.Random(seed)
    spacings = list(spacings)
    cases = []
    for _ in range(n):
        t, sched = 2, []
        if rng.random() < 0.75:
            sched.append((t, rng.choice(GAITS)))
            t += rng.randint(LEAD - 8, LEAD + 8)
        else:
            t += rng.randint(0, 10)
        for k in range(rng.randint(*changes)):
            if k:
                t += rng.choice(spacings)
            sched.append((t, rng.choice(GAITS)))
        cases.append(_one_per_tick(sched))
    return cases


def _one_per_tick(sched):
    """What the interface passes on: the last gait spike of each tick."""
    per = {}
    for t, g in sched:
        per[t] = g
    return sorted(per.items())


def refresh_cases(n=60, seed=3, ticks=160):
    """A gait started at tick 2..9, then ``1..25`` repeated spikes of it at random ticks
    from two ticks after the start on: ``[(start schedule, with repeats)]``. The repeats
    must change no output spike."""
    rng = random.Random(seed)
    cases = []
    for k in range(n):
        g = GAITS[k % len(GAITS)]
        t0 = rng.randint(2, 9)
        repeats = sorted(rng.sample(range(t0 + 2, ticks - 10), rng.randint(1, 25)))
        cases.append(([(t0, g)], [(t0, g)] + [(t, g) for t in repeats]))
    return cases


def spacing_table(cases, judged):
    """Per spacing D: ``{"cases", "failures", "worst_settle"}`` of :func:`rapid_cases`
    and their :func:`judge` results."""
    table = {}
    for (d, *_), res in zip(cases, judged):
        row = table.setdefault(d, {"cases": 0, "failures": 0, "worst_settle": 0})
        row["cases"] += 1
        if not res["ok"]:
            row["failures"] += 1
        if res["settle"] is None:
            row["worst_settle"] = None
        elif row["worst_settle"] is not None:
            row["worst_settle"] = max(row["worst_settle"], res["settle"])
    return table


def threshold_margins(schedules=None, ticks=None, design=Design()):
    """How close the network comes to a different decision, per population: over every
    tick and neuron not held refractory, the smallest amount (mV) by which the
    potential after the update is above threshold when the neuron fires, and below it
    when it does not; and how many inputs (first synapses of deltas, not the tails of
    the deltas that fired it) arrived at a neuron in the two ticks after it fired, when
    it is held: the design has none, so the refractory period never decides anything.

    Computed by a plain re-implementation of docs/spec.md §4 on the network's synapse
    list, independent of the engine, with the same inputs as :func:`.cpg.run`.
    """
    from .cpg import _per_tick, build_network
    from .neuron import Coefficients

    if schedules is None:
        schedules = [s for *_, s in rapid_cases(spacings=(1, 2, 3, 5))][::7] + \
            random_cases(40, seed=5)
    ticks = _ticks(schedules) if ticks is None else ticks
    net = build_network(design)
    n = net.n_neurons
    c = np.empty(n, dtype=object)
    pop_of = np.empty(n, dtype=object)
    for pop in net.populations.values():
        for k in range(pop.start, pop.start + pop.size):
            c[k] = Coefficients.of(pop.params, net.dt)
            pop_of[k] = pop
    dec = np.array([x.dec_E for x in c])
    init = np.array([x.init_E for x in c])
    em = np.array([x.em for x in c])
    R = np.array([x.R for x in c])
    nref = np.array([x.n_refrac for x in c])
    vrest = np.array([p.params.v_rest for p in pop_of])
    vth = np.array([p.params.v_thresh for p in pop_of])
    vreset = np.array([p.params.v_reset for p in pop_of])
    D = max(int(pr.delay.max()) for pr in net.projections) + 1
    syn = {}
    for pr in net.projections:
        sign = -1.0 if pr.receptor == "inhibitory" else 1.0
        for i, j, w, d in zip(pr.i, pr.j, pr.weight, pr.delay):
            syn.setdefault(net.pre_index(pr.pre) + int(i), []).append(
                (pr.post.start + int(j), sign * float(w), int(d), pr.label == "input"))
    names = sorted({p.name for p in net.populations.values()})
    fire_m = {k: math.inf for k in names}
    quiet_m = {k: math.inf for k in names}
    held_inputs = 0
    pops = np.array([p.name for p in pop_of])
    for sched in schedules:
        src = {t: net.n_neurons + net.sources["input"].start + g
               for t, g in _per_tick(sched, 0, ticks).items()}
        due = np.zeros((ticks + D + 1, n))
        first = np.zeros((ticks + D + 1, n), dtype=bool)        # a delta starts here
        v, cur = vrest.copy(), np.zeros(n)
        ref = np.zeros(n, int)
        last = np.full(n, -10)
        for t in range(ticks):
            held_inputs += int(np.count_nonzero(first[t] & (t - last <= 2) &
                                                (t - last >= 1) & (nref > 0)))
            cur = cur * dec + due[t] * init
            free = ref <= 0
            alpha = cur * R + vrest
            v = np.where(free, alpha - em * (alpha - v), v)
            ref = np.where(free, ref, ref - 1)
            fired = free & (v >= vth)
            quiet = free & ~fired
            for name in names:
                sel = pops == name
                f = fired & sel
                if f.any():
                    fire_m[name] = min(fire_m[name], float((v[f] - vth[f]).min()))
                q = quiet & sel
                if q.any():
                    quiet_m[name] = min(quiet_m[name], float((vth[q] - v[q]).min()))
            v = np.where(fired, vreset, v)
            ref = np.where(fired, nref, ref)
            last = np.where(fired, t, last)
            rows = list(np.flatnonzero(fired)) + ([src[t]] if t in src else [])
            for r in rows:
                for post, w, d, starts in syn.get(int(r), ()):
                    due[t + d, post] += w
                    if starts:
                        first[t + d, post] = True
    return {"fire_mV": fire_m, "quiet_mV": quiet_m, "inputs_while_held": held_inputs,
            "cases": len(schedules)}


def handover(design=Design()):
    """Over every switch from every phase (ticks after the gait spike): the latest FW
    output of the old gait and the first of the new one."""
    last_old, first_new = 0, None
    for old in GAITS:
        for new in GAITS:
            if new == old:
                continue
            for phase in range(TIMING[old][0]):
                out, sw, s, _ = switch_run(old, new, phase, design)
                tail = [t - sw for t, _ in fw_events(out) if sw <= t < sw + s]
                last_old = max([last_old] + tail)
                first_new = s if first_new is None else min(first_new, s)
    return {"last_old_output": last_old, "first_new_output": first_new}
