"""Measure the network: each gait's pattern, every switch's settle time, the balance.

A switch is measured from every phase of the old gait (the gait spike can arrive at any
tick of its cycle), and the worst case is reported. "idle" is the robot at home before
its first gait spike.
"""

from .balance import Geometry, track
from .cpg import Design, run
from .gaits import GAITS, TIMING, analyse, check_bw, fw_events, fit_phase, settle_ticks

__all__ = ["LEAD", "TAIL", "gait_run", "switch_run", "transition_table", "gait_table"]

#: Ticks the old gait runs before a switch, and ticks measured after it.
LEAD, TAIL = 30, 48


def gait_run(gait, ticks=120, design=Design()):
    """One gait from power-up: its spikes and what the checker sees in the last half."""
    out = run([(0, gait)], ticks, design)
    rep = analyse(out, ticks // 2, ticks)
    return out, rep


def switch_run(old, new, phase=0, design=Design(), lead=LEAD, tail=TAIL):
    """``old`` (a gait or None for idle) from tick 0, then ``new`` at ``lead + phase``.

    Returns ``(spikes, switch_tick, settle_ticks or None, balance Track)``.
    """
    switch = lead + phase
    schedule = ([(0, old)] if old is not None else []) + [(switch, new)]
    ticks = switch + tail
    out = run(schedule, ticks, design)
    settle = settle_ticks(fw_events(out), new, switch, ticks)
    return out, switch, settle, track(out, ticks, Geometry())


def transition_table(design=Design()):
    """Worst settle (ticks) and worst balance margin (mm) of every ordered switch,
    over all phases of the old gait: ``{(old, new): (settle, margin)}`` with old in
    (None, walk, trot, run) and new in (walk, trot, run) -- the six transitions, the
    three starts from idle, and the three re-selections of the running gait."""
    table = {}
    for old in (None,) + GAITS:
        period = TIMING[old][0] if old else 1
        for new in GAITS:
            worst, margin = 0, float("inf")
            for phase in range(period):
                _, _, s, tr = switch_run(old, new, phase, design)
                worst = None if (s is None or worst is None) else max(worst, s)
                margin = min(margin, tr.min_margin)
            table[(old, new)] = (worst, margin)
    return table


def gait_table(design=Design(), ticks=120):
    """Per gait: ``{"period", "matches_target", "phase", "leg_phase", "coxa_lag",
    "bw_follows_fw", "margin"}`` from a run of ``ticks`` ticks."""
    table = {}
    for gait in GAITS:
        out, rep = gait_run(gait, ticks, design)
        period = TIMING[gait][0]
        table[gait] = {
            "period": rep.period,
            "matches_target": rep.gait == gait and rep.period == period and
            fit_phase(fw_events(out), gait, ticks // 2, ticks) is not None,
            "seen_as": rep.gait,
            "leg_phase": rep.leg_phase,
            "coxa_lag": rep.coxa_lag,
            "bw_follows_fw": check_bw({a: [t for t in ts if t < ticks - 1]
                                       if a < 12 else ts for a, ts in out.items()}),
            "margin_mm": track(out, ticks).min_margin,
        }
    return table


def spacing_table(max_spacing=12, min_spacing=0, design=Design()):
    """Two gait spikes ``D`` ticks apart, for D = 1..``max_spacing``: how many of the
    24 cases (idle or a running gait before, then every ordered pair of different
    gaits) fail to end in the second gait's pattern within 12 ms of it, or lose
    balance. ``min_spacing`` is the interface's hold-off (0: the raw network).

    Returns ``{D: [failing cases as (before, first, second, settle, margin)]}``.
    """
    out = {}
    for spacing in range(1, max_spacing + 1):
        bad = []
        for before in (None,) + GAITS:
            for first in GAITS:
                for second in GAITS:
                    if first == second:
                        continue
                    sched = ([(0, before)] if before else []) + \
                        [(LEAD, first), (LEAD + spacing, second)]
                    stop = LEAD + spacing + TAIL
                    out_ = run(sched, stop, design, min_spacing=min_spacing)
                    s = settle_ticks(fw_events(out_), second, LEAD + spacing, stop)
                    m = track(out_, stop).min_margin
                    if s is None or s > 12 or m <= 0:
                        bad.append((before, first, second, s, round(m, 1)))
        out[spacing] = bad
    return out
