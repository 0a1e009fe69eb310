"""AER in (aer.Receiver): 4-phase receiver, one transfer per event, back-pressure, delay.

Configuration: 48 MHz clock; the sender is the AerSource model with random timing.
"""

import random

import cocotb
from cocotb.triggers import FallingEdge, ReadOnly, RisingEdge, Timer

from npod.hdl.aer import Receiver
from npod.testbench.aerbfm import AerSource
from npod.testbench.harness import Bench, config, record_latency
from npod.testbench.tbutil import edge_cycle, now, reset, settle, wait_cycles

PAPER_CYCLES = 2
DEFINITION = ("REQ asserted at the pin (between two clock edges) to the event offered on "
              "the stream (the edge after which `valid` is high); both cycles are the "
              "REQ synchroniser")


class Events:
    """Records every transfer on the receiver's output stream."""

    def __init__(self, dut):
        self.dut, self.got, self.long = dut, [], 0
        cocotb.start_soon(self._watch())

    async def _watch(self):
        dut = self.dut
        while True:
            await RisingEdge(dut.events__valid)
            await ReadOnly()
            while int(dut.events__ready.value) == 0:
                await RisingEdge(dut.clk)
                await ReadOnly()
            self.got.append(int(dut.events__payload.value))
            start = now(dut)
            await FallingEdge(dut.events__valid)
            await ReadOnly()
            if now(dut) - start != 1:
                self.long += 1


def source(dut, **kw):
    return AerSource(dut.aer__req_n, dut.aer__ack_n, dut.aer__data, **kw)


@cocotb.test()
async def random_events_arrive_in_order(dut):
    rng = random.Random(config()["seed"])
    dut.events__ready.value = 1
    src = source(dut)
    ev = Events(dut)
    await reset(dut)
    sent = [rng.getrandbits(16) for _ in range(200)]
    for a in sent:
        src.setup_ps = rng.randint(0, 50_000)
        await src.send(a, hold_ps=rng.randint(0, 100_000), scramble_after_ack=True)
        await Timer(rng.randint(0, 200_000), "ps")
    await Timer(1, "us")
    assert ev.got == sent
    assert ev.long == 0, "a transfer lasted more than one cycle with ready high"


@cocotb.test()
async def not_ready_holds_the_sender(dut):
    dut.events__ready.value = 0
    src = source(dut)
    ev = Events(dut)
    await reset(dut)
    task = cocotb.start_soon(src.send(0x1234))
    await Timer(2, "us")
    assert int(dut.aer__ack_n.value) == 1, "acknowledged an event nobody took"
    assert ev.got == []
    await settle(dut)
    dut.events__ready.value = 1
    await task
    assert ev.got == [0x1234]


@cocotb.test()
async def reset_while_req_held_delivers_once_more(dut):
    dut.events__ready.value = 1
    src = source(dut)
    ev = Events(dut)
    await reset(dut)
    await settle(dut)
    dut.aer__data.value = 7
    dut.aer__req_n.value = 0
    await FallingEdge(dut.aer__ack_n)
    assert ev.got == [7]
    await reset(dut)                      # the FPGA resets while REQ is still held
    await Timer(200, "ns")
    # The held event is delivered again (servo commands are idempotent) and acknowledged.
    assert ev.got == [7, 7] and int(dut.aer__ack_n.value) == 0
    dut.aer__req_n.value = 1
    await RisingEdge(dut.aer__ack_n)
    await src.send(8)
    assert ev.got == [7, 7, 8]


@cocotb.test()
async def delay_req_to_event(dut):
    dut.events__ready.value = 1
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


def test_aer_in():
    Bench(Receiver(), "aer_in", params={"seed": 5}).run("npod.testbench.test_aer_in")
