"""The vectorised engine against the literal docs/spec.md §4 recipe, and its argument
checks."""

import numpy as np
import pytest

from npod.snn.network import Network
from npod.snn.neuron import IFCurrExp, Coefficients


def reference_network(net, ticks, inputs):
    """Every neuron of ``net`` stepped one by one, literally as docs/spec.md §4 says."""
    n = net.n_neurons
    params = [None] * n
    for pop in net.populations.values():
        for k in range(pop.size):
            params[pop.start + k] = (pop.params, pop.v_init[k])
    coef = [Coefficients.of(p) for p, _ in params]
    v = [v0 for _, v0 in params]
    ie, ii, ref = [0.0] * n, [0.0] * n, [0] * n
    due_e, due_i = {}, {}
    syn = {}        # presynaptic row -> list of (post, weight, delay, inhibitory)
    for p in net.projections:
        for a, b, w, d in zip(p.i, p.j, p.weight, p.delay):
            syn.setdefault(net.pre_index(p.pre) + int(a), []).append(
                (p.post.start + int(b), float(w), int(d), p.receptor == "inhibitory"))
    src_rows = {}
    for t, name, k in inputs:
        src_rows.setdefault(t, []).append(n + net.sources[name].start + k)
    trace, spikes = [], []
    for t in range(ticks):
        trace.append(list(v))
        fired = []
        for m in range(n):
            p, c = params[m][0], coef[m]
            ie[m] = ie[m] * c.dec_E + due_e.get((t, m), 0.0) * c.init_E
            ii[m] = ii[m] * c.dec_I + due_i.get((t, m), 0.0) * c.init_I
            if ref[m] <= 0:
                alpha = (ie[m] - ii[m] + p.i_offset) * c.R + p.v_rest
                v[m] = alpha - c.em * (alpha - v[m])
            else:
                ref[m] -= 1
            if v[m] >= p.v_thresh:
                v[m] = p.v_reset
                ref[m] = c.n_refrac
                fired.append(m)
                spikes.append((t, m))
        for row in fired + src_rows.get(t, []):
            for post, w, d, inh in syn.get(row, ()):
                due = due_i if inh else due_e
                due[(t + d, post)] = due.get((t + d, post), 0.0) + w
    return np.array(trace), spikes


def random_network(seed, n_a=7, n_b=5, n_c=4):
    rng = np.random.default_rng(seed)
    net = Network()
    net.source("in", 3)
    net.population("a", n_a, IFCurrExp(tau_syn_I=3.0, i_offset=0.1),
                   v_init=rng.uniform(-70, -49, n_a))
    net.population("b", n_b, IFCurrExp(tau_refrac=1.0, v_reset=-70.0))
    # no refractory period at all (the NeuroPod gates): reset now, never held
    net.population("c", n_c, IFCurrExp(tau_refrac=0.0), v_init=rng.uniform(-66, -50, n_c))
    for pre, post, rec in [("in", "a", "excitatory"), ("a", "b", "excitatory"),
                           ("b", "a", "inhibitory"), ("a", "a", "excitatory"),
                           ("b", "b", "inhibitory"), ("in", "b", "inhibitory"),
                           ("in", "c", "excitatory"), ("a", "c", "excitatory"),
                           ("c", "c", "inhibitory"), ("c", "a", "excitatory")]:
        m = 12
        size_pre = net.sources[pre].size if pre in net.sources else net.populations[pre].size
        net.connect(pre, post, rng.integers(0, size_pre, m),
                    rng.integers(0, net.populations[post].size, m),
                    rng.uniform(0, 6, m), rng.integers(1, 7, m).astype(float),
                    receptor=rec)
    # A source fires at most once per tick, so the inputs are a set.
    inputs = sorted({(int(t), "in", int(rng.integers(0, 3))) for t in rng.integers(0, 80, 25)})
    return net, inputs


@pytest.mark.parametrize("delivery", ["dense", "sparse"])
@pytest.mark.parametrize("seed", range(4))
def test_engine_matches_literal_recipe(seed, delivery):
    net, inputs = random_network(seed)
    sim = net.build(record_v=True, delivery=delivery)
    rec = sim.run(100, inputs)
    trace, spikes = reference_network(net, 100, inputs)
    assert len(spikes) > 20, "the test network should be active"
    got = sorted(zip(rec.ticks.tolist(), rec.neurons.tolist()))
    assert got == sorted(spikes)
    assert np.abs(sim.v_trace - trace).max() < 1e-9


def test_step_equals_run():
    net, inputs = random_network(7)
    inputs = [i for i in inputs if i[0] < 60]
    a = net.build().run(60, inputs)
    sim = net.build()
    per_tick = {}
    for t, name, k in inputs:
        per_tick.setdefault(t, []).append(k)
    fired = [sim.step({"in": per_tick.get(t, [])}) for t in range(60)]
    assert sum(len(f) for f in fired) == len(a)
    assert np.concatenate(fired).tolist() == a.neurons.tolist()
    assert sim.tick == 60


def test_union_steps_copies_independently():
    net, inputs = random_network(3)
    one = net.build().run(80, inputs)
    both = Network.union([net, net])
    rec = both.build().run(80, [(t, f"{k}/{s}", i) for t, s, i in inputs for k in (0, 1)])
    for k in (0, 1):
        for name in ("a", "b", "c"):
            got = [list(x) for x in rec.trains(f"{k}/{name}")]
            assert got == [list(x) for x in one.trains(name)]


def test_sparse_delivery_of_many_copies():
    # Many copies at once: the sparse path delivers a tick's spikes with one bincount
    # (instead of a scatter-add) when they are many; the spikes must not change.
    net, inputs = random_network(4)
    one = net.build(delivery="dense").run(80, inputs)
    many = Network.union([net] * 60)
    sim = many.build(delivery="sparse")
    rec = sim.run(80, [(t, f"{k}/{s}", i) for t, s, i in inputs for k in range(60)])
    want = {name: [list(x) for x in one.trains(name)] for name in ("a", "b", "c")}
    for k in range(60):
        for name in ("a", "b", "c"):
            assert [list(x) for x in rec.trains(f"{k}/{name}")] == want[name]


def test_long_run_crosses_buffer_rebase():
    # A self-exciting ring that runs for several delay-buffer chunks.
    net = Network()
    net.population("r", 2, v_init=[-49.0, -65.0])
    net.connect("r", "r", [0, 1], [1, 0], 8.0, 3.0)
    net.connect("r", "r", [0, 1], [1, 0], 8.0 * np.exp(-0.2), 4.0, receptor="inhibitory")
    rec = net.build().run(5 * 2048 + 7)
    a, b = rec.trains("r")
    assert np.all(np.diff(a) == 6) and np.all(b - a[:len(b)] == 3)
    assert a[-1] > 5 * 2048 - 7


@pytest.mark.parametrize("call, match", [
    (lambda n: n.connect("a", "a", 5, 0, 1.0, 1.0), "pre index 5"),
    (lambda n: n.connect("a", "a", 0, -1, 1.0, 1.0), "post index -1"),
    (lambda n: n.connect("a", "a", 0, 0, -2.0, 1.0), "-2.0"),
    (lambda n: n.connect("a", "a", 0, 0, 1.0, 1.0, receptor="gaba"), "gaba"),
    (lambda n: n.connect("a", "nope", 0, 0, 1.0, 1.0), "nope"),
    (lambda n: n.connect("a", "in", 0, 0, 1.0, 1.0), "post must be a population"),
    (lambda n: n.population("a", 2), "already used"),
    (lambda n: n.population("c", 0), "size"),
    (lambda n: n.build().step({"in": [4]}), "source index 4"),
    (lambda n: n.build().step({"out": [0]}), "'out'"),
    (lambda n: n.build().run(-1), "ticks"),
    (lambda n: n.build().run(5, [(9, "in", 0)]), "tick 9"),
])
def test_bad_arguments(call, match):
    net = Network()
    net.population("a", 2)
    net.source("in", 2)
    with pytest.raises(ValueError, match=match):
        call(net)


def test_lazy_reset_changes_nothing():
    # Without V recording the engine lets the next tick's hold do a spike's reset; the
    # spikes and the potentials between steps must be the same as with it.
    net, inputs = random_network(5)
    per_tick = {}
    for t, name, k in inputs:
        per_tick.setdefault(t, []).append(k)
    eager, lazy = net.build(record_v=True), net.build()
    for t in range(90):
        a = eager.step({"in": per_tick.get(t, [])})
        b = lazy.step({"in": per_tick.get(t, [])})
        assert a.tolist() == b.tolist()
        assert np.abs(eager.v - lazy.v).max() < 1e-12
    ra, rb = net.build().run(90, inputs), net.build(record_v=True).run(90, inputs)
    assert ra.neurons.tolist() == rb.neurons.tolist()
