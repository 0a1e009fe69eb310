"""The timing table reproduces the docs/spec.md §4 targets; the checker sees what it should."""

import pytest

from npod.snn.gaits import (FW_DELAY, GAITS, JOINTS, LEGS, TARGET, TIMING, address,
                            analyse, check_bw, decode, fit_phase, fw_events, gait_code,
                            ideal, pattern, settle_ticks, strict_gait)


@pytest.mark.parametrize("gait", GAITS)
def test_timing_table_gives_the_target(gait):
    period, offsets = pattern(gait)
    t_period, rows = TARGET[gait]
    assert period == t_period
    assert offsets == {s: o for o, servos in enumerate(rows) for s in servos}
    # each timing neuron drives exactly two output neurons; every servo exactly once
    assert all(len(targets) == 2 for _, targets in TIMING[gait][1])
    assert sorted(s for _, t in TIMING[gait][1] for s, _ in t) == list(range(12))
    # no hop shorter than two ticks (what NEST can represent)
    assert min(d for _, t in TIMING[gait][1] for _, d in t) == FW_DELAY == 2


@pytest.mark.parametrize("gait", GAITS)
def test_femur_one_tick_before_its_coxa(gait):
    period, offsets = pattern(gait)
    for leg, (coxa, femur) in LEGS.items():
        assert (offsets[coxa] - offsets[femur]) % period == 1, leg


def test_run_is_a_tripod_walk_and_trot_tetrapods():
    def groups(gait):
        period, offsets = pattern(gait)
        return {frozenset(leg for leg, (c, f) in LEGS.items() if offsets[f] == o)
                for o in range(period)} - {frozenset()}
    assert groups("run") == {frozenset({"FR", "BR", "ML"}), frozenset({"MR", "FL", "BL"})}
    for gait in ("walk", "trot"):
        assert sorted(len(g) for g in groups(gait)) == [2, 2, 2]


def test_addresses():
    assert address("CFR", "FW") == 0 and address("FBL", "BW") == 23
    assert decode(13) == ("FFR", "BW") and decode(8) == ("CML", "FW")
    assert [decode(a)[0] for a in range(12)] == list(JOINTS)
    for bad in (24, -1, 3.0, "0", True):
        with pytest.raises(ValueError, match="unknown output address"):
            decode(bad)


def test_unknown_gait():
    assert gait_code("run") == 2 and gait_code(1) == 1
    for bad in (3, -1, "gallop", 1.0, None):
        with pytest.raises(ValueError, match="unknown gait"):
            gait_code(bad)


def test_unknown_address_in_a_spike_map():
    with pytest.raises(ValueError, match="'24'"):
        fw_events({"24": [1]})
    with pytest.raises(ValueError, match="'x'"):
        analyse({"x": [1]}, 0, 10)


def spikes_of(events, stop=None):
    out = {a: [] for a in range(24)}
    for t, s in sorted(events):
        out[s].append(t)
        out[s + 12].append(t + 1)
    return out


@pytest.mark.parametrize("gait", GAITS)
@pytest.mark.parametrize("phase", [0, 3])
def test_checker_names_a_perfect_pattern(gait, phase):
    spikes = spikes_of(ideal(gait, phase, 0, 60))
    rep = analyse(spikes, 0, 60)
    assert rep.gait == gait and rep.period == TARGET[gait][0]
    assert rep.phase == phase % TARGET[gait][0]
    assert set(rep.coxa_lag.values()) == {1}
    assert check_bw(spikes)


def test_checker_rejects_a_damaged_pattern():
    events = ideal("walk", 0, 0, 60)
    events.discard(next(e for e in sorted(events) if e[0] > 30))
    assert analyse(spikes_of(events), 0, 60).gait is None
    assert analyse(spikes_of(events), 40, 60).gait == "walk"
    bad = spikes_of(ideal("run", 0, 0, 20))
    bad[13] = [t + 1 for t in bad[13]]
    assert not check_bw(bad)


def test_settle_counts_to_the_first_clean_tick():
    old = {e for e in ideal("walk", 0, 0, 50)}
    new = {e for e in ideal("trot", 2, 57, 100)}
    events = old | new
    # the last walk events are at tick 49, trot from 57 on: settled at 57
    assert settle_ticks(events, "trot", 50, 100) == 7
    assert settle_ticks(events, "run", 50, 100) is None
    assert settle_ticks(ideal("run", 1, 0, 80), "run", 20, 80) == 0
    assert fit_phase(new, "trot", 60, 90) == 2


def test_strict_checker_wants_exactly_one_pattern_fw_and_bw():
    good = spikes_of(ideal("trot", 2, 0, 60))
    assert strict_gait(good, 10, 60) == ("trot", 2)
    # the FW-only checker and the strict one agree on a perfect pattern
    assert analyse(good, 10, 60).gait == "trot"
    # two sCPGs at once (walk on top of trot): the FW checker may still fit nothing,
    # the strict one never names a gait
    both = spikes_of(ideal("trot", 2, 0, 60) | ideal("walk", 0, 0, 60))
    assert strict_gait(both, 10, 60) is None
    # the same gait twice, half a period apart (every servo fires twice per cycle)
    twice = spikes_of(ideal("walk", 0, 0, 60) | ideal("walk", 3, 0, 60))
    assert strict_gait(twice, 10, 60) is None and analyse(twice, 10, 60).gait is None
    # one missing FW, or one extra
    events = ideal("run", 1, 0, 60)
    missing = spikes_of(events - {next(e for e in sorted(events) if e[0] > 30)})
    assert strict_gait(missing, 10, 60) is None
    assert strict_gait(spikes_of(events | {(33, 0)}), 10, 60) is None
    # BW out of step: right FW, one BW a tick late
    late = spikes_of(events)
    late[12 + 0] = [t + 1 if 30 < t < 40 else t for t in late[12]]
    assert analyse(late, 10, 60).gait == "run" and strict_gait(late, 10, 60) is None
    # a BW at the first tick belongs to a FW before the window: not looked at
    assert strict_gait(spikes_of(events), 31, 60) is not None
    # nothing at all is no gait
    assert strict_gait({a: [] for a in range(24)}, 0, 60) is None
