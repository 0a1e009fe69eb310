"""make snn, make bench and the sweep: the files they write and their shape."""

import json

import pytest

from npod.snn import bench, cli, sweep
from npod.snn.gaits import GAITS


@pytest.fixture(scope="module")
def snn_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("snn")
    assert cli.main(["--out", str(out)]) == 0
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
    # BW is FW one tick later
    sw = data["runs"]["switch"]["spikes"]
    assert sw["13"] == [t + 1 for t in sw["1"] if t + 1 < data["runs"]["switch"]["ticks"]]


def test_summary_json(snn_out):
    s = json.loads((snn_out / "summary.json").read_text())
    for g in GAITS:
        assert s["gaits"][g]["matches_target"] is True
        assert s["gaits"][g]["period_ms"] == {"walk": 6, "trot": 6, "run": 4}[g]
    six = [f"{a}->{b}" for a in GAITS for b in GAITS if a != b]
    for k in six + [f"idle->{g}" for g in GAITS] + [f"{g}->{g}" for g in GAITS]:
        assert isinstance(s["transitions"][k]["settle_ms"], float), k
    assert s["worst_settle_ms"] == max(s["transitions"][k]["settle_ms"]
                                       for k in six + [f"idle->{g}" for g in GAITS])
    assert s["worst_settle_ms"] <= 23
    assert s["stability_margin_mm"] > 0 and s["stable_everywhere"] is True
    assert [x["gait"] for x in s["switch_run"]] == ["walk", "trot", "run", "walk"]


def test_rasters_and_script(snn_out):
    for name in ("walk", "trot", "run", "switch"):
        png = (snn_out / f"raster_{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "def build_from_spec" in (snn_out / "neuropod_pynn.py").read_text()


def test_bad_options(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--bogus"])
    assert e.value.code == 2
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit):
        cli.main(["--out", str(f)])
    assert "not a directory" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        sweep.main(["--w-drive", "8,x"])


def test_bench_quick(tmp_path):
    assert bench.main(["--quick", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "snn.json").read_text())
    assert data["realtime_factor"] > 0 and data["neuron_updates_per_s"] > 0
    assert data["realtime_factor_10k_1M"] > 0
    assert [r["neurons"] for r in data["scaling"]] == [100, 300, 1000, 3000, 10000]
    assert data["scaling"][-1]["synapses"] == 1_000_000
    assert all(r["rate_hz"] > 1 for r in data["scaling"])


def test_sweep_separates_good_from_bad(tmp_path):
    rows, info = sweep.sweep({"w_drive": [4.0, 8.0], "window": [3, 4]})
    ok = {(r["w_drive"], r["window"]): r["ok"] for r in rows}
    # 4 nA is below the 4.24 nA a pulse needs to fire a resting neuron in one tick
    assert ok == {(4.0, 3): False, (4.0, 4): False, (8.0, 3): True, (8.0, 4): True}
    assert info["neuron_updates_per_s"] > 0
    best = [r for r in rows if r["w_drive"] == 8.0 and r["window"] == 3][0]
    assert best["worst_settle_ms"] == 6 and len(best["settle_ms"]) == len(sweep.SCHEDULE)
    assert best["robust"] and best["fire_margin_mV"] > 10
    # a window of 3 nA still blocks, but only just: it passes without the margins
    rows, _ = sweep.sweep({"w_window": [3.0]})
    assert rows[0]["ok"] and not rows[0]["robust"] and rows[0]["quiet_margin_mV"] < 1
