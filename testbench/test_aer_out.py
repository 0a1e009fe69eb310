# amaranth: UnusedElaboratable=no
"""AER out (aer.Sender): one event per gait change, newest gait after a busy bus, delay.

Configuration: 48 MHz clock, base address 0x40 (so the test sees the base is added).
"""

import os
import random
import re

import cocotb
import pytest
from cocotb.triggers import ReadOnly, RisingEdge, Timer
from npod.flow.report import record_latency
from npod.flow.verilator import Simulation, config
from npod.hdl.aer import Sender
from npod.hdl.blocks import PAPER
from npod.hdl.top import Config
from npod.testbench.bfm.aer import AerBus, AerSink
from npod.testbench.cycles import edge_cycle, now, reset, settle, wait_cycles

BASE = 0x40
PAPER_CYCLES = PAPER["aer_out"]["cycles"]
DEFINITION = ("`new_mode` strobe (the edge at which it rises) to REQ asserted on the "
              "pins (the edge at which req_n falls), bus idle")


def sink(dut, **kw):
    return AerSink(AerBus.from_prefix(dut, "aer"), **kw)


def addresses(far):
    return [e.address for e in far.drain()]


async def change(dut, gait):
    """The selector's view: gait changes and new_mode pulses for one cycle."""
    await settle(dut)
    dut.gait.value = gait
    dut.new_mode.value = 1
    await wait_cycles(dut, 1)
    dut.new_mode.value = 0


@cocotb.test()
async def one_event_per_change(dut):
    far = sink(dut, delay_ps=50_000)
    await reset(dut)
    got = []
    for g in (1, 2, 1, 0):
        await change(dut, g)
        got.append((await far.recv()).address)
        await Timer(2, "us")
    assert got == [BASE + g for g in (1, 2, 1, 0)]
    assert far.unstable == 0, "data changed between REQ and ACK"
    await Timer(5, "us")
    assert far.empty(), "an event was sent without a gait change"


@cocotb.test()
async def change_during_handshake_sends_newest(dut):
    far = sink(dut, delay_ps=3_000_000)          # a slow far end: 3 us per phase
    await reset(dut)
    await change(dut, 1)
    await Timer(500, "ns")                       # the handshake for 1 is in flight
    await change(dut, 2)
    await Timer(500, "ns")
    await change(dut, 0)                         # newest
    await Timer(20, "us")
    assert addresses(far) == [BASE + 1, BASE + 0]
    assert far.unstable == 0


@cocotb.test()
async def reset_mid_handshake_recovers(dut):
    far = sink(dut, delay_ps=2_000_000)
    await reset(dut)
    await change(dut, 2)
    await Timer(500, "ns")                       # REQ asserted, not yet acknowledged
    assert int(dut.aer__req_n.value) == 0
    await reset(dut)
    await ReadOnly()
    assert int(dut.aer__req_n.value) == 1, "reset must withdraw REQ"
    await Timer(10, "us")                        # the far end finishes its half
    await change(dut, 1)
    await Timer(20, "us")
    assert addresses(far) == [BASE + 2, BASE + 1]
    assert int(dut.aer__req_n.value) == 1 and int(dut.busy.value) == 0


@cocotb.test()
async def jittery_far_end_loses_nothing(dut):
    rng = random.Random(config()["seed"])
    far = sink(dut, delay_ps=lambda: rng.randint(0, 400_000))
    await reset(dut)
    sent = []
    g = 0
    for _ in range(60):
        g = rng.choice([x for x in (0, 1, 2) if x != g])
        await change(dut, g)
        sent.append(g)
        await Timer(rng.randint(0, 1500), "ns")
    await Timer(20, "us")
    got = [a - BASE for a in addresses(far)]
    assert got and got[-1] == sent[-1], "the last gait chosen must be the last one sent"
    assert all(a != b for a, b in zip(got, got[1:])) or len(got) <= len(sent)
    assert far.unstable == 0
    # Every event sent was the gait selected at the time REQ went out: a subsequence.
    it = iter(sent)
    assert all(any(x == y for y in it) for x in got), (got, sent)


@cocotb.test()
async def delay_new_mode_to_req(dut):
    sink(dut)
    await reset(dut)
    await wait_cycles(dut, 5)
    req_fall = cocotb.start_soon(edge_cycle(dut.aer__req_n, dut, rising=False))
    await settle(dut)
    dut.gait.value = 1
    dut.new_mode.value = 1
    await RisingEdge(dut.clk)
    await ReadOnly()
    strobe_edge = now(dut)                       # the edge at which new_mode is sampled high
    req_edge = await req_fall
    # new_mode comes from a register in the top: it rises at the edge before the one
    # that samples it, so that edge is where the delay starts.
    cycles = req_edge - (strobe_edge - 1)
    await settle(dut)
    dut.new_mode.value = 0
    record_latency("aer_out", cycles, PAPER_CYCLES, DEFINITION)
    assert 1 <= cycles <= PAPER_CYCLES, f"AER out takes {cycles} cycles; paper {PAPER_CYCLES}"


SPACING_US = 20


def _spaced():
    """Inside the simulator: whether this run is the spaced configuration."""
    return "NPOD_TB_CONFIG" in os.environ and config().get("spacing_us") == SPACING_US


@cocotb.test(skip="NPOD_TB_CONFIG" in os.environ and not _spaced())
async def spacing_keeps_events_apart_and_sends_the_newest(dut):
    """With a spacing (the top's: more than a network tick), changes closer than it go
    out as one event of the newest gait, when the spacing is over; a change after it goes
    at once. (testbench/test_prescaler.py measures the bounds at every phase.)"""
    far = sink(dut)
    await reset(dut)
    starts = []

    async def watch():
        while True:
            await RisingEdge(dut.clk)
            await ReadOnly()
            if int(dut.aer__req_n.value) == 0 and (not starts or starts[-1][1]):
                starts.append([now(dut), False])
            elif int(dut.aer__req_n.value) == 1 and starts:
                starts[-1][1] = True
    cocotb.start_soon(watch())
    await change(dut, 1)
    await Timer(3, "us")
    await change(dut, 2)
    await Timer(3, "us")
    await change(dut, 0)                         # newest, within the spacing
    await Timer(2 * SPACING_US, "us")
    assert addresses(far) == [BASE + 1, BASE + 0]
    gap = (starts[1][0] - starts[0][0]) / (Config().clk_hz * 1e-6)
    # The spacing counts strobes of the sender's own time base, an eighth of the
    # spacing (hdl/prescaler.py): at least the spacing, at most one period more.
    assert SPACING_US < gap <= SPACING_US * 9 / 8, f"events {gap:.2f} us apart"
    await change(dut, 2)                         # after the spacing: at once
    await Timer(1, "us")
    assert addresses(far) == [BASE + 2]


@pytest.mark.report
def test_aer_out():
    Simulation(Sender(base=BASE), "aer_out", clk_hz=Config().clk_hz,
               params={"seed": 11}).run("npod.testbench.test_aer_out")


def test_aer_out_spaced():
    clk = Config().clk_hz
    Simulation(Sender(base=BASE, clk_hz=clk, spacing_s=SPACING_US * 1e-6), "aer_out_spaced",
               clk_hz=clk, params={"seed": 11, "spacing_us": SPACING_US}).run(
        "npod.testbench.test_aer_out", "spacing_keeps_events_apart_and_sends_the_newest")


@pytest.mark.parametrize("kwargs, error, message", [
    ({"base": -1}, ValueError, "AER base address must be an integer in 0..0xfffc, not -1"),
    ({"base": 0xfffd}, ValueError, "not 65533"),
    ({"base": "0x40"}, ValueError, "not '0x40'"),
    ({"synchronise": "yes"}, TypeError, "synchronise must be True or False, not 'yes'"),
    ({"spacing_s": -1}, ValueError, "spacing must be a time >= 0 s, not -1"),
    ({"spacing_s": 1e-3}, ValueError, "a spacing needs the clock: clk_hz must be > 0, not None"),
])
def test_wrong_arguments_say_what_was_given(kwargs, error, message):
    with pytest.raises(error, match=re.escape(message)):
        Sender(**kwargs)
