"""``make spinnaker``: write the sPyNNaker application a user runs on a real board.

Writes, into ``--out`` (default ``build/spinnaker``):

* ``neuropod_spinnaker.py`` -- ``app.py`` of this package with its generated part
  filled in: the key table (from :mod:`.keys`) and the network (from
  ``npod.snn.pynn_export.spec()``) as readable Python tables, one projection per
  block of rows ``(i, j, weight nA, delay ticks)``.
* ``spynnaker.cfg`` -- the commented sPyNNaker configuration template (board address
  or spalloc, version, virtual board for a dry run, Debug reports).

Ref: docs/spinnaker.md; docs/spec.md §4, §5.

The generator takes the network as plain data, whatever its populations, so a
redesigned network follows without change here. It checks the contract with the FPGA
(:func:`check_network`): the input is a source of 3 gait atoms, and the output
population has one neuron per output address the board sends.
"""

import json
import os
import sys
import tempfile
from pathlib import Path

from ..cli import ArgumentParser
from .. import paths
from ..snn.pynn_export import format_rows
from . import keys

__all__ = ["generate", "check_network", "write", "main", "APP", "CFG"]

HERE = Path(__file__).resolve().parent
APP = HERE / "app.py"
CFG = HERE / "spynnaker.cfg"
SCRIPT_NAME = "neuropod_spinnaker.py"

BEGIN = "# --- generated: keys and network (npod.spinnaker.script) ---\n"
END = "# --- end of generated part ---\n"


class NetworkError(ValueError):
    """A network the board's link devices cannot carry; one line."""


def n_board_outputs():
    """Output neurons the board sends: 24, neuron ``a`` sending address ``a`` (the
    network makes its BW commands itself, docs/spec.md §3)."""
    return keys.N_ADDRESSES


def check_network(spec, n_outputs=None):
    """Refuse a network whose input or output does not fit the FPGA's keys."""
    n_outputs = n_board_outputs() if n_outputs is None else n_outputs
    sources = {s["name"]: s["size"] for s in spec["sources"]}
    pops = {p["name"]: p["size"] for p in spec["populations"]}
    if spec["input"] not in sources or sources[spec["input"]] != keys.N_GAITS:
        raise NetworkError(f"the input {spec['input']!r} must be a source of "
                           f"{keys.N_GAITS} gait atoms, got {sources}")
    if len(sources) != 1:
        raise NetworkError(f"one spike source (the FPGA's gaits) expected, got {sources}")
    out = spec["output"]
    if pops.get(out) != n_outputs:
        raise NetworkError(
            f"the output population {out!r} has {pops.get(out)} neurons; the board sends "
            f"{n_outputs} output addresses")
    if n_outputs > keys.OUTPUT.n:
        raise NetworkError(f"{n_outputs} outputs do not fit the FPGA's {keys.OUTPUT}")
    for prj in spec["projections"]:
        for name in (prj["pre"], prj["post"]):
            if name not in pops and name not in sources:
                raise NetworkError(f"projection names an unknown population {name!r}")
        for i, j, w, d in prj["connections"]:
            if w < 0 or int(d) != d or d < 1:
                raise NetworkError(f"projection {prj['pre']}->{prj['post']}: bad row "
                                   f"{[i, j, w, d]} (weight >= 0, whole delay >= 1)")


def generated_part(spec, n_outputs=None):
    """The tables that fill ``app.py``'s generated part, as Python source."""
    n_outputs = n_board_outputs() if n_outputs is None else n_outputs
    check_network(spec, n_outputs)
    cfg = keys.fpga_config()
    out = [BEGIN]
    out.append("# The key table (spinnaker/keys.py); the FPGA's bitstream is built from the\n"
               "# same table (hdl/top.py Config). Ref: docs/spec.md §5.\n")
    out.append("KEYS = {\n"
               f"    # gait g arrives from the FPGA as key gait_base | g\n"
               f"    \"gait_base\": 0x{keys.GAIT.base:08X}, "
               f"\"gait_mask\": 0x{keys.GAIT.mask:08X},\n"
               f"    # the FPGA accepts key output_base | address (its receive filter)\n"
               f"    \"output_base\": 0x{cfg['rx_key_base']:08X}, "
               f"\"output_mask\": 0x{cfg['rx_key_mask']:08X},\n"
               "}\n\n")
    out.append("# Output neuron a sends address a: FW s = s, BW s = 12 + s (docs/spec.md §3).\n")
    q = json.dumps
    out.append("NETWORK = {\n"
               f"    \"dt\": {float(spec['dt'])!r},  # ms per tick\n"
               f"    \"input\": {q(spec['input'])}, \"n_gaits\": {keys.N_GAITS},\n"
               f"    \"output\": {q(spec['output'])}, \"n_outputs\": {n_outputs},\n"
               "    # the default time_scale_factor; the FPGA paces its gait packets by it\n"
               f"    \"time_scale_factor\": {keys.TIME_SCALE_FACTOR},\n"
               "}\n\n")
    # Neuron parameters: one table per distinct set (today all populations share one).
    sets = []
    for p in spec["populations"]:
        if p["params"] not in sets:
            sets.append(p["params"])
    names = ["NEURON"] if len(sets) == 1 else [f"NEURON_{k}" for k in range(len(sets))]
    out.append("# IF_curr_exp parameters (PyNN units: nF, ms, mV, nA).\n")
    for name, params in zip(names, sets):
        body = "".join(f"    {q(k)}: {float(v)!r},\n" for k, v in params.items())
        out.append(f"{name} = {{\n{body}}}\n")
    out.append("\n# Populations and the initial membrane potential v (mV) of each neuron.\n")
    out.append("POPULATIONS = [\n")
    for p in spec["populations"]:
        vs = [float(x) for x in p["v_init"]]
        v = (f"[{vs[0]!r}] * {len(vs)}" if len(set(vs)) == 1 else
             "[" + ", ".join(repr(x) for x in vs) + "]")
        name = names[sets.index(p["params"])]
        out.append(f"    {{\"name\": {q(p['name'])}, \"size\": {p['size']}, "
                   f"\"params\": {name}, \"v_init\": {v}}},\n")
    out.append("]\n\n")
    n_syn = sum(len(p["connections"]) for p in spec["projections"])
    out.append(f"# {len(spec['projections'])} projections, {n_syn} synapses: (pre, post, "
               "receptor, rows), each row\n"
               "# (i, j, weight nA, delay ticks) from neuron i of pre to neuron j of post.\n")
    out.append("PROJECTIONS = [\n")
    for prj in spec["projections"]:
        out.append(f"    ({q(prj['pre'])}, {q(prj['post'])}, {q(prj['receptor'])}, [\n")
        out.append(format_rows(prj["connections"]) + "\n")
        out.append("    ]),\n")
    out.append("]\n")
    out.append(END)
    return "".join(out)


def generate(spec, n_outputs=None):
    """The whole script, as text."""
    app = APP.read_text()
    start, stop = app.index(BEGIN), app.index(END) + len(END)
    return app[:start] + generated_part(spec, n_outputs) + app[stop:]


def _write_atomic(path, text, mode=None):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        if mode is not None:
            os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def write(out=None, spec=None, n_outputs=None):
    """Write the script and the cfg template into ``out``; return the script's path.

    Both are generated in full before either file is replaced, so a failure leaves
    the old pair as it was."""
    if spec is None:
        from ..snn.pynn_export import spec as network_spec
        spec = network_spec()
    text = generate(spec, n_outputs)
    compile(text, SCRIPT_NAME, "exec")           # never write a script that cannot run
    cfg = CFG.read_text()
    out = Path(out) if out is not None else paths.build_dir("spinnaker")
    out.mkdir(parents=True, exist_ok=True)
    _write_atomic(out / SCRIPT_NAME, text, 0o755)
    _write_atomic(out / "spynnaker.cfg", cfg)
    return out / SCRIPT_NAME


def main(argv=None):
    ap = ArgumentParser(prog="python -m npod.spinnaker",
                                 description="Write the sPyNNaker application and its "
                                             "cfg template (make spinnaker).")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default build/spinnaker)")
    args = ap.parse_args(argv)
    try:
        path = write(args.out)
    except (keys.KeyTableError, NetworkError, OSError) as e:
        print(f"spinnaker: {e}", file=sys.stderr)
        return 1
    print(f"wrote {path} and {path.parent / 'spynnaker.cfg'}")
    print(f"  dry run (no board): python {path} --virtual --version 3")
    print(f"  on a board:         python {path} --board-address HOST --version 3")
    return 0
