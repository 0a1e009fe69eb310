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
no request is acked before it is delivered (k-induction, depth 6, no reset: with a reset
this fails, finding F1 in /work/notes/formal-findings.md, kept as a strict xfail bounded
check). Against a far end that does anything at all, resets anywhere: ACK follows REQ
within the synchroniser's latency (3 cycles; 1 without it) while the consumer is ready, so
the block never locks up (k-induction, depth 6). A transfer in a reset cycle does not
count: the consumer is reset with the block.
"""

from fractions import Fraction
from math import floor

import pytest
from amaranth import Elaboratable, Module, Mux, ResetSignal, Signal
from amaranth.hdl import Assert, Assume
from npod.flow.formal import prove
from npod.hdl.aer import Receiver as AerReceiver
from npod.hdl.aer import Sender
from npod.hdl.calibration import CALIBRATION
from npod.hdl.decoder import PatternDecoder
from npod.hdl.pwm import PWMBlock
from npod.hdl.selector import Gait, GaitSelector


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
        if self.keep:
            with m.If(delivered):
                # The data of the request in flight, while the far end still holds it,
                # and only once.
                m.d.comb += [Assert(~req & ~seen_ack), Assert(dut.events.payload == cur_data),
                             Assert(~cur_done)]
            with m.If(~req & ~ack):
                m.d.comb += Assert(cur_done | delivered)   # never acked before delivery
            # ... and acked from then until the far end withdraws it; the far end has
            # seen an ACK only for a delivered request (these also make the induction
            # close: they rule out unreachable states that the proof would start from).
            m.d.comb += [Assert(~(~req & cur_done) | ~ack),
                         Assert(~(~req & seen_ack) | cur_done),
                         Assert(~(req & ~ack) | ~seen_rel),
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


@pytest.mark.xfail(strict=True, reason="AER in: a reset mid-handshake re-delivers the request, "
                   "with data the far end may already have changed (see the docstring)")
@pytest.mark.parametrize("synchronise", [True, False])
def test_aer_in_delivers_each_request_once_with_resets_anywhere(synchronise):
    """Fails today (4 cycles): the far end lowers REQ, the Receiver delivers and asserts
    ACK, the far end sees it and changes data (allowed once ACKed) before raising REQ; a
    reset in that cycle releases ACK, and the Receiver, seeing REQ low and ACK high,
    delivers the new data -- an event no request carried. With its synchroniser it does so
    even after REQ rose (the synchroniser, not reset, shows the old REQ for 2 cycles). In
    the top both ends of this hop share one reset; the block at pins does not. A fix:
    after a reset, hold ACK asserted without delivering until REQ is seen released (a
    request in flight at the reset is then dropped, never invented)."""
    p = AerInProps(synchronise, keep=True, resets=True)
    passed, log = prove(p, [p.req_n, p.data, p.ready], f"aer_in_reset_{synchronise:d}",
                        depth=20, mode="bmc")
    assert passed, log


@pytest.mark.parametrize("synchronise", [True, False])
def test_aer_in_never_locks_up_whatever_the_far_end_does(synchronise):
    p = AerInProps(synchronise, keep=False, resets=True)
    passed, log = prove(p, [p.req_n, p.data, p.ready], f"aer_in_any_{synchronise:d}", depth=6)
    assert passed, log
