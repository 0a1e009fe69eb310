# amaranth: UnusedElaboratable=no
"""AER in (aer.Receiver): 4-phase receiver, one transfer per event, back-pressure, delay.

Configuration: 48 MHz clock; the sender is the AerSource model with random timing.
"""

import random

import cocotb
import pytest
from cocotb.triggers import FallingEdge, ReadOnly, RisingEdge, Timer
from npod.flow.report import record_latency
from npod.flow.verilator import Simulation, config
from npod.hdl.aer import EventSender, Receiver
from npod.hdl.blocks import PAPER
from npod.hdl.top import Config
from npod.testbench.bfm.aer import AerBus, AerSource
from npod.testbench.bfm.stream import StreamSink
from npod.testbench.cycles import edge_cycle, now, reset, settle, wait_cycles

PAPER_CYCLES = PAPER["aer_in"]["cycles"]
DEFINITION = ("REQ asserted at the pin (between two clock edges) to the event offered on "
              "the stream (the edge after which `valid` is high); both cycles are the "
              "REQ synchroniser")


def source(dut, **kw):
    return AerSource(AerBus.from_prefix(dut, "aer"), **kw)


def received(sink):
    return [t.payload for t in sink.drain()]


@cocotb.test()
async def random_events_arrive_in_order(dut):
    rng = random.Random(config()["seed"])
    sink = StreamSink.on(dut, "events", ready=1)
    src = source(dut, setup_ps=lambda: rng.randint(0, 50_000),
                 hold_ps=lambda: rng.randint(0, 100_000), scramble_after_ack=True,
                 seed=rng.getrandbits(32))
    await reset(dut)
    sent = [rng.getrandbits(16) for _ in range(200)]
    for a in sent:
        await src.send(a)
        await src.wait()
        await Timer(rng.randint(0, 200_000), "ps")
    await Timer(1, "us")
    # With ready high, a `valid` that lasted two cycles would be two transfers.
    assert received(sink) == sent


@cocotb.test()
async def not_ready_holds_the_sender(dut):
    sink = StreamSink.on(dut, "events", ready=0)
    src = source(dut)
    await reset(dut)
    await src.send(0x1234)
    await Timer(2, "us")
    assert int(dut.aer__ack_n.value) == 1, "acknowledged an event nobody took"
    assert sink.empty()
    await settle(dut)
    dut.events__ready.value = 1
    await src.wait()
    assert received(sink) == [0x1234]


@cocotb.test()
async def reset_while_req_held_invents_nothing(dut):
    """A reset while a delivered request is still held: the sender has seen ACK and may
    already have changed the data, so the held request is acked and dropped, never
    delivered again (that would be an event nobody sent); the next one arrives."""
    sink = StreamSink.on(dut, "events", ready=1)
    src = source(dut)
    await reset(dut)
    await settle(dut)
    dut.aer__data.value = 7
    dut.aer__req_n.value = 0
    await FallingEdge(dut.aer__ack_n)
    await ReadOnly()                      # the sink has seen the transfer at this edge
    assert received(sink) == [7]
    await settle(dut)
    dut.aer__data.value = 9               # allowed once ACK is seen
    await reset(dut)                      # the FPGA resets while REQ is still held
    await Timer(200, "ns")
    assert sink.empty(), "delivered a request again after a reset"
    assert int(dut.aer__ack_n.value) == 0, "the held request is not acked: a stuck sender"
    dut.aer__req_n.value = 1
    await RisingEdge(dut.aer__ack_n)
    await src.send(8)
    await src.wait()
    assert received(sink) == [8]


@cocotb.test()
async def delay_req_to_event(dut):
    StreamSink.on(dut, "events", ready=1)
    source(dut)
    await reset(dut)
    await wait_cycles(dut, 4)
    await settle(dut)
    valid = cocotb.start_soon(edge_cycle(dut.events__valid, dut))
    dut.aer__data.value = 5
    start = now(dut)                      # REQ changes after this edge
    dut.aer__req_n.value = 0
    cycles = (await valid) - start
    record_latency("aer_in", cycles, PAPER_CYCLES, DEFINITION)
    await settle(dut)
    dut.aer__req_n.value = 1
    assert cycles <= PAPER_CYCLES, f"AER in takes {cycles} cycles; paper {PAPER_CYCLES}"



@pytest.mark.report
def test_aer_in():
    Simulation(Receiver(), "aer_in", clk_hz=Config().clk_hz, params={"seed": 5}).run(
        "npod.testbench.test_aer_in")


@pytest.mark.parametrize("block", [Receiver, EventSender])
def test_wrong_arguments_say_what_was_given(block):
    with pytest.raises(TypeError, match="synchronise must be True or False, not 1"):
        block(synchronise=1)
