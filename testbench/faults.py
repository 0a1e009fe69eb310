"""A seeded fault campaign on the whole top: one fault at a time on either 2-of-7 link.

Ref: docs/spec.md §5. The top (:class:`FaultRig`: ``hdl.top.NeuroPod`` with an XOR fault
mask on every link wire, and probes) runs under Verilator between SpiNNaker's two link
ends, built here on the bus models of ``bfm/spinnlink.py``:

* :class:`FarSource` -- SpiNNaker sending on the top's ``rx`` link: an endless stream of
  valid output packets (keys of ``spinnaker.keys.OUTPUT``, addresses 0..23, a fifth of
  them 72-bit), independent of the gait. It waits for each ack; an ack overdue for
  :data:`FAR_TIMEOUT_PS` makes it take the ack level as it is, send an EOP (so that the
  receiver drops the partial packet) and send the packet again -- the recovery policy
  issue 10 proposes for our transmitter, assumed here for SpiNNaker's (without one, a
  single lost ack would hang SpiNNaker whatever the FPGA did).
* :class:`FarSink` -- SpiNNaker receiving on the top's ``tx`` link: a ``LinkSink`` (its
  ack written through :class:`AckTap`, where ack faults are made); the gait the far end
  holds is the last valid gait key it received.

Each fault of :data:`CLASSES` is injected on its own at a random time (faults aimed at
the transmit direction are aimed at a gait packet in flight, just after a button press),
and judged before the next:

* **valid_packets / lost**: valid packets SpiNNaker sent (their EOP on the wires) in the
  fault's window, and those of them that never reached the decoder as an event;
* **phantom_commands**: a decoder enable (a servo command) that no valid packet with
  that address sent within :data:`DELIVERY_PS` before explains;
* **duplicates**: a second delivery of a valid packet (after a resend);
* **stalls**: a direction without progress for longer than its timeout plus one packet:
  a symbol whose ack transition (as the receiving end drives it, for the receive
  direction; as the FPGA sees it, for the transmit direction) has not come, with no
  next symbol either, for longer than ``rx_timeout_s`` (receive) or ``tx_timeout_s``
  (transmit) plus one packet (:class:`WaitMeter`); or nothing delivered within
  :data:`CAP_PS`. A button press after every fault checks the transmit direction;
* **gait_failures**: the far end did not hold the gait the LEDs show (received after the
  LEDs last changed) within 1 ms of the fault's end, or of the check press after it;
* **max_recovery_us**: the fault's end to both directions working again.

After a reset of the FPGA the LEDs show home, which has no gait packet: the gait check
waits for the check press. A fault after which the link does not recover within
:data:`CAP_PS` is a stall; the rig is then repaired (both far ends restarted, the FPGA
reset) and the campaign goes on.

``python -m npod.testbench.faults`` runs a campaign and writes ``build/report/faults.json``
(see :func:`main`); ``testbench/test_faults.py`` runs a short one in ``make test``.
"""

import bisect
import json
import random
import sys
import time
from collections import deque
from pathlib import Path

import cocotb
from amaranth import Module, Signal, Value
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out
from cocotb.triggers import Event, First, ReadOnly, Timer
from cocotb.utils import get_sim_time

from .. import paths
from ..hdl.spinnlink import Link
from ..hdl.top import Config, NeuroPod
from ..spinnaker import keys
from .bfm.spinnlink import EOP_WIRES, SYMBOL_WIRES, LinkBus, LinkSink, LinkSource, Packet

__all__ = ["CLASSES", "CONFIG", "FaultRig", "FarSource", "FarSink", "AckTap",
           "run_campaign", "summarise", "goals", "format_table", "main"]

US = 1_000_000                       # ps
#: The robot's top with a 1 us debounce, so that a press (and a gait packet) takes
#: microseconds, not milliseconds; the link's settings are the defaults but for the gait
#: pacing, which the board sets in network ticks (125 ms apart, a refresh every 0.5 s,
#: for the network's sake: docs/spec.md §5.5): here gait packets go as fast as the
#: buttons make them and the refresh comes every 250 us, so that the campaign measures
#: the link's recovery in microseconds. On the board a gait packet the far end drops
#: unseen (a far-end reset, a glitch on our wires) waits for the next refresh, 0.5 s.
CONFIG = Config(debounce_s=1e-6, gait_spacing_s=0, gait_refresh_s=250e-6)
#: SpiNNaker's sender: time from an ack to its next symbol, and its overdue-ack timeout.
SOURCE_GAP_PS = (2_000, 60_000)
FAR_TIMEOUT_PS = 100 * US
#: How long a reset of SpiNNaker's sender lasts: longer than the FPGA's receive timeout
#: (a chip or link reset takes far longer still; a sender that stopped mid-packet for
#: less than that and went on with a new packet is indistinguishable from one packet).
FAR_RESET_PS = (20 * US, 100 * US)
#: SpiNNaker's receiver: time from a symbol to its ack.
SINK_ACK_PS = (0, 300_000)
#: The latest a decoder enable may follow the EOP of the packet it came from.
DELIVERY_PS = 5 * US
#: A fault owns what happens from this long before its start to the next fault's.
PRE_PS = 2 * US
#: How long a fault may take to recover before it is a stall (and the rig repaired).
CAP_PS = 1200 * US
#: The far end must hold the LEDs' gait within this long of a fault's end.
GAIT_PS = 1000 * US
#: 2-of-7 patterns that are neither a data symbol nor EOP (docs/spec.md §5).
UNUSED_CODES = tuple(c for c in (sum(1 << w for w in (a, b)) for a in range(7)
                                 for b in range(a + 1, 7))
                     if c not in SYMBOL_WIRES.values() and c != EOP_WIRES)

#: Fault class -> (direction, what it is).
CLASSES = {
    "rx_glitch": ("rx", "a pulse on 1-3 of SpiNNaker's data wires, 1 ns to 5 clocks"),
    "rx_lone": ("rx", "one of SpiNNaker's data wires flips and stays (a lone wire)"),
    "rx_noise": ("rx", "a burst of 3-8 glitches within 300 ns on SpiNNaker's data wires"),
    "rx_eop_glitch": ("rx", "a pulse of 1-5 clocks on the two EOP wires"),
    "rx_illegal": ("rx", "a packet with one symbol an unused 2-of-7 code"),
    "rx_3hot": ("rx", "a packet with one symbol on 3 wires"),
    "rx_parity": ("rx", "a packet with wrong parity"),
    "rx_early_eop": ("rx", "an EOP inside a packet (40- or 72-bit), then the rest of it"),
    "rx_missing_eop": ("rx", "a packet without its EOP"),
    "rx_ack_glitch": ("rx", "a pulse on the FPGA's ack wire, 1 ns to 5 clocks"),
    "rx_ack_drop": ("rx", "SpiNNaker misses one ack transition of the FPGA"),
    "rx_ack_dup": ("rx", "one ack transition of the FPGA bounces (seen three times)"),
    "rx_ack_late": ("rx", "SpiNNaker sees one ack transition 1-300 us late"),
    "rx_far_reset": ("rx", "SpiNNaker's sender resets (20-100 us), abandoning its packet"),
    "tx_glitch": ("tx", "a pulse on 1-3 of the FPGA's data wires, 1 ns to 5 clocks"),
    "tx_lone": ("tx", "one of the FPGA's data wires flips and stays (a lone wire)"),
    "tx_noise": ("tx", "a burst of 3-8 glitches within 300 ns on the FPGA's data wires"),
    "tx_eop_glitch": ("tx", "a pulse of 1-5 clocks on the FPGA's two EOP wires"),
    "tx_ack_glitch": ("tx", "a pulse on SpiNNaker's ack wire, 1 ns to 5 clocks"),
    "tx_ack_drop": ("tx", "SpiNNaker takes one symbol and never acks it"),
    "tx_ack_dup": ("tx", "one ack transition of SpiNNaker bounces (a 5-100 ns pulse after it)"),
    "tx_ack_late": ("tx", "SpiNNaker acks one symbol 1-300 us late"),
    "tx_far_reset": ("tx", "SpiNNaker's receiver resets (half of the time with a ready "
                           "transition)"),
    "fpga_reset": ("both", "the FPGA's reset, 1-5 cycles at a random cycle"),
}
#: What every class reports (``make report`` shows these).
FIELDS = ("injected", "valid_packets", "lost", "phantom_commands", "stalls",
          "max_recovery_us", "gait_failures", "max_lost_per_fault", "duplicates",
          "phantom_gaits", "phantom_events", "missed")


def _now():
    return int(get_sim_time("ps"))


# -- the rig: the top on a faulty cable ----------------------------------------------------

class FaultRig(wiring.Component):
    """:class:`~npod.hdl.top.NeuroPod` with fault masks on both links and probes.

    Members
    -------
    up, down, leds, status_leds : as the top's.
    tx, rx : the far ends of the cable (the bus models connect here).
    fault_tx_data, fault_tx_ack, fault_rx_data, fault_rx_ack : In
        XORed onto the wire of that name between the top and the far end.
    top_tx_data : Out(7)
        The transmit wires as the top drives them, before the cable.
    top_tx_ack : Out(1)
        The transmit ack as the top sees it, after the cable.
    top_rx_ack : Out(1)
        The receive ack as the top drives it, before the cable.
    events : Out(8)
        Counts the AER events that reach the pattern decoder (each one a servo command
        if its address is below 24, else a count in the decoder's error LED).
    event_addr : Out(16)
        The address of the last of them.
    status : the top's status bits, whatever its layout.
    """

    def __init__(self, config=CONFIG):
        self.top = NeuroPod(config)
        status = Value.cast(self.top.status).shape().width
        super().__init__({
            "up": In(1), "down": In(1), "leds": Out(2), "status_leds": Out(2),
            "tx": Out(Link), "rx": In(Link),
            "fault_tx_data": In(7), "fault_tx_ack": In(1),
            "fault_rx_data": In(7), "fault_rx_ack": In(1),
            "top_tx_data": Out(7), "top_tx_ack": Out(1), "top_rx_ack": Out(1),
            "events": Out(8), "event_addr": Out(16),
            "status": Out(status),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.top = top = self.top
        m.d.comb += [
            top.up.eq(self.up), top.down.eq(self.down),
            self.leds.eq(top.leds), self.status_leds.eq(top.status_leds),
            self.status.eq(top.status),
            self.tx.data.eq(top.tx.data ^ self.fault_tx_data),
            top.tx.ack.eq(self.tx.ack ^ self.fault_tx_ack),
            top.rx.data.eq(self.rx.data ^ self.fault_rx_data),
            self.rx.ack.eq(top.rx.ack ^ self.fault_rx_ack),
            self.top_tx_data.eq(top.tx.data),
            self.top_tx_ack.eq(self.tx.ack ^ self.fault_tx_ack),
            self.top_rx_ack.eq(top.rx.ack),
        ]
        # Not reset: a reset of the top must not look like an event.
        count = Signal(8, reset_less=True)
        addr = Signal(16, reset_less=True)
        ev = top.decoder.events
        with m.If(ev.valid & ev.ready):
            m.d.sync += [count.eq(count + 1), addr.eq(ev.payload)]
        m.d.comb += [self.events.eq(count), self.event_addr.eq(addr)]
        return m


class WaitMeter:
    """The longest a symbol of one direction waited for its receiver's ack transition
    (at the receiver's side of the cable) before the next symbol or the ack."""

    def __init__(self):
        self.since = None
        self.longest = 0

    def symbol(self, t):
        self.answer(t)
        self.since = t

    def answer(self, t):
        if self.since is not None:
            self.longest = max(self.longest, t - self.since)
            self.since = None

    def peek(self, t):
        return max(self.longest, 0 if self.since is None else t - self.since)

    def restart(self):
        """A new fault: forget the longest wait (one still going on goes on)."""
        self.longest = 0


# -- SpiNNaker's sender --------------------------------------------------------------------

class Sent:
    """One packet SpiNNaker's sender began: its address, whether it is valid, and the
    times its EOP went on the wires (once per attempt)."""

    __slots__ = ("pid", "address", "valid", "eops", "delivered", "fault")

    def __init__(self, pid, address, valid):
        self.pid, self.address, self.valid = pid, address, valid
        self.eops = []
        self.delivered = 0
        self.fault = None


class FarSource(LinkSource):
    """SpiNNaker's transmitter: endless valid traffic, faulty packets on request.

    What the sender sees of the ack is the wire XOR :attr:`view`; the ack faults change
    the view (a missed, bouncing or late transition), the wire faults go on the rig.
    """

    def __init__(self, bus, rng, on_eop):
        self.rng = rng
        self.on_eop = on_eop                 # called with each Sent at its EOP
        self.view = 0
        self.poke = Event()
        self.pending = deque()               # faulty packets to send next: (masks, Sent, done)
        self.hook = None                     # "drop", ("late", ps), ("dup", ps) for the next ack
        self.go = Event()                    # cleared: no new valid packet (faulty ones go)
        self.go.set()
        self.hooked = Event()
        self.overdue = 0
        self.meter = WaitMeter()
        self.trace = deque(maxlen=48)        # (ps, what): the last symbols and acks
        self.last_overdue = []               # the trace when an ack was last overdue
        self.pid = 0
        self.current = None
        self._late = None
        super().__init__(bus, gap_ps=lambda: rng.randint(*SOURCE_GAP_PS), ack_timeout_ps=None)

    def seen(self):
        return int(self.bus.ack.value) ^ self.view

    def flip_view(self):
        self.view ^= 1
        self.poke.set()

    def new_packet(self):
        rng = self.rng
        a = rng.randrange(keys.N_ADDRESSES)
        p = Packet(keys.OUTPUT.base | a, rng.getrandbits(32) if rng.random() < 0.2 else None)
        return p

    def make_sent(self, address, valid):
        self.pid += 1
        return Sent(self.pid, address, valid)

    async def _run(self):
        while True:
            if self.pending:
                masks, sent, done = self.pending.popleft()
                self.current = sent
                await self._send_masks(masks, sent)
                done.set()
            else:
                if not self.go.is_set():
                    await self.go.wait()
                    continue
                p = self.new_packet()
                sent = self.make_sent(p.key & 0xffff, True)
                self.current = sent
                masks = [SYMBOL_WIRES[n] for n in p.nibbles()] + [EOP_WIRES]
                for _ in range(100):
                    if await self._send_masks(masks, sent):
                        break
            self.current = None

    async def _send_masks(self, masks, sent):
        """Send the masks; a mask equal to EOP_WIRES is an EOP. On an overdue ack: take
        the ack as it is, send an EOP and return False."""
        for i, mask in enumerate(masks):
            if mask == EOP_WIRES:
                sent.eops.append(_now())
                self.on_eop(sent)
            if not await self.symbol(mask):
                self.overdue += 1
                if sent.valid and i == len(masks) - 2:
                    # Every nibble is out: this EOP may complete the packet after all.
                    sent.eops.append(_now())
                    self.on_eop(sent)
                await self.symbol(EOP_WIRES)
                return False
        return True

    async def symbol(self, mask):
        """One symbol: toggle, wait for the ack as the sender sees it (True) or until
        its timeout (False)."""
        before = self.seen()
        await self._toggle(mask)
        self.symbols_sent += 1
        t0 = _now()
        self.meter.symbol(t0)
        self.trace.append((t0, f"sym {mask:07b}"))
        while True:
            if self.seen() != before:
                hook, self.hook = self.hook, None
                if hook == "drop":
                    self.view ^= 1                       # never seen
                    self.hooked.set()
                    continue
                if isinstance(hook, tuple) and hook[0] == "late":
                    self.view ^= 1
                    self._late = cocotb.start_soon(self._later(hook[1]))
                    self.hooked.set()
                    continue
                if isinstance(hook, tuple) and hook[0] == "dup":
                    cocotb.start_soon(self._bounce(hook[1]))
                    self.hooked.set()
                self.trace.append((_now(), "ack seen"))
                break
            left = FAR_TIMEOUT_PS - (_now() - t0)
            if left <= 0:
                self.trace.append((_now(), "ack overdue"))
                self.last_overdue = list(self.trace)[-24:]
                return False
            self.poke.clear()
            await First(self.bus.ack.value_change, self.poke.wait(), Timer(left, "ps"))
        gap = self.gap_ps()
        if gap:
            await Timer(gap, "ps")
        return True

    async def _later(self, late_ps):
        await Timer(late_ps, "ps")
        self.flip_view()
        self._late = None

    async def _bounce(self, width_ps):
        await Timer(max(width_ps // 3, 1000), "ps")
        self.flip_view()
        await Timer(width_ps, "ps")
        self.flip_view()

    def restart(self):
        """A reset of SpiNNaker's sender: the packet in flight is abandoned; the wires
        stay as they are; it sees the ack wire as it is when it starts again."""
        self._stop()
        if self._late is not None:
            self._late.cancel()
            self._late = None
        self.hook = None
        self.current = None

    def start_again(self):
        self.view = 0
        self._start()


# -- SpiNNaker's receiver ------------------------------------------------------------------

class AckTap:
    """Stands in for the ack handle of a :class:`LinkSink`: each ack it writes passes
    here, where one may be dropped, made late or made to bounce."""

    def __init__(self, handle):
        self.handle = handle
        self.offset = 0
        self.hook = None
        self.hooked = Event()
        self._late = None
        self._after = None

    @property
    def value(self):
        return self.handle.value

    @value.setter
    def value(self, v):
        v = int(v)
        if self._late is not None:           # a slow end acks in order: after the late one
            self._after = v
            return
        hook, self.hook = self.hook, None
        if hook == "drop":
            self.offset ^= 1
            self.hooked.set()
            return
        if isinstance(hook, tuple) and hook[0] == "late":
            self._late = cocotb.start_soon(self._write_later(v ^ self.offset, hook[1]))
            self.hooked.set()
            return
        self.handle.value = v ^ self.offset
        if isinstance(hook, tuple) and hook[0] == "dup":
            cocotb.start_soon(self._bounce(v ^ self.offset, hook[1]))
            self.hooked.set()

    async def _write_later(self, v, late_ps):
        await Timer(late_ps, "ps")
        self.handle.value = v
        if self._after is not None:
            await Timer(LinkSink.MIN_GAP_PS if hasattr(LinkSink, "MIN_GAP_PS") else 25_000,
                        "ps")
            self.handle.value = self._after ^ self.offset
            self._after = None
        self._late = None

    async def _bounce(self, v, width_ps):
        await Timer(max(width_ps // 3, 1000), "ps")
        self.handle.value = v ^ 1
        await Timer(width_ps, "ps")
        self.handle.value = v

    def reset(self):
        if self._late is not None:
            self._late.cancel()
            self._late = None
        self._after = None
        self.hook = None
        self.offset = 0


class _TapBus:
    def __init__(self, data, tap):
        self.data = data
        self.ack = tap


class FarSink:
    """SpiNNaker's receiver: a ``LinkSink`` whose acks pass an :class:`AckTap`; a reset
    replaces the sink by a new one (which starts from the wires as they are)."""

    def __init__(self, bus, rng, on_packet):
        self.rng = rng
        self.tap = AckTap(bus.ack)
        self.bus = _TapBus(bus.data, self.tap)
        self.on_packet = on_packet
        self.errors = 0
        self.sink = self._new()

    def _new(self):
        rng = self.rng
        return LinkSink(self.bus, delay_ps=lambda: rng.randint(*SINK_ACK_PS),
                        on_packet=self.on_packet)

    def restart(self, ready):
        self.errors += len(self.sink.errors)
        self.sink.kill()
        self.tap.reset()
        self.sink = self._new()
        if ready:                            # spI/O's receivers ack once out of reset
            self.sink._level ^= 1
            self.tap.value = self.sink._level

    def error_count(self):
        return self.errors + len(self.sink.errors)


# -- the campaign --------------------------------------------------------------------------

def _width(rng, period_ps, max_clocks=5):
    """A glitch width: below a clock half of the time, else 1 to ``max_clocks`` clocks."""
    if rng.random() < 0.5:
        return rng.randint(1_000, period_ps - 1_000)
    return rng.randint(period_ps, max_clocks * period_ps)


def _wires(rng):
    return sum(1 << w for w in rng.sample(range(7), rng.choice((1, 2, 2, 3))))


def plan(classes, n, seed):
    """The classes of faults 0..n-1: each block of ``len(classes)`` faults has every class
    once, in a seeded order (so the first k faults do not depend on n)."""
    rng = random.Random(f"plan-{seed}")
    out = []
    while len(out) < n:
        block = list(classes)
        rng.shuffle(block)
        out += block
    return out[:n]


class Campaign:
    """The campaign inside the simulator (see the module)."""

    def __init__(self, dut, cfg):
        self.dut = dut
        self.cfg = cfg
        self.rng = random.Random(cfg["seed"])
        self.T = cfg["period_ps"]
        c = CONFIG
        self.gait_keys = {c.key_base | (c.gait_base + g): g for g in range(3)}
        # One packet: 20 symbols (18 nibbles, two EOPs) at the far end's slowest ack,
        # each through two synchroniser stages and a few cycles of logic.
        packet_ps = 20 * (max(SINK_ACK_PS[1], SOURCE_GAP_PS[1]) + 8 * self.T)
        self.tx_limit_ps = round(c.tx_timeout_s * 1e12) + packet_ps
        self.rx_limit_ps = round(c.rx_timeout_s * 1e12) + packet_ps
        self.tx_meter = WaitMeter()
        self.masks = {"fault_tx_data": 0, "fault_tx_ack": 0, "fault_rx_data": 0,
                      "fault_rx_ack": 0}
        self.sent = []                  # every Sent
        self.recent = deque()           # Sent with an EOP within DELIVERY_PS
        self.phantoms = []              # (ps, address) of phantom servo commands
        self.phantom_events = []        # (ps, address) of phantom unknown addresses
        self.phantom_log = []           # what was on the link at each phantom command
        self.duplicates = []            # (ps, address)
        self.deliveries = []            # (ps, Sent)
        self.leds_ps = 0                # when the LEDs last changed
        self.far_gait = None
        self.far_ps = -1
        self.phantom_gaits = []
        self.records = []
        self.source = FarSource(LinkBus.from_prefix(dut, "rx"),
                                random.Random(self.rng.getrandbits(32)), self._on_eop)
        self.sink = FarSink(LinkBus.from_prefix(dut, "tx"),
                            random.Random(self.rng.getrandbits(32)), self._from_fpga)
        self.prev_leds = [3, 3]

    # -- watching ------------------------------------------------------------------------

    def _on_eop(self, sent):
        self.recent.append(sent)
        if sent.eops[-1] == sent.eops[0]:
            self.sent.append(sent)

    def _from_fpga(self, packet):
        g = self.gait_keys.get(packet.key)
        if g is None or g not in self.prev_leds:
            self.phantom_gaits.append((_now(), packet.key))
        if g is not None:
            self.far_gait, self.far_ps = g, _now()

    async def _watch_events(self):
        dut = self.dut
        while True:
            await dut.events.value_change
            await ReadOnly()
            t = _now()
            while self.recent and self.recent[0].eops[-1] < t - DELIVERY_PS:
                self.recent.popleft()
            self._delivered(t, int(dut.event_addr.value))

    def _delivered(self, t, a):
        """Match an event to a valid packet sent with its address."""
        cands = [s for s in self.recent if s.address == a]
        fresh = [s for s in cands if s.valid and not s.delivered]
        if fresh:
            fresh[0].delivered += 1
            self.deliveries.append((t, fresh[0]))
        elif any(s.valid for s in cands):
            self.duplicates.append((t, a))
        elif a < keys.N_ADDRESSES:
            self.phantoms.append((t, a))          # a servo moves: a phantom command
            cur = self.source.current
            self.phantom_log.append({
                "cycle": t // self.T, "address": a,
                "sending": None if cur is None else [cur.address, cur.valid, cur.eops],
                "recent": [[x.address, x.valid, x.eops] for x in self.recent]})
        else:
            self.phantom_events.append((t, a))    # the decoder drops it, counts it

    async def _watch_acks(self):
        """The wait meters: a symbol on the wires, the receiver's ack transition."""
        dut = self.dut
        last = [int(dut.top_tx_data.value), int(dut.top_tx_ack.value),
                int(dut.top_rx_ack.value)]
        while True:
            await First(dut.top_tx_data.value_change, dut.top_tx_ack.value_change,
                        dut.top_rx_ack.value_change)
            await ReadOnly()
            t = _now()
            now = [int(dut.top_tx_data.value), int(dut.top_tx_ack.value),
                   int(dut.top_rx_ack.value)]
            if now[0] != last[0]:
                self.tx_meter.symbol(t)
            if now[1] != last[1]:
                self.tx_meter.answer(t)
            if now[2] != last[2]:
                self.source.meter.answer(t)
                self.source.trace.append((t, "FPGA acks"))
            last = now

    async def _watch_leds(self):
        dut = self.dut
        while True:
            await dut.leds.value_change
            await ReadOnly()
            self.prev_leds = [self.prev_leds[1], int(dut.leds.value)]
            self.leds_ps = _now()

    def leds(self):
        return int(self.dut.leds.value)

    def gait_held(self, since=None):
        """The far end holds the LEDs' gait, received after the LEDs changed (and after
        ``since``)."""
        g = self.leds()
        return g == self.far_gait and self.far_ps >= max(self.leds_ps, since or 0)

    def rx_progress(self, since):
        """When a valid packet whose first EOP went out after ``since`` was first
        delivered (None: not yet)."""
        best = None
        for t, s in reversed(self.deliveries):
            if t < since:
                break
            if s.eops[0] >= since:
                best = t
        return best

    # -- the user --------------------------------------------------------------------------

    async def press(self, button=None):
        """Press a button that changes the gait; hold past the debounce; release."""
        g = self.leds()
        if button is None:
            button = ("up" if g in (3, 0) else "down" if g == 2 else
                      self.rng.choice(("up", "down")))
        pin = getattr(self.dut, button)
        hold = round(CONFIG.debounce_s * 1e12) + 2 * US
        pin.value = 1
        await Timer(hold, "ps")
        pin.value = 0
        await Timer(hold, "ps")

    # -- faults ----------------------------------------------------------------------------

    def flip(self, name, mask):
        self.masks[name] ^= mask
        getattr(self.dut, name).value = self.masks[name]

    async def pulse(self, name, mask, width_ps):
        self.flip(name, mask)
        await Timer(width_ps, "ps")
        self.flip(name, mask)

    async def noise(self, name):
        rng, T = self.rng, self.T
        stop = _now() + 300_000
        for _ in range(rng.randint(3, 8)):
            left = stop - _now()
            if left <= 1_000:
                break
            await self.pulse(name, _wires(rng), min(_width(rng, T, 2), left))
            await Timer(rng.randint(1_000, 40_000), "ps")

    async def hooked(self, owner, hook, within_ps):
        """Arm a one-shot ack fault; True once it has hit, False (disarmed) if no ack
        came within ``within_ps``."""
        owner.hooked.clear()
        owner.hook = hook
        t0 = _now()
        while owner.hook is not None and _now() - t0 < within_ps:
            await First(owner.hooked.wait(), Timer(within_ps, "ps"))
        if owner.hook is not None:
            owner.hook = None
            return False
        return True

    def faulty_masks(self, name):
        """A faulty packet of class ``name``: its wire masks and its address."""
        rng = self.rng
        p72 = rng.random() < (0.6 if name == "rx_early_eop" else 0.3)
        p = Packet(keys.OUTPUT.base | rng.randrange(keys.N_ADDRESSES),
                   rng.getrandbits(32) if p72 else None)
        masks = [SYMBOL_WIRES[n] for n in p.nibbles()]
        n = len(masks)
        if name == "rx_illegal":
            masks[rng.randrange(n)] = rng.choice(UNUSED_CODES)
            masks.append(EOP_WIRES)
        elif name == "rx_3hot":
            masks[rng.randrange(n)] = sum(1 << w for w in rng.sample(range(7), 3))
            masks.append(EOP_WIRES)
        elif name == "rx_parity":
            bad = Packet(p.key, p.payload, header=p.header_byte() ^ 1)
            masks = [SYMBOL_WIRES[x] for x in bad.nibbles()] + [EOP_WIRES]
        elif name == "rx_early_eop":
            at = rng.randrange(1, n)
            masks = masks[:at] + [EOP_WIRES] + masks[at:] + [EOP_WIRES]
        elif name == "rx_missing_eop":
            pass
        return masks, p.key & 0xffff

    async def inject(self, name):
        """Inject one fault of ``name``; return (start_ps, end_ps, hit, pressed)."""
        rng, dut, T = self.rng, self.dut, self.T
        direction = CLASSES[name][0]
        hit = True
        press = None
        if direction == "tx" or (name == "fpga_reset" and rng.random() < 0.5):
            press = cocotb.start_soon(self.press())
            await First(dut.top_tx_data.value_change, Timer(50 * US, "ps"))
            await Timer(rng.randint(1, 1_500_000 if "ack" in name else 2_500_000), "ps")
        else:
            await Timer(rng.randint(1, 3 * US), "ps")
        start = _now()
        if name in ("rx_glitch", "tx_glitch"):
            await self.pulse(f"fault_{direction}_data", _wires(rng), _width(rng, T))
        elif name in ("rx_lone", "tx_lone"):
            self.flip(f"fault_{direction}_data", 1 << rng.randrange(7))
        elif name in ("rx_noise", "tx_noise"):
            await self.noise(f"fault_{direction}_data")
        elif name in ("rx_eop_glitch", "tx_eop_glitch"):
            await self.pulse(f"fault_{direction}_data", EOP_WIRES, rng.randint(T, 5 * T))
        elif name in ("rx_ack_glitch", "tx_ack_glitch"):
            await self.pulse(f"fault_{direction}_ack", 1, _width(rng, T))
        elif name.endswith(("ack_drop", "ack_dup", "ack_late")):
            owner = self.source if direction == "rx" else self.sink.tap
            kind = name.rsplit("_", 1)[1]
            late = rng.randint(1 * US, 300 * US)
            hook = {"drop": "drop", "dup": ("dup", rng.randint(5_000, 100_000)),
                    "late": ("late", late)}[kind]
            hit = await self.hooked(owner, hook, 20 * US)
            start = _now()
            if hit and kind == "late":
                await Timer(late, "ps")
        elif name == "rx_far_reset":
            self.source.restart()
            await Timer(rng.randint(*FAR_RESET_PS), "ps")
            self.source.start_again()
        elif name == "tx_far_reset":
            self.sink.restart(ready=rng.random() < 0.5)
        elif name == "fpga_reset":
            await self.reset_fpga(rng.randint(1, 5))
        else:
            masks, address = self.faulty_masks(name)
            done = Event()
            self.source.pending.append((masks, self.source.make_sent(address, False), done))
            await First(done.wait(), Timer(CAP_PS, "ps"))
            start = max(start, _now() - 5 * US)       # the packet's own time
        end = _now()
        if press is not None:
            await press
        return start, end, hit, press is not None

    async def reset_fpga(self, cycles):
        self.dut.rst.value = 1
        await Timer(cycles * self.T, "ps")
        self.dut.rst.value = 0

    async def judge(self, end, pressed):
        """After a fault: when the far end holds the LEDs' gait, when the receive
        direction delivered again, and the check press. Returns a dict."""
        t_gait = t_rx = None
        home = self.leds() == 3
        while _now() - end < CAP_PS:
            if t_gait is None and self.leds() == 3:
                t_gait = _now()
            elif t_gait is None and self.gait_held():
                t_gait = max(self.far_ps, end)
            if t_rx is None:
                t_rx = self.rx_progress(end)
                if t_rx is not None:
                    # The receive direction has recovered: its traffic pauses until the
                    # next fault (it would only slow the simulation of what is left).
                    self.source.go.clear()
            if t_gait is not None and t_rx is not None:
                break
            await Timer(1 * US, "ps")
        # The fault's consequences last until SpiNNaker's sender is idle again (its
        # traffic pauses once the receive direction delivered): a sender left one ack
        # out of step stalls on the packet after, until its own timeout; that stall
        # (and what it costs) is this fault's, and the next fault starts on a link at
        # rest.
        while self.source.current is not None and _now() - end < CAP_PS:
            await Timer(1 * US, "ps")
        # The check press: the transmit direction carries a new gait.
        t_press = _now()
        await self.press()
        t_led = self.leds_ps if self.leds_ps >= t_press else None
        t_check = None
        while t_led is not None and _now() - t_led < CAP_PS:
            if self.gait_held(since=t_led):
                t_check = self.far_ps
                break
            await Timer(1 * US, "ps")
        held_leds = self.leds() != 3
        r = {"t_gait": t_gait, "t_rx": t_rx, "t_led": t_led, "t_check": t_check}
        # A stall: a symbol that waited for its ack (at the receiver's side of the
        # cable) longer than the limit with no next symbol, or nothing delivered at all
        # within CAP_PS. A gait that never arrives but keeps nothing else from going is
        # a lost packet (and a gait failure), not a stall.
        now = _now()
        r["tx_wait_us"] = self.tx_meter.peek(now) / US
        r["rx_wait_us"] = self.source.meter.peek(now) / US
        r["stall_tx"] = self.tx_meter.peek(now) > self.tx_limit_ps or t_check is None
        r["gait_sent"] = int(pressed and not home) + int(t_led is not None)
        r["gait_lost"] = int(pressed and not home and t_gait is None) + \
            int(t_led is not None and t_check is None)
        r["stall_rx"] = self.source.meter.peek(now) > self.rx_limit_ps or t_rx is None
        if r["stall_rx"]:
            trace = self.source.last_overdue
            if not trace or trace[-1][0] < end - PRE_PS:
                trace = list(self.source.trace)
            r["rx_trace"] = [f"cycle {t // self.T}: {what}" for t, what in trace]
        r["gait_fail"] = (t_gait is None or t_gait - end > GAIT_PS or not held_leds or
                          t_check is None or t_check - t_led > GAIT_PS)
        done = [t for t in (t_gait, t_rx) if t is not None]
        r["recovery_ps"] = max(done) - end if len(done) == 2 else None
        return r

    async def repair(self):
        """After a stall: both far ends restarted, the FPGA reset, walk chosen."""
        for name in self.masks:
            if name.endswith("ack"):
                self.masks[name] = 0
                getattr(self.dut, name).value = 0
        self.source.restart()
        self.sink.restart(ready=True)
        await Timer(1 * US, "ps")
        self.source.start_again()
        await self.reset_fpga(5)
        await Timer(20 * US, "ps")
        await self.press("up")
        await Timer(50 * US, "ps")

    async def run(self):
        dut = self.dut
        cocotb.start_soon(self._watch_events())
        cocotb.start_soon(self._watch_leds())
        cocotb.start_soon(self._watch_acks())
        await Timer(20 * US, "ps")
        await self.press("up")                        # walk
        await Timer(50 * US, "ps")
        names = plan(self.cfg["classes"], self.cfg["faults"], self.cfg["seed"])
        wall0 = time.perf_counter()
        lines = self.cfg.get("progress_lines", 20)
        step = max(1, len(names) // lines) if lines else 0
        for i, name in enumerate(names):
            if step and i % step == 0 and i:
                print(f"[faults] {i}/{len(names)} faults, {_now() / 1e9:.1f} ms simulated, "
                      f"{time.perf_counter() - wall0:.0f} s", flush=True)
            self.tx_meter.restart()
            self.source.meter.restart()
            self.source.go.set()
            start, end, hit, pressed = await self.inject(name)
            r = await self.judge(end, pressed)
            r.update({"i": i, "class": name, "start_ps": start, "end_ps": end, "hit": hit,
                      "cycle": start // self.T})
            stalled = (r["stall_tx"] or r["stall_rx"]) and (
                r["t_check"] is None or r["t_rx"] is None)
            if stalled:
                r["repair_ps"] = [_now(), None]
                await self.repair()
                r["repair_ps"][1] = _now()
            r["next_ps"] = _now()
            self.records.append(r)
            await Timer(self.rng.randint(1 * US, 4 * US), "ps")
        await Timer(2 * DELIVERY_PS, "ps")
        return self.result(_now())

    def result(self, stop_ps):
        """Per fault: the packets of its window, lost ones, phantoms and duplicates."""
        starts = [r["start_ps"] - PRE_PS for r in self.records]

        repairs = [r["repair_ps"] for r in self.records if "repair_ps" in r]

        def owner(t):
            """The fault whose window holds ``t``; None outside any; "repair" while the
            rig is being repaired after a stall (that costs no fault anything more)."""
            k = bisect.bisect_right(starts, t) - 1
            if k >= 0 and "repair_ps" in self.records[k]:
                a, b = self.records[k]["repair_ps"]
                if a <= t <= b + PRE_PS:
                    return "repair"
            return k if k >= 0 else None

        for r in self.records:
            # The gait packets of the fault's presses count as valid packets too.
            r.update(valid=r["gait_sent"], lost=r["gait_lost"], phantoms=0, duplicates=0,
                     phantom_gaits=0, phantom_events=0)
        outside = {"valid": 0, "lost": 0, "phantoms": 0, "duplicates": 0,
                   "phantom_gaits": 0, "phantom_events": 0}
        repairing = dict(outside)

        def count(t, field):
            k = owner(t)
            (outside if k is None else repairing if k == "repair" else
             self.records[k])[field] += 1
            return k if isinstance(k, int) else None

        for s in self.sent:
            if not s.valid or s.eops[0] > stop_ps - 2 * DELIVERY_PS:
                continue
            count(s.eops[0], "valid")
            if not s.delivered:
                k = count(s.eops[0], "lost")
                if k is not None:
                    self.records[k].setdefault("lost_at", []).append(s.eops[0] // self.T)
        for t, _ in self.phantoms:
            k = count(t, "phantoms")
            if k is not None:
                self.records[k].setdefault("phantom_at", []).append(t // self.T)
        for t, _ in self.duplicates:
            count(t, "duplicates")
        for t, _ in self.phantom_gaits:
            count(t, "phantom_gaits")
        for t, _ in self.phantom_events:
            count(t, "phantom_events")
        return {"records": self.records, "outside": outside, "repairing": repairing,
                "phantom_log": self.phantom_log,
                "sim_ps": stop_ps,
                "far_overdue": self.source.overdue, "far_errors": self.sink.error_count(),
                "tx_limit_us": self.tx_limit_ps / US, "rx_limit_us": self.rx_limit_ps / US,
                "status": int(self.dut.status.value)}


@cocotb.test()
async def campaign(dut):
    from ..flow.verilator import config
    from .cycles import reset
    cfg = config()
    for name in ("fault_tx_data", "fault_tx_ack", "fault_rx_data", "fault_rx_ack",
                 "up", "down"):
        getattr(dut, name).value = 0
    await reset(dut)
    await Timer(2 * US, "ps")         # past a receiver's ready transition out of reset
    wall = time.perf_counter()
    raw = await Campaign(dut, cfg).run()
    raw["wall_s"] = round(time.perf_counter() - wall, 1)
    paths.write_text_atomic(Path(cfg["raw"]), json.dumps(raw))


# -- outside the simulator -----------------------------------------------------------------

def summarise(raw, classes):
    """Per fault class the campaign's figures (:data:`FIELDS`), and the totals."""
    out = {name: {f: 0 for f in FIELDS} for name in classes}
    for name in classes:
        out[name]["max_recovery_us"] = 0.0
        out[name]["description"] = CLASSES[name][1]
    for r in raw["records"]:
        o = out[r["class"]]
        if not r["hit"]:
            o["missed"] += 1
        o["injected"] += 1 if r["hit"] else 0
        o["valid_packets"] += r["valid"]
        o["lost"] += r["lost"]
        o["max_lost_per_fault"] = max(o["max_lost_per_fault"], r["lost"])
        o["phantom_commands"] += r["phantoms"]
        o["duplicates"] += r["duplicates"]
        o["phantom_gaits"] += r["phantom_gaits"]
        o["phantom_events"] += r["phantom_events"]
        o["stalls"] += int(r["stall_tx"] or r["stall_rx"])
        o["gait_failures"] += int(r["gait_fail"])
        rec = r["recovery_ps"] if r["recovery_ps"] is not None else CAP_PS
        o["max_recovery_us"] = round(max(o["max_recovery_us"], rec / US), 2)
    total = {f: sum(o[f] for o in out.values()) for f in FIELDS}
    total["max_recovery_us"] = max((o["max_recovery_us"] for o in out.values()), default=0)
    total["max_lost_per_fault"] = max((o["max_lost_per_fault"] for o in out.values()),
                                      default=0)
    return {"classes": out, "total": total, "outside_faults": raw["outside"],
            "while_repairing": raw["repairing"]}


def failures(raw, limit=3):
    """Per class, the first few faults that missed a goal: (index, cycle, what)."""
    found = {}
    for r in raw["records"]:
        what = []
        if r["phantoms"]:
            what.append(f"{r['phantoms']} phantom command(s) at cycle(s) "
                        f"{r.get('phantom_at', [])[:3]}")
        if r["lost"] > 1:
            what.append(f"{r['lost']} valid packets lost ({r.get('gait_lost', 0)} of them "
                        f"gait packets; servo packets' EOPs at cycles "
                        f"{r.get('lost_at', [])[:4]})")
        if r["stall_tx"]:
            what.append("transmit stall")
        if r["stall_rx"]:
            what.append("receive stall")
        if r["gait_fail"]:
            what.append("gait not held within 1 ms")
        if what:
            found.setdefault(r["class"], []).append(
                {"fault": r["i"], "cycle": r["cycle"], "what": "; ".join(what)})
    return {k: v[:limit] + ([{"more": len(v) - limit}] if len(v) > limit else [])
            for k, v in found.items()}


def findings_markdown(summary, raw, title):
    """A note of what the campaign found: totals, goals, and per class the faults that
    missed a goal, each with the command that reproduces it (the plan and every draw
    are seeded and the first k faults of a run do not depend on its length, so
    ``--faults k+1`` ends with fault k)."""
    run = summary["run"]
    base = run["command"].split(" --faults ")[0]
    rest = run["command"].split(" --seed ")[1]
    lines = [f"# {title}", "", f"Command: `{run['command']}` ({run['campaign_wall_s']} s "
             f"for {run['faults']} faults, {run['simulated_ms']} ms simulated).", "",
             "```", format_table(summary), "```", "",
             f"Stall limits: transmit {run['tx_stall_limit_us']:.1f} us, receive "
             f"{run['rx_stall_limit_us']:.1f} us (the direction's timeout plus one packet); "
             f"the far end's own overdue-ack timeout {FAR_TIMEOUT_PS / US:.0f} us.", "",
             "## Faults that missed a goal", ""]
    by_class = {}
    for r in raw["records"]:
        bad = (r["phantoms"] or r["lost"] > 1 or r["stall_tx"] or r["stall_rx"] or
               r["gait_fail"])
        if bad:
            by_class.setdefault(r["class"], []).append(r)
    if not by_class:
        lines.append("None.")
    for name, recs in by_class.items():
        lines.append(f"### {name} ({len(recs)} of {summary['classes'][name]['injected']}): "
                     f"{CLASSES[name][1]}")
        lines.append("")
        for r in recs[:3]:
            what = failures({"records": [r]})[name][0]["what"]
            extra = "" if rest.find("--classes") < 0 else " --classes" + rest.split("--classes")[1]
            lines.append(f"- fault {r['i']} at cycle {r['cycle']}: {what} (transmit wait "
                         f"{r.get('tx_wait_us', 0):.1f} us, receive wait "
                         f"{r.get('rx_wait_us', 0):.1f} us). Reproduce: `{base} --faults "
                         f"{r['i'] + 1} --seed {run['seed']}{extra}`")
            if r.get("rx_trace"):
                lines.append("  - the far end's last symbols before its ack was overdue: " +
                             "; ".join(r["rx_trace"][-12:]))
        lines.append("")
    return "\n".join(lines) + "\n"


def goals(summary):
    """The issue's goals, each as (name, met)."""
    t = summary["total"]
    return [("0 phantom commands", t["phantom_commands"] == 0),
            ("0 stalls", t["stalls"] == 0),
            ("at most 1 valid packet lost per fault", t["max_lost_per_fault"] <= 1),
            ("the gait held within 1 ms", t["gait_failures"] == 0),
            ("nothing lost or phantom outside a fault",
             summary["outside_faults"]["lost"] == 0 and
             summary["outside_faults"]["phantoms"] == 0)]


def run_campaign(faults, seed=1, classes=None, out=None, progress_lines=20):
    """Build the rig, run ``faults`` single faults (seeded), write ``out`` (default
    ``build/report/faults.json``) atomically and return the whole result."""
    from ..flow.verilator import Simulation
    classes = list(classes or CLASSES)
    unknown = [c for c in classes if c not in CLASSES]
    if unknown:
        raise ValueError(f"unknown fault class(es) {', '.join(unknown)}; known: "
                         f"{', '.join(CLASSES)}")
    out = Path(out) if out is not None else paths.build_dir("report", "faults.json")
    # The campaign's every fault (what faults-findings quote), kept beside the summary.
    raw_path = paths.build_dir("faults", out.stem + ".raw.json")
    raw_path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.process_time()
    w0 = time.perf_counter()
    sim = Simulation(FaultRig(CONFIG), "fault_rig", clk_hz=CONFIG.clk_hz, opt="-O2",
                     params={"faults": faults, "seed": seed, "classes": classes,
                             "raw": str(raw_path), "progress_lines": progress_lines})
    sim.run("npod.testbench.faults", log_file=raw_path.with_suffix(".log")
            if progress_lines == 0 else None)
    raw = json.loads(raw_path.read_text())
    summary = summarise(raw, classes)
    summary["goals"] = {name: met for name, met in goals(summary)}
    summary["failures"] = failures(raw)
    summary["run"] = {
        "faults": faults, "seed": seed, "classes": len(classes),
        "simulated_ms": round(raw["sim_ps"] / 1e9, 2), "campaign_wall_s": raw["wall_s"],
        "total_wall_s": round(time.perf_counter() - w0, 1),
        "cpu_s_outside_simulator": round(time.process_time() - t0, 1),
        "tx_stall_limit_us": raw["tx_limit_us"], "rx_stall_limit_us": raw["rx_limit_us"],
        "far_end_overdue_acks": raw["far_overdue"], "far_end_bad_packets": raw["far_errors"],
        "command": f"python -m npod.testbench.faults --faults {faults} --seed {seed}"
                   + ("" if len(classes) == len(CLASSES) else f" --classes {','.join(classes)}"),
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    paths.write_text_atomic(out, json.dumps(summary, indent=2) + "\n")
    return summary


def format_table(summary):
    head = ("class", "injected", "valid", "lost", "max lost", "phantom", "stalls",
            "gait fail", "dup", "max rec us")
    keys_ = ("injected", "valid_packets", "lost", "max_lost_per_fault", "phantom_commands",
             "stalls", "gait_failures", "duplicates", "max_recovery_us")
    rows = [(k,) + tuple(v[f] for f in keys_) for k, v in summary["classes"].items()]
    t = summary["total"]
    rows.append(("TOTAL",) + tuple(t[f] for f in keys_))
    widths = [max(len(str(r[i])) for r in [head] + rows) for i in range(len(head))]
    fmt = lambda r: "  ".join(str(c).ljust(w) if i == 0 else str(c).rjust(w)
                              for i, (c, w) in enumerate(zip(r, widths)))
    lines = [fmt(head)] + [fmt(r) for r in rows]
    lines += [f"goal {'met    ' if met else 'MISSED '} {name}"
              for name, met in summary.get("goals", {}).items()]
    return "\n".join(lines)


def main(argv=None):
    from ..cli import ArgumentParser
    p = ArgumentParser(prog="python -m npod.testbench.faults",
                       description=__doc__.splitlines()[0],
                       epilog="exit codes: 0 every goal met, 1 a goal missed, 2 wrong "
                              "arguments")
    p.add_argument("--faults", type=int, default=10_000,
                   help="single faults to inject (default 10000)")
    p.add_argument("--seed", type=int, default=1, help="the campaign's seed (default 1)")
    p.add_argument("--classes", default=None,
                   help=f"comma-separated fault classes (default all: {', '.join(CLASSES)})")
    p.add_argument("--out", default=None, help="the JSON (default build/report/faults.json)")
    p.add_argument("--findings", default=None,
                   help="also write a Markdown note of the faults that missed a goal here")
    p.add_argument("--title", default="Fault campaign findings", help="the note's title")
    args = p.parse_args(argv)
    if args.faults < 1:
        p.error(f"--faults must be at least 1, not {args.faults}")
    classes = args.classes.split(",") if args.classes else None
    try:
        summary = run_campaign(args.faults, args.seed, classes, args.out)
    except ValueError as e:
        p.error(str(e))
    print(format_table(summary))
    print(json.dumps(summary["run"]))
    if args.findings:
        out = Path(args.out) if args.out else paths.build_dir("report", "faults.json")
        raw = json.loads(paths.build_dir("faults", out.stem + ".raw.json").read_text())
        paths.write_text_atomic(Path(args.findings),
                                findings_markdown(summary, raw, args.title))
    return 0 if all(summary["goals"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
