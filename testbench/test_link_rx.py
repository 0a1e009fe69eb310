# amaranth: UnusedElaboratable=no
"""2-of-7 link receiver against the SpiNNaker-side driver: round trips, every error.

Configurations: the robot's 48 MHz clock and 100 MHz (the lone-wire timeout is a time:
it must not change), lone-wire timeout 10 us (the default).
"""

import json
import os
import random

import cocotb
import pytest
from cocotb.triggers import FallingEdge, ReadOnly, SimTimeoutError, Timer, with_timeout
from cocotb.utils import get_sim_time
from npod.flow.verilator import Simulation, config
from npod.hdl.spinnlink import PacketLayout, Receiver
from npod.hdl.top import Config
from npod.testbench.bfm.spinnlink import (
    EOP_WIRES,
    SYMBOL_WIRES,
    LinkBus,
    LinkSource,
    Packet,
    jitter,
    random_packet,
)
from npod.testbench.bfm.stream import StreamSink
from npod.testbench.cycles import reset, settle

from npod import paths

ROBOT_HZ = Config().clk_hz


class Packets:
    """The receiver's output stream, read as packets through the gateware's layout."""

    def __init__(self, dut, **kw):
        self.sink = StreamSink.on(dut, "packets", layout=PacketLayout, ready=1, **kw)

    @property
    def got(self):
        return [Packet(int(t.payload.key),
                       int(t.payload.payload) if t.payload.has_payload else None)
                for t in self.sink.drain()]


async def start(dut, **kw):
    drv = LinkSource(LinkBus.from_prefix(dut, "link"), **kw)
    sink = Packets(dut)
    await reset_and_ready(dut, drv)
    return drv, sink


async def reset_and_ready(dut, drv):
    """Reset, and wait for the receiver's ready transition (docs/spec.md §5.3)."""
    ready = cocotb.start_soon(drv.wait_ready())
    await reset(dut)
    await ready
    await Timer(100, "ns")        # a far end reacts through its synchroniser


async def counters(dut):
    await ReadOnly()
    return (int(dut.parity_errors.value), int(dut.framing_errors.value),
            int(dut.symbol_errors.value))


@cocotb.test()
async def random_packets_round_trip(dut):
    rng = random.Random(config()["seed"])
    drv, sink = await start(dut, gap_ps=jitter(rng, 0, 400_000))
    sent = [random_packet(rng) for _ in range(250)] + [Packet(0), Packet(0xffffffff, 0xffffffff)]
    for i, p in enumerate(sent):
        drv.skew_ps = 0 if i % 3 else rng.randint(1, 15_000)   # wires of a symbol skewed
        await drv.send_now(p)
    await Timer(1, "us")
    assert sink.got == sent
    assert await counters(dut) == (0, 0, 0)
    assert {n for p in sent for n in p.nibbles()} == set(range(16))


@cocotb.test()
async def bad_parity_is_dropped_and_counted(dut):
    drv, sink = await start(dut)
    good = Packet(0x1234)
    await drv.send_now(Packet(0x1234, header=good.header_byte() ^ 1))
    await drv.send_now(Packet(0x99, 0x77, header=Packet(0x99, 0x77).header_byte() ^ 1))
    await drv.send_now(good)
    await Timer(1, "us")
    assert sink.got == [good]
    assert await counters(dut) == (2, 0, 0)


@cocotb.test()
async def illegal_symbols_are_dropped_and_counted(dut):
    drv, sink = await start(dut)
    nib = Packet(0xCAFE).nibbles()
    await drv.send_raw(nib[:3], extra=[0b0110000], eop=False)   # unused 2-of-7 code
    await drv.send_raw(nib[3:])
    await drv.send_raw(nib[:5], extra=[0b0000111])              # three wires at once
    await drv.send_now(Packet(0xCAFE))
    await Timer(1, "us")
    assert sink.got == [Packet(0xCAFE)]
    assert await counters(dut) == (0, 0, 2)


@cocotb.test()
async def an_eop_hit_by_a_fault_costs_only_its_packet(dut):
    """A fault that turns a packet's EOP into an illegal symbol (a third wire with it, or
    one of its wires missing until the lone-wire timeout) drops that packet only: a
    packet with all its nibbles is followed by its EOP, so the next packet starts clean
    instead of being merged into the dropped one (before this rule, the fault campaign's
    glitches and lone wires cost two packets this way)."""
    drv, sink = await start(dut)
    for first in (Packet(0x1234), Packet(0x1234, 0x5555)):
        for wrong in (EOP_WIRES | 0b0000001, EOP_WIRES | 0b0010000, 0b0100000):
            await drv.send_raw(first.nibbles(), extra=[wrong], eop=False)
            await drv.send_now(Packet(0x5678))
    await Timer(1, "us")
    assert sink.got == [Packet(0x5678)] * 6
    assert await counters(dut) == (0, 0, 6)


@cocotb.test()
async def eop_glitches_shorter_than_the_hold_cost_nothing(dut):
    """A pulse of 1-5 clocks on both EOP wires, between packets or inside one, is no
    symbol: no ack, no packet lost, nothing counted (an EOP that would end no good packet
    is taken only once it has held for ``Receiver.EOP_HOLD_CYCLES``). Before, each edge
    of such a pulse was taken as an EOP: two acks nobody asked for, which put the far
    end's count out of step, and the packet it hit was lost (the fault campaign's
    rx_eop_glitch stalls)."""
    period = config()["period_ps"]
    drv, sink = await start(dut)
    acks = []
    counter = cocotb.start_soon(count_acks(dut, acks))
    sent = []
    for width in range(1, 6):
        acks.clear()
        await drv.glitch(EOP_WIRES, width * period)          # between packets
        await Timer(20 * period, "ps")
        assert acks == [], f"a {width}-clock pulse was acked {len(acks)} times"
        p = Packet(0x100 + width)
        await drv.send_raw(p.nibbles()[:4], eop=False)
        await drv.glitch(EOP_WIRES, width * period)          # inside a packet
        await Timer(20 * period, "ps")
        await drv.send_raw(p.nibbles()[4:])
        sent.append(p)
    counter.cancel()
    await Timer(1, "us")
    assert sink.got == sent
    assert await counters(dut) == (0, 0, 0)


@cocotb.test()
async def eop_in_the_wrong_place_is_dropped_and_counted(dut):
    drv, sink = await start(dut)
    await drv.send_raw(Packet(0x42).nibbles()[:5])              # short
    await drv.send_raw(Packet(1, 2).nibbles() + [3, 3])        # long
    await drv.send_raw([])                                      # EOP alone
    flagged = Packet(0x42, header=0b10 | (Packet(0x42).header_byte() ^ 1))
    await drv.send_now(flagged)                                      # payload flag, 40 bits
    await drv.send_now(Packet(0x42))
    await Timer(1, "us")
    assert sink.got == [Packet(0x42)]
    assert await counters(dut) == (0, 4, 0)


@cocotb.test()
async def glitches_shorter_than_a_clock_are_ignored(dut):
    rng = random.Random(config()["seed"] + 1)
    drv, sink = await start(dut)
    shortest = min(15_000, config()["period_ps"] - 2_000)     # below one clock period
    sent = [random_packet(rng) for _ in range(40)]
    for p in sent:
        for n in p.nibbles() + [None]:
            for _ in range(rng.randint(0, 2)):
                wires = rng.choice([1 << rng.randrange(7), SYMBOL_WIRES[rng.randrange(16)],
                                    EOP_WIRES])
                await drv.glitch(wires, rng.randint(1_000, shortest))
                await Timer(rng.randint(30_000, 80_000), "ps")
            await drv.send_symbol(SYMBOL_WIRES[n] if n is not None else EOP_WIRES)
    await Timer(1, "us")
    assert sink.got == sent
    assert await counters(dut) == (0, 0, 0)


@cocotb.test()
async def not_ready_holds_back_the_second_eop_ack(dut):
    """One finished packet waits in the output; symbols are still taken and acked (a
    second packet buffer), and only the next EOP's ack is held back."""
    drv, sink = await start(dut)
    await settle(dut)
    dut.packets__ready.value = 0
    await drv.send_now(Packet(0xBEEF))              # acked: it waits in the output
    nib = Packet(0xF00D, 0x1234).nibbles()
    await drv.send_raw(nib, eop=False)              # every nibble taken and acked
    task = cocotb.start_soon(drv.send_symbol(EOP_WIRES))
    await Timer(5, "us")
    assert not task.done(), "the second EOP was acked before the first packet was taken"
    assert sink.got == []
    await settle(dut)
    dut.packets__ready.value = 1
    await task
    await Timer(200, "ns")
    assert sink.got == [Packet(0xBEEF), Packet(0xF00D, 0x1234)]


@cocotb.test()
async def lone_wire_times_out_and_recovers(dut):
    drv, sink = await start(dut)
    await drv.send_raw(Packet(0x77).nibbles()[:4], eop=False)
    await drv.send_symbol(0b0000001)      # only one wire changes: acked after the timeout
    await drv.send_raw(Packet(0x77).nibbles()[4:])
    await drv.send_now(Packet(0x77))
    await Timer(1, "us")
    assert sink.got == [Packet(0x77)]
    assert await counters(dut) == (0, 0, 1)


@cocotb.test()
async def reset_mid_packet_drops_only_that_packet(dut):
    drv, sink = await start(dut)
    nib = Packet(0x5555, 0x6666).nibbles()
    await drv.send_raw(nib[:7], eop=False)
    await reset_and_ready(dut, drv)
    await drv.send_raw(nib[7:])           # the rest of the packet, then EOP: framing
    await drv.send_now(Packet(0xAAAA))
    await Timer(1, "us")
    assert sink.got == [Packet(0xAAAA)]
    assert await counters(dut) == (0, 1, 0)


# -- issue 10: one test per defect (each failed on the code before the fix) -------------


@cocotb.test()
async def one_ready_transition_after_reset(dut):
    """Leaving reset the receiver makes exactly one ack transition (docs/spec.md §5.3),
    within 4 cycles of the reset's end, and none at all while the wires are still."""
    period = config()["period_ps"]
    for _ in range(3):
        await settle(dut)
        before = int(dut.link__ack.value)
        await reset(dut)
        await Timer(4 * period, "ps")
        await ReadOnly()
        assert int(dut.link__ack.value) == before ^ 1, "no ready transition"
        await Timer(2, "us")
        assert int(dut.link__ack.value) == before ^ 1, "more than one transition"
        await Timer(1, "ns")


async def try_send(coro, within_ps):
    """True if ``coro`` (a send that waits for acks) finishes within ``within_ps``."""
    task = cocotb.start_soon(coro)
    await Timer(within_ps, "ps")
    done = task.done()
    if not done:
        task.cancel()
    return done


@cocotb.test()
async def defect1_reset_never_leaves_an_eop_unacked(dut):
    """A reset at any of 32 cycles after an EOP (the packet taken at once), or while an
    EOP's ack is held back (the consumer not ready), leaves no EOP unacked: the ready
    transition acks it (docs/spec.md §5.3)."""
    period = config()["period_ps"]
    stuck = []
    for case in list(range(32)) + ["held"]:
        drv = LinkSource(LinkBus.from_prefix(dut, "link"), ack_timeout_ps=4_000_000)
        sink = Packets(dut)
        await reset_and_ready(dut, drv)
        await settle(dut)
        dut.packets__ready.value = int(case != "held")
        for key in (0x1111, 0x2222, 0x3333):     # until an EOP's ack is held back
            await drv.send_raw(Packet(key).nibbles(), eop=False)
            eop = cocotb.start_soon(drv.send_symbol(EOP_WIRES))
            if case != "held":
                break
            await Timer(2, "us")
            if not eop.done():
                break
        if case != "held" and case:
            await Timer(case * period, "ps")
        await reset(dut)
        await Timer(1, "us")
        if not eop.done():
            stuck.append(case)
            eop.cancel()
        drv.kill()
        sink.sink.kill()
        dut.packets__ready.value = 1
        await Timer(20 * period, "ps")
    assert stuck == [], f"EOP never acked after a reset at (cycles after the EOP) {stuck}"


@cocotb.test()
async def a_reset_costs_at_most_one_packet_and_never_stalls_a_fast_far_end(dut):
    """Resets of 1-5 cycles at random moments while a far end faster than a clock (it
    answers an ack within 1-15 ns) sends packets back to back: no symbol waits for its
    ack (the ready transition acks the symbol at the pins, and the far end's answer to
    it is taken), and at most the one packet the reset cut is lost, the rest in order.
    On the Receiver before the start window's last cycle followed the wires, every
    case here stalled the far end until its own timeout (a third of the fault campaign's
    FPGA resets, whose far end answers in 2-60 ns), and a reset just before a packet lost
    that packet too (its first nibble absorbed)."""
    period = config()["period_ps"]
    rng = random.Random(config()["seed"] + 10)
    problems = []
    for case in range(48):
        drv = LinkSource(LinkBus.from_prefix(dut, "link"),
                         gap_ps=lambda: rng.randint(1_000, 15_000), ack_timeout_ps=3_000_000)
        sink = Packets(dut, reset=None)       # what came before the reset counts
        await reset_and_ready(dut, drv)
        await settle(dut)
        sent = [Packet(0x100 + 16 * case + i) for i in range(6)]

        async def send_all():
            for p in sent:
                await drv.send_now(p)

        task = cocotb.start_soon(send_all())
        await Timer(rng.randrange(20 * period, 120 * period), "ps")
        await reset(dut, cycles=rng.randint(1, 5))
        try:
            await with_timeout(task, 20, "us")
        except SimTimeoutError:
            problems.append((case, "stall"))
        await Timer(1, "us")
        got = sink.got
        kept = [p for p in sent if p in got]
        if len(sent) - len(kept) > 1 or got != kept:
            problems.append((case, f"{len(sent) - len(kept)} lost"))
        drv.kill()
        sink.sink.kill()
        await Timer(20 * period, "ps")
    assert problems == [], f"resets that stalled the far end or lost more: {problems}"


@cocotb.test()
async def defect3_glitches_of_clocks_cost_at_most_their_packet(dut):
    """2- and 3-wire glitches lasting 2-4 clocks inside packets: the link keeps acking, and
    each glitch costs at most the packet it hit, and the next packet after a pause of the
    receiver's timeout is delivered."""
    rng = random.Random(config()["seed"] + 3)
    period = config()["period_ps"]
    drv, sink = await start(dut, ack_timeout_ps=50_000_000)
    sent, lost, stalls, phantoms = 0, 0, 0, 0
    for trial in range(60):
        p = random_packet(rng)
        n_wires = 2 if trial % 2 else 3
        wires = sum(1 << w for w in rng.sample(range(7), n_wires))
        send = cocotb.start_soon(drv.send_now(p))
        await Timer(rng.randint(1, 8) * 7 * period + rng.randint(0, period), "ps")
        await drv.glitch(wires, rng.randint(2, 4) * period)
        try:
            await send
        except Exception:
            stalls += 1
            break
        await Timer(12, "us")                  # the next packet after a pause longer
        # than the receiver's timeout (a glitch that hid an EOP is resolved by then)
        follow = random_packet(rng)
        await drv.send_now(follow)
        await Timer(1, "us")
        got = sink.got
        sent += 2
        lost += (p not in got) + (follow not in got)
        assert follow in got, f"trial {trial}: the packet after the glitch was lost"
        assert got.count(follow) == 1 and got.count(p) <= 1, f"trial {trial}: {got}"
        phantoms += len([g for g in got if g not in (p, follow)])
    assert stalls == 0, "the link stopped acking"
    # A glitch that adds and cancels symbols can leave a packet of the right length whose
    # parity is odd by chance: without a CRC no receiver can tell; the top's key filter
    # and header check drop those (test_top's defect 2, 6 and 7 tests).
    dut._log.info(f"60 glitches: {lost} packets lost, {phantoms} "
                                     f"packets made of glitches (no key filter here)")
    assert lost <= 60, lost


async def count_acks(dut, log):
    """Append the time of every ack transition at the receiver's pin to ``log``."""
    while True:
        await dut.link__ack.value_change
        log.append(get_sim_time("ps"))


@cocotb.test()
async def a_glitch_just_after_a_symbol_costs_nothing(dut):
    """A far end that waits for each ack (a SpiNNaker chip) cannot answer an ack sooner
    than the pins' synchroniser and filter let it: a code that appears before then is
    a glitch (Receiver ``far_end_waits``). A 2-wire pulse of 2-5 clocks that forms a
    nibble or an EOP just after a symbol arrived, and is over before the far end's next
    symbol, is held and dropped: no ack, no packet lost. (A next symbol that comes
    within 2 clocks of the pulse's end meets it in the per-wire filter, like any two
    changes of one wire less than 2 clocks apart.) Before, it was taken as a symbol: an ack SpiNNaker never
    asked for, and the packet lost; after a packet's last nibble a pulse on the EOP
    wires ended the packet, and SpiNNaker's own EOP, cancelling the pulse's return,
    was never acked (the campaign's rx_eop_glitch stalls)."""
    period = config()["period_ps"]
    rng = random.Random(config()["seed"] + 30)
    drv, sink = await start(dut, ack_timeout_ps=30_000_000)
    acks = []
    watcher = cocotb.start_soon(count_acks(dut, acks))
    sent, symbols = [], 0
    for width in range(2, 6):
        for shape in ("nibble", "eop"):
            p = random_packet(rng, payload_share=0)
            nibbles = p.nibbles()
            at = len(nibbles) - 1 if shape == "eop" else rng.randrange(len(nibbles))
            wires = EOP_WIRES if shape == "eop" else SYMBOL_WIRES[rng.randrange(16)]
            for i, n in enumerate(nibbles):
                if i != at:
                    await drv.send_symbol(SYMBOL_WIRES[n])
                    continue
                before = int(dut.link__ack.value)
                await drv.send_symbol(SYMBOL_WIRES[n], expect_ack=False)
                await Timer(2 * period, "ps")           # the symbol is through the filter
                await drv.glitch(wires, width * period)
                await drv._await_ack(before)            # (it came during the pulse)
                await Timer(3 * period, "ps")           # the pulse is over, filter and all
            await drv.send_symbol(EOP_WIRES)
            sent.append(p)
            symbols += len(nibbles) + 1
            await Timer(20 * period, "ps")
    watcher.cancel()
    assert len(acks) == symbols, f"{len(acks)} acks for {symbols} symbols"
    assert sink.got == sent
    assert await counters(dut) == (0, 0, 0)


@cocotb.test()
async def a_far_end_one_ack_ahead_falls_back_in_step(dut):
    """A forged ack (a glitch on the ack wire, a bounce) makes a far end that waits for
    each ack send its next symbol early: it then takes the ack of the symbol before for
    this one's and runs one symbol ahead, and every later pair of equal nibbles cancels
    on the wires.
    The Receiver holds a symbol that came too soon; when the far end moves on from it, it
    is taken without an ack, which puts the far end back in step: the link never stalls
    and the packets after the next are delivered (the packet hit is lost, and the next
    too where the early symbol and the far end's next meet in the filter across an
    EOP); where the two are equal and cancel, the silence rule answers the far end
    after the receive timeout. A guard more than a defect test: a far end one ahead in
    a steady stream pipelines two symbols and the Receiver before this rule also came
    through these 14 forged acks without a stall, losing 9 packets against 5 (the
    campaign's stalls come from the cases where the two symbols meet)."""
    period = config()["period_ps"]
    rng = random.Random(config()["seed"] + 31)
    drv, sink = await start(dut, ack_timeout_ps=30_000_000)
    lost = worst = tried = 0
    for gap in (1, 2, 3):                # the forged ack comes before ours
        for k in range(0, 11, 2):
            hit = random_packet(rng, payload_share=0)
            after = [random_packet(rng, payload_share=0) for _ in range(3)]
            symbols = [SYMBOL_WIRES[n] for n in hit.nibbles()] + [EOP_WIRES]
            # Symbols a clock apart that are equal cancel in the filter before any
            # receiver sees them (not tried): the one hit and the early one (gap 1), or
            # the early one and the far end's answer to our ack (gap 3).
            following = symbols + [SYMBOL_WIRES[n] for n in after[0].nibbles()[:2]]
            if (gap == 1 and following[k] == following[k + 1]) or \
                    (gap == 3 and following[k + 1] == following[k + 2]):
                continue
            try:
                for i, mask in enumerate(symbols):
                    if i == k:
                        # A forged ack: the far end goes on without waiting ...
                        await drv.send_symbol(mask, expect_ack=False)
                        await Timer(gap * period, "ps")
                    else:
                        await drv.send_symbol(mask)         # ... and waits again
                for p in after:
                    await drv.send_now(p)
            except SimTimeoutError:
                assert False, f"stalled (forged ack at symbol {k}, next after {gap} clocks)"
            await Timer(40 * period, "ps")
            got = sink.got
            missing = [p for p in [hit] + after if p not in got]
            # Back in step: the last two delivered, in order, nothing invented.
            assert got[-2:] == after[1:] and got == [p for p in [hit] + after if p in got], \
                (k, gap, got, [hit] + after)
            lost += len(missing)
            worst = max(worst, len(missing))
            tried += 1
    dut._log.info(f"one ack ahead, {tried} forged acks: {lost} packets lost, at most "
                  f"{worst} by one")


@cocotb.test()
async def a_lost_ack_inside_a_packet_costs_nothing(dut):
    """An ack of ours lost on the cable leaves the far end waiting inside a packet. The
    silence rule answers it after the receive timeout, and the far end goes on at once:
    the packet is kept and delivered whole (before this rule it was dropped, one packet
    per lost ack: the fault campaign's rx_ack_drop; an ack later than the timeout cost
    that packet and, the late ack putting the far end one ahead, often the next). A lost
    ack of the last nibble still costs its packet (its EOP may have been the symbol
    lost)."""
    rng = random.Random(config()["seed"] + 41)
    drv, sink = await start(dut, ack_timeout_ps=30_000_000)
    waits = []
    for k in range(10):
        hit, after = (random_packet(rng, payload_share=0) for _ in range(2))
        for i, n in enumerate(hit.nibbles()):
            await drv.send_symbol(SYMBOL_WIRES[n])
            if i == k:
                t0 = get_sim_time("ps")
                await drv.wait_ack()            # ours was lost: the silence rule's
                waits.append((get_sim_time("ps") - t0) / 1e6)
        await drv.send_symbol(EOP_WIRES)
        await drv.send_now(after)
        await Timer(2, "us")
        got = sink.got
        assert got == ([hit, after] if k < 9 else [after]), (k, got, hit, after)
    assert all(9.9 < w < 10.5 for w in waits), waits
    errors = await counters(dut)
    # The last nibble's packet, dropped by the silence rule, and its EOP after it.
    assert errors == (0, 2, 0), errors


async def consume(dut, rng, share, got):
    """A consumer that is ready in ``share`` of the cycles (drawn each cycle): records the
    packets it takes."""
    while True:
        await FallingEdge(dut.clk)
        dut.packets__ready.value = int(rng.random() < share)
        await ReadOnly()
        if int(dut.packets__valid.value) and int(dut.packets__ready.value):
            got.append(Packet.from_stream(dut.packets__payload.value))


def _runs_ahead():
    return "NPOD_TB_CONFIG" in os.environ and not config().get("far_end_waits", True)


@cocotb.test(skip="NPOD_TB_CONFIG" in os.environ and not _runs_ahead())
async def second_buffer_takes_a_predictive_sender(dut):
    """spI/O's open-loop sender (a window of 4 symbols, one every 2 of its cycles) at equal
    clocks and slower, with wire skew, against a consumer that back-pressures. Such a
    sender runs ahead of the acks by design: the Receiver built for it
    (``far_end_waits=False``) has no rule for symbols that come too soon."""
    from npod.testbench.bfm.spinnlink import PredictiveSource
    rng = random.Random(config()["seed"] + 4)
    period = config()["period_ps"]
    results = {}
    cases = [(1.0, 0, 0.3), (1.0, 0.25, 0.3), (1.5, 0, 0.3), (1.5, 0.25, 0.3), (2.0, 0.5, 0.3)]
    # Measured, not required: a consumer ready in 1 % of the cycles holds EOPs back long
    # enough for the sender's window to run past them (docs/spec.md §5.5).
    heavy = [(1.0, 0, 0.01), (1.5, 0, 0.01), (1.0, 0.4, 0.3), (0.8, 0, 0.3)]
    for ratio, skew, share in cases + heavy:
        src = PredictiveSource(LinkBus.from_prefix(dut, "link"), round(period * ratio),
                               skew_ps=round(period * skew), window=4)
        await reset(dut)
        sent = [random_packet(rng) for _ in range(40)]
        for p in sent:
            src.send_nowait(p)
        got = []
        bp = cocotb.start_soon(consume(dut, rng, share, got))
        try:
            await src.wait(timeout_ps=200_000_000)
            ok = True
        except TimeoutError:
            ok = False
        await Timer(2, "us")
        bp.cancel()
        results[(ratio, skew, share)] = (ok, len(got), got == sent)
        src.kill()
        await settle(dut)
        dut.packets__ready.value = 1
        await Timer(2, "us")
    dut._log.info(f"predictive sender (clock ratio, skew, ready share): {results}")
    out = paths.build_dir("report", "link")
    out.mkdir(parents=True, exist_ok=True)
    (out / "predictive.json").write_text(json.dumps(
        [{"sender_period_ratio": r, "skew_of_period": k, "ready_share": sh,
          "finished": v[0], "packets_of_40": v[1], "all_in_order": v[2]}
         for (r, k, sh), v in results.items()], indent=2) + "\n")
    assert all(results[c] == (True, 40, True) for c in cases), results


#: A receive key filter with bits of the base in every nibble and a mask that splits
#: nibbles (the top's own filter, keys.OUTPUT, is checked by test_top).
FILTER = {"key_base": 0x12A40050, "key_mask": 0xFFFE00F3}


def _filtered():
    return "NPOD_TB_CONFIG" in os.environ and "key_mask" in config()


@cocotb.test(skip="NPOD_TB_CONFIG" in os.environ and not _filtered())
async def key_filter_delivers_exactly_the_keys_it_passes(dut):
    """The key filter is checked nibble by nibble as the key arrives, and only the key
    bits outside the mask are kept: a packet is delivered exactly when its key passes,
    with its whole key, and every other is dropped and counted (``key_drops``); wrong
    headers are still caught (``header_errors``)."""
    rng = random.Random(config()["seed"] + 20)
    base, mask = config()["key_base"], config()["key_mask"]
    drv, sink = await start(dut)
    sent, want = [], []
    for i in range(120):
        key = (base | (rng.getrandbits(32) & ~mask)) & 0xffffffff
        if i % 3 == 1:                    # one bit under the mask wrong
            key ^= 1 << rng.choice([b for b in range(32) if mask >> b & 1])
        elif i % 3 == 2:
            key = rng.getrandbits(32)
        p = Packet(key, rng.getrandbits(32) if rng.random() < 0.3 else None)
        sent.append(p)
        if key & mask == base:
            want.append(p)
        await drv.send_now(p)
    bad_header = Packet(base, header=Packet(base).header_byte() ^ 0b11000000)
    await drv.send_now(bad_header)
    await Timer(1, "us")
    assert sink.got == want
    await ReadOnly()
    assert int(dut.key_drops.value) == len(sent) - len(want)
    assert int(dut.header_errors.value) == 1


@pytest.mark.parametrize("clk_hz", [ROBOT_HZ, 100e6])
def test_link_rx(clk_hz):
    name = "link_rx" if clk_hz == ROBOT_HZ else f"link_rx_{clk_hz / 1e6:g}mhz"
    Simulation(Receiver(clk_hz), name, clk_hz=clk_hz, params={"seed": 31}).run(
        "npod.testbench.test_link_rx")


def test_far_end_waits_must_be_a_bool():
    for bad in ("no", 0, None):
        with pytest.raises(TypeError, match="far_end_waits must be True or False"):
            Receiver(ROBOT_HZ, far_end_waits=bad)


def test_link_rx_predictive_sender():
    Simulation(Receiver(ROBOT_HZ, far_end_waits=False), "link_rx_predictive", clk_hz=ROBOT_HZ,
               params={"seed": 31, "far_end_waits": False}).run(
        "npod.testbench.test_link_rx", "second_buffer_takes_a_predictive_sender")


def test_link_rx_key_filter():
    Simulation(Receiver(ROBOT_HZ, key_base=FILTER["key_base"], key_mask=FILTER["key_mask"]),
               "link_rx_filter", clk_hz=ROBOT_HZ, params={"seed": 31, **FILTER}).run(
        "npod.testbench.test_link_rx", "key_filter_delivers_exactly_the_keys_it_passes")
