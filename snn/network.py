"""A network of ``IF_curr_exp`` populations and spike sources, stepped one 1 ms tick at a
time with numpy, exactly as docs/spec.md §4 (and :func:`.neuron.reference_run`) says.

Ref: docs/spec.md §4 (update order, exact integration, ``>=`` threshold, refractory ticks,
whole-tick delays of at least 1).

Build a :class:`Network` (populations, sources, projections with weights and delays),
then :meth:`Network.build` a :class:`Simulator` and :meth:`~Simulator.step` or
:meth:`~Simulator.run` it. Every tick is a handful of numpy operations on whole arrays:
there is no Python loop over neurons or synapses.

How the state is kept (algebraically the SPEC update, rearranged so a tick costs few
operations):

* ``u = V - v_rest``; the update ``V <- alpha - em*(alpha - V)`` is
  ``u <- em*u + (1-em)*R*(I_E - I_I + i_offset)``.
* Synaptic currents are kept pre-multiplied by ``g = (1-em)*R`` (so in mV per tick), and
  a spike's weight is stored as ``g * init * W`` (negative for inhibition). When every
  neuron has ``tau_syn_E == tau_syn_I`` the two receptors decay alike and only their
  difference is kept (one channel instead of two).
* Spikes due later wait in a delay buffer (``tape``) of one row per future tick; a spike
  at tick t through delay d adds its weight to the row of tick t + d.
* Refractory neurons are put back to ``v_reset`` after the update; that *is* holding
  them, since a neuron is refractory only right after a reset.

Two ways to deliver spikes, picked by size: small networks keep, per presynaptic neuron,
a dense block of its effect on the next D ticks (and remember the summed block of each
set of neurons that fired together, since a CPG fires the same sets again and again);
large networks keep a compressed sparse row table and scatter-add the events.
"""

import time

import numpy as np

from .neuron import IWANN2017, IFCurrExp, Coefficients, _check_dt

__all__ = ["Population", "SpikeSource", "Projection", "Network", "Simulator",
           "SpikeRecord", "RECEPTORS"]

#: Receptor types, as PyNN names them.
RECEPTORS = ("excitatory", "inhibitory")


class Population:
    """A named group of ``IF_curr_exp`` neurons sharing one parameter set.

    Members
    -------
    name : str
    size : int
    params : IFCurrExp
    v_init : numpy.ndarray
        Membrane potential (mV) of each neuron before the first tick.
    start : int
        Index of the first neuron in the network's neuron numbering.
    """

    kind = "population"

    def __init__(self, name, size, params, v_init, start):
        self.name, self.size, self.params, self.v_init, self.start = \
            name, size, params, v_init, start

    @property
    def indices(self):
        """Global neuron indices of this population."""
        return np.arange(self.start, self.start + self.size)

    def __repr__(self):
        return f"Population({self.name!r}, {self.size})"


class SpikeSource:
    """A named group of spike sources (PyNN's ``SpikeSourceArray``): they fire only when
    told to, by :meth:`Simulator.step` or the schedule of :meth:`Simulator.run`.

    Members
    -------
    name : str
    size : int
    start : int
        Index of the first source among the network's sources.
    """

    kind = "source"

    def __init__(self, name, size, start):
        self.name, self.size, self.start = name, size, start

    def __repr__(self):
        return f"SpikeSource({self.name!r}, {self.size})"


class Projection:
    """Synapses from one population or source to one population, of one receptor type.

    Members
    -------
    pre : Population or SpikeSource
    post : Population
    receptor : str
        ``"excitatory"`` or ``"inhibitory"``.
    i, j : numpy.ndarray of int
        Pre- and postsynaptic indices within ``pre`` and ``post``.
    weight : numpy.ndarray of float
        Weight of each synapse, nA, not negative (the receptor gives the sign).
    delay : numpy.ndarray of int
        Delay of each synapse in whole ticks (at least 1).
    label : str or None
    """

    def __init__(self, pre, post, receptor, i, j, weight, delay, label=None):
        self.pre, self.post, self.receptor = pre, post, receptor
        self.i, self.j, self.weight, self.delay, self.label = i, j, weight, delay, label

    def __len__(self):
        return len(self.i)

    def __repr__(self):
        return (f"Projection({self.pre.name!r} -> {self.post.name!r}, {self.receptor}, "
                f"{len(self)} synapses)")


def _name(name):
    if not isinstance(name, str) or not name:
        raise ValueError(f"a name must be a non-empty string, got {name!r}")
    return name


def _size(size):
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ValueError(f"size must be a positive integer, got {size!r}")
    return int(size)


class Network:
    """Populations, spike sources and projections; the description a simulator runs.

    Parameters
    ----------
    dt : float
        Tick length in ms (default 1.0, as on SpiNNaker).
    """

    def __init__(self, dt=1.0):
        self.dt = _check_dt(dt)
        self.populations = {}
        self.sources = {}
        self.projections = []
        self.n_neurons = 0
        self.n_sources = 0

    # -- building --------------------------------------------------------------------

    def _fresh(self, name):
        name = _name(name)
        if name in self.populations or name in self.sources:
            raise ValueError(f"name {name!r} is already used in this network")
        return name

    def population(self, name, size, params=IWANN2017, v_init=None):
        """Add a population of ``size`` neurons with parameters ``params``.

        ``v_init`` is a number or one value per neuron, mV (default ``v_rest``).
        """
        name = self._fresh(name)
        size = _size(size)
        if not isinstance(params, IFCurrExp):
            raise ValueError(f"params must be an IFCurrExp, got {params!r}")
        v = np.full(size, params.v_rest) if v_init is None else \
            np.broadcast_to(np.asarray(v_init, dtype=float), (size,)).copy()
        if not np.all(np.isfinite(v)):
            raise ValueError(f"v_init must be finite, got {v_init!r}")
        pop = Population(name, size, params, v, self.n_neurons)
        self.populations[name] = pop
        self.n_neurons += size
        return pop

    def source(self, name, size):
        """Add ``size`` spike sources (they fire only when told to)."""
        name = self._fresh(name)
        size = _size(size)
        src = SpikeSource(name, size, self.n_sources)
        self.sources[name] = src
        self.n_sources += size
        return src

    def _member(self, obj, what):
        if isinstance(obj, str):
            found = self.populations.get(obj) or self.sources.get(obj)
            if found is None:
                raise ValueError(f"no population or source named {obj!r}")
            obj = found
        if self.populations.get(getattr(obj, "name", None)) is not obj and \
                self.sources.get(getattr(obj, "name", None)) is not obj:
            raise ValueError(f"{what} {obj!r} is not part of this network")
        return obj

    def connect(self, pre, post, i, j, weight, delay, receptor="excitatory", label=None):
        """Add synapses ``pre[i] -> post[j]`` with ``weight`` (nA) and ``delay`` (ms).

        ``i``, ``j``, ``weight`` and ``delay`` are numbers or equal-length sequences
        (numbers are repeated). Delays are rounded to whole ticks and must be at least
        one tick; weights must not be negative (``receptor`` gives the sign).

        Raises
        ------
        ValueError
            Naming the offending index, weight, delay or receptor.
        """
        pre = self._member(pre, "pre")
        post = self._member(post, "post")
        if not isinstance(post, Population):
            raise ValueError(f"post must be a population, got {post!r}")
        if receptor not in RECEPTORS:
            raise ValueError(f"receptor must be one of {RECEPTORS}, got {receptor!r}")
        i, j, weight, delay = np.broadcast_arrays(np.asarray(i), np.asarray(j),
                                                  np.asarray(weight, dtype=float),
                                                  np.asarray(delay, dtype=float))
        i, j = i.ravel(), j.ravel()
        weight, delay = weight.ravel().copy(), delay.ravel()
        for name, idx, size in (("pre index", i, pre.size), ("post index", j, post.size)):
            if idx.size and not np.issubdtype(idx.dtype, np.integer):
                raise ValueError(f"{name} must be integers, got {idx[:3]!r}")
            bad = (idx < 0) | (idx >= size)
            if bad.any():
                raise ValueError(f"{name} {int(idx[bad][0])} is out of range for "
                                 f"{size} neurons")
        bad = ~np.isfinite(weight) | (weight < 0)
        if bad.any():
            raise ValueError(f"weight must be a finite number >= 0 nA (use "
                             f"receptor='inhibitory' for inhibition), got "
                             f"{weight[bad][0]!r}")
        bad = ~np.isfinite(delay)
        if bad.any():
            raise ValueError(f"delay must be a finite number of ms, got {delay[bad][0]!r}")
        ticks = np.round(delay / self.dt).astype(np.int64)
        bad = ticks < 1
        if bad.any():
            raise ValueError(f"delay must be at least one tick ({self.dt!r} ms), got "
                             f"{delay[bad][0]!r} ms")
        proj = Projection(pre, post, receptor, i.astype(np.int64), j.astype(np.int64),
                          weight, ticks, label)
        self.projections.append(proj)
        return proj

    def pre_index(self, obj):
        """Global presynaptic index of the first member of a population or source
        (neurons first, then sources)."""
        return obj.start if isinstance(obj, Population) else self.n_neurons + obj.start

    @classmethod
    def union(cls, networks, name="{k}/{name}"):
        """The disjoint union of ``networks`` (same ``dt``): one network that steps them
        all at once. Member ``name`` of network ``k`` is renamed ``name.format(k=k,
        name=name)``. This is the batched mode used by sweeps and the benchmark."""
        networks = list(networks)
        if not networks:
            raise ValueError("union of no networks")
        dt = networks[0].dt
        out = cls(dt)
        for k, net in enumerate(networks):
            if net.dt != dt:
                raise ValueError(f"network {k} has dt {net.dt!r}, not {dt!r}")
            new = {}
            for pop in net.populations.values():
                new[pop.name] = out.population(name.format(k=k, name=pop.name), pop.size,
                                               pop.params, pop.v_init)
            for src in net.sources.values():
                new[src.name] = out.source(name.format(k=k, name=src.name), src.size)
            for p in net.projections:
                out.projections.append(Projection(new[p.pre.name], new[p.post.name],
                                                  p.receptor, p.i, p.j, p.weight,
                                                  p.delay, p.label))
        return out

    @property
    def n_synapses(self):
        return sum(len(p) for p in self.projections)

    def build(self, record_v=False, delivery="auto"):
        """A :class:`Simulator` for this network.

        Parameters
        ----------
        record_v : bool
            Keep the membrane potential of every neuron before every tick.
        delivery : str
            ``"dense"``, ``"sparse"`` or ``"auto"`` (dense for small networks).
        """
        return Simulator(self, record_v=record_v, delivery=delivery)


class SpikeRecord:
    """Spikes of a run: parallel arrays of tick and global neuron index.

    Members
    -------
    ticks, neurons : numpy.ndarray of int
    n_ticks : int
        Number of ticks simulated.
    """

    def __init__(self, network, ticks, neurons, n_ticks):
        self.network, self.ticks, self.neurons, self.n_ticks = \
            network, ticks, neurons, n_ticks

    def __len__(self):
        return len(self.ticks)

    def trains(self, population):
        """Spike ticks of each neuron of ``population`` (name or object), a list of
        arrays."""
        pop = self.network._member(population, "population")
        if not isinstance(pop, Population):
            raise ValueError(f"{pop!r} is a spike source: its spikes are not recorded")
        sel = (self.neurons >= pop.start) & (self.neurons < pop.start + pop.size)
        local, ticks = self.neurons[sel] - pop.start, self.ticks[sel]
        order = np.argsort(local, kind="stable")
        local, ticks = local[order], ticks[order]
        bounds = np.searchsorted(local, np.arange(pop.size + 1))
        return [ticks[bounds[n]:bounds[n + 1]] for n in range(pop.size)]

    def count(self, population=None):
        """Number of spikes, of one population or of all."""
        if population is None:
            return len(self.ticks)
        return sum(len(t) for t in self.trains(population))


class Simulator:
    """Steps a :class:`Network` one tick at a time (docs/spec.md §4).

    Members
    -------
    tick : int
        Index of the next tick to run (ticks run so far).
    v : numpy.ndarray
        Membrane potential of every neuron now, mV (read-only copy).
    v_trace : numpy.ndarray or None
        With ``record_v``: shape (ticks, neurons), the potential before each tick.
    v_after : numpy.ndarray or None
        With ``record_v``: the potential after each tick's update, before a spike's
        reset (how far above or below threshold each neuron came).
    delivery : str
        ``"dense"`` or ``"sparse"``, as chosen.
    last_run_s : float
        Wall time of the last :meth:`run`, seconds (the tick loop only).
    last_record : SpikeRecord or None
        What the last :meth:`run` returned.
    """

    #: Delay-buffer rows between two rebases (the buffer is a line, not a ring, so that
    #: the rows a spike touches are one contiguous slice).
    CHUNK = 2048
    #: Most distinct sets of co-firing neurons whose summed block is remembered.
    CACHE = 4096

    def __init__(self, network, record_v=False, delivery="auto"):
        if delivery not in ("auto", "dense", "sparse"):
            raise ValueError(f"delivery must be 'auto', 'dense' or 'sparse', "
                             f"got {delivery!r}")
        net = self.network = network
        n, s = net.n_neurons, net.n_sources
        if n == 0:
            raise ValueError("the network has no neurons")
        self._n, self._s = n, s
        dt = net.dt

        # Per-neuron constants.
        em, g = np.empty(n), np.empty(n)
        dec = np.empty((2, n))
        init = np.empty((2, n))
        coff, uthr, ureset, v_rest = (np.empty(n) for _ in range(4))
        nref = np.empty(n, dtype=np.int64)
        u = np.empty(n)
        for pop in net.populations.values():
            sl = slice(pop.start, pop.start + pop.size)
            p, c = pop.params, Coefficients.of(pop.params, dt)
            em[sl] = c.em
            g[sl] = (1.0 - c.em) * c.R
            dec[0, sl], dec[1, sl] = c.dec_E, c.dec_I
            init[0, sl], init[1, sl] = c.init_E, c.init_I
            coff[sl] = (1.0 - c.em) * c.R * p.i_offset
            uthr[sl] = p.v_thresh - p.v_rest
            ureset[sl] = p.v_reset - p.v_rest
            v_rest[sl] = p.v_rest
            nref[sl] = c.n_refrac
            u[sl] = pop.v_init - p.v_rest
        merged = bool(np.all(dec[0] == dec[1]))
        self._C = C = 1 if merged else 2
        self._em, self._uthr, self._v_rest = em, uthr, v_rest
        self._dec = dec[:1].copy() if merged else dec
        self._coff = coff if np.any(coff != 0) else None
        self._ureset = ureset
        self._ureset_scalar = float(ureset[0]) if np.all(ureset == ureset[0]) else None
        self._nref = nref
        self._max_nref = int(nref.max())
        self._nref_uniform = bool(np.all(nref == nref[0]))
        # State: row 0 is u, rows 1.. the scaled currents (one row per channel), so
        # that one multiply decays all of them and leaks u.
        self._z = np.zeros((1 + C, n))
        self._z[0] = u
        self._coef = np.vstack([em[None, :], self._dec])
        self._u = self._z[0]
        self._J = self._z[1:]

        # All synapses as global arrays: presynaptic row (neurons, then sources),
        # delay in ticks, channel, post neuron, scaled signed weight.
        pres, posts, delays, chans, ws = [], [], [], [], []
        for p in net.projections:
            post = p.post.start + p.j
            inh = p.receptor == "inhibitory"
            ch = 1 if (inh and not merged) else 0
            w = p.weight * g[post] * init[1 if inh else 0, post]
            pres.append(net.pre_index(p.pre) + p.i)
            posts.append(post)
            delays.append(p.delay)
            chans.append(np.full(len(p), ch, dtype=np.int64))
            ws.append(-w if inh else w)
        cat = (lambda a, dtype: np.concatenate(a).astype(dtype) if a
               else np.zeros(0, dtype))
        pre, post = cat(pres, np.int64), cat(posts, np.int64)
        delay, chan, w = cat(delays, np.int64), cat(chans, np.int64), cat(ws, float)
        self._D = D = int(delay.max()) if len(delay) else 1
        rows = n + s
        # The sparse table is always built (it is cheap); the dense blocks only for
        # small networks. "auto" starts dense and falls back to sparse if the sets of
        # neurons that fire together do not repeat (then remembering them is no help).
        small = n <= 512 and rows * D * C * n <= 4_000_000
        if delivery == "dense" and not small:
            raise ValueError(f"dense delivery needs a small network, not {n} neurons "
                             f"with delays up to {D} ticks")
        self._adaptive = delivery == "auto" and small
        if delivery == "auto":
            delivery = "dense" if small else "sparse"
        self.delivery = delivery
        if small:
            blk = np.zeros((rows, D, C, n))
            np.add.at(blk, (pre, delay - 1, chan, post), w)
            self._blk = blk
            # Remember at most ~32 MB of summed blocks.
            self._cache_max = max(16, min(self.CACHE, (32 << 20) // (D * C * n * 8)))
        order = np.argsort(pre, kind="stable")
        self._indptr = np.searchsorted(pre[order], np.arange(rows + 1))
        # Offset of each synapse's target from the row of the firing tick, in the
        # flattened delay buffer.
        self._rel = (delay * (C * n) + chan * n + post)[order]
        self._w = w[order]
        self._misses = 0
        self._cache = {}

        self._tape = np.zeros((self.CHUNK + D + 1, C, n))
        self._base = 0
        self.tick = 0
        self._holds = [[] for _ in range(self._max_nref + 1)]
        self._spk = np.zeros(n, dtype=bool)
        self._rec = []          # (tick, indices of the neurons that fired)
        self.last_run_s = 0.0
        self.last_record = None
        self.record_v = bool(record_v)
        self._v_rows = []
        self._va_rows = []

    # -- public ----------------------------------------------------------------------

    @property
    def v(self):
        return self._u + self._v_rest

    @property
    def v_trace(self):
        if not self.record_v:
            return None
        return np.array(self._v_rows).reshape(-1, self._n)

    @property
    def v_after(self):
        if not self.record_v:
            return None
        return np.array(self._va_rows).reshape(-1, self._n)

    def _source_rows(self, sources):
        """Presynaptic rows of the sources told to fire, from {name: indices}."""
        rows = []
        for name, idx in sources.items():
            src = self.network.sources.get(name)
            if src is None:
                raise ValueError(f"no spike source named {name!r}")
            idx = np.atleast_1d(np.asarray(idx))
            if idx.size and not np.issubdtype(idx.dtype, np.integer):
                raise ValueError(f"source index must be an integer, got {idx[0]!r}")
            bad = (idx < 0) | (idx >= src.size)
            if bad.any():
                raise ValueError(f"source index {int(idx[bad][0])} is out of range for "
                                 f"{name!r} ({src.size} sources)")
            rows.append(self._n + src.start + idx)
        if not rows:
            return None
        rows = np.unique(np.concatenate(rows))
        return rows if rows.size else None

    def step(self, sources=None):
        """Run one tick. ``sources`` maps a source name to the indices that fire now.

        Returns the global indices of the neurons that fired in this tick.
        """
        inject = {}
        if sources:
            rows = self._source_rows(sources)
            if rows is not None:
                inject[self.tick] = rows
        n0 = len(self._rec)
        self._advance(1, inject)
        return self._rec[-1][1] if len(self._rec) > n0 else np.zeros(0, np.int64)

    def run(self, ticks, inputs=()):
        """Run ``ticks`` ticks; ``inputs`` is an iterable of ``(tick, source, index)``
        (absolute tick numbers, not before the current tick). Returns the
        :class:`SpikeRecord` of the ticks just run."""
        if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or ticks < 0:
            raise ValueError(f"ticks must be a non-negative integer, got {ticks!r}")
        per_tick = {}
        for t, name, idx in inputs:
            if t < self.tick or t >= self.tick + ticks:
                raise ValueError(f"input at tick {t!r} is outside ticks "
                                 f"{self.tick}..{self.tick + ticks - 1}")
            per_tick.setdefault(int(t), {}).setdefault(name, []).append(idx)
        inject = {t: self._source_rows(d) for t, d in per_tick.items()}
        n0, t0 = len(self._rec), self.tick
        start = time.perf_counter()
        self._advance(int(ticks), inject)
        self.last_run_s = time.perf_counter() - start
        self.last_record = self._record(n0, t0)
        return self.last_record

    def record(self):
        """All spikes since the simulator was built."""
        return self._record(0, 0)

    def _record(self, n0, t0):
        ts = [t for t, _ in self._rec[n0:]]
        ids = [i for _, i in self._rec[n0:]]
        if ts:
            lens = [len(i) for i in ids]
            ticks = np.repeat(np.asarray(ts, dtype=np.int64), lens)
            neurons = np.concatenate(ids)
        else:
            ticks = neurons = np.zeros(0, np.int64)
        return SpikeRecord(self.network, ticks, neurons, self.tick - t0)

    # -- the tick loop ---------------------------------------------------------------

    def _advance(self, n_ticks, inject):
        z, coef, spk = self._z, self._coef, self._spk
        u, J = self._u, self._J
        J0 = J[0]
        J1 = J[1] if self._C == 2 else None
        uthr, coff = self._uthr, self._coff
        holds, M = self._holds, self._max_nref + 1
        D, n = self._D, self._n
        rec = self._rec.append
        v_rows = self._v_rows.append if self.record_v else None
        va_rows = self._va_rows.append if self.record_v else None
        v_rest = self._v_rest
        mul, add, ge, cnz = np.multiply, np.add, np.greater_equal, np.count_nonzero
        dense = self.delivery == "dense"
        if dense:
            blk, cache, cache_max = self._blk, self._cache, self._cache_max
        adaptive = self._adaptive
        indptr, rel, wsyn = self._indptr, self._rel, self._w
        stride = self._C * n
        flat = self._tape.reshape(-1)
        chunk = self.CHUNK
        tape, base = self._tape, self._base
        fire = None
        t = self.tick
        for _ in range(n_ticks):
            k = t - base
            if k == chunk:
                tape[:D + 1] = tape[chunk:chunk + D + 1]
                tape[D + 1:] = 0.0
                base += chunk
                k = 0
            if v_rows is not None:
                v_rows(u + v_rest)
            # 1. currents decay and take the spikes due now; 2. u leaks and integrates
            mul(z, coef, out=z)
            add(J, tape[k], out=J)
            add(u, J0, out=u)
            if J1 is not None:
                add(u, J1, out=u)
            if coff is not None:
                add(u, coff, out=u)
            # refractory neurons are held at the reset value (this also resets the
            # neurons that fired in the tick before, see _fire_info)
            hold = holds[t % M]
            if hold:
                for sel, val in hold:
                    u[sel] = val
                hold.clear()
            # 3. threshold
            if va_rows is not None:
                va_rows(u + v_rest)
            ge(u, uthr, out=spk)
            src = inject.get(t) if inject else None
            if cnz(spk):
                if dense and src is None:
                    key = spk.tobytes()
                    entry = cache.get(key)
                    if entry is None:
                        entry = self._dense_entry(spk.nonzero()[0])
                        if len(cache) >= cache_max:
                            cache.clear()
                        cache[key] = entry
                        self._misses += 1
                        if adaptive and self._misses > 500 and \
                                self._misses > 0.2 * len(self._rec):
                            dense = False
                            self.delivery = "sparse"
                            cache.clear()
                    fire, rows, b = entry
                else:
                    fire = self._fire_info(spk.nonzero()[0])
                    rows = -1
                idx, fire_holds, eager, eager_val = fire
                if eager is not None:
                    u[eager] = eager_val
                rec((t, idx))
                for a, sel, val in fire_holds:
                    holds[(t + a) % M].append((sel, val))
                if rows > 0:
                    tape[k + 1:k + 1 + rows] += b
                    t += 1
                    continue
                if rows == 0:
                    t += 1
                    continue
                pre = idx if src is None else np.concatenate((idx, src))
            elif src is not None:
                fire = None
                pre = src
            else:
                fire = None
                t += 1
                continue
            # Delivery: the spikes of tick t land on rows t+1 .. t+D.
            if dense:
                tape[k + 1:k + 1 + D] += blk[pre].sum(axis=0)
            else:
                starts = indptr[pre]
                counts = indptr[pre + 1] - starts
                total = int(counts.sum())
                if total:
                    ends = np.cumsum(counts)
                    syn = np.repeat(starts - (ends - counts), counts) + np.arange(total)
                    if total * 8 < D * stride:
                        np.add.at(flat, rel[syn] + k * stride, wsyn[syn])
                    else:
                        # every target is 1..D rows after row k: one bincount
                        acc = np.bincount(rel[syn] - stride, weights=wsyn[syn],
                                          minlength=D * stride)
                        flat[(k + 1) * stride:(k + 1 + D) * stride] += acc
            t += 1
        if fire is not None and self._rec and self._rec[-1][0] == t - 1:
            # the resets of the last tick that the next tick's hold would have done
            for a, sel, val in fire[1]:
                if a == 1:
                    u[sel] = val
        self.tick = t
        self._base = base

    def _fire_info(self, idx):
        """What the tick loop does when the neurons ``idx`` fire together: ``(idx,
        holds, eager, eager_val)``. ``holds`` = ``[(a, neurons, value)]``: the neurons
        held ``a`` ticks later, at the reset value. A neuron that is held at least one
        tick is reset by the hold of the next tick (which overwrites u anyway), unless
        potentials are recorded; the others (``eager``, or None) are reset now."""
        nref, M = self._nref, self._max_nref + 1
        scalar = self._ureset_scalar
        if self._nref_uniform:
            val = scalar if scalar is not None else self._ureset[idx]
            holds = [(a, idx, val) for a in range(1, M)]
            if self.record_v or M == 1:
                return idx, holds, idx, val
            return idx, holds, None, None
        holds = []
        for a in range(1, M):
            sel = idx[nref[idx] >= a]
            if sel.size:
                holds.append((a, sel, scalar if scalar is not None else self._ureset[sel]))
        eager = idx if self.record_v else idx[nref[idx] == 0]
        if not eager.size:
            return idx, holds, None, None
        return idx, holds, eager, scalar if scalar is not None else self._ureset[eager]

    def _dense_entry(self, idx):
        """What a set of co-firing neurons needs, remembered by the dense path: its
        :meth:`_fire_info`, how many future rows their spikes touch, the summed block."""
        b = self._blk[idx[0]] if len(idx) == 1 else self._blk[idx].sum(axis=0)
        used = np.flatnonzero(np.any(b.reshape(b.shape[0], -1) != 0, axis=1))
        rows = int(used[-1]) + 1 if used.size else 0
        return self._fire_info(idx), rows, np.ascontiguousarray(b[:rows])
