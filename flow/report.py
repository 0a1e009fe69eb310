"""`make report`: measured delays and resources of every block beside the paper's table.

The data flows one way. The cocotb tests measure each delay at 48 MHz and write it with
:func:`record_latency` (``make report`` runs them first); this collects those files, has
Yosys synthesise every block (``synth_xilinx -family xc7``, each block alone) and the whole
design, and writes:

* ``build/report/latency.json`` -- each block's delay with its definition;
* ``build/report/resources.json`` -- LUTs and FFs of each block;
* ``build/report/modules.md`` -- both, side by side with the paper's table;
* ``fulltop.json`` and ``blocks.png`` (:mod:`.fullreport`);
* ``timing.json`` -- the 48 MHz clock's maximum frequency and critical path from the last
  ``make bitstream`` that placed and routed (:mod:`.timing`), or ``"measured": false``;
* ``faults.json`` -- the fault campaign's figures per fault class (written by the test
  of ``testbench/test_faults.py``, or by the long campaign of ``make bench``), kept and
  shown here as a table in ``modules.md``.

``make regress`` then holds these numbers to ``baseline.json`` (:mod:`.baseline`).
"""

import argparse
import json
import sys

from .. import paths
from ..cli import ArgumentParser
from ..hdl.blocks import BLOCKS, PAPER, goal
from .fullreport import report_full_top
from .synth import synthesise_all
from .timing import report_timing

__all__ = ["latency_dir", "record_latency", "collect_latency", "modules_md", "main"]

def latency_dir():
    """Where the tests write one measured delay per block."""
    return paths.build_dir("report", "latency")


def record_latency(key, cycles, paper_cycles, definition, **extra):
    """Write one measured delay where ``make report`` collects it (called by a test)."""
    out = latency_dir()
    out.mkdir(parents=True, exist_ok=True)
    entry = {"cycles": int(cycles), "paper_cycles": int(paper_cycles),
             "definition": definition, **extra}
    (out / f"{key}.json").write_text(json.dumps(entry, indent=2) + "\n")
    return entry


def collect_latency(keys):
    """The delays the tests wrote; raise SystemExit naming any block without one."""
    frag = latency_dir()
    missing = [k for k in keys if not (frag / f"{k}.json").exists()]
    if missing:
        raise SystemExit(f"report: no delay was measured for {', '.join(missing)}: run the "
                         f"block tests first (`make report` does)")
    return {k: json.loads((frag / f"{k}.json").read_text()) for k in keys}


def modules_md(latency, resources):
    lines = [
        "# NeuroPod blocks against the paper",
        "",
        "Delays measured in simulation at 48 MHz by the cocotb tests; resources from Yosys",
        "`synth_xilinx -family xc7` (each block alone, IO buffers not counted); the paper's",
        "figures are Vivado post-implementation (docs/spec.md §2). Goal: at most half the",
        "paper's LUTs and FFs, never below 8, and at most the paper's cycles.",
        "",
        "| block | cycles | paper | LUTs | paper | goal | FFs | paper | goal |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for key in latency:
        lat, res, p = latency[key], resources[key], PAPER[key]
        lg, fg = goal(p["luts"]), goal(p["regs"])
        mark = lambda v, g: f"{v}" if v <= g else f"**{v}**"
        lines.append(f"| {key} ({p['name']}) | {lat['cycles']} | {p['cycles']} | "
                     f"{mark(res['luts'], lg)} | {p['luts']} | {lg} | "
                     f"{mark(res['ffs'], fg)} | {p['regs']} | {fg} |")
    lines += ["", "Bold: above the goal (see the README for why).", "", "## Delay definitions", ""]
    for key, lat in latency.items():
        lines.append(f"- **{key}**: {lat['definition']}.")
        if "tx_cycles" in lat:
            lines.append(f"  Out {lat['tx_cycles']} cycles, in {lat['rx_cycles']} cycles.")
        if lat.get("throughput"):
            t = lat["throughput"]
            lines.append(f"  Throughput ({t['setup']}): {t['packets_per_s']} packets/s, "
                         f"{t['symbols_per_s']} symbols/s at {t['clk_hz'] / 1e6:g} MHz.")
    return "\n".join(lines) + "\n"


def _jobs(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not 1 <= value <= 64:
        raise argparse.ArgumentTypeError(f"must be from 1 to 64, not {value}")
    return value


def main(argv=None):
    """Exit codes: 0 written; 1 a measurement is missing or a check failed (one line);
    2 wrong arguments. ``build/report`` is replaced whole when everything is written
    (the tests' measurements in ``latency/``, ``link/`` and ``faults.json`` are kept), or
    not at all."""
    parser = ArgumentParser(prog="python -m npod.flow.report",
                            description=__doc__.splitlines()[0],
                            epilog="exit codes: 0 written, 1 a measurement missing or a check "
                                   "failed, 2 wrong arguments")
    parser.add_argument("--jobs", type=_jobs, default=2,
                        help="parallel synthesis jobs (default 2)")
    args = parser.parse_args(argv)
    keys = list(BLOCKS)
    latency = collect_latency(keys)
    report = paths.build_dir("report")
    faults = report / "faults.json"
    if not faults.is_file():
        raise SystemExit("report: no fault campaign was run (build/report/faults.json): "
                         "run the tests first (`make report` does)")
    from ..testbench.faults import format_table
    campaign = json.loads(faults.read_text())
    faults_md = (f"\n## Fault campaign (issue 10)\n\n`{campaign['run']['command']}`, "
                 f"{campaign['run']['campaign_wall_s']} s:\n\n```\n" +
                 format_table(campaign) + "\n```\n")
    synth = synthesise_all(BLOCKS, paths.build_dir("synth"), jobs=args.jobs)
    latched = [k for k in keys if synth[k]["latches"]]
    if latched:
        raise SystemExit(f"report: latches in the netlist of {', '.join(latched)}")
    resources = {k: {"luts": synth[k]["luts"], "ffs": synth[k]["ffs"],
                     "paper_luts": PAPER[k]["luts"], "paper_regs": PAPER[k]["regs"],
                     "carry4": synth[k]["carry4"]} for k in keys}
    with paths.staged_dir(report, keep=("latency", "link", "faults.json")) as stage:
        # Every field the test measured: the link adds both directions and its throughput.
        (stage / "latency.json").write_text(json.dumps(
            {k: latency[k] for k in keys}, indent=2) + "\n")
        (stage / "resources.json").write_text(json.dumps(resources, indent=2) + "\n")
        md = modules_md(latency, resources)
        (stage / "modules.md").write_text(md)
        print(md)
        print(report_full_top(stage).replace(str(stage), str(report)))
        timing, timing_md = report_timing(paths.build_dir("bitstream", "summary.json"))
        (stage / "timing.json").write_text(json.dumps(timing, indent=2) + "\n")
        with (stage / "modules.md").open("a") as f:
            f.write("\n" + timing_md)
            f.write(faults_md)
        print(timing_md)
        print(faults_md)
    print(f"wrote {report}/latency.json, resources.json, modules.md, fulltop.json, "
          f"timing.json, blocks.png (faults.json kept)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
