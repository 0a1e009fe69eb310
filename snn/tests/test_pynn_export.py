"""The PyNN export: the same network on pyNN.brian2 gives the same gait patterns.

This test is never skipped: PyNN 0.13 and Brian2 2.9 are pinned in the environment.
"""

import json
import subprocess
import sys
import types

import pytest

from npod.snn import sweep
from npod.snn.cpg import run
from npod.snn.gaits import analyse, fw_events
from npod.snn.pynn_export import build_pynn, hop_offset, run_pynn, spec, write_script

# Brian2 2.9 still calls pyparsing's camelCase names; that is theirs, not ours.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

#: walk -> trot -> run -> walk, like the paper's switch figure, plus a re-selection.
SCHEDULE = [(5, "walk"), (60, "trot"), (120, "run"), (150, "run"), (190, "walk")]
TICKS = 250
SEGMENTS = [(30, 60, "walk"), (85, 120, "trot"), (160, 190, "run"), (215, 250, "walk")]


def within_one_tick(a, b):
    """Every FW spike of ``a`` has one of ``b`` on the same servo within a tick, and
    the other way round."""
    def covered(x, y):
        ys = {(t, s) for t, s in y}
        return all(any((t + d, s) in ys for d in (-1, 0, 1)) for t, s in x)
    ea, eb = fw_events(a), fw_events(b)
    return covered(ea, eb) and covered(eb, ea)


@pytest.fixture(scope="module")
def brian2_sim():
    from brian2 import prefs
    prefs.codegen.target = "numpy"        # no C compiler needed, and quick to build
    import pyNN.brian2 as sim
    return sim


def test_brian2_gives_the_same_gaits(brian2_sim):
    # every ordered transition and a re-selection (the sweep's schedule)
    ours = run(sweep.SCHEDULE, sweep.TICKS)
    theirs = run_pynn(brian2_sim, sweep.SCHEDULE, sweep.TICKS)
    assert sum(len(v) for v in theirs.values()) > 600
    assert within_one_tick(ours, theirs)
    a = sweep.evaluate({s: theirs[s] for s in range(12)})
    b = sweep.evaluate({s: ours[s] for s in range(12)})
    assert a["ok"] and b["ok"], (a, b)
    assert a["settle_ms"] == b["settle_ms"]
    for (t, gait), stop in zip(sweep.SCHEDULE, [t for t, _ in sweep.SCHEDULE[1:]] + [sweep.TICKS]):
        assert analyse(theirs, stop - 12, stop).gait == gait
    exact = sum(list(ours[k]) == list(theirs[k]) for k in range(24))
    print(f"addresses with identical spike ticks: {exact}/24")


def test_written_script_runs_on_brian2(tmp_path):
    script = write_script(tmp_path / "neuropod_pynn.py", schedule=SCHEDULE, ticks=TICKS)
    out = tmp_path / "spikes.json"
    subprocess.run([sys.executable, str(script), "--backend", "brian2", "--out", str(out)],
                   check=True, cwd=tmp_path, capture_output=True, timeout=300)
    data = json.loads(out.read_text())
    assert data["backend"] == "pyNN.brian2" and data["ticks"] == TICKS
    theirs = {int(a): t for a, t in data["spikes"].items()}
    assert within_one_tick(run(SCHEDULE, TICKS), theirs)
    for lo, hi, gait in SEGMENTS:
        assert analyse(theirs, lo, hi).gait == gait


def test_script_rejects_bad_options(tmp_path):
    script = write_script(tmp_path / "s.py")
    r = subprocess.run([sys.executable, str(script), "--ticks", "0"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--ticks must be positive" in r.stderr


class FakePyNN(types.ModuleType):
    """Records what the builder asks of a PyNN module."""

    def __init__(self, name):
        super().__init__(name)
        self.projections, self.setup_args = [], None

    def setup(self, **kw):
        self.setup_args = kw

    def Population(self, n, celltype, initial_values=None, label=None):
        return types.SimpleNamespace(size=n, label=label, record=lambda *a: None)

    def SpikeSourceArray(self, spike_times):
        return ("source", spike_times)

    def IF_curr_exp(self, **params):
        return ("cell", params)

    def FromListConnector(self, conns):
        return conns

    def StaticSynapse(self):
        return None

    def Projection(self, pre, post, conns, syn, receptor_type):
        self.projections.append((pre.label, post.label, receptor_type, conns))


@pytest.mark.parametrize("name, offset", [("pyNN.spiNNaker", 0), ("pyNN.brian2x", 1)])
def test_builder_maps_delays_and_signs(name, offset):
    fake = FakePyNN(name)
    assert hop_offset(fake) == offset
    build_pynn(fake, schedule=[(3, "trot")])
    if offset == 0:
        assert fake.setup_args == {"timestep": 1.0, "time_scale_factor": 100}
    sp = spec()
    assert len(fake.projections) == len(sp["projections"])
    for (pre, post, rec, conns), want in zip(fake.projections, sp["projections"]):
        assert (pre, post, rec) == (want["pre"], want["post"], want["receptor"])
        for (i, j, w, d), (wi, wj, ww, wd) in zip(conns, want["connections"]):
            assert (i, j) == (wi, wj) and d == wd - offset
            assert w == (-ww if rec == "inhibitory" else ww)
            assert w < 0 if rec == "inhibitory" else w > 0


def test_spec_has_no_duplicate_pairs_in_a_projection():
    for prj in spec()["projections"]:
        pairs = [(i, j) for i, j, _, _ in prj["connections"]]
        assert len(pairs) == len(set(pairs))
    # and all delays fit a SpiNNaker synaptic row without delay extensions (< 16)
    assert max(d for p in spec()["projections"] for *_, d in p["connections"]) < 16
