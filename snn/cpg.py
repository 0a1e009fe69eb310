"""The NeuroPod network: gait input, the gates that switch gaits, three sCPGs, 24 output
neurons; and the two interfaces the rest of the project uses (tick by tick, and batch).

Ref: docs/spec.md §4 (the network SpiNNaker ran), §3 (output addresses), the paper's
Fig. "CPG SNN" (selector -> sCPGs -> output layer).

Populations (all ``IF_curr_exp``; the sCPGs and the outputs with the IWANN 2017
parameters, the gates with the same but ``tau_refrac = 0``, see "Control neurons")::

    input      3 spike sources  the gait spike from the FPGA: address 0, 1 or 2
    selector   3                start gate g: starts sCPG g when it is not running
    stop      32                stop gate (gait, phase, requested gait): stops the
                                running sCPG at its phase when another gait is asked for
    walk       8                sCPG: 0 green, 1 red (rhythm), 2..7 timing neurons 0..5
    trot       8                sCPG
    run        8                sCPG
    output    24                0..11 FW of servo 0..11, 12..23 BW of the same servos,
                                in the joint order of docs/spec.md §3

Output neuron ``s`` *is* output address ``s``: the network makes the BW commands
itself, one tick after the FW.

**Every connection is a delta**: three synapses, an excitatory one of weight ``w`` at
delay ``d``, an inhibitory one of ``w*(e^(-dt/tau_syn) + e^(-dt/tau_m))`` at ``d + 1``
and an excitatory one of ``w*e^(-dt/tau_syn)*e^(-dt/tau_m)`` at ``d + 2`` (signs swapped
for an inhibitory delta). The second cancels the potential the first left, the third
the current the second left, so the input raises the membrane potential by
``3.536 mV/nA * w`` in the tick it is due and leaves *nothing* behind: a neuron's
potential in a tick is the sum of what is due in that tick, not of its history. The
network is then a clocked threshold circuit, and since the decomposition is exact for
any linear integrator it holds in sPyNNaker, NEST and Brian2 alike (``pynn_export``).

Every hop is at least two ticks, the shortest NEST can represent (``pynn_export``).

**Rhythm.** In each sCPG green and red drive each other half a period apart (3 ticks in
walk and trot, 2 in run); each timing neuron is driven by green or red 2 to 4 ticks
later and drives its two servos' FW neurons 2 ticks later (3 for the coxa of run's
timing neurons 1 and 4, :data:`.gaits.TIMING`) and their BW neurons one tick after
that. Every timing neuron fires once per period; in every tick of a running gait at
least one does.

**Switching.** A gait spike of gait q at tick x is *valid* if no other gait spike comes
in tick x + 1 and none of another gait in tick x (several in one tick cannot be ordered
by the network: they cancel each other, and the network keeps its gait; ``step`` and
``run`` pass only the last of a tick). A valid spike acts at tick x + 3:

* if sCPG q runs: nothing happens -- a repeated spike of the running gait leaves the
  output spikes unchanged;
* otherwise the running sCPG g (if any) is stopped by the stop gate of g's present
  phase, and sCPG q is started by its start gate, in the same tick.

A stop gate fires on its phase (the spike of one timing neuron of g, two ticks
before) and the request (the gait spike, three ticks before), and then *vetoes* every
spike of g that is already on its way: an inhibitory delta at the very tick each
excitatory one is due, so that they cancel exactly. Vetoes never arrive at a neuron
that has just fired, so refractoriness never matters (no neuron of the sCPGs or the
outputs ever receives an input in the two ticks after it fired). The last FW of g comes
at most one tick after the stop gate; the first FW of q three ticks after it (x + 7):
the robot never has a leg of the old gait and one of the new lifted together, and no
servo is told FW twice within three ticks.

A start gate kicks q's neurons into the first cycle (phase 0 two ticks after the gate),
with the same deltas as the drives. For the two ticks after a start or stop the
phases of the gaits are not yet (or still) seen by the gates, so the gates hand them on
themselves: a stop gate silences its sCPG's other stop gates and releases its start
gate, a start gate gives its sCPG's stop gates the phase it will have and silences
itself. Two valid spikes are at least two ticks apart, which is all that needs.

**Control neurons** (start and stop gates) decide from the inputs of one tick and
must be able to decide again two ticks later; with the IWANN 2017 refractory period of
2 ms a neuron ignores what arrives in the two ticks after it fired (and keeps the tail
of a delta that arrives in the second of them), which would lose or invent gait
changes. So they have ``tau_refrac = 0``; their own spike's leftovers (the reset, the
tails of the deltas that fired them) are erased by a correction pulse from each gate to
itself two ticks later. Every other neuron has the IWANN 2017 parameters.

The one table that says which timing neuron drives which servo is
:data:`.gaits.TIMING`; :class:`Rhythm` derives each sCPG's schedule from it, and
:func:`stop_effects` / :func:`start_effects` the vetoes and kicks from the schedule.
"""

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .gaits import GAITS, N_ADDRESSES, N_SERVOS, TIMING, gait_code
from .network import Network
from .neuron import IWANN2017, Coefficients, IFCurrExp

__all__ = ["Design", "Rhythm", "RHYTHMS", "stop_gates", "stop_effects", "start_effects",
           "build_network", "NeuroPodSNN", "run", "run_cases", "run_batch",
           "GREEN", "RED", "TIMING0", "REQUEST_DELAY", "HANDOVER", "CONTROL"]

#: Indices inside an sCPG population.
GREEN, RED, TIMING0 = 0, 1, 2
#: Ticks from a gait spike to the gates it acts on; a spike of any gait one tick later
#: (delay 2) cancels it, one of another gait in the same tick (delay 3) too.
REQUEST_DELAY = 3
#: Ticks after a gate fired in which the gates still see the old phases (and not yet
#: the new one): the gate hands the state on itself in these ticks.
HANDOVER = (2, 3)
#: The gates' parameters: IWANN 2017 but without refractory period ("Control neurons").
CONTROL = IFCurrExp(tau_refrac=0.0)


@dataclass(frozen=True)
class Design:
    """Weights of the NeuroPod network, nA of the first synapse of a delta (3.536 mV per
    nA in the tick it is due, for the IWANN 2017 neuron); the defaults are the
    documented design (README, "Weights").

    Parameters
    ----------
    w_drive : float
        Every drive in the sCPGs and to the outputs, every kick and every veto (they must
        be equal, so that a veto cancels its drive or kick exactly). Fires a neuron at
        rest in one tick: 28.3 mV for the 15 mV to threshold (and 2.5 mV more four ticks
        after its last spike, the reset's remainder).
    w_phase, w_request : float
        The two inputs of a stop gate: each alone stays 5 mV below threshold, together
        they are 5 mV above it (10 + 10 mV for the 15 mV to threshold).
    w_start : float
        The request input of a start gate: fires it alone.
    w_block : float
        Every input that keeps a gate from firing: a later gait spike, another gait's
        spike in the same tick, a running sCPG (at a start gate), a gate that has just
        fired. It must outweigh everything that excites a gate in one tick.
    params : IFCurrExp
        Neuron parameters of the sCPGs and outputs (IWANN 2017); deltas need
        ``tau_syn_E == tau_syn_I``.
    control : IFCurrExp
        Parameters of the start and stop gates.
    """

    w_drive: float = 8.0
    w_phase: float = 2.83
    w_request: float = 2.83
    w_start: float = 8.0
    w_block: float = 16.0
    params: IFCurrExp = IWANN2017
    control: IFCurrExp = CONTROL

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name.startswith("w_"):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                        not math.isfinite(v) or v <= 0:
                    raise ValueError(f"{f.name} must be a positive number of nA, got {v!r}")
            elif not isinstance(v, IFCurrExp):
                raise ValueError(f"{f.name} must be an IFCurrExp, got {v!r}")
        for p in (self.params, self.control):
            if p.tau_syn_E != p.tau_syn_I:
                raise ValueError(f"deltas need tau_syn_E == tau_syn_I, got "
                                 f"{p.tau_syn_E!r} and {p.tau_syn_I!r}")
        if self.params.tau_m != self.control.tau_m or \
                self.params.tau_syn_E != self.control.tau_syn_E:
            raise ValueError("the gates must have the same tau_m and tau_syn as the sCPGs")

    def replace(self, **kw):
        return replace(self, **kw)

    def mv_per_na(self, dt=1.0):
        """Potential (mV) a delta of 1 nA adds in its tick: ``init * (1 - em) * R``."""
        c = Coefficients.of(self.params, dt)
        return c.init_E * (1.0 - c.em) * c.R


class Rhythm:
    """The steady-state schedule of one sCPG, from :data:`.gaits.TIMING`.

    Members
    -------
    period, half : int
        Period and ring hop (green -> red -> green), ticks.
    cycle : dict
        Neuron index (GREEN, RED, TIMING0 + k) -> tick of the cycle at which it fires.
    internal : list of (pre, post, delay)
        The sCPG's own connections: the ring and each timing neuron's driver.
    outputs : list of (timing neuron, servo, FW delay)
        Each timing neuron's two servos; the BW neuron is driven one tick after the FW.
    refs : dict
        Cycle tick -> the timing neuron whose spike tells a stop gate that tick (one
        per tick of the cycle).
    """

    def __init__(self, gait):
        period, rows = TIMING[gait]
        if period % 2:
            raise ValueError(f"an sCPG period must be even, got {period}")
        half = period // 2
        self.gait, self.period, self.half = gait, period, half
        # green at cycle tick `period - 2`: every timing neuron is 2..half+1 ticks after
        # green or red
        green = period - 2
        self.cycle = {GREEN: green, RED: (green + half) % period}
        self.internal = [(GREEN, RED, half), (RED, GREEN, half)]
        self.outputs = []
        for k, (fire, targets) in enumerate(rows):
            n = TIMING0 + k
            self.cycle[n] = fire
            dg = (fire - green) % period
            if 2 <= dg <= half + 1:
                self.internal.append((GREEN, n, dg))
            else:
                self.internal.append((RED, n, (fire - green - half) % period))
            for servo, delay in targets:
                self.outputs.append((n, servo, delay))
        self.refs = {}
        for k, (fire, _) in enumerate(rows):
            self.refs.setdefault(fire, TIMING0 + k)
        if sorted(self.refs) != list(range(period)):
            raise ValueError(f"{gait}: some tick of the cycle has no timing neuron")

    def spikes(self, neuron, at, lo, hi):
        """Ticks in ``lo..hi`` at which ``neuron`` fires, if cycle tick 0 is at tick ``at``."""
        first = at + self.cycle[neuron] + self.period * math.floor((lo - at) / self.period)
        return [t for t in range(first, hi + 1, self.period) if t >= lo]


#: The schedule of each sCPG.
RHYTHMS = {g: Rhythm(g) for g in GAITS}


def stop_gates():
    """The stop gates, in population order: ``(gait, cycle tick, requested gait)``."""
    return [(g, c, q) for g in GAITS for c in sorted(RHYTHMS[g].refs)
            for q in GAITS if q != g]


def stop_effects(gait, tick):
    """What the stop gate of ``gait`` at cycle ``tick`` does when it fires at tick 0
    (its reference timing neuron fired at tick -2, at cycle ``tick``).

    Returns ``(vetoes, output_vetoes, seen)``: ``vetoes`` = ``[(neuron, at)]``, every
    spike of the sCPG due at ``at >= 2`` from a spike at or before tick 1 (all of them:
    nothing of the old gait survives after tick 1); ``output_vetoes`` = ``[(servo,
    at)]``, every FW due at ``at >= 2`` (the BW, one tick later, is vetoed with it);
    ``seen`` = ``{d: n}``, for each tick ``d`` of :data:`HANDOVER`, how many timing
    neurons of the gait fired at ``d - 2`` (what its start gate sees of it in tick d).
    """
    r = RHYTHMS[gait]
    at = -2 - tick                          # cycle tick 0
    vetoes, out = [], []
    for pre, post, d in r.internal:
        for t in r.spikes(pre, at, 2 - d, 1):
            if t + d >= 2:
                vetoes.append((post, t + d))
    for n, servo, d in r.outputs:
        for t in r.spikes(n, at, 2 - d, 1):
            if t + d >= 2:
                out.append((servo, t + d))
    seen = {d: sum(1 for n in r.cycle if n >= TIMING0 and r.spikes(n, at, d - 2, d - 2))
            for d in HANDOVER}
    return sorted(vetoes), sorted(out), seen


def start_effects(gait):
    """What the start gate of ``gait`` does when it fires at tick 0: ``[(neuron, at)]``,
    the kicks that make the sCPG's schedule from cycle tick 0 at tick 2 on (every spike
    at or after tick 2 whose driver would have fired before tick 2)."""
    r = RHYTHMS[gait]
    kicks = []
    for pre, post, d in r.internal:
        for t in r.spikes(post, 2, 2, 2 + 2 * r.period):
            if t - d < 2:
                kicks.append((post, t))
    return sorted(kicks)


class _Synapses:
    """Synapses collected while the network is drawn up, made as one projection per
    (pre, post, receptor) at the end (thousands of small projections would make every
    copy of the network in a batch slow to build)."""

    def __init__(self, net):
        self.net, self.rows = net, {}

    def add(self, pre, post, i, j, w, d, receptor, role="input"):
        self.rows.setdefault((pre, post, receptor, role), []).append((i, j, w, d))

    def delta(self, pre, post, i, j, w, d, receptor="excitatory"):
        """A delta from ``pre[i]`` to ``post[j]``: +/-w in tick d, nothing after."""
        p = self.net.populations[post].params
        dec, em = math.exp(-self.net.dt / p.tau_syn_E), math.exp(-self.net.dt / p.tau_m)
        other = "inhibitory" if receptor == "excitatory" else "excitatory"
        self.add(pre, post, i, j, w, d, receptor)
        self.add(pre, post, i, j, w * (dec + em), d + 1, other, "tail")
        self.add(pre, post, i, j, w * dec * em, d + 2, receptor, "tail")

    def fire_correction(self, pop, j, fired_by_mv, design):
        """A gate's pulse to itself two ticks after it fired: it erases what the spike
        left (module doc). A gate that fired with ``fired_by_mv`` due in its tick has,
        one tick later, ``-em*(fired_by + v_rest - v_reset)``, decaying with ``em``; a
        plain pulse (excitatory, then the inhibitory one that cancels its current a tick
        later) of ``em**2`` times that cancels it from the second tick on."""
        p = self.net.populations[pop].params
        dec, em = math.exp(-self.net.dt / p.tau_syn_E), math.exp(-self.net.dt / p.tau_m)
        w = em ** 2 * (fired_by_mv + p.v_rest - p.v_reset) / design.mv_per_na(self.net.dt)
        self.add(pop, pop, j, j, w, 2, "excitatory", "correction")
        self.add(pop, pop, j, j, w * dec, 3, "inhibitory", "correction")

    def make(self):
        """One projection per (pre, post, receptor, role), labelled with the role:
        ``"input"`` (the first synapse of a delta), ``"tail"`` (its other two),
        ``"correction"`` (a gate's pulse to itself)."""
        for (pre, post, receptor, role), rows in self.rows.items():
            i, j, w, d = (np.array(x) for x in zip(*rows))
            self.net.connect(pre, post, i.astype(np.int64), j.astype(np.int64), w, d,
                             receptor, label=role)


def build_network(design=Design(), dt=1.0):
    """The NeuroPod network of ``design`` (see the module docstring)."""
    if dt != 1.0:
        raise ValueError(f"the NeuroPod network is designed for dt = 1 ms, got {dt!r}")
    net = Network(dt)
    gates = stop_gates()
    index = {key: k for k, key in enumerate(gates)}
    net.source("input", len(GAITS))
    net.population("selector", len(GAITS), design.control)
    net.population("stop", len(gates), design.control)
    for g in GAITS:
        net.population(g, 2 + 6, design.params)
    net.population("output", N_ADDRESSES, design.params)
    syn = _Synapses(net)
    _delta, _fire_correction = syn.delta, syn.fire_correction
    mv = design.mv_per_na(dt)
    d, wb = REQUEST_DELAY, design.w_block

    # Valid requests only: every gate for a request of gait q is blocked by any gait
    # spike one tick later and by another gait's spike in the same tick.
    def request(pop, j, q, w):
        _delta("input", pop, q, j, w, d)
        for src in range(len(GAITS)):
            _delta("input", pop, src, j, wb, d - 1, "inhibitory")
            if src != q:
                _delta("input", pop, src, j, wb, d, "inhibitory")

    # Start gates.
    for h, g in enumerate(GAITS):
        r = RHYTHMS[g]
        request("selector", h, h, design.w_start)
        _fire_correction("selector", h, design.w_start * mv, design)
        for n in range(TIMING0, TIMING0 + 6):           # not while sCPG g runs
            _delta(g, "selector", n, h, wb, 2, "inhibitory")
        for n, at in start_effects(g):
            _delta("selector", g, h, n, design.w_drive, at)
        for dd in HANDOVER:
            _delta("selector", "selector", h, h, wb, dd, "inhibitory")
            tick = (dd - 4) % r.period                   # the phase it will seem to have
            for q in GAITS:
                if q != g:
                    _delta("selector", "stop", h, index[(g, tick, q)],
                           design.w_phase, dd)

    # Stop gates.
    for k, (g, tick, q) in enumerate(gates):
        r, gi = RHYTHMS[g], GAITS.index(g)
        request("stop", k, GAITS.index(q), design.w_request)
        _delta(g, "stop", r.refs[tick], k, design.w_phase, 2)
        _fire_correction("stop", k, (design.w_phase + design.w_request) * mv, design)
        vetoes, out, seen = stop_effects(g, tick)
        for n, at in vetoes:
            _delta("stop", g, k, n, design.w_drive, at, "inhibitory")
        for servo, at in out:
            _delta("stop", "output", k, servo, design.w_drive, at, "inhibitory")
            _delta("stop", "output", k, N_SERVOS + servo, design.w_drive, at + 1,
                   "inhibitory")
        for dd in HANDOVER:
            if seen[dd]:                                 # release its own start gate
                _delta("stop", "selector", k, gi, wb * seen[dd], dd)
            for k2, (g2, _, _) in enumerate(gates):       # silence g's other stop gates
                if g2 == g:
                    _delta("stop", "stop", k, k2, wb, dd, "inhibitory")

    # The sCPGs and the outputs.
    for g in GAITS:
        r = RHYTHMS[g]
        for pre, post, dl in r.internal:
            _delta(g, g, pre, post, design.w_drive, dl)
        for n, servo, dl in r.outputs:
            _delta(g, "output", n, servo, design.w_drive, dl)
            _delta(g, "output", n, N_SERVOS + servo, design.w_drive, dl + 1)
    syn.make()
    return net


def _addresses(addresses):
    if isinstance(addresses, (str, bytes)) or not hasattr(addresses, "__iter__"):
        raise ValueError(f"input_addresses must be a list of gait addresses, "
                         f"got {addresses!r}")
    return [gait_code(a) for a in addresses]


class NeuroPodSNN:
    """The NeuroPod spiking CPG, tick by tick: what the co-simulation talks to.

    Every gait spike goes to the network in the tick it arrives; there is no hold-off
    (the network handles any sequence itself, module docstring).

    Parameters
    ----------
    design : Design
    time_scale_factor : float
        How many times slower than real time the network runs (docs/spec.md §4: 100 on
        the robot, 1 ms of network time = 100 ms of wall time). It changes only
        :meth:`wall_seconds`, never the spikes.

    Members
    -------
    tick : int
        The next tick :meth:`step` will run (ticks run so far).
    gait : str or None
        The gait last asked for (None until the first gait spike).
    sent : list of (int, str)
        The gait spikes passed to the network, as ``(tick, gait)``: one per tick that had
        any (the last of the tick).
    """

    def __init__(self, design=Design(), time_scale_factor=100):
        if not isinstance(design, Design):
            raise ValueError(f"design must be a Design, got {design!r}")
        self.design = design
        self.sent = []
        self.time_scale_factor = time_scale_factor
        self.network = build_network(design)
        self._sim = self.network.build()
        self._out = self.network.populations["output"].start
        self.gait = None

    @property
    def tick(self):
        return self._sim.tick

    @property
    def dt(self):
        """Tick length, ms of network time."""
        return self.network.dt

    @property
    def time_scale_factor(self):
        return self._tsf

    @time_scale_factor.setter
    def time_scale_factor(self, value):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value) or value <= 0:
            raise ValueError(f"time_scale_factor must be a positive number, got {value!r}")
        self._tsf = float(value)

    def wall_seconds(self, ticks=None):
        """Wall-clock seconds that ``ticks`` ticks (default: those run so far) take on
        the robot: ``ticks * dt * time_scale_factor / 1000``."""
        ticks = self.tick if ticks is None else ticks
        return ticks * self.dt * self._tsf / 1000.0

    def step(self, input_addresses=()):
        """Run one tick with the gait spikes that arrived for it; return the output
        addresses (0..23) whose neurons fire in it, sorted.

        ``input_addresses`` are gait spike addresses (0 walk, 1 trot, 2 run). If more
        than one arrives in the same tick, the last one counts (the FPGA sends them in
        order, and only its newest gait is the one its LEDs show): only that one goes
        to the network.

        Raises
        ------
        ValueError
            If an address is not a gait address; the message names it.
        """
        codes = _addresses(input_addresses)
        sources = None
        if codes:
            g = codes[-1]
            self.gait = GAITS[g]
            self.sent.append((self.tick, GAITS[g]))
            sources = {"input": [g]}
        fired = self._sim.step(sources)
        out = fired[(fired >= self._out) & (fired < self._out + N_ADDRESSES)] - self._out
        return sorted(out.tolist())

    def run(self, schedule=(), ticks=0):
        """Run ``ticks`` ticks from the current one, with gait spikes ``schedule`` =
        ``[(tick, gait), ...]`` (absolute ticks; gait as name or code; several in one
        tick: the last counts). Returns ``{address: ticks}`` for all 24 output
        addresses."""
        start = self.tick
        per_tick = _per_tick(schedule, start, start + ticks)
        for t in sorted(per_tick):
            self.sent.append((t, GAITS[per_tick[t]]))
        if per_tick:
            self.gait = GAITS[per_tick[max(per_tick)]]
        rec = self._sim.run(ticks, [(t, "input", g) for t, g in sorted(per_tick.items())])
        return {a: tr for a, tr in enumerate(rec.trains("output"))}


def _per_tick(schedule, start, stop):
    """``{tick: gait code}`` of a schedule, the last entry of a tick winning."""
    per_tick = {}
    for entry in schedule:
        try:
            t, g = entry
        except (TypeError, ValueError):
            raise ValueError(f"a schedule entry must be (tick, gait), got {entry!r}") \
                from None
        if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or \
                not start <= t < stop:
            raise ValueError(f"schedule tick {t!r} is outside the run ({start}..{stop - 1})")
        per_tick[int(t)] = gait_code(g)
    return per_tick


def run(schedule=(), ticks=0, design=Design()):
    """Offline run from power-up: ``{address: ticks}`` (see :meth:`NeuroPodSNN.run`)."""
    return NeuroPodSNN(design).run(schedule, ticks)


def run_cases(schedules, ticks, design=Design(), chunk=256, populations=("output",)):
    """Many independent runs of one network at once (the batched mode): one schedule
    per copy of the network, all ``ticks`` long. Returns, per schedule, ``{population:
    [spike ticks of each neuron]}`` for ``populations`` (``"output"`` gives the 24
    addresses)."""
    schedules = [list(s) for s in schedules]
    net = build_network(design)
    out = []
    for lo in range(0, len(schedules), chunk):
        part = schedules[lo:lo + chunk]
        big = Network.union([net] * len(part))
        inputs = []
        for k, sch in enumerate(part):
            for t, g in sorted(_per_tick(sch, 0, ticks).items()):
                inputs.append((t, f"{k}/input", g))
        rec = big.build().run(ticks, inputs)
        for k in range(len(part)):
            out.append({p: rec.trains(f"{k}/{p}") for p in populations})
    return out


def run_batch(designs, schedule=(), ticks=0, record_v=False):
    """Run many designs at once (one network made of all of them, see
    :meth:`.network.Network.union`), all with the same ``schedule``. Returns one
    ``{address: ticks}`` map per design, and the simulator (for its timing and, with
    ``record_v``, its potentials; design k's neurons are the k-th block of
    ``build_network().n_neurons``)."""
    designs = list(designs)
    nets = [build_network(d) for d in designs]
    big = Network.union(nets)
    sim = big.build(record_v=record_v)
    per_tick = _per_tick(schedule, 0, ticks)
    inputs = [(t, f"{k}/input", g) for t, g in sorted(per_tick.items())
              for k in range(len(designs))]
    rec = sim.run(ticks, inputs)
    return [{a: tr for a, tr in enumerate(rec.trains(f"{k}/output"))}
            for k in range(len(designs))], sim
