"""Bus functional models of SpiNNaker's end of a 2-of-7 link.

Ref: docs/spec.md §5. Written from the specification, independent of the RTL in
``hdl/spinnlink.py`` (it keeps its own copy of the code table and its own packet
format), so that it can catch the RTL's mistakes:

* :class:`Packet` -- a multicast packet, its header, parity and 4-bit symbols;
* :class:`LinkSource` -- SpiNNaker sending: puts each queued packet's symbols on the seven
  data wires, one per ack transition; it can also send raw (illegal) symbols and glitches;
* :class:`LinkSink` -- SpiNNaker receiving: decodes the wires, answers each symbol with
  one ack transition after a configurable delay (with jitter), and queues the packets;
  a test can make it lose, duplicate or glitch an ack, or reset;
* :class:`PredictiveSource` -- an open-loop sender of its own clock that sends a window
  of symbols ahead of their acks, one every 2 of its cycles (spI/O's predictive sender,
  from its description).

The wire and ack levels are the state of the cable, which outlives any model: a model
starts from the levels it finds. The FPGA's reset does not reset SpiNNaker, so these
models have no reset input.
"""

from collections import Counter
from dataclasses import dataclass

import cocotb
from cocotb.queue import Queue
from cocotb.triggers import Event, SimTimeoutError, Timer, with_timeout
from cocotb.utils import get_sim_time

from ...hdl.spinnlink import PacketLayout
from .base import Bus, Model

__all__ = ["SYMBOL_WIRES", "EOP_WIRES", "LinkBus", "Packet", "LinkSource", "LinkSink",
           "PredictiveSource", "random_packet", "jitter"]

#: Wires 6..0 toggled by each data symbol (docs/spec.md §5.2).
SYMBOL_WIRES = {
    0: 0b0010001, 1: 0b0010010, 2: 0b0010100, 3: 0b0011000,
    4: 0b0100001, 5: 0b0100010, 6: 0b0100100, 7: 0b0101000,
    8: 0b1000001, 9: 0b1000010, 10: 0b1000100, 11: 0b1001000,
    12: 0b0000011, 13: 0b0000110, 14: 0b0001100, 15: 0b0001001,
}
EOP_WIRES = 0b1100000
_DECODE = {wires: sym for sym, wires in SYMBOL_WIRES.items()}


def _ones(x):
    return bin(x).count("1")


class LinkBus(Bus):
    """One direction of a link: the seven ``data`` wires and the ``ack`` wire."""

    SIGNALS = ("data", "ack")


@dataclass(frozen=True)
class Packet:
    """A multicast packet: 32-bit key, optional 32-bit payload.

    ``header`` is computed (type multicast, payload flag, odd parity) unless given, which
    is how a test makes a packet with bad parity.
    """

    key: int
    payload: int | None = None
    header: int | None = None

    def __post_init__(self):
        if not 0 <= self.key < 1 << 32:
            raise ValueError(f"key {self.key!r} is not a 32-bit value")
        if self.payload is not None and not 0 <= self.payload < 1 << 32:
            raise ValueError(f"payload {self.payload!r} is not a 32-bit value")

    @property
    def nbits(self):
        return 40 if self.payload is None else 72

    def header_byte(self):
        if self.header is not None:
            return self.header
        flag = 0b10 if self.payload is not None else 0
        ones = _ones(self.key) + _ones(flag) + (_ones(self.payload) if self.payload else 0)
        return flag | (0 if ones % 2 else 1)            # the whole packet's parity odd

    def bits(self):
        value = self.header_byte() | self.key << 8
        if self.payload is not None:
            value |= self.payload << 40
        return value

    def nibbles(self):
        """The data symbols, least significant nibble first (EOP not included)."""
        value = self.bits()
        return [(value >> (4 * i)) & 0xf for i in range(self.nbits // 4)]

    def parity_ok(self):
        return _ones(self.bits()) % 2 == 1

    @classmethod
    def from_nibbles(cls, nibbles):
        """Decode received nibbles; raise ``ValueError`` saying what is wrong."""
        if len(nibbles) not in (10, 18):
            raise ValueError(f"framing: {len(nibbles)} nibbles before EOP, not 10 or 18")
        value = sum(n << (4 * i) for i, n in enumerate(nibbles))
        header = value & 0xff
        has_payload = bool(header & 0b10)
        if has_payload != (len(nibbles) == 18):
            raise ValueError(f"framing: payload flag {int(has_payload)} with "
                             f"{len(nibbles) * 4} bits")
        if _ones(value) % 2 != 1:
            raise ValueError(f"parity: {len(nibbles) * 4}-bit packet {value:#x} has even parity")
        return cls(key=(value >> 8) & 0xffffffff,
                   payload=(value >> 40) & 0xffffffff if has_payload else None)

    # The packet as the gateware's streams carry it, through the gateware's own layout.

    def to_stream(self):
        """The bits of ``hdl.spinnlink.PacketLayout`` that carry this packet."""
        return PacketLayout.const({"key": self.key, "payload": self.payload or 0,
                                   "has_payload": int(self.payload is not None)}).as_bits()

    @classmethod
    def from_stream(cls, bits):
        """The packet that ``PacketLayout`` bits carry."""
        view = PacketLayout.from_bits(int(bits))
        return cls(int(view.key), int(view.payload) if view.has_payload else None)

    def __repr__(self):
        pl = "" if self.payload is None else f", payload={self.payload:#010x}"
        return f"Packet(key={self.key:#010x}{pl})"


def _value(x):
    return int(x() if callable(x) else x)


class LinkSource(Model):
    """SpiNNaker's transmitter: drives the ``data`` wires, watches ``ack``.

    Parameters
    ----------
    bus : LinkBus
    skew_ps : int
        Delay between the two wires of a symbol (0: both at once).
    gap_ps : int or callable
        Extra time between an ack and the next symbol.
    ack_timeout_ps : int
        How long to wait for an ack before failing the test.

    Members
    -------
    symbols_sent : int
        Every symbol put on the wires, raw ones included.
    """

    def __init__(self, bus, *, skew_ps=0, gap_ps=0, ack_timeout_ps=200_000_000):
        self.bus = bus
        self.skew_ps, self.gap_ps, self.ack_timeout_ps = skew_ps, gap_ps, ack_timeout_ps
        self.wires = int(bus.data.value)     # the wires' state outlives any model
        self._glitch = 0
        self.symbols_sent = 0
        self.packets_sent = 0
        self._queue = Queue()
        super().__init__()

    # -- the queue -------------------------------------------------------------------

    def send_nowait(self, packet):
        """Queue one packet."""
        if not isinstance(packet, Packet):
            raise TypeError(f"LinkSource sends Packets, not {packet!r}")
        self._idle.clear()
        self._queue.put_nowait(packet)

    async def send(self, packet):
        """Queue one packet (the queue is unbounded: this never waits)."""
        self.send_nowait(packet)

    async def wait(self):
        """Wait until every queued packet is sent and its EOP acknowledged."""
        while not self.idle():
            await self._idle.wait()

    def idle(self):
        return self._queue.empty() and self._idle.is_set()

    def count(self):
        return self._queue.qsize()

    async def _run(self):
        while True:
            if self._queue.empty():
                self._idle.set()
            packet = await self._queue.get()
            self._idle.clear()
            await self.send_now(packet)
            self.packets_sent += 1
            if self._queue.empty():
                self._idle.set()

    # -- raw symbols (use while the queue is idle) -----------------------------------

    async def _await_ack(self, before):
        while int(self.bus.ack.value) == before:
            await with_timeout(self.bus.ack.value_change, self.ack_timeout_ps, "ps")

    async def _toggle(self, mask):
        bits = [1 << i for i in range(7) if mask >> i & 1]
        if self.skew_ps and len(bits) > 1:
            self.wires ^= bits[0]
            self.bus.data.value = self.wires ^ self._glitch
            await Timer(self.skew_ps, "ps")
            for b in bits[1:]:
                self.wires ^= b
        else:
            self.wires ^= mask
        self.bus.data.value = self.wires ^ self._glitch

    async def send_symbol(self, mask, *, expect_ack=True):
        """Toggle the wires in ``mask`` and wait for the ack transition."""
        before = int(self.bus.ack.value)
        await self._toggle(mask)
        self.symbols_sent += 1
        if expect_ack:
            await self._await_ack(before)
        gap = _value(self.gap_ps)
        if gap:
            await Timer(gap, "ps")

    async def wait_ack(self):
        """Wait for the next ack transition (up to ``ack_timeout_ps``): a far end that
        missed the last one (lost on the cable) and waits on."""
        await self._await_ack(int(self.bus.ack.value))

    async def wait_ready(self, timeout_ps=1_000_000):
        """Wait up to ``timeout_ps`` for the receiver's ready transition (after its reset;
        docs/spec.md §5.3); return whether it came (a receiver may make none)."""
        try:
            await with_timeout(self.bus.ack.value_change, timeout_ps, "ps")
            return True
        except SimTimeoutError:
            return False

    async def send_now(self, packet):
        """Send one packet at once, past the queue: its nibbles, then EOP."""
        for n in packet.nibbles():
            await self.send_symbol(SYMBOL_WIRES[n])
        await self.send_symbol(EOP_WIRES)

    async def send_raw(self, nibbles, extra=(), eop=True):
        """Send ``nibbles``, then the raw wire masks in ``extra``, then (if ``eop``) EOP."""
        for n in nibbles:
            await self.send_symbol(SYMBOL_WIRES[n])
        for mask in extra:
            await self.send_symbol(mask)
        if eop:
            await self.send_symbol(EOP_WIRES)

    async def glitch(self, wires, width_ps):
        """Pulse ``wires`` and put them back after ``width_ps``: no symbol, no ack. The
        pulse is on top of the wires (a symbol sent meanwhile still moves them)."""
        self._glitch ^= wires
        self.bus.data.value = self.wires ^ self._glitch
        await Timer(width_ps, "ps")
        self._glitch ^= wires
        self.bus.data.value = self.wires ^ self._glitch


@dataclass(frozen=True)
class Received:
    """A packet as :class:`LinkSink` received it, and when its EOP came (ps)."""

    packet: Packet
    time_ps: int


class LinkSink(Model):
    """SpiNNaker's receiver: decodes the ``data`` wires and acks each symbol on ``ack``.

    Parameters
    ----------
    bus : LinkBus
    delay_ps : int or callable
        Time from a symbol to its ack (a callable gives jitter).
    on_packet : callable
        Called with each good packet as it arrives (the co-simulation answers from here).

    Members
    -------
    errors : list of str
        Why each packet dropped at its EOP was bad (framing, parity, an illegal symbol).
    illegal : list of int
        Each illegal wire pattern seen.
    symbol_counts : collections.Counter
        How often each symbol (0..15, "EOP") was seen.
    acks : int
        Ack transitions made.
    """

    #: The least time between two acks (a symbol found waiting when the last was acked).
    MIN_GAP_PS = 25_000

    def __init__(self, bus, *, delay_ps=0, on_packet=None):
        self.bus = bus
        self.delay_ps = delay_ps
        self.on_packet = on_packet
        self.errors = []
        self.illegal = []
        self.symbol_counts = Counter()
        self.acks = 0
        self.good = 0
        self.drop_acks = 0
        self._nibbles = []
        self._queue = Queue()
        self._ended = Event()
        self._resume = Event()
        self._resume.set()
        self._level = int(bus.ack.value)   # the link's ack state outlives any model
        super().__init__()

    def pause(self):
        """Stop acknowledging (SpiNNaker off or unplugged)."""
        self._resume.clear()

    def resume(self):
        self._resume.set()

    # -- faults a test injects ----------------------------------------------------

    def drop_next_ack(self, n=1):
        """Do not make the next ``n`` ack transitions (acks lost on the cable)."""
        self.drop_acks += n

    async def extra_ack(self):
        """One ack transition no symbol asked for (a duplicate ack)."""
        self._level ^= 1
        self.bus.ack.value = self._level

    async def glitch_ack(self, width_ps):
        """Pulse the ack wire for ``width_ps`` and put it back (two transitions)."""
        self.bus.ack.value = self._level ^ 1
        await Timer(width_ps, "ps")
        self.bus.ack.value = self._level

    async def reset_far_end(self, ready=True):
        """SpiNNaker's receiver resets: the partial packet is forgotten, the wires as they
        are now are its state, and (``ready``) it makes the ready transition."""
        self._nibbles = []
        self._reset_wires = True
        if ready:
            await self.extra_ack()

    async def recv(self, timeout_ps=None):
        """The next good packet, as :class:`Received` (waits for it)."""
        if timeout_ps is None:
            return await self._queue.get()
        return await with_timeout(self._queue.get(), timeout_ps, "ps")

    def recv_nowait(self):
        return self._queue.get_nowait()

    def count(self):
        return self._queue.qsize()

    def empty(self):
        return self._queue.empty()

    def drain(self):
        """Every good packet received and not yet taken, in order (as :class:`Packet`)."""
        out = []
        while not self._queue.empty():
            out.append(self._queue.get_nowait().packet)
        return out

    async def wait_packets(self, n, timeout_ps=1_000_000_000):
        """Wait until ``n`` packets (good or bad) have ended with an EOP, and been acked."""
        while self.good + len(self.errors) < n:
            self._ended.clear()
            await with_timeout(self._ended.wait(), timeout_ps, "ps")

    async def _run(self):
        bus = self.bus
        await Timer(1, "ps")
        last = int(bus.data.value)
        fresh = True
        self._reset_wires = False
        while True:
            if self._reset_wires:
                self._reset_wires = False
                last = int(bus.data.value)
            now = int(bus.data.value)     # wires that moved while this end was busy count
            diff = now ^ last
            if _ones(diff) < 2:
                await bus.data.value_change
                fresh = True
                continue                  # a wire of a symbol still to come (or a glitch)
            last = now
            ended = False
            if diff == EOP_WIRES:
                self.symbol_counts["EOP"] += 1
                try:
                    if None in self._nibbles:
                        raise ValueError("symbol: an illegal symbol in the packet")
                    packet = Packet.from_nibbles(self._nibbles)
                    self.good += 1
                    self._queue.put_nowait(Received(packet, get_sim_time("ps")))
                    if self.on_packet:
                        self.on_packet(packet)
                except ValueError as exc:
                    self.errors.append(str(exc))
                self._nibbles = []
                ended = True
            elif diff in _DECODE:
                self.symbol_counts[_DECODE[diff]] += 1
                self._nibbles.append(_DECODE[diff])
            else:
                self.illegal.append(diff)
                self._nibbles.append(None)
            await self._resume.wait()
            delay = _value(self.delay_ps)
            if not fresh:                 # found on the wires after the last ack: two acks
                delay = max(delay, self.MIN_GAP_PS)   # never merge into one level
            if delay:
                await Timer(delay, "ps")
            fresh = False
            if self.drop_acks:            # the ack is lost (a fault injected by a test)
                self.drop_acks -= 1
            else:
                self._level ^= 1
                bus.ack.value = self._level
                self.acks += 1
            if ended:                     # a packet counts as arrived once acked
                await Timer(1, "ps")      # (and the ack written, even if the test ends)
                self._ended.set()


class PredictiveSource(Model):
    """An open-loop ("predictive") sender of its own clock (docs/spec.md §5.3).

    Written from the description of spI/O's predictive sender, not from its code: it waits
    for the receiver's ready transition, then puts one symbol on the wires every 2 of its
    clock cycles as long as fewer than ``window`` symbols wait for their acks; it samples
    the ack wire once per cycle of its clock and counts each change as one ack.

    Parameters
    ----------
    bus : LinkBus
    period_ps : int
        Its clock period (the receiver's, or a slower one).
    window : int
        Symbols it may send ahead of their acks.
    skew_ps : int
        Delay of the second wire of each symbol.
    wait_ready : bool
        Wait for the ready transition before the first symbol.

    Members
    -------
    outstanding : int
        Symbols sent and not yet acked.
    stalled : bool
        The window was full for longer than ``stall_ps`` (the receiver stopped acking).
    """

    def __init__(self, bus, period_ps, *, window=4, skew_ps=0, wait_ready=True,
                 stall_ps=100_000_000):
        self.bus, self.period_ps, self.window = bus, period_ps, window
        self.skew_ps, self.wait_ready, self.stall_ps = skew_ps, wait_ready, stall_ps
        self.wires = int(bus.data.value)
        self.outstanding = 0
        self.stalled = False
        self.symbols_sent = 0
        self._symbols = []
        super().__init__()

    def send_nowait(self, packet):
        self._symbols += [SYMBOL_WIRES[n] for n in packet.nibbles()] + [EOP_WIRES]
        self._idle.clear()

    async def wait(self, timeout_ps=1_000_000_000):
        """Wait until every queued symbol is sent and acked."""
        waited = 0
        while self._symbols or self.outstanding:
            await Timer(self.period_ps * 16, "ps")
            waited += self.period_ps * 16
            if waited > timeout_ps:
                raise TimeoutError(f"{len(self._symbols)} symbols unsent, "
                                   f"{self.outstanding} unacked")

    async def _wire(self, mask):
        bits = [1 << i for i in range(7) if mask >> i & 1]
        self.wires ^= bits[0]
        if self.skew_ps:
            self.bus.data.value = self.wires
            await Timer(self.skew_ps, "ps")
        for b in bits[1:]:
            self.wires ^= b
        self.bus.data.value = self.wires

    async def _run(self):
        ack = int(self.bus.ack.value)
        if self.wait_ready:
            await self.bus.ack.value_change
            await Timer(self.period_ps, "ps")
            ack = int(self.bus.ack.value)
        phase, full_for = 0, 0
        while True:
            await Timer(self.period_ps, "ps")
            now = int(self.bus.ack.value)
            if now != ack:
                ack = now
                self.outstanding = max(0, self.outstanding - 1)
            phase ^= 1
            if self.outstanding >= self.window:
                full_for += self.period_ps
                self.stalled |= full_for > self.stall_ps
                continue
            full_for = 0
            if phase and self._symbols:
                self.outstanding += 1
                self.symbols_sent += 1
                cocotb.start_soon(self._wire(self._symbols.pop(0)))


def random_packet(rng, payload_share=0.5):
    """A random packet, with a payload in ``payload_share`` of the draws."""
    key = rng.getrandbits(32)
    return Packet(key, rng.getrandbits(32) if rng.random() < payload_share else None)


def jitter(rng, low_ps, high_ps):
    """A delay callable drawing uniformly from ``low_ps..high_ps``."""
    return lambda: rng.randint(low_ps, high_ps)
