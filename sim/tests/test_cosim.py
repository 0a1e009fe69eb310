"""The whole loop -- buttons, FPGA top under Verilator, 2-of-7 links, spiking CPG as
SpiNNaker, servo pins -- judged at the pins.

Configurations (at the real 48 MHz clock and 50 Hz PWM frame, except the fast mode's):

* ``fast``: time_scale_factor 30 (a network tick is 30 ms of robot time, one and a half
  PWM frames), scenario ``all_switches.toml``: home -> walk, then all six ordered gait
  changes, each phase 8 ticks of settling plus three gait cycles;
* ``robot``: time_scale_factor 100, as on the robot, for home -> walk -> trot.
"""

import json
import subprocess
import sys

import pytest
from npod.sim.__main__ import write_outputs
from npod.sim.analysis import analyse_run
from npod.sim.run import run_cosim
from npod.sim.scenario import DEFAULT

from npod import paths

SCENARIOS = DEFAULT.parent

# The tests that share the `fast` run stay on one test worker (make test runs pytest with
# --dist loadgroup, see pyproject.toml), so the minute-long co-simulation runs once, not once per worker.
pytestmark = pytest.mark.xdist_group("cosim")


@pytest.fixture(scope="module")
def fast():
    out = paths.build_dir("test_sim", "fast")      # one worker runs it (see pytestmark)
    raw = run_cosim(SCENARIOS / "all_switches.toml", time_scale_factor=30,
                    waves_window_ms=10, out=out, progress=False)
    summary, series = analyse_run(raw)
    return raw, summary, out


def test_every_gait_and_every_switch_at_the_pins(fast):
    raw, summary, _ = fast
    assert [p["seen"] for p in summary["phases"]] == \
        ["walk", "trot", "run", "trot", "walk", "run", "walk"]
    # ...and strictly: nothing superposed, every BW one tick after its FW, at the pins.
    assert all(p["strict"] for p in summary["phases"]), summary["phases"]
    pairs = {(s["from"], s["to"]) for s in summary["switches"]}
    assert pairs == {("home", "walk"), ("walk", "trot"), ("trot", "run"), ("run", "trot"),
                     ("trot", "walk"), ("walk", "run"), ("run", "walk")}
    for sw in summary["switches"]:
        assert sw["settle_ms_network"] is not None, sw
        assert sw["settle_ms_network"] <= 23.0, sw         # the paper's bound
    print("worst settle (ms of network time):", summary["worst_settle_ms_network"])


def test_no_pulse_cut_short_or_doubled_and_the_robot_stands(fast):
    raw, summary, _ = fast
    assert summary["pins"]["pulses"] > 12 * 100
    assert summary["pins"]["bad_width"] == 0 and summary["pins"]["bad_frame"] == 0
    assert summary["stable"] and summary["balance_margin_mm"] > 0
    assert summary["link"]["bad_to_spinnaker"] == [] and summary["unknown_packets_from_fpga"] == 0
    assert summary["outputs_the_fpga_drops"] == 0, "SpiNNaker sent a key the FPGA drops"
    # The gait keys the FPGA sent are the key table's, as the sPyNNaker input device
    # declares them.
    assert {g for _, g in raw["gait_packets"]} == {0, 1, 2}
    assert raw["status_leds"] == 0, "the top saw a link or decoder error"


def test_outputs_are_written(fast):
    raw, _, out = fast
    summary = write_outputs(raw, out, animation=True)
    saved = json.loads((out / "summary.json").read_text())
    assert saved["switches"] == summary["switches"]
    for key in ("scenario", "phases", "switches", "balance_margin_mm", "simulated_s",
                "wall_s", "cycles", "cycles_per_s"):
        assert key in saved
    cmds = json.loads((out / "servo_commands.json").read_text())
    assert len(cmds) == 12 and all(len(v) > 5 for v in cmds.values())
    for name in ("raster.png", "gait_diagram.png", "joint_angles.png", "hexapod.gif",
                 "physics_gait.png", "physics_body.png", "physics.gif"):
        assert (out / name).stat().st_size > 1000, name
    waves = sorted((out / "waves").glob("*.fst"))
    assert len(waves) == 7 and all(w.with_suffix(".gtkw").exists() for w in waves)
    # The physics twin ran on the same widths: a line per phase, and it stayed upright.
    phys = saved["physics"]
    assert [p["gait"] for p in phys["phases"]] == [p["gait"] for p in saved["phases"]]
    assert not phys["fell"], [p["fell_how"] for p in phys["phases"]]
    contacts = json.loads((out / "foot_contacts.json").read_text())
    assert contacts["tick_s"] == 0.03 and sorted(contacts["legs"]) == sorted(
        ["FR", "MR", "BR", "FL", "ML", "BL"])
    # Without the twin, none of its old outputs stay beside the new ones.
    summary = write_outputs(raw, out, animation=False, physics=False)
    assert "physics" not in json.loads((out / "summary.json").read_text())
    for name in ("physics_gait.png", "physics_body.png", "physics.gif", "foot_contacts.json"):
        assert not (out / name).exists(), name



def test_waveforms_hold_every_block_the_clock_and_the_joints(fast):
    """Read a trace back (pywellen, Surfer's waveform library): the clock, the reset,
    the cycle count, every block's scope with its signals, the pins by joint, and the
    first press inside the window."""
    import pywellen
    from npod.flow.waves import read_signals
    from npod.hdl.calibration import JOINT_ORDER
    raw, _, out = fast
    trace = out / "waves" / "switch1_home-walk.fst"
    scopes = read_signals(trace)
    top = dict(scopes["tb"])
    assert {"clk", "rst", "cycle", "up", "down", "pwm_bus", "tx__data", "rx__ack",
            "status"} <= set(top), top
    for block in ("selector", "aer_out", "aer_spinn", "aer_spinn.link_tx",
                  "aer_spinn.link_rx", "aer_in", "decoder", "pwm"):
        names = {n for n, _ in scopes[f"tb.dut.top.{block}"] if not n.startswith("$")}
        assert names and "clk" in names, (block, names)
    assert [n for n, _ in scopes["tb.pwm_bus_by_name"] if n != "bits"] == list(JOINT_ORDER)
    gtkw = trace.with_suffix(".gtkw").read_text()
    assert "tb.clk" in gtkw and "-selector" in gtkw and "tb.pwm_bus_by_name.CFR" in gtkw
    wave = pywellen.Waveform(str(trace))
    clk = next(v for v in wave.all_vars() if v.full_name == "tb.clk").signal
    up = next(v for v in wave.all_vars() if v.full_name == "tb.up").signal
    press_ps = round(raw["presses"][0][0] * 1e12)
    period = round(1e12 / raw["config"]["clk_hz"])
    assert {clk.value_at(press_ps + k * period // 2) for k in range(4)} == {0, 1}
    assert up.value_at(press_ps + round(0.003 * 1e12)) == 1        # held during the press


def test_robot_configuration_switch(tmp_path):
    scenario = tmp_path / "walk_trot.toml"
    scenario.write_text('name = "walk-trot"\nhome_s = 0.1\nsettle_ticks = 8\n'
                        '[[phase]]\ngait = "walk"\ncycles = 3\n'
                        '[[phase]]\ngait = "trot"\ncycles = 3\n')
    raw = run_cosim(scenario, time_scale_factor=100, waves_window_ms=0, traced=True,
                    out=paths.build_dir("test_sim", "robot"), progress=False)
    summary, _ = analyse_run(raw)
    assert [p["seen"] for p in summary["phases"]] == ["walk", "trot"]
    assert all(s["settle_ms_network"] <= 23.0 for s in summary["switches"]), summary["switches"]
    assert summary["pins"]["bad_width"] == 0 and summary["stable"]


def test_fast_mode_gives_the_same_servo_commands(tmp_path):
    """The top at 4.8 MHz (``--fast``) and at 48 MHz, home then walk: the same width
    changes at every pin, in microseconds exactly, at the same robot time within 2 us.

    Why 2 us: a width changes at a frame boundary, and the frames count from the end of
    the reset, a fixed number of clock cycles, which is ten times longer at 4.8 MHz
    (4 cycles: 0.8 us against 0.08 us). The servo packets of a tick arrive microseconds
    after the boundary they follow in both modes, far from the next one (20 ms), so a
    command can not move to another frame.
    """
    from npod.sim.analysis import servo_commands_json
    from npod.sim.run import FAST_CLK_HZ
    scenario = tmp_path / "walk.toml"
    scenario.write_text('name = "walk"\nhome_s = 0.1\nsettle_ticks = 8\n'
                        '[[phase]]\ngait = "walk"\ncycles = 3\n')
    cmds = {}
    for clk in (None, FAST_CLK_HZ):
        raw = run_cosim(scenario, time_scale_factor=30, waves_window_ms=0, traced=True,
                        out=paths.build_dir("test_sim", f"clk_{clk or 48e6:g}"),
                        progress=False, clk_hz=clk)
        summary, series = analyse_run(raw)
        assert summary["scenario"]["clk_hz"] == (clk or 48e6)
        assert [p["seen"] for p in summary["phases"]] == ["walk"]
        assert summary["pins"]["bad_width"] == 0 and summary["pins"]["bad_frame"] == 0
        cmds[clk] = servo_commands_json(series["cmds"])
    full, fast = cmds[None], cmds[FAST_CLK_HZ]
    assert sum(len(v) for v in full.values()) > 24
    for joint in full:
        assert [w for _, w in fast[joint]] == [w for _, w in full[joint]], joint
        assert all(abs(a - b) <= 2e-6 for (a, _), (b, _) in zip(fast[joint], full[joint])), \
            (joint, full[joint], fast[joint])


@pytest.mark.parametrize("args, message", [
    (["--time-scale-factor", "-3"], "must be > 0"),
    (["--duration", "abc"], "is not a number"),
    (["--scenario", "no/such/file.toml"], "does not exist"),
    (["--waves-window", "-1"], "must be >= 0"),
    (["--waves-range", "2:1"], "needs 0 <= FROM < TO"),
    (["--clk-hz", "0"], "must be > 0"),
    (["--fast", "--clk-hz", "1e6"], "not allowed with argument"),
    (["--bogus"], "unrecognized arguments"),
])
def test_bad_options_are_refused(args, message):
    r = subprocess.run([sys.executable, "-m", "npod.sim", *args], capture_output=True,
                       text=True)
    assert r.returncode == 2 and message in r.stderr, r.stderr


def test_bad_scenario_names_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[[phase]]\ngait = "gallop"\n')
    r = subprocess.run([sys.executable, "-m", "npod.sim", "--scenario", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "'gallop'" in r.stderr and "walk" in r.stderr


def test_default_scenario_has_three_cycles_per_gait():
    from npod.sim.scenario import load
    s = load(DEFAULT)
    assert [p.gait for p in s.phases] == ["walk", "trot", "run", "walk"]
    assert all(p.cycles >= 3 and p.duration_s is None for p in s.phases)


SCENARIO_HEAD = 'name = "bad"\nhome_s = 0.1\nsettle_ticks = 8\n'
WALK = '[[phase]]\ngait = "walk"\ncycles = 3\n'


@pytest.mark.parametrize("text, message", [
    ('phase = 3\n', "phase must be a list of tables (one [[phase]] per phase), not 3"),
    ('phase = [3]\n', "phase must be a list of tables"),
    (SCENARIO_HEAD.replace("0.1", "nan") + WALK, "home_s must be a number of seconds from 0 "
                                                 "to 3600, not nan"),
    (SCENARIO_HEAD.replace("0.1", "inf") + WALK, "home_s must be a number of seconds from 0 "
                                                 "to 3600, not inf"),
    (SCENARIO_HEAD.replace("0.1", "true") + WALK, "home_s must be a number"),
    (SCENARIO_HEAD + WALK + "duration_s = nan\n", "phase 1: duration_s must be a number of "
                                                  "seconds, > 0 and at most 3600, not nan"),
    (SCENARIO_HEAD + WALK + "duration_s = inf\n", "not inf"),
    (SCENARIO_HEAD + WALK + "duration_s = 1e300\n", "not 1e+300"),
    (SCENARIO_HEAD + WALK + "duration_s = true\n", "not True"),
    (SCENARIO_HEAD + WALK.replace("3", "1000000000000"),
     "phase 1: cycles must be a whole number from 1 to 1000, not 1000000000000"),
    (SCENARIO_HEAD + WALK.replace("3", "true"), "cycles must be a whole number from 1 to "
                                                "1000, not True"),
    (SCENARIO_HEAD.replace("8", "true") + WALK, "settle_ticks must be a whole number from 1 "
                                                "to 1000, not True"),
    (SCENARIO_HEAD + WALK.replace('"walk"', "[1]"), "phase 1: gait [1] is not one of"),
    ('name = 3\n' + WALK, "name must be a text, not 3"),
    (SCENARIO_HEAD + ('[[phase]]\ngait = "run"\nduration_s = 3000\n'
                      '[[phase]]\ngait = "walk"\nduration_s = 3000\n'),
     "lasts 6000."),
    (SCENARIO_HEAD + WALK + WALK, "phase 2: gait walk is the gait of phase 1 already: no "
                                  "button to press"),
])
def test_bad_scenario_is_one_line_and_exit_2(tmp_path, text, message):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    r = subprocess.run([sys.executable, "-m", "npod.sim", "--scenario", str(bad)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "build").exists()


@pytest.mark.parametrize("args, message", [
    (["--scenario", "DIR"], "is a folder, not a scenario file"),
    (["--scenario", "DIR/latin1.toml"], "not UTF-8 text"),
    (["--out", "DIR/file"], "is an existing file, not a folder"),
    (["--time-scale-factor", "1e300"], "must be at most 10000"),
    (["--duration", "1e300"], "must be at most 3600"),
    (["--duration", "nan"], "must be > 0, not nan"),
    (["--waves-window", "inf"], "must be >= 0, not inf"),
])
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, args, message):
    (tmp_path / "file").write_text("x")
    (tmp_path / "latin1.toml").write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    args = [a.replace("DIR", str(tmp_path)) for a in args]
    r = subprocess.run([sys.executable, "-m", "npod.sim", *args], capture_output=True,
                       text=True, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


@pytest.mark.parametrize("failure", [KeyboardInterrupt, RuntimeError])
def test_a_failed_or_interrupted_run_leaves_the_last_outputs_whole(tmp_path, monkeypatch,
                                                                  failure, capsys):
    import npod.sim.run
    from npod.sim.__main__ import EXIT_SIM_FAILED, main
    out = tmp_path / "sim"
    (out / "waves").mkdir(parents=True)
    old = {"summary.json": "{}", "raw.json": "{}", "raster.png": "png",
           "waves/switch1_home-walk.vcd": "$var"}
    for name, text in old.items():
        (out / name).write_text(text)

    def half_a_run(scenario, *, out, **kwargs):
        (out / "waves").mkdir()
        (out / "waves" / "switch1_home-walk.vcd").write_text("new, unfinished")
        (out / "raw.json").write_text("{\"new\": ")
        raise failure("Verilator build of cosim failed (log build/tb/cosim/build.log)")
    monkeypatch.setattr(npod.sim.run, "run_cosim", half_a_run)
    if failure is KeyboardInterrupt:
        with pytest.raises(KeyboardInterrupt):
            main(["--out", str(out), "--no-progress"])
    else:
        assert main(["--out", str(out), "--no-progress"]) == EXIT_SIM_FAILED == 3
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "the simulation failed" in err and \
            "Verilator build of cosim failed" in err
    assert {str(p.relative_to(out)): p.read_text() for p in out.rglob("*") if p.is_file()} \
        == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim"]
