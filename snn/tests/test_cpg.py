"""The NeuroPod network: gaits, switches, re-selection, balance, the two interfaces."""

import numpy as np
import pytest

from npod.snn.cpg import SAFE_SPACING, Design, NeuroPodSNN, build_network, run
from npod.snn.gaits import GAITS, TARGET, analyse, fw_events, settle_ticks
from npod.snn.balance import track
from npod.snn.transitions import gait_table, transition_table, switch_run

#: The issue's bound and goal for the settle time, ms (= ticks).
BOUND, GOAL = 23, 12


def test_structure():
    net = build_network()
    sizes = {name: p.size for name, p in net.populations.items()}
    assert sizes == {"selector": 3, "walk": 8, "trot": 8, "run": 8, "output": 12}
    assert net.sources["input"].size == 3
    # every timing neuron drives exactly two output neurons (excitatory half of pulses)
    for gait in GAITS:
        ex = [p for p in net.projections
              if p.pre.name == gait and p.post.name == "output" and p.receptor == "excitatory"]
        pre = np.concatenate([p.i for p in ex])
        assert sorted(np.bincount(pre, minlength=8)[2:].tolist()) == [2] * 6


def test_home_until_the_first_gait_spike():
    out = run([], 200)
    assert all(len(t) == 0 for t in out.values())


@pytest.mark.parametrize("gait", GAITS)
def test_every_gait_matches_its_target(gait):
    row = gait_table(ticks=120)[gait]
    assert row["matches_target"], row
    assert row["period"] == TARGET[gait][0]
    assert set(row["coxa_lag"].values()) == {1}
    assert row["bw_follows_fw"]
    assert row["margin_mm"] > 0


def test_runs_forever():
    out = run([(0, "walk")], 10_000)
    rep = analyse(out, 9_900, 10_000)
    assert rep.gait == "walk"
    # every servo fired once per period all along
    assert all(len(out[s]) == pytest.approx(10_000 / 6, abs=2) for s in range(12))


def test_every_transition_settles_and_keeps_balance():
    table = transition_table()
    assert len(table) == 12
    worst = max(s for s, _ in table.values())
    for (old, new), (settle, margin) in table.items():
        assert settle is not None and settle <= BOUND, (old, new, settle)
        assert margin > 0, (old, new, margin)
    print(f"worst settle {worst} ms over {len(table)} switches")
    assert worst <= GOAL


@pytest.mark.parametrize("gait", GAITS)
def test_reselecting_the_running_gait_is_harmless(gait):
    for phase in range(TARGET[gait][0]):
        out, sw, settle, tr = switch_run(gait, gait, phase)
        assert settle is not None and settle <= GOAL
        assert tr.stable
        assert analyse(out, sw + settle, sw + 40).gait == gait


@pytest.mark.parametrize("spacing", [7, 8, 11])
def test_raw_network_handles_spikes_seven_ticks_apart(spacing):
    for first in GAITS:
        for second in GAITS:
            if first == second:
                continue
            sched = [(0, "run"), (30, first), (30 + spacing, second)]
            stop = 30 + spacing + 48
            out = run(sched, stop, min_spacing=0)
            s = settle_ticks(fw_events(out), second, 30 + spacing, stop)
            assert s is not None and s <= 6, (first, second, spacing, s)
            assert track(out, stop).stable


def test_raw_network_fails_on_spikes_one_tick_apart():
    # Why the interface holds spikes back: the first gait's first cycle is already
    # being written when the second spike arrives, and both gaits run on.
    out = run([(30, "walk"), (31, "trot")], 90, min_spacing=0)
    assert settle_ticks(fw_events(out), "trot", 31, 90) is None
    held = run([(30, "walk"), (31, "trot")], 90)
    assert settle_ticks(fw_events(held), "trot", 31, 90) == SAFE_SPACING - 1 + 6


def test_any_sequence_of_gait_spikes_through_the_interface():
    rng = np.random.default_rng(1)
    for trial in range(6):
        t, sched = 3, []
        for _ in range(12):
            sched.append((t, GAITS[rng.integers(0, 3)]))
            t += int(rng.integers(1, 16))
        stop = t + 40
        snn = NeuroPodSNN()
        out = snn.run(sched, stop)
        assert all(b - a >= SAFE_SPACING for (a, _), (b, _) in zip(snn.sent, snn.sent[1:]))
        assert snn.sent[-1][1] == sched[-1][1] == snn.gait
        assert track(out, stop).stable, (trial, sched)
        s = settle_ticks(fw_events(out), sched[-1][1], sched[-1][0], stop)
        assert s is not None and s <= GOAL, (trial, sched, s)


def test_step_and_run_agree():
    sched = [(3, 0), (40, 2), (70, 1), (71, 1), (100, "walk")]
    batch = run(sched, 140)
    snn = NeuroPodSNN()
    per_tick = {}
    for t, g in sched:
        per_tick.setdefault(t, []).append(g if isinstance(g, int) else GAITS.index(g))
    got = {a: [] for a in range(24)}
    for t in range(140):
        for a in snn.step(per_tick.get(t, [])):
            got[a].append(t)
    assert snn.tick == 140 and snn.gait == "walk"
    assert {a: list(v) for a, v in batch.items()} == got


def test_step_several_spikes_in_one_tick_last_wins():
    a, b = NeuroPodSNN(), NeuroPodSNN()
    outs_a = [a.step([0, 2] if t == 5 else []) for t in range(40)]
    outs_b = [b.step([2] if t == 5 else []) for t in range(40)]
    assert outs_a == outs_b and a.gait == "run"


def test_run_continues_from_step():
    snn = NeuroPodSNN()
    for t in range(20):
        snn.step([1] if t == 0 else [])
    out = snn.run([(30, "run")], 40)
    assert snn.tick == 60
    rep = analyse(out, 40, 60)
    assert rep.gait == "run"


@pytest.mark.parametrize("bad", [3, -1, "2", 1.5, None])
def test_unknown_gait_address(bad):
    with pytest.raises(ValueError, match="unknown gait"):
        NeuroPodSNN().step([bad])


def test_bad_calls():
    snn = NeuroPodSNN()
    with pytest.raises(ValueError, match="list of gait addresses"):
        snn.step(1)
    with pytest.raises(ValueError, match="schedule tick 50"):
        snn.run([(50, "walk")], 10)
    with pytest.raises(ValueError, match="unknown gait 'gallop'"):
        snn.run([(1, "gallop")], 10)
    with pytest.raises(ValueError, match="time_scale_factor"):
        NeuroPodSNN(time_scale_factor=0)
    with pytest.raises(ValueError, match="w_drive"):
        Design(w_drive=-1.0)
    with pytest.raises(ValueError, match="window"):
        Design(window=2)
    with pytest.raises(ValueError, match="d_input"):
        Design(d_input=0)
    with pytest.raises(ValueError, match="min_spacing"):
        NeuroPodSNN(min_spacing=-1)


def test_time_scale_factor():
    snn = NeuroPodSNN()
    assert snn.time_scale_factor == 100
    assert snn.wall_seconds(8) == pytest.approx(0.8)       # the paper's 800 ms
    for _ in range(10):
        snn.step()
    assert snn.wall_seconds() == pytest.approx(1.0)
    snn.time_scale_factor = 1
    assert snn.wall_seconds() == pytest.approx(0.01)


def test_design_margins():
    # The margins that make sPyNNaker's and Brian2's integration give the same spikes.
    from npod.snn.transitions import threshold_margins
    m = threshold_margins()
    assert m["fire_mV"] > 5 and m["quiet_driven_mV"] > 5 and m["quiet_mV"] > 5
    assert m["drive_within_2_ticks_of_a_spike"] == 0
