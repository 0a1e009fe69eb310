"""make snn, make bench and the sweep: the files they write and their shape."""

import json

import pytest

from npod.snn import benchmark, cli, sweep
from npod.snn.gaits import GAITS


@pytest.fixture(scope="module")
def snn_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("snn")
    # the backends' rapid-change tables are what test_pynn_export checks; here the
    # engine's alone
    assert cli.main(["--out", str(out), "--backends", "none"]) == 0
    return out


def test_spikes_json(snn_out):
    data = json.loads((snn_out / "spikes.json").read_text())
    assert set(data["runs"]) == {"walk", "trot", "run", "switch"}
    for name, r in data["runs"].items():
        assert set(r["spikes"]) == {str(a) for a in range(24)}
        assert all(isinstance(t, int) and 0 <= t < r["ticks"]
                   for ts in r["spikes"].values() for t in ts)
        assert all(len(p) == 2 and p[1] in GAITS for p in r["schedule"])
    assert [g for _, g in data["runs"]["switch"]["schedule"]] == \
        ["walk", "trot", "run", "walk"]
    # BW is FW one tick later, from the network's own BW neurons
    sw = data["runs"]["switch"]["spikes"]
    assert sw["13"] == [t + 1 for t in sw["1"] if t + 1 < data["runs"]["switch"]["ticks"]]


def test_summary_json(snn_out):
    s = json.loads((snn_out / "summary.json").read_text())
    for g in GAITS:
        assert s["gaits"][g]["matches_target"] is True and s["gaits"][g]["strict"] is True
        assert s["gaits"][g]["period_ms"] == {"walk": 6, "trot": 6, "run": 4}[g]
    six = [f"{a}->{b}" for a in GAITS for b in GAITS if a != b]
    for k in six + [f"idle->{g}" for g in GAITS] + [f"{g}->{g}" for g in GAITS]:
        assert isinstance(s["transitions"][k]["settle_ms"], float), k
    assert s["worst_settle_ms"] == max(s["transitions"][k]["settle_ms"]
                                       for k in six + [f"idle->{g}" for g in GAITS])
    assert s["worst_settle_ms"] <= s["goal_settle_ms"] <= s["paper_settle_ms"]
    assert s["stability_margin_mm"] > 0 and s["stable_everywhere"] is True
    assert [x["gait"] for x in s["switch_run"]] == ["walk", "trot", "run", "walk"]
    assert all(x["strict"] for x in s["switch_run"])
    rapid = s["rapid_gait_changes"]
    assert set(rapid["tables"]) == {"engine"} and rapid["cases"] == 13 * 153
    assert all(row == {"cases": 153, "failures": 0, "worst_settle": row["worst_settle"]}
               for row in rapid["tables"]["engine"].values())
    assert s["random_sequences"]["cases"] == 1000 and s["random_sequences"]["failures"] == 0
    assert s["repeated_spikes"]["changed"] == 0
    assert s["threshold_margins_mV"]["inputs_while_held"] == 0


def test_rapid_table_text():
    rapid = {"tables": {"engine": {"0": {"cases": 153, "failures": 0, "worst_settle": 7}},
                        "nest": {"0": {"cases": 153, "failures": 2, "worst_settle": None}}}}
    text = cli.rapid_table_text(rapid)
    assert "engine" in text and "nest" in text
    assert "0 /  7 ms" in text and "2 / None ms" in text


def test_rasters_and_script(snn_out):
    for name in ("walk", "trot", "run", "switch", "network"):
        png = (snn_out / f"raster_{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "def build_from_spec" in (snn_out / "neuropod_pynn.py").read_text()


def test_bad_options(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--bogus"])
    assert e.value.code == 2
    capsys.readouterr()
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit):
        cli.main(["--out", str(f)])
    err = capsys.readouterr().err
    assert "is an existing file" in err and "\n" not in err.strip()
    with pytest.raises(SystemExit):
        cli.main(["--backends", "neuron"])
    assert "unknown backend 'neuron'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        sweep.main(["--w-drive", "8,x"])
    with pytest.raises(SystemExit):
        benchmark.main(["--simulators", "engine,neuron"])
    assert "unknown simulator 'neuron'" in capsys.readouterr().err


def test_bench_quick(tmp_path):
    assert benchmark.main(["--quick", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "snn.json").read_text())
    sbs = data["side_by_side"]
    assert set(sbs["table"]) == {"engine", "pyNN.nest", "pyNN.brian2"}
    assert sbs["same_spikes"] is True
    for row in sbs["table"].values():
        assert row["process_cpu_s"] > 0 and row["spikes"] > 100
        assert row["run_s"] <= row["process_cpu_s"]
    assert data["realtime_factor"] > 0 and data["neuron_updates_per_s"] > 0
    assert data["realtime_factor_10k_1M"] > 0
    assert [r["neurons"] for r in data["scaling"]] == [100, 300, 1000, 3000, 10000]
    assert data["scaling"][-1]["synapses"] == 1_000_000
    assert all(r["rate_hz"] > 1 for r in data["scaling"])


def test_sweep_separates_good_from_bad():
    rows, info = sweep.sweep({"w_drive": [3.0, 8.0], "w_phase": [2.83, 5.0]})
    ok = {(r["w_drive"], r["w_phase"]): r["ok"] for r in rows}
    # 3 nA is below the 4.24 nA a delta needs to fire a resting neuron; a phase input
    # of 5 nA (17.7 mV) fires a stop gate alone and stops the running gait unasked
    assert ok == {(3.0, 2.83): False, (3.0, 5.0): False, (8.0, 2.83): True,
                  (8.0, 5.0): False}
    assert info["neuron_updates_per_s"] > 0
    best = [r for r in rows if r["w_drive"] == 8.0 and r["w_phase"] == 2.83][0]
    assert best["worst_settle_ms"] == 7 and best["robust"]
    assert best["fire_margin_mV"] > 4.5 and best["quiet_margin_mV"] > 4.5
    assert len(best["switches"]["settle_ms"]) == len(sweep.SWITCHES)
    # a phase input at the edge passes without the margins
    rows, _ = sweep.sweep({"w_phase": [3.6]})
    assert rows[0]["ok"] and not rows[0]["robust"]


def test_every_population_of_the_switch_run():
    """What raster_network.png draws: the outputs are run()'s, the input is the
    schedule, and only the requested gait's sCPG fires once a switch has settled."""
    from npod.snn.cpg import run
    sched, ticks = cli.SWITCH_SCHEDULE, cli.SWITCH_TICKS
    trains = cli.network_trains(sched, ticks)
    assert set(trains) == {"input", "selector", "stop", "walk", "trot", "run", "output"}
    out = run(sched, ticks)
    assert {a: list(ts) for a, ts in enumerate(trains["output"]) if len(ts)} == \
        {a: list(ts) for a, ts in out.items() if len(ts)}
    assert trains["input"] == [[t for t, g in sched if g == name]
                               for name in ("walk", "trot", "run")]
    ends = [t for t, _ in sched[1:]] + [ticks]
    for (start, gait), end in zip(sched, ends):
        for name in ("walk", "trot", "run"):
            late = [t for ts in trains[name] for t in ts if start + 10 <= t < end]
            assert bool(late) == (name == gait), (gait, name)
