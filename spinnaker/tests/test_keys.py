"""The key table, the script generator and the script's command line (no mapping here;
see test_board.py).

Ref: docs/spec.md §3, §5.
"""

import importlib.util
import subprocess
import sys

import pytest
from npod.hdl.top import Config
from npod.snn.pynn_export import spec
from npod.spinnaker import keys, script
from npod.spinnaker.keys import KeyBlock, KeyTableError


def test_table_blocks_and_fpga_config():
    assert 0x0001_0000 in keys.GAIT and 0x0001_0003 in keys.GAIT
    assert 0x0001_0004 not in keys.GAIT and 0x0000_0000 not in keys.GAIT
    assert [keys.GAIT.key(g) for g in range(3)] == [0x10000, 0x10001, 0x10002]
    assert keys.OUTPUT.size == 32 and keys.OUTPUT.n == 24
    assert keys.OUTPUT.index(0x17) == 23 and keys.OUTPUT.index(0x18) is None
    assert keys.OUTPUT.index(0x20) is None and keys.OUTPUT.index(0x10005) is None
    assert not keys.GAIT.overlaps(keys.OUTPUT)
    with pytest.raises(ValueError, match="not in 0..2"):
        keys.GAIT.key(3)


def test_config_takes_its_keys_from_the_table():
    cfg = Config()
    for g in range(keys.N_GAITS):
        sent = cfg.key_base | (cfg.gait_base + g)        # what AerSpinn sends
        assert keys.GAIT.index(sent) == g
    assert (cfg.rx_key_base, cfg.rx_key_mask) == (keys.OUTPUT.base, keys.OUTPUT.mask)
    for a in range(keys.N_ADDRESSES):
        k = keys.OUTPUT.key(a)
        assert k & cfg.rx_key_mask == cfg.rx_key_base and k & 0xFFFF == a


def test_addresses_follow_the_decode_table():
    from npod.snn.gaits import JOINTS, decode
    for s in range(keys.N_SERVOS):
        assert decode(keys.address(s, "FW")) == (JOINTS[s], "FW")
        assert decode(keys.address(s, "BW")) == (JOINTS[s], "BW")


@pytest.mark.parametrize("gait, output, message", [
    # the trap: gait keys 0..2 inside the outputs' block
    (KeyBlock("gait", 0, 0xFFFFFFFC, 3), keys.OUTPUT, "overlap"),
    (keys.GAIT, KeyBlock("output", 0x10000, 0xFFFF0000, 24), "overlap"),
    (keys.GAIT, KeyBlock("output", 0x10, 0xFFFFFFE0, 24), "not aligned"),
    (keys.GAIT, KeyBlock("output", 0, 0xFFFFFFF0, 24), "do not fit"),
    (keys.GAIT, KeyBlock("output", 0, 0xFFFF0FE0, 24), "ones followed by zeros"),
    (keys.GAIT, KeyBlock("output", 0x00200000, 0xFFFFFFE0, 12), "24 output addresses"),
    (keys.GAIT, KeyBlock("output", 0x100, 0xFFFFFF00, 24), r"key\[15:0\]"),
    (KeyBlock("gait", 0x1FFFC, 0xFFFFFFFC, 4), keys.OUTPUT, "3 gaits"),
    (KeyBlock("gait", 1 << 32, 0xFFFFFFFC, 3), keys.OUTPUT, "32-bit"),
])
def test_bad_tables_are_refused(gait, output, message):
    with pytest.raises(KeyTableError, match=message) as e:
        keys.check(gait, output)
    assert "\n" not in str(e.value)


def _load(path):
    sp = importlib.util.spec_from_file_location("neuropod_spinnaker", path)
    mod = importlib.util.module_from_spec(sp)
    sp.loader.exec_module(mod)                     # imports no sPyNNaker at top level
    return mod


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("spinnaker")
    return script.write(out)


def test_script_carries_the_network_and_the_table(written):
    mod = _load(written)
    sp = spec()
    assert mod.KEYS == {"gait_base": keys.GAIT.base, "gait_mask": keys.GAIT.mask,
                        "output_base": keys.OUTPUT.base, "output_mask": keys.OUTPUT.mask}
    assert [(p["name"], p["size"], p["params"], p["v_init"]) for p in mod.POPULATIONS] == \
        [(p["name"], p["size"], p["params"], p["v_init"]) for p in sp["populations"]]
    assert [(a, b, c, [list(r) for r in rows]) for a, b, c, rows in mod.PROJECTIONS] == \
        [(p["pre"], p["post"], p["receptor"], p["connections"]) for p in sp["projections"]]
    assert mod.NETWORK["n_outputs"] == keys.N_ADDRESSES == 24
    assert mod.NETWORK["time_scale_factor"] == keys.TIME_SCALE_FACTOR
    assert mod.parse_args(["--virtual", "--version", "3"]).time_scale_factor == \
        keys.TIME_SCALE_FACTOR
    text = written.read_text()
    assert "time_scale_factor" in text and "run_forever" in text
    assert max(len(line) for line in text.splitlines()) < 120      # readable, not one line
    assert (written.parent / "spynnaker.cfg").read_text() == script.CFG.read_text()


def test_runtime_key_check(written):
    mod = _load(written)
    n = mod.NETWORK["n_outputs"]
    assert mod.check_keys({a: a for a in range(n)}) is None
    msg = mod.check_keys({a: 0x80 + a for a in range(n)})
    assert "0x00000080" in msg and "docs/spinnaker.md" in msg and "\n" not in msg
    assert mod.check_keys({a: a for a in range(n - 1)}) is not None     # one missing
    swapped = {a: a for a in range(n)}
    swapped[0], swapped[1] = 1, 0                                       # wrong order
    assert mod.check_keys(swapped) is not None


def test_generator_refuses_a_network_the_link_cannot_carry():
    sp = spec()
    sp["sources"][0]["size"] = 4
    with pytest.raises(script.NetworkError, match="3 gait atoms"):
        script.generate(sp)
    sp = spec()
    out = next(p for p in sp["populations"] if p["name"] == sp["output"])
    out["size"] = 12                                   # a network without its BW outputs
    with pytest.raises(script.NetworkError, match="has 12 neurons; the board sends 24"):
        script.generate(sp)


def test_failed_write_keeps_the_old_files(tmp_path, monkeypatch):
    path = script.write(tmp_path)
    before = path.read_text()
    sp = spec()
    sp["sources"][0]["size"] = 4
    with pytest.raises(script.NetworkError):
        script.write(tmp_path, spec=sp)
    assert path.read_text() == before


@pytest.mark.parametrize("args, message", [
    (["--version", "4"], "invalid choice"),
    (["--virtual"], "--virtual needs --version"),
    (["--time-scale-factor", "0", "--virtual", "--version", "3"], "must be >= 1"),
    (["--board-address", "a", "--virtual"], "not allowed with"),
    (["--bogus"], "unrecognized arguments"),
])
def test_script_rejects_bad_options(written, tmp_path, args, message):
    r = subprocess.run([sys.executable, str(written), *args], capture_output=True,
                       text=True, cwd=tmp_path, env={"HOME": str(tmp_path), "PATH": ""})
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_script_without_config_or_spynnaker_says_so(written, tmp_path):
    env = {"HOME": str(tmp_path), "PATH": ""}
    r = subprocess.run([sys.executable, str(written), "--virtual", "--version", "3"],
                       capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 2 and "~/.spynnaker.cfg" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / ".spynnaker.cfg").exists()      # nothing written for the user
    (tmp_path / ".spynnaker.cfg").write_text(script.CFG.read_text())
    # This environment has no sPyNNaker (it lives in .venv-spinnaker).
    r = subprocess.run([sys.executable, str(written), "--virtual", "--version", "3"],
                       capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 2 and "sPyNNaker is not installed" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_make_spinnaker_cli(tmp_path):
    r = subprocess.run([sys.executable, "-m", "npod.spinnaker", "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "neuropod_spinnaker.py").exists()
    assert (tmp_path / "spynnaker.cfg").exists()


class _DB:
    def __init__(self, keys=None, error=None):
        self.keys, self.error = keys, error

    def get_atom_id_to_key_mapping(self, label):
        if self.error:
            raise self.error
        assert label == "output"
        return self.keys


@pytest.mark.parametrize("base, stopped", [(0x000, False), (0x280, True), (None, True)])
def test_run_control_stops_a_board_run_with_wrong_keys(written, base, stopped, capsys):
    mod = _load(written)
    n = mod.NETWORK["n_outputs"]
    db = _DB(error=KeyError("no table")) if base is None else \
        _DB({a: base + a for a in range(n)})
    calls = []
    ctl = mod.RunControl(lambda: calls.append("stop"))
    ctl.on_database(db)                  # the listener's thread, before the start
    assert ctl.checked and (ctl.problem is not None) == stopped
    assert "\n" not in (ctl.problem or "")
    ctl.on_start()                       # sPyNNaker started the network
    assert calls == (["stop"] if stopped else [])
    assert ("running" in capsys.readouterr().out) != stopped
    ctl.stop = True                      # Ctrl-C afterwards: one stop request in all
    ctl.send_stop()
    ctl.send_stop()
    assert calls == ["stop"]


def test_run_control_ctrl_c_while_loading_stops_at_the_start(written):
    mod = _load(written)
    calls = []
    ctl = mod.RunControl(lambda: calls.append("stop"))
    ctl.stop = True
    ctl.send_stop()                      # not started: nothing to stop yet
    assert calls == []
    ctl.on_database(_DB({a: a for a in range(mod.NETWORK["n_outputs"])}))
    ctl.on_start()
    assert calls == ["stop"]
