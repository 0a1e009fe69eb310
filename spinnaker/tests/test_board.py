"""The sPyNNaker application mapped by the real sPyNNaker (1!7.4.1) on a virtual SpiNN-3
and a virtual SpiNN-5 in Debug mode, judged from sPyNNaker's own reports.

Ref: docs/spec.md §3, §5; docs/spinnaker.md.

Each mapping runs the generated script, as a user's dry run does
(``--virtual --version V``), in sPyNNaker's own environment ``.venv-spinnaker``
(``make spinnaker-venv``), with a home folder of its own holding the cfg template in
Debug mode. The checks then read the report folder here:

* the keys that leave SpiNNaker link 0 (followed through the loaded, compressed
  routing tables from every core that sends) are exactly the output keys the FPGA
  accepts, output neuron ``a`` sending address ``a``, and nothing else leaves there;
* the key the FPGA sends for each gait reaches the selector's core and nothing else;
* the weights sPyNNaker stores keep the network's margins (report: worst rounding).

The network is the project's (``snn.pynn_export.spec()``): 24 output neurons, neuron
``a`` sending address ``a`` (FW ``s`` = ``s``, BW ``s`` = ``12 + s``).
"""

import json
import os
import subprocess
from pathlib import Path

import pytest
from npod.hdl.top import Config
from npod.snn.gaits import JOINTS, decode
from npod.snn.pynn_export import spec
from npod.spinnaker import fixedpoint, keys, script
from npod.spinnaker.reports import Run, find_run

from npod import paths

#: sPyNNaker's own environment, which make creates beside .venv in the repository.
SPVENV_PY = Path(__file__).resolve().parents[2] / ".venv-spinnaker" / "bin" / "python"

#: Where SpiNNaker link 0 leaves the board (the boards' documentation, independent of
#: sPyNNaker): SpiNN-3 chip (0, 0) link 3 (west), SpiNN-5 chip (0, 0) link 4 (SW).
LINK0 = {3: (0, 0, 3), 5: (0, 0, 4)}


def map_on_virtual_board(tmp, version):
    if not SPVENV_PY.exists():
        pytest.fail(f"no {SPVENV_PY}: run make spinnaker-venv (make test does)")
    sp, n_out = spec(), keys.N_ADDRESSES
    path = script.write(tmp / "app", spec=sp, n_outputs=n_out)
    home = tmp / "home"
    home.mkdir()
    cfg = script.CFG.read_text()
    assert "\nmode = Production\n" in cfg and "\ndefault_report_file_path = DEFAULT\n" in cfg
    cfg = cfg.replace("\nmode = Production\n", "\nmode = Debug\n").replace(
        "\ndefault_report_file_path = DEFAULT\n",
        f"\ndefault_report_file_path = {tmp / 'reports'}\n")
    (home / ".spynnaker.cfg").write_text(cfg)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["HOME"] = str(home)
    r = subprocess.run([str(SPVENV_PY), str(path), "--virtual", "--version", str(version)],
                       cwd=tmp, env=env, capture_output=True, text=True, timeout=600)
    (tmp / "spynnaker.log").write_text(r.stdout + r.stderr)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert f"mapped on a virtual SpiNN-{version}" in r.stdout
    return sp, n_out, Run(find_run(tmp / "reports"))


@pytest.mark.parametrize("version", [3, 5])
def test_mapping(tmp_path, version):
    """One mapping per case (a few seconds each), then every check on its reports."""
    sp, n_out, run = map_on_virtual_board(tmp_path, version)
    mapped = { "version": version, "spec": sp, "n_out": n_out,
              "run": run}
    check_keys_out_of_link_0(mapped)
    check_gait_keys(mapped)
    check_no_delay_extensions_and_compression_checked(mapped)
    check_fixed_point_weights(mapped)


def check_keys_out_of_link_0(mapped):
    """The keys routed out of link 0 are exactly the outputs the FPGA accepts."""
    run, n_out, version = mapped["run"], mapped["n_out"], mapped["version"]
    x, y, link = LINK0[version]
    sent = run.sent_keys()
    out_cores = run.cores_of(mapped["spec"]["output"])
    to_fpga, lost = {}, []
    for key, xyp in sent.items():
        cores, exits, dropped = run.route(key, xyp[:2])
        assert not dropped, f"key 0x{key:08X} from {xyp} dropped at {dropped}"
        if (x, y, link) in exits:
            to_fpga[key] = xyp
        lost += [(key, e) for e in exits if e != (x, y, link)]
    assert not lost, f"keys leaving on other links: {lost[:5]}"
    cfg = Config()
    expected = {keys.OUTPUT.base | a for a in range(n_out)}
    assert set(to_fpga) == expected, sorted(map(hex, to_fpga))
    # In the right order: output neuron a (the a-th key written to the output core)
    # sends the key the FPGA decodes as address a.
    order = [k for xyp in out_cores for k in run.cores[xyp]["keys"]]
    assert len(order) == n_out and run.cores[out_cores[0]]["colour_bits"] == 0
    for a, k in enumerate(order):
        assert k & cfg.rx_key_mask == cfg.rx_key_base            # the receive filter
        assert k & 0xFFFF == a                                   # AerSpinn's address
        assert decode(a) == (JOINTS[a % 12], "FW" if a < 12 else "BW")
    # No other core sends a key the FPGA's filter would take.
    others = [hex(k) for k, xyp in sent.items() if xyp not in out_cores
              and k & cfg.rx_key_mask == cfg.rx_key_base]
    assert not others
    mapped["to_fpga"] = sorted(to_fpga)


def check_gait_keys(mapped):
    """Each gait key from the FPGA reaches the cores of the populations the network's
    input projects to (the selector's start and stop gates), and nothing else."""
    run, version, sp = mapped["run"], mapped["version"], mapped["spec"]
    x, y, link = LINK0[version]
    cfg = Config()
    targets = {p["post"] for p in sp["projections"] if p["pre"] == sp["input"]}
    assert "selector" in targets
    expected = set().union(*(run.cores_of(name) for name in targets))
    assert run.keyspace["app"]["input"] == (keys.GAIT.base, keys.GAIT.mask)
    for g in range(keys.N_GAITS):
        key = cfg.key_base | (cfg.gait_base + g)                   # what the FPGA sends
        assert keys.GAIT.index(key) == g                           # input atom g
        cores, exits, dropped = run.route(key, (x, y), from_link=link)
        assert cores == expected and not exits and not dropped, (g, cores, exits)
    # (That atom g means gait g to the network is the snn tests' concern: the
    # generated script carries spec()'s projections unchanged, test_keys.py.)


def check_no_delay_extensions_and_compression_checked(mapped):
    run = mapped["run"]
    assert not [label for label in run.placements.values() if "elay" in label]
    report = (run.dir / "routing_compression_checker_report.rpt").read_text()
    assert "compression was fully checked" in report


def check_fixed_point_weights(mapped):
    """The weights sPyNNaker stores keep the network's margins; writes the report."""
    run, sp = mapped["run"], mapped["spec"]
    shifts = {}
    for core in run.cores.values():
        if core:
            for receptor, s in zip(fixedpoint.RECEPTORS, core["shifts"]):
                shifts[core["label"].split("(")[0], receptor] = s
    rep = fixedpoint.compare(sp, shifts)
    rep.update({"version": mapped["version"],
                "to_fpga": [f"0x{k:08X}" for k in mapped.get("to_fpga", [])]})
    out = paths.build_dir("spinnaker",
                          f"mapping_v{mapped['version']}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rep, indent=1) + "\n")
    print(f"\nSpiNN-{mapped['version']}: worst weight rounding "
          f"{rep['worst_rounding_nA']:.5f} nA ({rep['worst_rounding_relative']:.3%}, "
          f"{rep['worst_rounding_at']}); margins exact {rep['exact']['fire_mV']:.3f} / "
          f"{rep['exact']['quiet_mV']:.3f} mV, stored (nearest) "
          f"{rep['nearest']['fire_mV']:.3f} / {rep['nearest']['quiet_mV']:.3f} mV, "
          f"(floor) {rep['floor']['fire_mV']:.3f} / {rep['floor']['quiet_mV']:.3f} mV")
    assert rep["largest_stored_weight"] <= fixedpoint.U16
    for rounding in ("nearest", "floor"):
        q = rep[rounding]
        assert q["same_spikes"], rounding
        assert q["largest_ring_buffer_sum"] <= fixedpoint.U16, rounding
        # Rounding may move a margin, by a small part of it: at most 5 % (the
        # network's delta connections subtract large weights, so their rounding adds
        # up; measured 2.6 % nearest, 3.7 % truncated, docs/spinnaker.md).
        assert q["fire_mV"] > 0.95 * rep["exact"]["fire_mV"], rounding
        assert q["quiet_mV"] > 0.95 * rep["exact"]["quiet_mV"], rounding
    # The design's tightest spot is the stop gates, 5 mV either side of threshold by
    # construction (snn/README.md); this stepper finds 5.0 mV: anything under 4 mV
    # means the network on the board is not the one designed.
    assert rep["exact"]["fire_mV"] > 4 and rep["exact"]["quiet_mV"] > 4


def test_script_refuses_keys_the_fpga_would_drop(tmp_path):
    """The same script with its edge to the FPGA made after the projections (so that
    sPyNNaker's allocator gives the output population another block): the script's
    own check, from sPyNNaker's database after mapping, stops with exit 3 and names
    the keys it got."""
    if not SPVENV_PY.exists():
        pytest.fail(f"no {SPVENV_PY}: run make spinnaker-venv (make test does)")
    path = script.write(tmp_path / "app")
    text = path.read_text()
    edge = "    ext.activate_live_output_to(pops[out], fpga)\n"
    assert text.count(edge) == 1 and text.count("    return pops\n") == 1
    text = text.replace(edge, "").replace("    return pops\n", edge + "    return pops\n")
    path.write_text(text)
    home = tmp_path / "home"
    home.mkdir()
    (home / ".spynnaker.cfg").write_text(script.CFG.read_text())
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["HOME"] = str(home)
    r = subprocess.run([str(SPVENV_PY), str(path), "--virtual", "--version", "3"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode == 3, (r.stdout + r.stderr)[-3000:]
    n = keys.N_ADDRESSES
    assert f"sPyNNaker gave the {n} output neurons keys 0x" in last
    print("\n" + last)
    assert "0x00000000 | address" in last and "Traceback" not in r.stderr
