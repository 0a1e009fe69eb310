"""The PyNN export: the same network on pyNN.nest and pyNN.brian2 gives the engine's
spikes, tick for tick, in every case of a sample that covers every spacing and every
pair; the builder maps each backend from its row of BACKENDS.

These tests are never skipped: PyNN 0.13, NEST 3.10 and Brian2 2.9 are pinned in the
environment. Every backend run is made with warnings as errors: the backends' own
warnings are filtered, by message, where they are triggered (pynn_export.quiet).
"""

import json
import subprocess
import sys
import types

import numpy as np
import pytest

from npod.snn.cli import SWITCH_SCHEDULE, SWITCH_TICKS, same_spikes
from npod.snn.cpg import run, run_cases
from npod.snn.gaits import GAITS, TIMING
from npod.snn.neuron import IWANN2017
from npod.snn.pynn_export import (BACKENDS, EARLIEST_TICK, build_pynn, import_backend,
                                  quiet, run_pynn, spec, write_script)
from npod.snn.transitions import evaluate, random_cases, rapid_cases

BACKEND_NAMES = ("nest", "brian2")


def sample():
    """Every spacing 0..12 and every (before, first, second) of the two-spike cases, at
    one phase each (rotating), and 60 random sequences: 528 schedules."""
    seen, out = set(), []
    for d, before, first, second, phase, sched in rapid_cases():
        period = TIMING[before][0] if before else 1
        if phase != (d + GAITS.index(first) + 2 * GAITS.index(second)) % period:
            continue
        seen.add((d, before, first, second))
        out.append(sched)
    assert len(seen) == 13 * 4 * 9
    return out + random_cases(60, seed=99)


@pytest.fixture(scope="module")
def cases():
    scheds = sample()
    ticks = max(max(t for t, _ in s) for s in scheds) + 40
    engine = run_cases(scheds, ticks, populations=("output",) + GAITS)
    return scheds, ticks, engine


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_backend_gives_the_engines_spikes(backend, cases):
    scheds, ticks, engine = cases
    sim = import_backend(backend)
    theirs = run_pynn(sim, backend, scheds, ticks)
    differ = [s for s, e, o in zip(scheds, engine, theirs)
              if not same_spikes({a: e["output"][a] for a in range(24)}, o)]
    assert not differ, differ[:3]
    # and so they pass the same judge
    judged = evaluate(scheds, ticks, results=[{"output": [o[a] for a in range(24)]}
                                              for o in theirs])
    assert all(r["ok"] for r in judged)
    print(f"{backend}: {len(scheds)}/{len(scheds)} cases with the engine's spikes")


def _probe(sim, backend, drive_ticks, tau_refrac):
    """One neuron with a constant drive (a delta in every tick from a source): the ticks
    it fires in, as the backend reports them."""
    row = BACKENDS[backend]
    with quiet(backend):
        kw = dict(row["setup"])
        if row["time_scale_factor"]:
            kw["time_scale_factor"] = 1
        sim.setup(timestep=1.0, **kw)
        if backend == "brian2":
            import brian2
            brian2.defaultclock.dt = 1 * brian2.ms
        src = sim.Population(1, sim.SpikeSourceArray(spike_times=[float(t) for t in drive_ticks]))
        params = dict(IWANN2017.as_pynn(), tau_refrac=tau_refrac)
        n = sim.Population(1, sim.IF_curr_exp(**params))
        n.record("spikes")
        d = 2 - row["delay_offset"]
        sim.Projection(src, n, sim.FromListConnector([(0, 0, 12.0, float(d))]),
                       sim.StaticSynapse(), receptor_type="excitatory")
        sim.run(30.0)
        out = [int(round(float(t))) for t in
               n.get_data("spikes").segments[0].spiketrains[0].magnitude]
        sim.end()
    return [t for t in out if t < 30]


def _engine_probe(drive_ticks, tau_refrac):
    from npod.snn.network import Network
    from npod.snn.neuron import IFCurrExp
    net = Network()
    net.source("s", 1)
    net.population("n", 1, IFCurrExp(tau_refrac=tau_refrac))
    net.connect("s", "n", 0, 0, 12.0, 2.0)
    rec = net.build().run(30, [(t, "s", 0) for t in drive_ticks])
    return [int(t) for t in rec.trains("n")[0]]


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_measured_hop_and_refractory_period(backend):
    # What the builder's row maps. A neuron driven from tick 5 on through a 2-tick
    # synapse (written as 2 - delay_offset ms) first fires at tick 7 everywhere, and
    # then as often as its refractory period lets it: every third tick in the engine
    # (held two ticks, as sPyNNaker's neuron_model_lif_impl.h does for 2 ms), and on the
    # backend only with the row's refractory period -- PyNN's Brian2 model given 2 ms
    # holds a neuron one tick.
    sim = import_backend(backend)
    drive = list(range(5, 20))
    engine = _engine_probe(drive, 2.0)
    assert engine[:5] == [7, 10, 13, 16, 19]
    mapped = (2 + BACKENDS[backend]["refrac_extra"]) * 1.0
    assert _probe(sim, backend, drive, mapped) == engine
    if backend == "brian2":
        unmapped = _probe(sim, backend, drive, 2.0)
        assert unmapped[:3] == [7, 9, 11] and unmapped != engine
    # no refractory period at all (the gates): every tick, everywhere
    assert _probe(sim, backend, drive, 0.0) == _engine_probe(drive, 0.0)


@pytest.mark.filterwarnings("error")
def test_nest_refuses_a_spike_at_1_ms():
    # why gait spikes start at EARLIEST_TICK
    sim = import_backend("nest")
    with pytest.raises(Exception, match="spike time cannot be set to 0"):
        _probe(sim, "nest", [1], 2.0)
    assert EARLIEST_TICK == 2


class FakePyNN(types.ModuleType):
    """Records what the builder asks of a PyNN module."""

    def __init__(self, name):
        super().__init__(name)
        self.projections, self.setup_args, self.populations = [], None, []

    def setup(self, **kw):
        self.setup_args = kw

    def Population(self, n, celltype, initial_values=None, label=None):
        pop = types.SimpleNamespace(size=n, label=label, celltype=celltype,
                                    record=lambda *a: None)
        self.populations.append(pop)
        return pop

    def SpikeSourceArray(self, spike_times):
        return ("source", spike_times)

    def IF_curr_exp(self, **params):
        return ("cell", params)

    def FromListConnector(self, conns):
        return np.asarray(conns)

    def StaticSynapse(self):
        return None

    def Projection(self, pre, post, conns, syn, receptor_type):
        self.projections.append((pre.label, post.label, receptor_type, conns))


@pytest.mark.parametrize("backend", BACKENDS)
def test_builder_maps_each_backend_from_its_row(backend):
    # The module is named as none of them: the row alone decides.
    row = BACKENDS[backend]
    fake = FakePyNN("pyNN.something")
    scheds = [[(3, "trot"), (9, "walk")], [(4, "run"), (4, "walk"), (20, "trot")]]
    build_pynn(fake, backend, schedules=scheds, bulk=False)
    want = dict(row["setup"])
    if row["time_scale_factor"]:
        want["time_scale_factor"] = 100
    assert fake.setup_args == {"timestep": 1.0, **want}
    sp = spec()
    assert len(fake.projections) == len(sp["projections"])
    sizes = {p["name"]: p["size"] for p in sp["populations"] + sp["sources"]}
    for (pre, post, rec, conns), wantp in zip(fake.projections, sp["projections"]):
        assert (pre, post, rec) == (wantp["pre"], wantp["post"], wantp["receptor"])
        c = np.asarray(wantp["connections"], float)
        n = len(c)
        assert len(conns) == 2 * n                      # two copies side by side
        for k in (0, 1):
            part = conns[k * n:(k + 1) * n]
            assert np.array_equal(part[:, 0], c[:, 0] + k * sizes[pre])
            assert np.array_equal(part[:, 1], c[:, 1] + k * sizes[post])
            assert np.array_equal(part[:, 3], c[:, 3] - row["delay_offset"])
            sign = -1 if rec == "inhibitory" else 1
            assert np.array_equal(part[:, 2], sign * c[:, 2])
        assert part[:, 3].min() >= 1                    # every backend's shortest delay
    cells = {p.label: p.celltype for p in fake.populations}
    # copy 0: trot at 3, walk at 9; copy 1: walk at 4 (the last of its tick), trot at 20
    assert cells["input"][1] == [[9.0], [3.0], [], [4.0], [20.0], []]
    for name in ("walk", "output", "stop"):
        params = cells[name][1]
        held = 2 if name != "stop" else 0
        assert params["tau_refrac"] == ((held + row["refrac_extra"]) if held else 0.0)


def test_sources_take_the_last_spike_of_a_tick():
    fake = FakePyNN("x")
    build_pynn(fake, "nest", schedules=[[(3, "trot"), (3, "run"), (9, "walk")]], bulk=False)
    src = [p for p in fake.populations if p.label == "input"][0]
    assert src.celltype[1] == [[9.0], [], [3.0]]


def test_schedule_before_the_earliest_tick_is_refused():
    with pytest.raises(ValueError, match="from tick 2 on"):
        build_pynn(FakePyNN("x"), "brian2", schedules=[[(1, "walk")]], bulk=False)
    with pytest.raises(ValueError, match="unknown backend 'neuron'"):
        build_pynn(FakePyNN("x"), "neuron")


def test_spec_has_no_duplicate_pairs_in_a_projection():
    sp = spec()
    for prj in sp["projections"]:
        pairs = [(i, j) for i, j, _, _ in prj["connections"]]
        assert len(pairs) == len(set(pairs))
    # the same synapses, fewer projections, for the bulk paths
    merged = spec(one_per_pair=False)

    def flat(s):
        return sorted((p["pre"], p["post"], p["receptor"], tuple(c))
                      for p in s["projections"] for c in p["connections"])
    assert flat(sp) == flat(merged) and len(merged["projections"]) < len(sp["projections"])
    delays = [d for p in sp["projections"] for *_, d in p["connections"]]
    assert min(delays) == 2 and max(delays) < 16
    held = {p["name"]: p["held_ticks"] for p in sp["populations"]}
    assert held == {"selector": 0, "stop": 0, "walk": 2, "trot": 2, "run": 2, "output": 2}


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_written_script_runs_on_the_backend(tmp_path, backend):
    # the script builds with PyNN's FromListConnector (no bulk path), in its own
    # process; it is the user's, not ours, so the backends' warnings may show
    script = write_script(tmp_path / "neuropod_pynn.py", schedule=SWITCH_SCHEDULE,
                          ticks=SWITCH_TICKS)
    out = tmp_path / "spikes.json"
    r = subprocess.run([sys.executable, "-W", "ignore", str(script), "--backend", backend,
                        "--out", str(out)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    data = json.loads(out.read_text())
    assert data["backend"] == backend and data["ticks"] == SWITCH_TICKS
    theirs = {int(a): t for a, t in data["spikes"].items()}
    assert same_spikes(run(SWITCH_SCHEDULE, SWITCH_TICKS), theirs)


def test_script_rejects_bad_options(tmp_path):
    script = write_script(tmp_path / "s.py")
    for args, msg in [(["--ticks", "0"], "--ticks must be positive"),
                      (["--schedule", "[[1, 0]]"], "bad schedule entry"),
                      (["--schedule", "nope"], "not a JSON list"),
                      (["--backend", "neuron"], "invalid choice")]:
        r = subprocess.run([sys.executable, str(script), *args], cwd=tmp_path,
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and msg in r.stderr, (args, r.stderr)
