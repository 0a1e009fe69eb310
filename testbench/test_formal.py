"""Formal proofs (SymbiYosys + Yices) of properties that random tests can only sample:
for every input sequence, with reset asserted at any time unless a test says otherwise.
"k-induction" below is an unbounded proof; "bounded" checks every input sequence of the
given number of cycles from power-up.

Configurations: the decoder as built; the selector with a 3-cycle debounce (the
properties do not depend on the debounce length; a short one keeps the induction short);
AER out with its ACK synchroniser, against any far end that keeps the 4-phase protocol,
however fast. AER out is a bounded check (every input sequence of 30 cycles from power-up,
resets anywhere in them), not an unbounded proof: k-induction also starts from states in
which the synchroniser holds a history the pins never had, and would need an invariant
over the synchroniser's inside. This check found the reset-mid-handshake bug that
``aer._synchronised`` now guards against (a stale ACK in the synchroniser taken for the
next request's).

PWM block (k-induction, depth 36): the frame strobe comes in the cycle after a
reset and then exactly every ``frame_cycles``; each pin is high exactly in cycles
1..w of every frame, where w is the width of the command in force at the frame's start
(home after reset; an enable loads fw or bw, both at once cancel), and a pulse read off
the pin alone is w cycles long unless a reset cut it. w comes from an oracle written here
(docs/spec.md §3.3, §7.1: microseconds of ``calibration.CALIBRATION`` times clk_hz / 1e6
to the nearest cycle, in exact arithmetic), not from ``pwm.width_table``. The proofs use
frames of 23 and 18 cycles (9.1 and 7.1 kHz clocks, 400 Hz frames) instead of 48 MHz and
50 Hz (960,000 cycles, far beyond any induction): the block is the same circuit for every
configuration -- one counter modulo ``frame_cycles`` and a comparator per channel against
three constants -- and the properties are stated for any ``frame_cycles`` and widths, so
only those constants change; the oracle is what checks the constants of the robot's
configuration, and testbench/test_pwm.py measures that one in simulation.

AER in (``aer.Receiver``, with and without its REQ synchroniser), against a far end that
keeps the 4-phase protocol at any speed (REQ falls only once ACK was seen released, rises
only once ACK was seen asserted, data held from REQ falling until ACK was seen) and any
consumer: every event delivered is the data of the request in flight, once, in order, and
no request is acked before it is delivered (k-induction, depth 6, no reset); with resets
anywhere the same, but that a request held across a reset is acked and dropped (bounded,
20 cycles; this check found that a reset invented an event, fixed in ``aer.Receiver``;
with the synchroniser a new request just after a reset can still be lost: a strict xfail). Against a far end that does anything
at all, resets anywhere: ACK follows REQ within the synchroniser's latency (3 cycles; 1 without it) while the consumer is ready, so
the block never locks up (k-induction, depth 6). A transfer in a reset cycle does not
count: the consumer is reset with the block.

The SpiNNaker link (``spinnlink.Transmitter`` and ``Receiver``; timeouts of 4 cycles for
the transmitter, 8 for the receiver -- more than its round trip, so that a far end that
answers at once never meets the receiver's silence timeout; the properties read the code
from docs/spec.md §5.2's table, not from ``spinnlink.CODE``). All bounded checks from
power-up, resets anywhere: k-induction does not close on them (the ack synchroniser, the
timeout and quiet counters and the packet in flight would need invariants over the
blocks' insides).

* Transmitter, against an ack wire that does anything (a far end that keeps the protocol
  is one case of it), 30 cycles: the wires change only by exactly one symbol of the code
  at a time, and a symbol goes out only after an ack transition at the pin from the cycle
  the previous symbol appeared on, or after a reset, or -- the recovery: an EOP, or
  symbol 0 (the filler) right after an EOP -- when no ack had reached the pin by 3 cycles
  before it appears and ``timeout`` cycles have passed (the 3 cycles are the ack
  synchroniser and the deciding edge: an ack in the timeout's last 3 cycles at the pin
  does not stop the recovery, harmless at the board's 100 us). Against a far end that
  acks each symbol once within 2 cycles (timeout 6), 30 cycles: ``timeout`` never rises.
  What goes out (40-bit packets, 20 cycles; 36 cycles, one whole packet, with
  NPOD_FORMAL_DEEP=1): the nibbles of the accepted packet in order (header with odd
  parity over the whole packet, the payload flag, bits 7:2 zero; key), then EOP; an early
  EOP only as a recovery (timeout, or after a filler; then the packet again from its
  first nibble) or after a reset (then the packet is forgotten).
* Receiver (with its symbol-too-soon rules, the default; the first check below also
  without them, ``far_end_waits=False``), against a far end that keeps the protocol
  (it sends any symbol of the code in
  any order -- early and missing EOPs, bad parity and headers -- once the ack of the last
  one has come; inside a packet at most 1 cycle after it saw that ack, as a router sends
  back to back; its first symbol at least 3 cycles after a reset), consumer ready, 30
  cycles: every symbol is acked within 8 cycles of appearing (or of the end of a reset:
  the ready transition acks the symbol on the wires), and the ack never moves while the
  far end waits for nothing, but within 4 cycles of a reset. Against a far end that
  breaks the protocol (any wires, any timing: glitches, lone wires, illegal symbols,
  symbols without acks) and then holds still for 2 timeouts + 10 cycles and keeps it, 52
  cycles: the same from then on, so the receiver never locks up. (It needs the two
  timeouts: a lone wire left by the garbage is taken after one, as an illegal symbol
  that begins a packet, and that packet is dropped after a second of silence, each with
  an ack; a shorter wait fails.) Without the 3-cycle
  assumption, from power-up, 12 cycles: the same (this found a symbol that crossed the
  ready transition acked twice, now fixed). A strict xfail: a far end that pauses inside
  a packet for the receive timeout draws an ack nobody asked for.
  With NPOD_FORMAL_DEEP=1 (70 cycles, one whole packet; slow), a consumer that may hold
  the receiver off: every packet delivered is, in order and once, a good packet the far
  end sent whole between two EOPs (10 nibbles, or 18 with the payload flag; odd parity;
  multicast, not emergency routed; key in the filter), never the tail of one a reset cut
  into, and no good packet is lost but the one a reset may cost: the first good packet
  ended after a reset that came while it was being sent (or within 4 cycles of the far
  end's last symbol, or with a symbol of it within 3 cycles of the reset) may be
  delivered whole or dropped. (The model first tainted the first packet after any
  reset, power-up included; the start window that keeps a symbol as the next packet's
  first nibble made the receiver deliver such a packet, rightly, and the check failed
  at its last step.)

The counterexamples of the strict xfails are told in words in their docstrings.
"""

import os
from fractions import Fraction
from math import floor

import pytest
from amaranth import C, Cat, Elaboratable, Module, Mux, ResetSignal, Signal
from amaranth.hdl import Assert, Assume
from npod.flow.formal import prove
from npod.hdl.aer import Receiver as AerReceiver
from npod.hdl.aer import Sender
from npod.hdl.calibration import CALIBRATION
from npod.hdl.decoder import PatternDecoder
from npod.hdl.pwm import PWMBlock
from npod.hdl.selector import Gait, GaitSelector
from npod.hdl.spinnlink import Receiver as LinkReceiver
from npod.hdl.spinnlink import Transmitter as LinkTransmitter

#: Deeper bounded checks of the link (minutes each), for `make bench` or by hand.
DEEP = os.environ.get("NPOD_FORMAL_DEEP") == "1"


class DecoderProps(Elaboratable):
    def __init__(self, wrong=False):
        self.addr, self.valid, self.wrong = Signal(16), Signal(), wrong

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = PatternDecoder()
        m.d.comb += [dut.events.payload.eq(self.addr), dut.events.valid.eq(self.valid)]
        en = dut.enables
        m.d.comb += Assert((en & (en - 1)) == 0)              # never two at once
        limit = 25 if self.wrong else 24                       # `wrong`: must fail
        with m.If(~self.valid | (self.addr >= limit)):
            m.d.comb += Assert(en == 0)
        with m.Else():
            m.d.comb += Assert(en == (1 << self.addr[:5]))
        return m


class SelectorProps(Elaboratable):
    def __init__(self):
        self.up, self.down = Signal(), Signal()

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = GaitSelector(clk_hz=1000, debounce_s=3e-3)
        m.d.comb += [dut.up.eq(self.up), dut.down.eq(self.down)]
        g = dut.gait.as_value()
        prev = Signal(2, init=Gait.HOME.value)
        left_home = Signal()
        m.d.sync += prev.eq(g)
        with m.If(dut.new_mode):
            m.d.sync += left_home.eq(1)
        m.d.comb += [
            Assert(dut.leds == g),
            Assert(dut.new_mode == (g != prev)),               # a strobe exactly on change
            Assert(~left_home | (g != Gait.HOME.value)),       # home only until the first gait
            # One step at a time, in the 2-bit code (HOME, 3, steps up to WALK, 0).
            Assert((g == prev) | (g == (prev + 1)[:2]) | ((g + 1)[:2] == prev)),
        ]
        with m.If(dut.new_mode & (prev == Gait.HOME.value)):
            m.d.comb += Assert(g == Gait.WALK.value)           # up from home chooses walk
        return m


class SenderProps(Elaboratable):
    def __init__(self):
        self.gait, self.new_mode, self.ack_n = Signal(2), Signal(), Signal(init=1)

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = Sender(base=0x40)
        m.d.comb += [dut.gait.eq(self.gait), dut.new_mode.eq(self.new_mode),
                     dut.aer.ack_n.eq(self.ack_n)]
        req, ack = dut.aer.req_n, self.ack_n
        # Observers of the pins' history: not reset (a reset does not rewrite history).
        past_req = Signal(init=1, reset_less=True)
        past_ack = Signal(init=1, reset_less=True)
        past_data = Signal(16, reset_less=True)
        m.d.sync += [past_req.eq(req), past_ack.eq(ack), past_data.eq(dut.aer.data)]
        # The far end keeps the 4-phase protocol: ACK falls only while REQ is asserted
        # and rises only while it is released.
        m.d.comb += [Assume(~(past_ack & ~ack) | ~past_req),
                     Assume(~(~past_ack & ack) | past_req)]
        m.d.comb += [
            Assert(~(past_req & ~req) | ack),                  # a new REQ only on a free bus
            Assert(~(~past_req & ~req) | (dut.aer.data == past_data)),   # data held under REQ
        ]
        return m


def nearest(x):
    """``x`` (a Fraction) to the nearest integer; a tie is refused (the spec does not say
    which way it goes), so a configuration is only used where the answer is unambiguous."""
    n = floor(x + Fraction(1, 2))
    if x - floor(x) == Fraction(1, 2):
        raise ValueError(f"{x} is half-way between two cycle counts")
    return n


def oracle_widths(clk_hz, calibration=CALIBRATION):
    """Per channel, its (home, fw, bw) widths in cycles: microseconds * clk_hz / 1e6
    to the nearest cycle, in exact arithmetic (docs/spec.md §3.3, §7.1)."""
    return [tuple(nearest(Fraction(us) * Fraction(clk_hz) / 1_000_000)
                  for us in (j.home_us, j.fw_us, j.bw_us)) for j in calibration]


class PWMProps(Elaboratable):
    HOME, FW, BW = 0, 1, 2

    def __init__(self, clk_hz, frame_hz):
        self.clk_hz, self.frame_hz = clk_hz, frame_hz
        self.enables = Signal(24)
        self.frame_cycles = nearest(Fraction(clk_hz) / Fraction(frame_hz))
        self.widths = oracle_widths(clk_hz)

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = PWMBlock(self.clk_hz, self.frame_hz)
        m.d.comb += dut.enables.eq(self.enables)
        F = self.frame_cycles
        rst = ResetSignal()
        # Cycles since the last frame strobe (0 in the cycle after a reset, when a frame
        # must start): a strobe exactly then and F cycles after the previous one, never
        # in between.
        since = Signal(range(F + 1))
        m.d.sync += since.eq(Mux(dut.frame, 1, Mux(since == F, F, since + 1)))
        m.d.comb += Assert(dut.frame == ((since == 0) | (since == F)))
        for i in range(12):
            fw, bw = self.enables[i], self.enables[12 + i]
            # The command (docs/spec.md §3.3): home after reset, loaded by an enable,
            # held until another one; fw and bw together cancel (pwm.py's decision).
            cmd = Signal(2, name=f"cmd{i}")
            with m.If(fw & ~bw):
                m.d.sync += cmd.eq(self.FW)
            with m.Elif(bw & ~fw):
                m.d.sync += cmd.eq(self.BW)
            m.d.comb += Assert(dut.command[i].as_value() == cmd)
            # The width of this frame: the command in force when it starts.
            home, fwd, bwd = self.widths[i]
            width = Signal(range(F), name=f"width{i}")
            with m.If(dut.frame):
                m.d.sync += width.eq(Mux(cmd == self.FW, fwd, Mux(cmd == self.BW, bwd, home)))
            pin = dut.pwm[i]
            # High exactly in cycles 1..width of the frame, low in the rest.
            with m.If((since == 0) | (since == F)):
                m.d.comb += Assert(~pin)
            with m.Else():
                m.d.comb += Assert(pin == (since <= width))
            # Read off the pin alone: a pulse that ends without a reset inside it was
            # exactly `width` cycles long.
            run = Signal(range(F + 1), name=f"run{i}", reset_less=True)
            cut = Signal(name=f"cut{i}", reset_less=True)
            past = Signal(name=f"past{i}", reset_less=True)
            m.d.sync += [past.eq(pin), run.eq(Mux(pin, Mux(run == F, F, run + 1), 0)),
                         cut.eq(Mux(pin, cut | rst, rst))]
            with m.If(past & ~pin & ~cut & ~rst):
                m.d.comb += Assert(run == width)
        return m


class AerInProps(Elaboratable):
    """The far end (``req_n``, ``data``: free inputs) and the consumer's ``ready``.

    ``keep``: the far end keeps the 4-phase protocol, at any speed: REQ falls only once it
    has seen ACK released since REQ last rose, rises only once it has seen ACK asserted
    since REQ fell, and data is held from REQ falling until it has seen ACK.
    ``resets``: the FPGA's reset may rise in any cycle (the far end is not reset).
    """

    def __init__(self, synchronise=True, keep=True, resets=True):
        self.synchronise, self.keep, self.resets = synchronise, keep, resets
        self.req_n = Signal(init=1, name="req_n")
        self.data = Signal(16, name="data")
        self.ready = Signal(name="ready")

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = AerReceiver(synchronise=self.synchronise)
        m.d.comb += [dut.aer.req_n.eq(self.req_n), dut.aer.data.eq(self.data),
                     dut.events.ready.eq(self.ready)]
        rst = ResetSignal()
        if not self.resets:
            m.d.comb += Assume(~rst)
        req, ack, data = self.req_n, dut.aer.ack_n, self.data
        # The far end's history: not reset (a reset of the FPGA does not rewrite it).
        past_req = Signal(init=1, reset_less=True)
        past_data = Signal(16, reset_less=True)
        past2_req = Signal(init=1, reset_less=True)
        m.d.sync += past2_req.eq(past_req)
        seen_ack = Signal(reset_less=True)        # ACK asserted since REQ fell
        seen_rel = Signal(init=1, reset_less=True)  # ACK released since REQ rose
        req_data = Signal(16, reset_less=True)    # the current request's data
        done = Signal(reset_less=True)            # the current request was delivered
        fall = past_req & ~req
        m.d.sync += [past_req.eq(req), past_data.eq(data),
                     seen_ack.eq(~req & (seen_ack | ~ack)),
                     seen_rel.eq(req & (seen_rel | ack))]
        if self.keep:
            m.d.comb += [Assume(~fall | seen_rel),
                         Assume(~(~past_req & req) | seen_ack),
                         Assume(~(~past_req & ~req & ~seen_ack) | (data == past_data))]
        # A transfer in a reset cycle reaches nobody: the consumer is reset with the block.
        delivered = dut.events.valid & dut.events.ready & ~rst
        cur_data = Mux(fall, data, req_data)
        cur_done = ~fall & done
        with m.If(fall):
            m.d.sync += req_data.eq(data)
        m.d.sync += done.eq(cur_done | delivered)
        # A request in flight at a reset (`crossed`) may be acked and dropped: the Receiver
        # cannot know whether it delivered it before the reset. One that was delivered, or
        # whose ACK the far end saw, before the reset (`stale`: its data may have changed
        # since) must never be delivered.
        if self.resets:
            crossed = Signal(reset_less=True)
            stale = Signal(reset_less=True)
            with m.If(rst & ~req):
                m.d.sync += crossed.eq(1)          # (also a request begun in a reset)
                with m.If(done | seen_ack | ~ack):
                    m.d.sync += stale.eq(1)
            with m.Elif(fall):
                m.d.sync += [crossed.eq(0), stale.eq(0)]
        else:
            crossed = stale = C(0)
        crossed = crossed & ~fall              # a request that falls now is a new one
        stale = stale & ~fall
        if self.keep:
            with m.If(delivered):
                # The data of the request in flight, while the far end still holds it,
                # and only once; never again after a reset.
                m.d.comb += [Assert(~req & ~seen_ack), Assert(dut.events.payload == cur_data),
                             Assert(~cur_done), Assert(~stale)]
            with m.If(~req & ~ack):
                # never acked before delivery (but for a dropped request)
                m.d.comb += Assert(cur_done | delivered | crossed)
            # ... and acked from then until the far end withdraws it; the far end has
            # seen an ACK only for a delivered request (these also make the induction
            # close: they rule out unreachable states that the proof would start from).
            m.d.comb += [Assert(~(~req & cur_done) | ~ack | crossed),
                         Assert(~(~req & seen_ack) | cur_done | crossed),
                         # (after a reset the synchroniser may still show a request
                         # the far end has withdrawn: it is acked late, and released
                         # once REQ shows high; an idle far end waits for that)
                         Assert(~(req & ~ack) | ~seen_rel | crossed),
                         Assert(~(~past_req & ~seen_ack) | (past_data == req_data))]
            # An event is offered only for a request in flight, not yet delivered, that
            # the synchroniser has shown for its whole depth.
            held = ~req & ~seen_ack & ~cur_done
            if self.synchronise:
                held &= ~past_req & ~past2_req
            with m.If(dut.events.valid & ~rst):
                m.d.comb += Assert(held)
        else:
            # No lock-up whatever the far end does: ACK follows REQ within k cycles while
            # the consumer is ready (counted from a reset too).
            k = 3 if self.synchronise else 1
            m.d.comb += Assume(self.ready)
            low = Signal(range(k + 1))
            high = Signal(range(k + 1))
            m.d.sync += [low.eq(Mux(req, 0, Mux(low == k, k, low + 1))),
                         high.eq(Mux(~req, 0, Mux(high == k, k, high + 1)))]
            m.d.comb += [Assert(~(low == k) | ~ack), Assert(~(high == k) | ack)]
        return m


# The 2-of-7 code, from docs/spec.md §5.2's table (wires 6..0), written out here rather
# than taken from spinnlink.CODE.
SPEC_CODE = [int(w, 2) for w in (
    "0010001", "0010010", "0010100", "0011000", "0100001", "0100010", "0100100", "0101000",
    "1000001", "1000010", "1000100", "1001000", "0000011", "0000110", "0001100", "0001001")]
SPEC_EOP = int("1100000", 2)


def code_of(m, nibble, name):
    code = Signal(7, name=name)
    with m.Switch(nibble):
        for v, w in enumerate(SPEC_CODE):
            with m.Case(v):
                m.d.comb += code.eq(w)
    return code


class TxProps(Elaboratable):
    """The link transmitter against a far end whose ack wire does anything (``keep``: one
    that acks every symbol once, within ``delay`` cycles of seeing it)."""

    def __init__(self, timeout=4, keep=False, delay=2, content=True):
        self.timeout, self.keep, self.delay, self.content = timeout, keep, delay, content
        self.ack = Signal(name="ack")
        self.valid = Signal(name="valid")
        self.key = Signal(32, name="key")
        self.payload = Signal(32, name="payload")
        self.has_payload = Signal(name="has_payload")

    def elaborate(self, platform):
        m = Module()
        # 1 MHz: timeout_s = timeout us is `timeout` cycles.
        m.submodules.dut = dut = LinkTransmitter(1e6, self.timeout * 1e-6)
        assert dut.timeout_cycles == self.timeout
        p = dut.packets
        m.d.comb += [dut.link.ack.eq(self.ack), p.valid.eq(self.valid),
                     p.payload.key.eq(self.key), p.payload.payload.eq(self.payload),
                     p.payload.has_payload.eq(self.has_payload)]
        rst = ResetSignal()
        wires = dut.link.data
        # The pins' history (not reset).
        past_wires = Signal(7, reset_less=True)
        past_ack = Signal(reset_less=True)
        past_rst = Signal(reset_less=True)
        m.d.sync += [past_wires.eq(wires), past_ack.eq(self.ack), past_rst.eq(rst)]
        d = wires ^ past_wires
        sent = d != 0
        is_eop = d == SPEC_EOP
        is_data = Signal()
        for i, w in enumerate(SPEC_CODE):
            with m.If(d == w):
                m.d.comb += is_data.eq(1)
        # (T1) the wires change only by one symbol of the code at a time.
        m.d.comb += Assert(~sent | is_data | is_eop)

        # (T2) one symbol per ack: a transition on the ack pin from the cycle the last
        # symbol appeared on (the first cycle a far end could answer it), or a reset since
        # the last symbol was decided, or -- for an EOP only -- `timeout` cycles without
        # an ack, and never two such recovery EOPs without an ack between them.
        ack_tr = self.ack != past_ack
        acked = Signal(init=1, reset_less=True)     # (power-up: nothing to ack)
        rst_since = Signal(reset_less=True)
        age = Signal(range(64), reset_less=True)   # cycles since the last symbol appeared
        recovered = Signal(reset_less=True)        # the last symbol was a recovery EOP
        m.d.sync += [acked.eq(Mux(sent, ack_tr, acked | ack_tr)),
                     rst_since.eq(rst | Mux(sent, past_rst, rst_since)),
                     age.eq(Mux(sent, 1, Mux(age == 63, 63, age + 1)))]
        # The timeout can only count an ack that has come through the 2-flop synchroniser
        # to the edge that decides: one at the pin 3 cycles before the recovery EOP
        # appears (see the module docstring).
        tr1 = Signal(reset_less=True)
        tr2 = Signal(reset_less=True)
        tr3 = Signal(reset_less=True)
        acked_vis = Signal(reset_less=True)
        m.d.sync += [tr1.eq(ack_tr), tr2.eq(tr1), tr3.eq(tr2),
                     acked_vis.eq(Mux(sent, 0, acked_vis | (tr3 & (age >= 3))))]
        overdue = ~acked_vis & (age >= self.timeout)
        by_ack = acked | rst_since
        # Recovery symbols (each after a timeout without an ack): an EOP, or -- only right
        # after an EOP that got no ack -- the filler, symbol 0 (so they alternate).
        fresh = Signal(reset_less=True)          # a packet was taken in the last cycle:
        m.d.sync += fresh.eq(p.valid & p.ready)  # this symbol is its first
        filler = overdue & recovered & (d == SPEC_CODE[0]) & ~fresh
        with m.If(sent):
            m.d.comb += Assert(by_ack | (is_eop & overdue) | filler)
            m.d.sync += recovered.eq(is_eop)
        in_recovery = Signal(reset_less=True)    # since a recovery symbol, before the resend

        # (T3) what goes out: the nibbles of the accepted packet in order (header with odd
        # parity over the whole packet, its payload flag, bits 7:2 zero; key; payload if
        # flagged: docs/spec.md §5.1-5.2), then EOP after the last; an EOP before that
        # only as a recovery (then the packet again from its first nibble) or after a
        # reset (then the packet is forgotten). Nothing else.
        accept = p.valid & p.ready
        if self.content == "short":
            m.d.comb += Assume(~self.has_payload)    # 40-bit packets only
        if not self.content:
            return self._keep(m, sent, ack_tr, dut)
        parity = ~(self.key.xor() ^ (self.payload.xor() & self.has_payload) ^ self.has_payload)
        header = Cat(parity, self.has_payload, C(0, 6))
        exp = Signal(72, reset_less=True)
        exp_len = Signal(range(19), reset_less=True)
        inpkt = Signal(reset_less=True)        # a packet was accepted and not ended
        idx = Signal(range(19), reset_less=True)
        want = code_of(m, exp.word_select(idx, 4), "want")
        with m.If(sent & is_data & filler):
            m.d.sync += in_recovery.eq(1)
        with m.Elif(sent & is_data):
            m.d.comb += [Assert(inpkt), Assert(idx < exp_len), Assert(d == want)]
            m.d.sync += [idx.eq(idx + 1), in_recovery.eq(0)]
        with m.If(sent & is_eop):
            with m.If(inpkt & (idx == exp_len) & ~in_recovery):
                m.d.sync += inpkt.eq(0)
            with m.Else():
                # early: a recovery (by timeout, or the EOP after a filler) or a reset
                m.d.comb += Assert(overdue | rst_since | in_recovery)
                m.d.sync += [idx.eq(0), in_recovery.eq(1)]
                with m.If(rst_since):
                    m.d.sync += inpkt.eq(0)
        # A reset forgets the packet; the symbol decided in the reset cycle (it appears
        # in the next) is still the old packet's, and one taken in the reset cycle has
        # its first symbol out.
        with m.If(past_rst):
            m.d.sync += inpkt.eq(0)
        with m.If(accept):
            m.d.comb += Assert(~inpkt | past_rst)

            m.d.sync += [exp.eq(Cat(header, self.key, self.payload)), idx.eq(0),
                         exp_len.eq(Mux(self.has_payload, 18, 10)), inpkt.eq(1)]
        return self._keep(m, sent, ack_tr, dut)

    def _keep(self, m, sent, ack_tr, dut):
        if self.keep:
            # The far end acks each symbol once, within `delay` cycles.
            owe = Signal(reset_less=True)
            owe_age = Signal(range(8), reset_less=True)
            m.d.sync += [owe.eq(Mux(sent, 1, owe & ~ack_tr)),
                         owe_age.eq(Mux(sent, 0, Mux(owe_age == 7, 7, owe_age + 1)))]
            m.d.comb += [Assume(~ack_tr | owe | sent),
                         Assume(~(owe & ~sent & (owe_age >= self.delay)) | ack_tr)]
            m.d.comb += Assert(~dut.timeout)
        return m


class RxProps(Elaboratable):
    """The link receiver against a far end that keeps the protocol (``keep``: it sends one
    symbol of the code -- any symbol, in any order: early and missing EOPs, wrong parity,
    wrong headers -- only once the ack of the last one has come, as fast as the next
    cycle) or one that breaks it (``keep=False``: free data wires); the consumer is
    always ready unless ``backpressure``."""

    def __init__(self, timeout=4, keep=True, backpressure=False, integrity=False,
                 key_base=0, key_mask=0, polite=0, prompt=False, far_end_waits=True):
        self.polite, self.prompt, self.far_end_waits = polite, prompt, far_end_waits
        # A symbol's ack: 8 cycles at most, and an EOP that ends no good packet (an early
        # or a repeated one) waits EOP_HOLD_CYCLES more (a glitch filter for EOPs).
        self.latency = 8 + LinkReceiver.EOP_HOLD_CYCLES
        self.timeout, self.keep, self.backpressure = timeout, keep, backpressure
        self.integrity, self.key_base, self.key_mask = integrity, key_base, key_mask
        self.send = Signal(name="send")
        self.sym = Signal(5, name="sym")
        self.raw = Signal(7, name="raw")
        self.ready = Signal(name="ready")
        self.turn = Signal(name="turn")

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = LinkReceiver(1e6, self.timeout * 1e-6, self.key_base,
                                              self.key_mask, self.far_end_waits)
        assert dut.timeout_cycles == self.timeout
        rst = ResetSignal()
        ack = dut.link.ack
        past_ack = Signal(reset_less=True)
        past_rst = Signal(reset_less=True)
        m.d.sync += [past_ack.eq(ack), past_rst.eq(rst)]
        ack_tr = ack != past_ack
        m.d.comb += dut.packets.ready.eq(self.ready)
        if not self.backpressure:
            m.d.comb += Assume(self.ready)
        # Cycles since the last reset (saturating; not reset).
        since_rst = Signal(range(16), reset_less=True)     # power-up counts as one
        m.d.sync += since_rst.eq(Mux(rst, 0, Mux(since_rst == 15, 15, since_rst + 1)))

        # ``keep=False``: the far end drives any wires it likes (glitches of any length on
        # any wires, illegal symbols, lone wires, symbols without waiting for acks) until
        # it may turn (`turn`, once for good): it then holds still for `quiet` cycles and
        # keeps the protocol from there.
        good = Signal(init=int(self.keep), reset_less=True)
        since_turn = Signal(range(64), init=63 if self.keep else 0, reset_less=True)
        quiet = 2 * self.timeout + self.latency + 2   # a lone-wire and a silence timeout
        m.d.sync += [good.eq(good | self.turn),
                     since_turn.eq(Mux(good, Mux(since_turn == 63, 63, since_turn + 1), 0))]
        # The far end: its wires and whether it waits for an ack (not reset: a reset of
        # the FPGA is not one of the far end).
        fe = Signal(7, reset_less=True)
        wait = Signal(reset_less=True)          # (cleared when the far end turns)
        age = Signal(range(32), reset_less=True)
        m.d.comb += dut.link.data.eq(fe)
        code = Signal(7)
        with m.Switch(self.sym):
            for v, w in enumerate(SPEC_CODE):
                with m.Case(v):
                    m.d.comb += code.eq(w)
            with m.Default():
                m.d.comb += code.eq(SPEC_EOP)
        go = self.send & ~wait
        if self.prompt:
            # Inside a packet the far end sends the next symbol at most 1 cycle after
            # it has seen the last one's ack (a SpiNNaker router sends back to back).
            inside = Signal(reset_less=True)
            idle = Signal(range(4), reset_less=True)
            with m.If(go):
                m.d.sync += inside.eq(self.sym < 16)
            m.d.sync += idle.eq(Mux(wait | go, 0, Mux(idle == 3, 3, idle + 1)))
            m.d.comb += Assume(~(inside & ~wait & (idle >= 1) & good) | self.send)
        if self.polite:
            m.d.comb += Assume(~self.send | ((since_rst >= self.polite) & ~rst))
        # A reset after the garbage starts the settling again: the start window takes
        # the change at the pins as a symbol (it cannot tell the garbage's last change
        # from a symbol; a real far end's symbol it must keep, issue 10), and the silence
        # rule ends that packet one timeout later. So the far end returns to the protocol
        # `quiet` cycles after the later of its turn and the FPGA's last reset (a cost,
        # README: a far end that sends garbage, then a reset, then a symbol within a
        # timeout of it can see one ack out of step, and its own timeout recovers).
        calm = Signal(range(64), init=63 if self.keep else 0, reset_less=True)
        if not self.keep:
            m.d.sync += calm.eq(Mux(rst | ~good, 0, Mux(calm == 63, 63, calm + 1)))
            m.d.comb += Assume(~go | ~good | ((since_turn >= quiet) & (calm >= quiet)))
            go = go & good
        m.d.sync += [fe.eq(Mux(good, Mux(go, fe ^ code, fe), self.raw)),
                     wait.eq(go | (wait & ~ack_tr & good)),
                     age.eq(Mux(go | rst, 0, Mux(age == 31, 31, age + 1)))]
        # (R1) every symbol is acked within `self.latency` cycles of appearing or of the
        # end of a reset (the ready transition acks the symbol on the wires at a reset) ...
        settled = good & (since_turn >= quiet) & (calm >= quiet)
        if not self.backpressure:
            m.d.comb += Assert(~settled | ~wait | (age <= self.latency))
        # ... and the ack makes no transition nobody asked for, but ready transitions
        # within 4 cycles of a reset.
        with m.If(settled & ack_tr & ~wait):
            m.d.comb += Assert(since_rst <= 4)

        if self.integrity:
            self._integrity(m, dut, go, rst, since_rst)
        return m

    def _integrity(self, m, dut, go, rst, since_rst):
        # (R2) The far end's symbols as they were sent: the packet being sent (nibbles in
        # place, count), and the good packets sent but not yet delivered, oldest first
        # (at most 2: the output register and the second buffer; the far end cannot end
        # a third before the second's EOP is acked). Good, by docs/spec.md §5.1: 10
        # nibbles without the payload flag or 18 with it, odd parity over the whole
        # packet, type multicast and not emergency routed (header bits 7:4 zero),
        # key & key_mask == key_base.
        # A reset may cost the packet in flight (README: at most one packet per reset):
        # the first good packet ended after a reset is optional (`opt`: it may be
        # delivered whole, or dropped, never cut) when the reset came while it was being
        # sent, within `settle` cycles of the far end's last symbol (the receiver may not
        # have seen it yet), or when one of its symbols came within 3 cycles of a reset.
        # Every other good packet must be delivered, in order, once.
        cur = Signal(72, reset_less=True)
        cnt = Signal(range(20), reset_less=True)
        taint = Signal(reset_less=True)
        settle = 4                             # the receiver's synchroniser and filter
        since_go = Signal(range(settle + 1), init=settle, reset_less=True)
        m.d.sync += since_go.eq(Mux(go, 0, Mux(since_go == settle, settle, since_go + 1)))
        is_eop = self.sym >= 16
        key = cur[8:40]
        flag = cur[1]
        good = (Mux(flag, cnt == 18, cnt == 10) & cur.xor() & (cur[4:8] == 0) &
                ((key & self.key_mask) == self.key_base))
        Q = [Signal(65, name=f"q{i}", reset_less=True) for i in range(2)]
        n = Signal(range(3), reset_less=True)
        opt = Signal(65, reset_less=True)
        has_opt = Signal(reset_less=True)
        entry = Cat(key, Mux(flag, cur[40:72], 0), flag)
        out = dut.packets
        taken = out.valid & out.ready & ~rst
        got = Cat(out.payload.key, Mux(out.payload.has_payload, out.payload.payload, 0),
                  out.payload.has_payload)
        end = go & is_eop & good & ~rst & (since_rst >= 3)
        push = end & ~taint
        # A delivery is the oldest good packet (an optional one before it was dropped,
        # unless the two are alike: then either may have come, and the optional one may
        # still come) or the optional packet (then it is gone).
        as_q = taken & (n != 0) & (got == Q[0])
        as_opt = taken & ~as_q & has_opt & (got == opt)
        with m.If(taken):
            m.d.comb += Assert(as_q | as_opt)
            with m.If(~(as_q & (got == opt))):
                m.d.sync += has_opt.eq(0)
        with m.If(end & taint):
            m.d.comb += Assert(~has_opt & (n == 0))     # the first after a reset
            m.d.sync += [opt.eq(entry), has_opt.eq(1)]
        with m.If(push):
            m.d.comb += Assert(~((n == 2) & ~taken))
        # The queue after a pop and a push in the same cycle.
        pop = as_q
        n_pop = Mux(pop & (n != 0), n - 1, n)
        q0_pop = Mux(pop, Q[1], Q[0])
        with m.If(push):
            with m.If(n_pop == 0):
                m.d.sync += [Q[0].eq(entry), n.eq(1)]
            with m.Else():
                m.d.sync += [Q[0].eq(q0_pop), Q[1].eq(entry), n.eq(2)]
        with m.Else():
            m.d.sync += [Q[0].eq(q0_pop), n.eq(n_pop)]
        with m.If(go):
            with m.If(is_eop):
                m.d.sync += [cur.eq(0), cnt.eq(0), taint.eq(0)]
            with m.Else():
                with m.Switch(cnt):
                    for i in range(18):
                        with m.Case(i):
                            m.d.sync += cur.word_select(i, 4).eq(self.sym[:4])
                m.d.sync += cnt.eq(Mux(cnt == 19, 19, cnt + 1))
        with m.If(go & (since_rst < 3)):
            m.d.sync += taint.eq(1)
        with m.If(rst):                        # a reset loses what the receiver held
            m.d.sync += [n.eq(0), has_opt.eq(0)]
            with m.If((cnt != 0) | (since_go < settle) | go):
                m.d.sync += taint.eq(1)


def test_decoder_one_enable_and_none_for_unknown_addresses():
    p = DecoderProps()
    passed, log = prove(p, [p.addr, p.valid], "decoder", depth=2)
    assert passed, log


def test_a_false_property_fails():
    p = DecoderProps(wrong=True)
    passed, log = prove(p, [p.addr, p.valid], "decoder_wrong", depth=2)
    assert not passed and "FAIL" in log


def test_selector_strobes_exactly_on_change_and_never_returns_home():
    p = SelectorProps()
    passed, log = prove(p, [p.up, p.down], "selector", depth=12)
    assert passed, log


def test_aer_out_keeps_the_four_phase_protocol():
    p = SenderProps()
    passed, log = prove(p, [p.gait, p.new_mode, p.ack_n], "aer_out", depth=30, mode="bmc")
    assert passed, log


# Two small configurations (a frame of 23 and of 18 cycles; no width is a whole number of
# cycles before rounding); see the module's docstring for why they stand for every one.
@pytest.mark.parametrize("clk_hz,frame_hz", [(9100, 400), (7100, 400)])
def test_pwm_every_pulse_is_one_whole_calibrated_width_and_every_frame_exact(clk_hz, frame_hz):
    p = PWMProps(clk_hz, frame_hz)
    # Deep enough to leave the frame counter's unreachable values (its 2**n states).
    depth = (1 << (p.frame_cycles - 1).bit_length()) + 4
    passed, log = prove(p, [p.enables], f"pwm_{clk_hz}", depth=depth)
    assert passed, log


@pytest.mark.parametrize("synchronise", [True, False])
def test_aer_in_delivers_each_request_once_in_order(synchronise):
    p = AerInProps(synchronise, keep=True, resets=False)
    passed, log = prove(p, [p.req_n, p.data, p.ready], f"aer_in_keep_{synchronise:d}", depth=6)
    assert passed, log


@pytest.mark.parametrize("synchronise", [
    pytest.param(True, marks=pytest.mark.xfail(strict=True, reason=(
        "AER in with its REQ synchroniser: a request begun within the synchroniser's "
        "depth after a reset can take the ACK meant to drop the old one (lost, not "
        "invented); see the docstring"))),
    False])
def test_aer_in_delivers_each_request_once_with_resets_anywhere(synchronise):
    """With resets anywhere: nothing is ever delivered but the data of the request in
    flight, once, and a request held across a reset is acked and dropped, never delivered.
    This failed (4 cycles) before the Receiver waited for REQ released after a reset: the
    far end lowers REQ, the Receiver delivers and asserts ACK, the far end sees it and
    changes data (allowed once ACKed) before raising REQ; a reset in that cycle released
    ACK, and the Receiver, seeing REQ low and ACK high, delivered the new data -- an event
    no request carried (with its synchroniser even after REQ rose).

    Still open with the synchroniser (strict xfail, 6 cycles): the far end raises REQ
    just after the reset and lowers it again for a new request within the synchroniser's
    two cycles; the Receiver, still seeing the old low REQ, asserts ACK to drop the old
    request, and the far end takes that ACK for its new one, which is lost (never
    invented: nothing is delivered). The top's AER-in hop has no synchroniser (one clock,
    one reset) and is proved."""
    p = AerInProps(synchronise, keep=True, resets=True)
    passed, log = prove(p, [p.req_n, p.data, p.ready], f"aer_in_reset_{synchronise:d}",
                        depth=20, mode="bmc")
    assert passed, log


@pytest.mark.parametrize("synchronise", [True, False])
def test_aer_in_never_locks_up_whatever_the_far_end_does(synchronise):
    p = AerInProps(synchronise, keep=False, resets=True)
    passed, log = prove(p, [p.req_n, p.data, p.ready], f"aer_in_any_{synchronise:d}", depth=6)
    assert passed, log


TX_PORTS = ("ack", "valid", "key", "payload", "has_payload")
RX_PORTS = ("send", "sym", "raw", "ready", "turn")


def _ports(p, names):
    return [getattr(p, n) for n in names]


def test_link_tx_changes_the_wires_only_by_one_symbol_per_ack():
    p = TxProps(content=False)
    passed, log = prove(p, _ports(p, TX_PORTS), "link_tx_any", depth=30, mode="bmc")
    assert passed, log


def test_link_tx_sends_each_packet_whole_and_in_order():
    p = TxProps(content="short")
    passed, log = prove(p, _ports(p, TX_PORTS), "link_tx_content", depth=20, mode="bmc")
    assert passed, log


def test_link_tx_never_times_out_with_a_far_end_that_keeps_the_protocol():
    p = TxProps(timeout=6, keep=True, delay=2, content=False)
    passed, log = prove(p, _ports(p, TX_PORTS), "link_tx_keep", depth=30, mode="bmc")
    assert passed, log


RX_KEEP = dict(timeout=8, polite=3, prompt=True)


@pytest.mark.parametrize("waits", [True, False])
def test_link_rx_acks_each_symbol_once(waits):
    """Both receivers: with the symbol-too-soon rules (``far_end_waits``, the default)
    and without (for a sender that runs ahead of the acks)."""
    p = RxProps(keep=True, **dict(RX_KEEP, far_end_waits=waits))
    passed, log = prove(p, _ports(p, RX_PORTS), f"link_rx_keep_{waits:d}", depth=30,
                        mode="bmc")
    assert passed, log


def test_link_rx_acks_each_symbol_once_from_power_up():
    """The far end may send its first symbol from power-up, in any cycle around the ready
    transition. This found (issue-10-link 5c7e007, then 133cbfd, fixed in ca86e16) that a
    symbol crossing the ready transition on the cable was acked by it and again when
    taken: the Receiver's reference state must include the pins up to the cycle the
    transition is at the pin."""
    p = RxProps(keep=True, **dict(RX_KEEP, polite=0))
    passed, log = prove(p, _ports(p, RX_PORTS), "link_rx_keep_now", depth=12, mode="bmc")
    assert passed, log


@pytest.mark.xfail(strict=True, reason="link Receiver: a pause of the receive timeout inside a "
                   "packet draws an ack nobody asked for (see the docstring)")
def test_link_rx_acks_each_symbol_once_with_pauses_inside_a_packet():
    """Fails on issue-10-link d0ba1fb (17 cycles): a far end that keeps the protocol
    sends a nibble, gets its ack, and pauses; after ``timeout`` cycles of silence inside
    the packet the Receiver drops the packet and makes one ack transition. A far end
    that sends its next symbol in that cycle takes it for that symbol's ack (the count
    is then out of step); a slow far end loses every packet it sends slower than the
    timeout. The link is delay-insensitive: a pause is not a fault."""
    p = RxProps(keep=True, **dict(RX_KEEP, prompt=False))
    passed, log = prove(p, _ports(p, RX_PORTS), "link_rx_keep_slow", depth=30, mode="bmc")
    assert passed, log


def test_link_rx_recovers_from_a_far_end_that_breaks_the_protocol():
    p = RxProps(keep=False, **RX_KEEP)
    passed, log = prove(p, _ports(p, RX_PORTS), "link_rx_break", depth=52, mode="bmc")
    assert passed, log


@pytest.mark.skipif(not DEEP, reason="deep check: NPOD_FORMAL_DEEP=1 (minutes)")
def test_link_rx_delivers_exactly_the_good_packets_sent_deep():
    p = RxProps(keep=True, backpressure=True, integrity=True, **RX_KEEP)
    passed, log = prove(p, _ports(p, RX_PORTS), "link_rx_integrity", depth=70, mode="bmc")
    assert passed, log


@pytest.mark.skipif(not DEEP, reason="deep check: NPOD_FORMAL_DEEP=1 (minutes)")
def test_link_tx_sends_each_packet_whole_and_in_order_deep():
    p = TxProps(content="short")
    passed, log = prove(p, _ports(p, TX_PORTS), "link_tx_content_deep", depth=36, mode="bmc")
    assert passed, log


def test_link_rx_acks_each_symbol_once_with_resets_anywhere():
    """The FPGA may reset in any cycle while the far end (which is not reset) goes on
    sending, as fast as the cycle after it sees an ack. The Receiver takes the cycle after
    its ready transition as usual when the far end must have been waiting for that
    transition (an EOP's ack was held back, or a whole symbol was at the pins before it),
    and absorbs it otherwise (a symbol that crossed the transition on the cable). This
    checks that the inference never acks a symbol twice: its first draft did (18 cycles)
    when a reset cut a start window after its transition, so that the symbol at the pins
    had been acked already; `known` now stops the inference until a window ends."""
    p = RxProps(keep=True, **dict(RX_KEEP, polite=0))
    passed, log = prove(p, _ports(p, RX_PORTS), "link_rx_keep_resets", depth=24, mode="bmc")
    assert passed, log
