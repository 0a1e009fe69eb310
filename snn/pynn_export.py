"""The NeuroPod network for PyNN: built through a PyNN backend module handed in, or
written out as a standalone script, with the same spikes on every backend.

Ref: docs/spec.md §4 (sPyNNaker's update order); PyNN 0.13.

Both paths use one builder, :func:`build_from_spec`, which needs nothing but the PyNN
module, a row of :data:`BACKENDS` and a plain-data description of the network
(:func:`spec`): the script embeds the builder's source and the data, so the network it
builds is this one. The builder can lay many independent copies of the network side by
side in one simulation (each with its own gait spikes), which is how the tests run
hundreds of cases on NEST and Brian2 at once.

The backends keep time differently. What was measured (``tests/test_pynn_export.py``
checks each point) and how :data:`BACKENDS` maps it, per backend, by name (never by
guessing from the module):

* **Hops.** sPyNNaker adds a spike due in tick t to the synaptic current *before* the
  membrane update of tick t (its C code, README "sPyNNaker"), so a neuron can fire d
  ticks after its input. NEST and Brian2 add it *after* the update, so the same synapse
  acts one tick later, at every hop, from neurons and from spike sources alike. NEST's
  shortest delay is one step. The network therefore has no hop shorter than two ticks,
  and the builder writes a delay of d ticks as ``d - delay_offset`` ms: d for sPyNNaker,
  d - 1 for NEST and Brian2. With that, a spike reported at t ms by NEST or Brian2 is
  the spike of tick t of the engine (no offset).
* **Refractory period.** sPyNNaker holds a neuron for ``ceil(tau_refrac/dt)`` ticks
  after a spike (2 for 2 ms), and NEST (``iaf_psc_exp``) for ``tau_refrac/dt``; PyNN's
  Brian2 model holds it one tick less than ``tau_refrac/dt``, so the builder gives
  Brian2 ``(ticks + 1) * dt``: 3 ms for 2 held ticks, 0 for none.
* **NEST model.** PyNN's default for ``IF_curr_exp`` on NEST is ``iaf_psc_exp_ps``
  (precise spike times off the grid; it gave ``NumericalInstability`` on the previous
  design of this network); the builder asks for ``spike_precision="on_grid"``, i.e.
  ``iaf_psc_exp``, which steps on the 1 ms grid like SpiNNaker.
* **Spike sources.** ``pyNN.nest`` drops a source spike at 0 ms and refuses one at 1 ms;
  gait spikes must be at tick :data:`EARLIEST_TICK` or later (the builder says so
  otherwise). ``pyNN.brian2`` puts spike sources on Brian2's default clock (0.1 ms); the
  builder sets it to the 1 ms step.
* **Signs.** PyNN wants inhibitory current-based weights negative (``pyNN.brian2`` and
  ``pyNN.nest`` check); sPyNNaker stores the magnitude and takes the sign from the
  receptor.
* **Several gait spikes in one tick**: the last counts, as in :class:`.cpg.NeuroPodSNN`
  -- only that one is put into the spike source.

What remains different is the integration inside a tick: sPyNNaker applies the tick's
current as a constant, NEST and Brian2 integrate the decaying current exactly, so a
weight moves the potential by 3.536 mV/nA in the first and 3.533 mV/nA in the others.
The design's margins (README) are thousands of times larger.
"""

import contextlib
import inspect
import json
import logging
import textwrap
import warnings

import numpy as np

from .cpg import Design, _per_tick, build_network
from .gaits import GAITS, N_ADDRESSES
from .neuron import Coefficients

__all__ = ["BACKENDS", "BULK_CONNECT", "EARLIEST_TICK", "spec", "build_from_spec", "build_pynn",
           "run_pynn", "import_backend", "quiet", "write_script"]

#: The first tick at which every backend accepts a gait spike (``pyNN.nest``: not at 0
#: or 1 ms).
EARLIEST_TICK = 2

#: How each backend is driven. ``module``: the PyNN module; ``delay_offset``: ticks
#: taken off every delay; ``refrac_extra``: ticks added to the refractory period of
#: neurons that have one; ``setup``: extra arguments of ``sim.setup``;
#: ``time_scale_factor``: whether ``setup`` takes one.
BACKENDS = {
    "spiNNaker": {"module": "pyNN.spiNNaker", "delay_offset": 0, "refrac_extra": 0,
                  "setup": {}, "time_scale_factor": True},
    "nest": {"module": "pyNN.nest", "delay_offset": 1, "refrac_extra": 0,
             "setup": {"spike_precision": "on_grid", "min_delay": 1.0},
             "time_scale_factor": False},
    "brian2": {"module": "pyNN.brian2", "delay_offset": 1, "refrac_extra": 1,
               "setup": {"min_delay": 1.0}, "time_scale_factor": False},
}


def _backend(backend):
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
    return BACKENDS[backend]


class _DropMessages(logging.Filter):
    """A logging filter that drops records whose message starts with one of ``starts``."""

    def __init__(self, *starts):
        super().__init__()
        self.starts = starts

    def filter(self, record):
        return not str(record.getMessage()).startswith(self.starts)


#: Log lines a backend writes on every use, to no one's benefit: PyNN tells that NEST
#: keeps no initial synaptic current (there is none), Brian2 that it picked the exact
#: integrator for each group (the one it should).
_NOISE = {"nest": ("PyNN", _DropMessages("NEST does not allow setting an initial value")),
          "brian2": ("brian2.stateupdaters.base.method_choice",
                     _DropMessages("No numerical integration method specified"))}


@contextlib.contextmanager
def quiet(backend):
    """Silence exactly the warnings a backend gives on every use (they are theirs, not
    ours, and would be errors in the test run): pyNN.nest cannot build its optional
    extensions without nest-config and calls NEST 3.10 functions NEST marks deprecated;
    Brian2 2.9 calls pyparsing names that pyparsing 3.3 marks deprecated. Also drops the
    log lines of :data:`_NOISE`."""
    noise = _NOISE.get(backend)
    if noise:
        logging.getLogger(noise[0]).addFilter(noise[1])
    try:
        with _quiet_warnings(backend):
            yield
    finally:
        if noise:
            logging.getLogger(noise[0]).removeFilter(noise[1])


@contextlib.contextmanager
def _quiet_warnings(backend):
    with warnings.catch_warnings():
        if backend == "nest":
            warnings.filterwarnings("ignore", message="Cannot find nest-config",
                                    category=UserWarning)
            warnings.filterwarnings(
                "ignore", category=UserWarning,
                message=r"\s*(Provided for backward compatibility only|"
                        r"(SetStatus|GetStatus)\(\) is deprecated)")
        elif backend == "brian2":
            try:
                from pyparsing import PyparsingDeprecationWarning
            except ImportError:                     # an older pyparsing warns nothing
                pass
            else:
                warnings.filterwarnings("ignore", category=PyparsingDeprecationWarning)
        yield


def import_backend(backend, codegen="numpy"):
    """Import the PyNN module of ``backend`` (quietly). For Brian2, ``codegen`` is its
    code generation target (``"numpy"``: no compiler needed; ``"cython"``)."""
    import importlib
    import os
    row = _backend(backend)
    if backend == "nest":
        os.environ.setdefault("PYNEST_QUIET", "1")        # no banner on stdout
    with quiet(backend):
        if backend == "brian2":
            from brian2 import prefs
            prefs.codegen.target = codegen
        return importlib.import_module(row["module"])


def spec(design=Design(), one_per_pair=True):
    """The network of ``design`` as plain data (JSON-able): populations with their
    parameters and the number of ticks each holds a neuron after a spike, the input
    source, and every projection as ``[i, j, weight_nA, delay_ticks]`` rows (weights as
    magnitudes). With ``one_per_pair`` a projection never has two synapses between the
    same two neurons (PyNN's FromListConnector would merge them); the bulk connections
    of :data:`BULK_CONNECT` take any number, in fewer projections."""
    net = build_network(design)
    pops = []
    for p in net.populations.values():
        pops.append({"name": p.name, "size": p.size, "params": p.params.as_pynn(),
                     "held_ticks": Coefficients.of(p.params, net.dt).n_refrac,
                     "v_init": [float(v) for v in p.v_init]})
    srcs = [{"name": s.name, "size": s.size} for s in net.sources.values()]
    # One PyNN projection per (pre, post, receptor), split where a pair of neurons
    # would otherwise have two synapses in one projection (PyNN would merge them).
    groups = {}
    for p in net.projections:
        bucket = groups.setdefault((p.pre.name, p.post.name, p.receptor), [])
        for i, j, w, d in zip(p.i.tolist(), p.j.tolist(), p.weight.tolist(),
                              p.delay.tolist()):
            for g in bucket:
                if not one_per_pair or (i, j) not in g["_pairs"]:
                    break
            else:
                g = {"pre": p.pre.name, "post": p.post.name, "receptor": p.receptor,
                     "connections": [], "_pairs": set()}
                bucket.append(g)
            g["_pairs"].add((i, j))
            g["connections"].append([i, j, w, d])
    projections = [g for bucket in groups.values() for g in bucket]
    for g in projections:
        del g["_pairs"]
    return {"dt": net.dt, "input": "input", "output": "output", "gaits": list(GAITS),
            "populations": pops, "sources": srcs, "projections": projections}


def build_from_spec(sim, spec, schedules, row, copies=None, connect=None):
    """Create ``copies`` independent copies of the network ``spec`` in PyNN module
    ``sim`` (after ``sim.setup``), laid side by side in each population. ``schedules``
    is one ``[(tick, gait_code), ...]`` per copy: the gait spikes of its input source
    (one per tick, at :data:`EARLIEST_TICK` or later). ``row`` is the backend's row of
    :data:`BACKENDS`. ``connect(sim, pre, post, conns, receptor)`` makes the synapses
    of one projection (rows ``[i, j, signed weight nA, delay ms]``); by default a PyNN
    ``FromListConnector``. Returns ``{name: Population}``."""
    copies = len(schedules) if copies is None else copies
    dt = spec["dt"]
    if row["module"] == "pyNN.brian2":
        import brian2
        brian2.defaultclock.dt = dt * brian2.ms
    sizes = {p["name"]: p["size"] for p in spec["populations"] + spec["sources"]}
    pops = {}
    for s in spec["sources"]:
        times = [[] for _ in range(s["size"] * copies)]
        if s["name"] == spec["input"]:
            for k, sched in enumerate(schedules):
                for tick, gait in sorted(sched):
                    times[k * s["size"] + gait].append(float(tick * dt))
        pops[s["name"]] = sim.Population(len(times), sim.SpikeSourceArray(spike_times=times),
                                         label=s["name"])
    for p in spec["populations"]:
        params = dict(p["params"])
        held = p["held_ticks"]
        params["tau_refrac"] = (held + row["refrac_extra"]) * dt if held else 0.0
        pops[p["name"]] = sim.Population(p["size"] * copies, sim.IF_curr_exp(**params),
                                         initial_values={"v": list(p["v_init"]) * copies},
                                         label=p["name"])
    offset = np.arange(copies)
    for prj in spec["projections"]:
        c = np.asarray(prj["connections"], dtype=float)
        sign = -1.0 if prj["receptor"] == "inhibitory" else 1.0
        n_pre, n_post = sizes[prj["pre"]], sizes[prj["post"]]
        conns = np.empty((len(c) * copies, 4))
        conns[:, 0] = (c[None, :, 0] + n_pre * offset[:, None]).ravel()
        conns[:, 1] = (c[None, :, 1] + n_post * offset[:, None]).ravel()
        conns[:, 2] = np.tile(sign * c[:, 2], copies)
        conns[:, 3] = np.tile((c[:, 3] - row["delay_offset"]) * dt, copies)
        if connect is None:
            sim.Projection(pops[prj["pre"]], pops[prj["post"]], sim.FromListConnector(conns),
                           sim.StaticSynapse(), receptor_type=prj["receptor"])
        else:
            connect(sim, pops[prj["pre"]], pops[prj["post"]], conns, prj["receptor"])
    pops[spec["output"]].record("spikes")
    return pops


def _connect_nest(sim, pre, post, conns, receptor):
    """All synapses of a projection in one ``nest.Connect`` (one-to-one over arrays of
    node ids). PyNN's FromListConnector connects one target neuron at a time, which
    takes seconds per copy of this network; the synapses made are the same (PyNN's
    nA -> pA, the sign giving the receptor of ``iaf_psc_exp``)."""
    import nest
    pre_ids = np.asarray(pre.all_cells, dtype=np.int64)[conns[:, 0].astype(np.int64)]
    post_ids = np.asarray(post.all_cells, dtype=np.int64)[conns[:, 1].astype(np.int64)]
    nest.Connect(pre_ids, post_ids, {"rule": "one_to_one"},
                 {"synapse_model": "static_synapse", "weight": conns[:, 2] * 1000.0,
                  "delay": conns[:, 3]})


def _connect_brian2(sim, pre, post, conns, receptor):
    """All synapses of a projection in one ``Synapses.connect`` of the Brian2 object a
    PyNN ``Projection`` made (with no connections): PyNN's FromListConnector makes one
    Brian2 code object per target neuron, about 25 s per copy of this network."""
    import brian2
    prj = sim.Projection(pre, post, sim.FromListConnector(np.zeros((0, 4))),
                         sim.StaticSynapse(), receptor_type=receptor)
    syn = prj._brian2_synapses[0][0]
    syn.connect(i=conns[:, 0].astype(np.int64), j=conns[:, 1].astype(np.int64))
    syn.weight[:] = conns[:, 2] * brian2.nA
    syn.delay[:] = conns[:, 3] * brian2.ms
    prj._n_connections = len(conns)


#: Bulk connection per backend (module docstring); the written script uses PyNN's
#: FromListConnector everywhere.
BULK_CONNECT = {"nest": _connect_nest, "brian2": _connect_brian2}


def _setup(sim, row, dt, time_scale_factor):
    kw = dict(row["setup"])
    if row["time_scale_factor"]:
        kw["time_scale_factor"] = time_scale_factor
    sim.setup(timestep=dt, **kw)


def _schedules(schedules, ticks):
    out = []
    for sched in schedules:
        per_tick = _per_tick(sched, 0, ticks)
        early = [t for t in per_tick if t < EARLIEST_TICK]
        if early:
            raise ValueError(f"gait spike at tick {early[0]}: every backend accepts gait "
                             f"spikes from tick {EARLIEST_TICK} on")
        out.append(sorted(per_tick.items()))
    return out


def build_pynn(sim, backend, design=Design(), schedules=((),), ticks=1 << 30,
               time_scale_factor=100, bulk=True):
    """Set ``sim`` (the PyNN module of ``backend``) up and build ``len(schedules)``
    copies of the network of ``design`` in it; returns ``{name: Population}``. With
    ``bulk`` (and a backend in :data:`BULK_CONNECT`) every projection's synapses are
    made in one call of the backend, otherwise with PyNN's ``FromListConnector``."""
    row = _backend(backend)
    connect = BULK_CONNECT.get(backend) if bulk else None
    sp = spec(design, one_per_pair=connect is None)
    sch = _schedules(schedules, ticks)
    with quiet(backend):
        _setup(sim, row, sp["dt"], time_scale_factor)
        return build_from_spec(sim, sp, sch, row, connect=connect)


def _trains(pop, n_out, copies, dt, ticks):
    """Spike ticks of each copy's output neurons. NEST stamps a spike with the end of
    its step, which is the engine's tick of it; a run of ``ticks`` ms can then report a
    spike stamped ``ticks``, the first tick after the run, which is left out."""
    trains = pop.get_data("spikes").segments[0].spiketrains
    out = []
    for k in range(copies):
        out.append({a: np.array(sorted(t for t in (int(round(float(x) / dt)) for x in
                                                   trains[k * n_out + a].magnitude)
                                       if t < ticks), np.int64)
                    for a in range(n_out)})
    return out


def run_pynn(sim, backend, schedules, ticks, design=Design(), bulk=True):
    """Build one copy of the network per schedule in ``sim`` (backend ``backend``), run
    ``ticks`` ticks and return, per schedule, ``{address: ticks}`` of the 24 output
    neurons."""
    schedules = list(schedules)
    pops = build_pynn(sim, backend, design, schedules, ticks, bulk=bulk)
    dt = spec(design)["dt"]
    with quiet(backend):
        sim.run(ticks * dt)
        out = _trains(pops["output"], N_ADDRESSES, len(schedules), dt, ticks)
        sim.end()
    return out


_MAIN = '''
def main(argv=None):
    import argparse
    import importlib
    ap = argparse.ArgumentParser(description="NeuroPod spiking CPG (exported from npod.snn)")
    ap.add_argument("--backend", default="spiNNaker", choices=sorted(BACKENDS),
                    help="PyNN backend (default spiNNaker)")
    ap.add_argument("--ticks", type=int, default=TICKS, help="ticks (ms) to run")
    ap.add_argument("--schedule", default=None,
                    help="gait spikes as JSON [[tick, gait], ...] (gait 0 walk, 1 trot, 2 run)")
    ap.add_argument("--time-scale-factor", type=float, default=100.0,
                    help="sPyNNaker time_scale_factor (wall-clock stretch only)")
    ap.add_argument("--out", default="pynn_spikes.json",
                    help="where to write {address: [ticks]} of the 24 output addresses")
    ap.add_argument("--brian2-target", default="numpy", choices=("numpy", "cython"),
                    help="Brian2's code generation (default numpy: no compiler needed; "
                         "cython compiles every code object first, minutes, then runs faster)")
    args = ap.parse_args(argv)
    if args.ticks <= 0:
        ap.error(f"--ticks must be positive, got {args.ticks}")
    try:
        schedule = SCHEDULE if args.schedule is None else [tuple(x) for x in json.loads(args.schedule)]
    except (ValueError, TypeError):
        ap.error(f"--schedule is not a JSON list of [tick, gait] pairs: {args.schedule!r}")
    per_tick = {}
    for entry in schedule:
        if len(entry) != 2 or entry[1] not in (0, 1, 2) or \\
                not EARLIEST_TICK <= entry[0] < args.ticks:
            ap.error(f"bad schedule entry {list(entry)!r} (gait 0, 1 or 2; tick "
                     f"{EARLIEST_TICK}..{args.ticks - 1})")
        per_tick[entry[0]] = entry[1]             # several in one tick: the last counts
    row = BACKENDS[args.backend]
    sim = importlib.import_module(row["module"])
    if row["module"] == "pyNN.brian2":
        from brian2 import prefs
        prefs.codegen.target = args.brian2_target
    kw = dict(row["setup"])
    if row["time_scale_factor"]:
        kw["time_scale_factor"] = args.time_scale_factor
    sim.setup(timestep=SPEC["dt"], **kw)
    pops = build_from_spec(sim, SPEC, [sorted(per_tick.items())], row)
    sim.run(args.ticks * SPEC["dt"])
    trains = pops[SPEC["output"]].get_data("spikes").segments[0].spiketrains
    # NEST stamps a spike with the end of its step: a spike stamped `ticks` is of the
    # first tick after the run
    out = {str(a): sorted(t for t in (int(round(float(x) / SPEC["dt"])) for x in tr.magnitude)
                          if t < args.ticks)
           for a, tr in enumerate(trains)}
    sim.end()
    with open(args.out, "w") as f:
        json.dump({"backend": args.backend, "ticks": args.ticks,
                   "schedule": [list(x) for x in sorted(per_tick.items())], "spikes": out}, f)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
'''


def format_rows(rows, indent=8, width=96, bracket="()"):
    """Connection rows ``(i, j, weight, delay)`` as Python source, as many per line as
    fit in ``width``, each value exactly as it is (weights in full precision)."""
    o, c = bracket
    items = [f"{o}{i!r}, {j!r}, {w!r}, {d!r}{c}," for i, j, w, d in rows]
    pad = " " * indent
    lines, line = [], ""
    for item in items:
        if line and len(pad) + len(line) + 1 + len(item) > width:
            lines.append(pad + line)
            line = ""
        line += (" " if line else "") + item
    if line:
        lines.append(pad + line)
    return "\n".join(lines)


def spec_source(sp, name="SPEC"):
    """The network ``sp`` (:func:`spec`) as readable Python source assigning ``name``
    (and the parameter sets it names): one population per line, each projection a table
    of rows a person can edit. Executing the source gives ``name`` equal to ``sp``."""
    q = json.dumps
    sets = []
    for pop in sp["populations"]:
        if pop["params"] not in sets:
            sets.append(pop["params"])
    names = [f"NEURON_{chr(65 + k)}" for k in range(len(sets))]
    out = []
    for pname, params in zip(names, sets):
        users = ", ".join(pop["name"] for pop in sp["populations"] if pop["params"] == params)
        out.append(f"# IF_curr_exp parameters (PyNN units: nF, ms, mV, nA) of {users}.")
        out.append(f"{pname} = {{")
        out += [f"    {q(k)}: {x!r}," for k, x in params.items()]
        out.append("}")
    out.append("")
    out += [f"{name} = {{",
           f"    \"dt\": {sp['dt']!r},  # ms per tick",
           f"    \"input\": {q(sp['input'])}, \"output\": {q(sp['output'])},",
           f"    \"gaits\": {sp['gaits']!r},",
           "    # Spike sources (the gait input: neuron g spikes for gait g).",
           "    \"sources\": ["]
    out += [f"        {s!r}," for s in sp["sources"]]
    out += ["    ],",
            "    # IF_curr_exp populations: the ticks a neuron is held after its spike, the",
            "    # initial membrane potential (mV), the parameters (above).",
            "    \"populations\": ["]
    for pop in sp["populations"]:
        vs = list(pop["v_init"])
        v = f"[{vs[0]!r}] * {len(vs)}" if vs and len(set(vs)) == 1 else repr(vs)
        rest = {k: x for k, x in pop.items()
                if k not in ("name", "size", "params", "held_ticks", "v_init")}
        out.append(f"        {{\"name\": {q(pop['name'])}, \"size\": {pop['size']!r}, "
                   f"\"held_ticks\": {pop['held_ticks']!r}, \"v_init\": {v},")
        for k, x in rest.items():
            out.append(f"         {q(k)}: {x!r},")
        out.append(f"         \"params\": {names[sets.index(pop['params'])]}}},")
    n_syn = sum(len(prj["connections"]) for prj in sp["projections"])
    out += ["    ],",
            f"    # {len(sp['projections'])} projections, {n_syn} synapses; each row is",
            "    # [i, j, weight nA, delay ticks], from neuron i of pre to neuron j of post.",
            "    \"projections\": ["]
    for prj in sp["projections"]:
        rest = {k: x for k, x in prj.items()
                if k not in ("pre", "post", "receptor", "connections")}
        extra = "".join(f", {q(k)}: {x!r}" for k, x in rest.items())
        out.append(f"        {{\"pre\": {q(prj['pre'])}, \"post\": {q(prj['post'])}, "
                   f"\"receptor\": {q(prj['receptor'])}{extra}, \"connections\": [")
        out.append(format_rows(prj["connections"], indent=12, bracket="[]"))
        out.append("        ]},")
    out += ["    ],", "}"]
    return "\n".join(out)


def write_script(path, design=Design(), schedule=((5, 0),), ticks=200):
    """Write a standalone PyNN script of the network to ``path``.

    Run it with ``python path --backend spiNNaker`` on a SpiNNaker host, or
    ``--backend nest`` / ``--backend brian2``; it writes the spike ticks of the 24
    output addresses as JSON. It needs only PyNN, numpy and the backend, not this
    package.
    """
    sched = _schedules([schedule], ticks)[0]
    src = inspect.getsource(build_from_spec)
    body = "\n".join([
        '"""NeuroPod spiking CPG: gait gates, three sCPGs, 24 output neurons (FW 0..11,',
        "BW 12..23; output neuron s is output address s).",
        "",
        "Generated by npod.snn.pynn_export.write_script; runs unchanged on sPyNNaker",
        "(a SpiNNaker board), NEST or Brian2, with the same spikes.",
        '"""',
        "",
        "import json",
        "",
        "import numpy as np",
        "",
        "# The network: edit it here (the weights and delays of docs/spec.md §4's",
        "# network as snn/README.md describes them).",
        spec_source(spec(design)),
        "# How each PyNN backend is driven (snn/README.md, \"One network, three simulators\").",
        "BACKENDS = {",
        *[f"    {k!r}: {v!r}," for k, v in BACKENDS.items()],
        "}",
        f"EARLIEST_TICK = {EARLIEST_TICK!r}",
        f"SCHEDULE = {[list(x) for x in sched]!r}",
        f"TICKS = {int(ticks)!r}",
        "",
        "",
        textwrap.dedent(src),
        _MAIN,
    ])
    with open(path, "w") as f:
        f.write(body)
    return path

