"""Gaits: the servo/address map, the target patterns, the one timing-neuron-to-servo
table, and the pattern checkers that turn output spike trains into per-leg phases and
name the gait they see.

Ref: docs/spec.md §3 (joint order, FW/BW addresses) and §4 (target patterns, read off the
IWANN 2017 raster).

Addresses: output neuron ``s`` of the 24-neuron output population is output address
``s``: ``s < 12`` is the FW action of servo ``s``, ``12 + s`` its BW action, which the
network fires one tick after the FW.

Two checkers: :func:`analyse` (and :func:`settle_ticks`) look at the FW spikes, as the
co-simulation sees them at the servo pins; :func:`strict_gait` is the strict one: a
window of output is a gait only if its FW *and* BW spikes are exactly that gait's
pattern at some phase -- no extra spike, no missing one -- so that two superposed
sCPGs, or a BW that does not follow its FW, never pass.
"""

from dataclasses import dataclass, field

import numpy as np

__all__ = ["JOINTS", "LEGS", "GAITS", "N_SERVOS", "N_ADDRESSES", "TARGET", "TIMING",
           "FW_DELAY", "gait_code", "gait_name", "address", "decode", "pattern",
           "fw_events", "bw_events", "check_bw", "ideal", "fit_phase", "settle_ticks",
           "strict_gait", "GaitReport", "analyse"]

#: Servo order (docs/spec.md §3). C = coxa, F = femur; F/M/B = front/middle/back; R/L.
JOINTS = ("CFR", "FFR", "CMR", "FMR", "CBR", "FBR", "CFL", "FFL", "CML", "FML", "CBL",
          "FBL")
N_SERVOS = len(JOINTS)
N_ADDRESSES = 2 * N_SERVOS

#: Legs, each as (coxa servo, femur servo).
LEGS = {leg: (JOINTS.index("C" + leg), JOINTS.index("F" + leg))
        for leg in ("FR", "MR", "BR", "FL", "ML", "BL")}

#: Gait codes, as the FPGA sends them (docs/spec.md §1): 0 walk, 1 trot, 2 run.
GAITS = ("walk", "trot", "run")

#: Target patterns (docs/spec.md §4): period in ticks and, for each offset in the cycle, the
#: servos whose FW address fires at that offset.
TARGET = {
    "walk": (6, ((1, 9), (0, 8), (5, 7), (4, 6), (3, 11), (2, 10))),
    "trot": (6, ((3, 7), (2, 6), (1, 11), (0, 10), (5, 9), (4, 8))),
    "run": (4, ((1, 5, 9), (0, 4, 8), (3, 7, 11), (2, 6, 10))),
}

#: Fewest ticks from a timing neuron's spike to the FW spike it causes: every hop in the
#: network takes at least two ticks, so that every PyNN backend can represent it
#: (``pynn_export``; NEST's shortest delay is one step, and a hop there takes one tick
#: more than on SpiNNaker).
FW_DELAY = 2

#: THE neuron-to-servo map, the only place it is written down. For each gait: the
#: period, and for each of the sCPG's six timing neurons (0..5): the tick of the cycle
#: at which it fires, and the two output neurons (servos) it drives, each with the
#: delay of that synapse in ticks (the BW output neuron of the same servo is driven one
#: tick later). :mod:`.cpg` builds the network from this table; a test checks that it
#: reproduces :data:`TARGET`.
#:
#: Walk and trot: every timing neuron drives the pair of servos that move together.
#: Run fires three servos per tick, which six neurons of two servos each cannot do with
#: equal delays; so there timing neurons 1 and 4 drive a femur and the coxa of the same
#: leg, the coxa one tick later (delay 3), and fire together with neurons 0 and 3 --
#: "in run, two timing neurons fire at once" (docs/spec.md §4).
TIMING = {
    "walk": (6, ((0, ((1, 2), (9, 2))),
                 (1, ((0, 2), (8, 2))),
                 (2, ((5, 2), (7, 2))),
                 (3, ((4, 2), (6, 2))),
                 (4, ((3, 2), (11, 2))),
                 (5, ((2, 2), (10, 2))))),
    "trot": (6, ((0, ((3, 2), (7, 2))),
                 (1, ((2, 2), (6, 2))),
                 (2, ((1, 2), (11, 2))),
                 (3, ((0, 2), (10, 2))),
                 (4, ((5, 2), (9, 2))),
                 (5, ((4, 2), (8, 2))))),
    "run": (4, ((0, ((1, 2), (5, 2))),
                (0, ((9, 2), (8, 3))),
                (1, ((0, 2), (4, 2))),
                (2, ((3, 2), (7, 2))),
                (2, ((11, 2), (10, 3))),
                (3, ((2, 2), (6, 2))))),
}


def gait_code(gait):
    """The gait code (0, 1, 2) of a gait given by name or code.

    Raises
    ------
    ValueError
        Naming the unknown gait.
    """
    if isinstance(gait, str):
        if gait not in GAITS:
            raise ValueError(f"unknown gait {gait!r}; known: {', '.join(GAITS)}")
        return GAITS.index(gait)
    if isinstance(gait, bool) or not isinstance(gait, (int, np.integer)) or \
            not 0 <= gait < len(GAITS):
        raise ValueError(f"unknown gait address {gait!r}; the gait spike addresses are "
                         f"0 (walk), 1 (trot) and 2 (run)")
    return int(gait)


def gait_name(gait):
    return GAITS[gait_code(gait)]


def address(servo, action):
    """Output address of ``servo`` (index or joint name) doing ``action`` ("FW"/"BW")."""
    if isinstance(servo, str):
        if servo not in JOINTS:
            raise ValueError(f"unknown joint {servo!r}")
        servo = JOINTS.index(servo)
    if not 0 <= servo < N_SERVOS:
        raise ValueError(f"unknown servo {servo!r}")
    if action not in ("FW", "BW"):
        raise ValueError(f"action must be 'FW' or 'BW', got {action!r}")
    return servo + (N_SERVOS if action == "BW" else 0)


def decode(addr):
    """``(joint, action)`` of an output address (docs/spec.md §3).

    Raises
    ------
    ValueError
        If ``addr`` is not one of the 24 output addresses.
    """
    if isinstance(addr, bool) or not isinstance(addr, (int, np.integer)) or \
            not 0 <= addr < N_ADDRESSES:
        raise ValueError(f"unknown output address {addr!r}; output addresses are "
                         f"0..{N_ADDRESSES - 1}")
    return JOINTS[addr % N_SERVOS], ("BW" if addr >= N_SERVOS else "FW")


def pattern(gait):
    """``(period, {servo: offset})`` implied by :data:`TIMING`: the FW offset of each
    servo, counted from :data:`FW_DELAY` ticks after timing neuron 0 fires."""
    period, rows = TIMING[gait_name(gait)]
    offsets = {}
    for fire, targets in rows:
        for servo, delay in targets:
            offsets[servo] = (fire + delay - FW_DELAY) % period
    return period, offsets


def _spike_map(spikes):
    """Validate a map ``address -> ticks`` (keys int or str) and return int keys."""
    out = {}
    for key, ticks in spikes.items():
        a = key
        if isinstance(key, str):
            try:
                a = int(key)
            except ValueError:
                raise ValueError(f"unknown output address {key!r}") from None
        try:
            decode(a)
        except ValueError:
            raise ValueError(f"unknown output address {key!r}; output addresses are "
                             f"0..{N_ADDRESSES - 1}") from None
        out[a] = np.asarray(ticks, dtype=np.int64)
    return out


def fw_events(spikes):
    """The set of ``(tick, servo)`` FW events in a map ``address -> ticks``."""
    return {(int(t), a) for a, ticks in _spike_map(spikes).items() if a < N_SERVOS
            for t in ticks}


def bw_events(spikes):
    """The set of ``(tick, servo)`` BW events in a map ``address -> ticks``."""
    return {(int(t), a - N_SERVOS) for a, ticks in _spike_map(spikes).items()
            if a >= N_SERVOS for t in ticks}


def check_bw(spikes):
    """True if every BW address fires exactly one tick after its FW address."""
    m = _spike_map(spikes)
    empty = np.zeros(0, np.int64)
    return all(np.array_equal(np.sort(m.get(s + N_SERVOS, empty)),
                              np.sort(m.get(s, empty)) + 1) for s in range(N_SERVOS))


def ideal(gait, phase, start, stop):
    """The FW events of ``gait`` in ticks ``start..stop-1``, offset 0 at ``phase``."""
    period, offsets = pattern(gait)
    return {(t, s) for s, o in offsets.items() for t in range(start, stop)
            if (t - phase - o) % period == 0}


def fit_phase(events, gait, start, stop):
    """The phase at which ``events`` equal ``gait``'s pattern exactly over
    ``start..stop-1``, or None."""
    period, _ = pattern(gait)
    window = {e for e in events if start <= e[0] < stop}
    for phase in range(period):
        if window == ideal(gait, phase, start, stop):
            return phase
    return None


def settle_ticks(events, gait, switch, stop, tail=None):
    """Ticks from a gait spike at ``switch`` until the output is ``gait``'s stable
    pattern, or None if it is not by ``stop``.

    The phase is fitted on the last ``tail`` ticks (default three periods) before
    ``stop``; the output has settled at the tick after the last one, from ``switch`` on,
    where it differs from that phase-fitted pattern.
    """
    period, _ = pattern(gait)
    tail = 3 * period if tail is None else tail
    phase = fit_phase(events, gait, stop - tail, stop)
    if phase is None:
        return None
    want = ideal(gait, phase, switch, stop)
    have = {e for e in events if switch <= e[0] < stop}
    wrong = want ^ have
    if not wrong:
        return 0
    return max(t for t, _ in wrong) + 1 - switch


def strict_gait(spikes, start, stop):
    """``(gait, phase)`` if the output in ticks ``start..stop-1`` is exactly one gait's
    pattern, else None -- the strict checker.

    Exactly means: the FW events in the window are that gait's FW pattern at some phase,
    every one of them and nothing else, and the BW events in ticks ``start+1..stop-1``
    are exactly those FW events one tick later (a BW in tick ``start`` belongs to a FW
    before the window and is not looked at). Two superposed sCPGs, a missing or doubled
    spike, or a BW out of step all fail.
    """
    m = _spike_map(spikes)
    fw = {(int(t), a) for a, ts in m.items() if a < N_SERVOS for t in ts
          if start <= t < stop}
    bw = {(int(t), a - N_SERVOS) for a, ts in m.items() if a >= N_SERVOS for t in ts
          if start < t < stop}
    if bw != {(t + 1, s) for t, s in fw if t + 1 < stop}:
        return None
    for gait in GAITS:
        phase = fit_phase(fw, gait, start, stop)
        if phase is not None:
            return gait, phase
    return None


@dataclass
class GaitReport:
    """What :func:`analyse` sees in a stretch of output.

    Members
    -------
    gait : str or None
        The target gait the output matches exactly (at some phase), if any.
    period : int or None
        Period in ticks, from the femur spikes.
    leg_phase : dict
        Per leg, the tick of its femur FW spikes within the period (None if it did not
        step).
    coxa_lag : dict
        Per leg, ticks from femur FW to coxa FW (the target has 1 everywhere).
    phase : int or None
        The phase of the matching target.
    """

    gait: str = None
    period: int = None
    leg_phase: dict = field(default_factory=dict)
    coxa_lag: dict = field(default_factory=dict)
    phase: int = None


def analyse(spikes, start, stop):
    """Per-leg phases, period and the name of the gait in ticks ``start..stop-1`` of a
    map ``address -> ticks``."""
    events = {e for e in fw_events(spikes) if start <= e[0] < stop}
    rep = GaitReport()
    femur = {leg: sorted(t for t, s in events if s == f) for leg, (c, f) in LEGS.items()}
    gaps = [b - a for ts in femur.values() for a, b in zip(ts, ts[1:])]
    if gaps:
        rep.period = int(np.median(gaps))
    for leg, (c, f) in LEGS.items():
        ts = femur[leg]
        rep.leg_phase[leg] = None if not ts or not rep.period else ts[0] % rep.period
        coxa = sorted(t for t, s in events if s == c)
        lags = [min((b - a for b in coxa if b >= a), default=None) for a in ts]
        lags = [x for x in lags if x is not None]
        rep.coxa_lag[leg] = int(np.median(lags)) if lags else None
    for gait in GAITS:
        phase = fit_phase(events, gait, start, stop)
        if phase is not None:
            rep.gait, rep.phase = gait, phase
            break
    return rep
