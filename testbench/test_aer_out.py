"""AER out (aer.Sender): one event per gait change, newest gait after a busy bus, delay.

Configuration: 48 MHz clock, base address 0x40 (so the test sees the base is added).
"""

import random

import cocotb
from cocotb.triggers import ReadOnly, RisingEdge, Timer

from npod.hdl.aer import Sender
from npod.testbench.aerbfm import AerSink
from npod.testbench.harness import Bench, config, record_latency
from npod.testbench.tbutil import edge_cycle, now, reset, settle, wait_cycles

BASE = 0x40
PAPER_CYCLES = 5
DEFINITION = ("`new_mode` strobe (the edge at which it rises) to REQ asserted on the "
              "pins (the edge at which req_n falls), bus idle")


def sink(dut, **kw):
    return AerSink(dut.aer__req_n, dut.aer__ack_n, dut.aer__data, **kw)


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
    for g in (1, 2, 1, 0):
        await change(dut, g)
        await far.wait_for(len(far.events) + 1)
        await Timer(2, "us")
    assert [a for a, _ in far.events] == [BASE + g for g in (1, 2, 1, 0)]
    assert far.unstable == 0, "data changed between REQ and ACK"
    await Timer(5, "us")
    assert len(far.events) == 4, "an event was sent without a gait change"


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
    assert [a for a, _ in far.events] == [BASE + 1, BASE + 0]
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
    assert [a for a, _ in far.events] == [BASE + 2, BASE + 1]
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
    got = [a - BASE for a, _ in far.events]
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


def test_aer_out():
    Bench(Sender(base=BASE), "aer_out", params={"seed": 11}).run("npod.testbench.test_aer_out")
