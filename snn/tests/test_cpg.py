"""The NeuroPod network: gaits, switches, any sequence of gait spikes, repeats, balance,
the two interfaces. Every case is judged by the strict checker (transitions.judge)."""

import numpy as np
import pytest

from npod.snn.cpg import (HANDOVER, RHYTHMS, TIMING0, Design, NeuroPodSNN, build_network,
                          run, run_cases, start_effects, stop_effects, stop_gates)
from npod.snn.gaits import GAITS, TARGET, TIMING, analyse, strict_gait
from npod.snn.neuron import IWANN2017
from npod.snn.transitions import (SETTLE_BOUND, evaluate, gait_table, judge, random_cases,
                                  rapid_cases, refresh_cases, spacing_table,
                                  threshold_margins, transition_table)

#: The paper's bound for the settle time, ms (= ticks).
PAPER = 23


def test_structure():
    net = build_network()
    sizes = {name: p.size for name, p in net.populations.items()}
    assert sizes == {"selector": 3, "stop": 32, "walk": 8, "trot": 8, "run": 8,
                     "output": 24}
    assert net.sources["input"].size == 3
    # the sCPGs and the outputs have the IWANN 2017 parameters, the gates no
    # refractory period and otherwise the same
    for name, p in net.populations.items():
        if name in ("selector", "stop"):
            assert p.params == IWANN2017.__class__(tau_refrac=0.0)
        else:
            assert p.params == IWANN2017
    # every timing neuron drives exactly two FW and two BW neurons (first synapse of
    # each delta), and the outputs are driven by nothing else but vetoes
    for gait in GAITS:
        ex = [p for p in net.projections if p.pre.name == gait and
              p.post.name == "output" and p.label == "input"]
        pre = np.concatenate([p.i for p in ex])
        post = np.concatenate([p.j for p in ex])
        assert sorted(np.bincount(pre, minlength=8)[TIMING0:].tolist()) == [4] * 6
        assert sorted(post.tolist()) == list(range(24))
    assert {p.pre.name for p in net.projections if p.post.name == "output"} == \
        set(GAITS) | {"stop"}
    # no hop shorter than two ticks, none longer than a SpiNNaker row holds (16)
    delays = np.concatenate([p.delay for p in net.projections])
    assert delays.min() == 2 and delays.max() < 16


def test_schedules_are_consistent():
    # each sCPG: green/red a half period apart, every timing neuron once per period
    for gait, r in RHYTHMS.items():
        period = TIMING[gait][0]
        assert r.period == period and (r.cycle[1] - r.cycle[0]) % period == period // 2
        assert sorted({r.cycle[n] for n in range(TIMING0, TIMING0 + 6)}) == \
            list(range(period))
        # a start kicks the sCPG into cycle tick 0 two ticks later, with the ring
        kicks = start_effects(gait)
        assert min(t for _, t in kicks) == 2
        assert any(n in (0, 1) for n, _ in kicks)
    # a stop vetoes nothing that a start of the same gait two or more ticks later kicks
    # (they would cancel each other)
    for gait, tick, _ in stop_gates():
        vetoes, out, seen = stop_effects(gait, tick)
        assert min(t for _, t in vetoes) >= 2 and min(t for _, t in out) >= 2
        assert set(seen) == set(HANDOVER)
        for later in range(2, 12):
            assert not set(vetoes) & {(n, t + later) for n, t in start_effects(gait)}


def test_home_until_the_first_gait_spike():
    out = run([], 200)
    assert all(len(t) == 0 for t in out.values())


@pytest.mark.parametrize("gait", GAITS)
def test_every_gait_matches_its_target_strictly(gait):
    row = gait_table(ticks=120)[gait]
    assert row["matches_target"] and row["strict"], row
    assert row["period"] == TARGET[gait][0]
    assert set(row["coxa_lag"].values()) == {1}
    assert row["bw_follows_fw"]
    assert row["margin_mm"] > 0


def test_bw_is_made_by_the_network():
    # BW address 12+s is output neuron 12+s, firing exactly one tick after FW neuron s
    out = run([(2, "trot"), (40, "run")], 90)
    for s in range(12):
        assert len(out[s]) > 10
        assert list(out[12 + s]) == [t + 1 for t in out[s] if t + 1 < 90]


def test_runs_forever():
    out = run([(2, "walk")], 10_000)
    assert strict_gait(out, 9_900, 10_000)[0] == "walk"
    # every servo fired once per period all along
    assert all(len(out[s]) == pytest.approx(10_000 / 6, abs=2) for s in range(12))


def test_every_transition_settles_and_keeps_balance():
    table = transition_table()
    assert len(table) == 12
    for (old, new), (settle, margin) in table.items():
        assert settle is not None and settle <= SETTLE_BOUND <= PAPER, (old, new, settle)
        assert margin > 0, (old, new, margin)
        if old == new:
            assert settle == 0                   # a repeat of the running gait
    print("worst settle", max(s for s, _ in table.values()), "ms")


def test_two_spikes_at_every_spacing_and_phase():
    # 0..12 ticks apart, idle or any gait running, every phase, every ordered pair:
    # 1989 cases, all judged strictly (FW and BW, one sCPG, balance)
    cases = rapid_cases()
    judged = evaluate([c[-1] for c in cases])
    table = spacing_table(cases, judged)
    assert sorted(table) == list(range(13))
    assert all(row["cases"] == 153 for row in table.values())
    bad = [(c[:5], r["why"]) for c, r in zip(cases, judged) if not r["ok"]]
    assert not bad, bad[:5]
    assert max(row["worst_settle"] for row in table.values()) <= SETTLE_BOUND


def test_a_thousand_random_sequences():
    cases = random_cases(1000, seed=12)
    assert len(cases) == 1000
    assert {len(c) for c in cases} >= {2, 3, 4, 5, 6, 7}
    judged = evaluate(cases)
    bad = [(c, r["why"]) for c, r in zip(cases, judged) if not r["ok"]]
    assert not bad, bad[:3]
    assert max(r["settle"] for r in judged) <= SETTLE_BOUND


def test_repeated_spikes_of_the_running_gait_change_nothing():
    cases = refresh_cases(60)
    plain = run_cases([c[0] for c in cases], 160)
    repeated = run_cases([c[1] for c in cases], 160)
    for (only, many), a, b in zip(cases, plain, repeated):
        assert len(many) > len(only)
        assert all(list(a["output"][k]) == list(b["output"][k]) for k in range(24)), many


def test_a_repeat_right_after_the_start_moves_the_start():
    # A second spike of the gait in the tick after the first (before it runs) is the
    # spike that starts it: one tick later, the same pattern.
    a = run([(10, "run")], 80)
    b = run([(10, "run"), (11, "run")], 80)
    assert all(list(b[k]) == [t + 1 for t in a[k] if t + 1 < 80] for k in range(24))


def test_several_spikes_in_one_tick_on_the_raw_network_keep_the_gait():
    # The network cannot order spikes of one tick: different gaits in one tick cancel
    # each other (and anything pending), the running gait goes on.
    net = build_network()
    for before in GAITS:
        for pair in ((0, 1), (0, 2), (1, 2), (0, 1, 2)):
            for phase in range(6):
                sim = net.build()
                inputs = [(2, "input", GAITS.index(before))] + \
                    [(30 + phase, "input", g) for g in pair]
                rec = sim.run(100, inputs)
                out = {a: tr for a, tr in enumerate(rec.trains("output"))}
                assert strict_gait(out, 30, 100)[0] == before, (before, pair, phase)


def test_exactly_one_scpg_is_active():
    res = run_cases([[(2, "walk"), (30, "run"), (31, "trot"), (33, "walk"), (34, "run")]],
                    120, populations=("output",) + GAITS)[0]
    assert judge([(2, "walk"), (30, "run"), (31, "trot"), (33, "walk"), (34, "run")],
                 res, 120)["ok"]
    # and a case where it would not be: the judge sees a second running sCPG
    fake = dict(res)
    fake["walk"] = [np.array([100])] + list(res["walk"][1:])
    assert judge([(2, "walk"), (34, "run")], fake, 120)["others"] == ["walk"]


def test_step_and_run_agree():
    sched = [(3, 0), (40, 2), (70, 1), (71, 1), (72, 0), (100, "walk")]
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
    assert snn.sent == [(3, "walk"), (40, "run"), (70, "trot"), (71, "trot"), (72, "walk"),
                        (100, "walk")]


def test_step_several_spikes_in_one_tick_last_wins():
    a, b = NeuroPodSNN(), NeuroPodSNN()
    outs_a = [a.step([0, 2] if t == 5 else []) for t in range(40)]
    outs_b = [b.step([2] if t == 5 else []) for t in range(40)]
    assert outs_a == outs_b and a.gait == "run" and a.sent == [(5, "run")]


def test_run_continues_from_step():
    snn = NeuroPodSNN()
    for t in range(20):
        snn.step([1] if t == 2 else [])
    out = snn.run([(30, "run")], 40)
    assert snn.tick == 60
    assert analyse(out, 45, 60).gait == "run"
    assert strict_gait(out, 45, 60)[0] == "run"


def test_the_old_gait_stops_before_the_new_one_starts():
    # every switch from every phase: the old gait's last FW at most 4 ticks after the
    # spike, the new one's first 7 ticks after it (three ticks without a FW between)
    from npod.snn.transitions import handover
    h = handover()
    assert h["last_old_output"] <= 4 and h["first_new_output"] == 7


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
    with pytest.raises(ValueError, match="schedule entry"):
        snn.run([(1, "walk", 3)], 10)
    with pytest.raises(ValueError, match="time_scale_factor"):
        NeuroPodSNN(time_scale_factor=0)
    with pytest.raises(ValueError, match="w_drive"):
        Design(w_drive=-1.0)
    with pytest.raises(ValueError, match="w_block"):
        Design(w_block=float("nan"))
    with pytest.raises(ValueError, match="tau_syn"):
        Design(params=IWANN2017.__class__(tau_syn_I=3.0))
    with pytest.raises(ValueError, match="dt = 1 ms"):
        build_network(dt=0.5)
    with pytest.raises(ValueError, match="design must be a Design"):
        NeuroPodSNN(design="default")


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
    # How far every neuron stays from the other decision (independent re-implementation
    # of docs/spec.md §4), and that no input ever reaches a neuron while it is held:
    # what makes sPyNNaker, NEST and Brian2 give the same spikes.
    m = threshold_margins()
    assert m["inputs_while_held"] == 0
    for name in ("walk", "trot", "run", "output", "selector"):
        assert m["fire_mV"][name] > 10 and m["quiet_mV"][name] > 10, name
    assert m["fire_mV"]["stop"] > 4.5 and m["quiet_mV"]["stop"] > 4.5
