# amaranth: UnusedElaboratable=no
"""AER-SpiNN interface (spinnlink.AerSpinn): AER events to packets and back, error
counters, and its delay in each direction with a far end that acks at once.

Configuration: 48 MHz clock, key base 0x12340000, AER handshakes synchronised (as for an
interface board with AER devices on its pins).
"""

import json
import logging
import random
import re

import cocotb
import pytest
from cocotb.triggers import ReadOnly, Timer
from npod.flow.report import record_latency
from npod.flow.verilator import Simulation, config
from npod.hdl.blocks import PAPER
from npod.hdl.spinnlink import AerSpinn
from npod.hdl.top import Config
from npod.testbench.bfm.aer import AerBus, AerSink, AerSource
from npod.testbench.bfm.spinnlink import (
    EOP_WIRES,
    SYMBOL_WIRES,
    LinkBus,
    LinkSink,
    LinkSource,
    Packet,
)
from npod.testbench.cycles import edge_cycle, now, reset, settle

from npod import paths

KEY_BASE = 0x12340000
PAPER_CYCLES = PAPER["aer_spinn"]["cycles"]
TX_DEF = ("AER request in (REQ asserted at the interface's AER input, between two edges) "
          "to the end-of-packet transition on the outgoing 2-of-7 wires")
RX_DEF = ("end-of-packet transition on the incoming 2-of-7 wires (between two edges) to "
          "AER request out (REQ asserted at the interface's AER output)")


def ends(dut, monitor_delay=0, on_packet=None):
    src = AerSource(AerBus.from_prefix(dut, "aer_in"))
    sink = AerSink(AerBus.from_prefix(dut, "aer_out"))
    mon = LinkSink(LinkBus.from_prefix(dut, "tx"), delay_ps=monitor_delay, on_packet=on_packet)
    drv = LinkSource(LinkBus.from_prefix(dut, "rx"))
    return src, sink, mon, drv


def errors(dut):
    view = AerSpinn.ErrorLayout.from_bits(int(dut.errors.value))
    return {name: int(view[name]) for name in ("timeout", "timeouts", "parity", "framing",
                                               "symbol", "header", "filtered")}


async def reset_and_ready(dut, drv):
    """Reset, and wait for the receiver's ready transition (docs/spec.md §5.3)."""
    ready = cocotb.start_soon(drv.wait_ready())
    await reset(dut)
    await ready
    await Timer(100, "ns")        # a far end reacts through its synchroniser


@cocotb.test()
async def events_out_as_packets(dut):
    rng = random.Random(config()["seed"])
    src, sink, mon, drv = ends(dut, monitor_delay=200_000)
    await reset(dut)
    addrs = [rng.getrandbits(16) for _ in range(60)] + [0, 0xffff]
    for a in addrs:
        await src.send(a)
    await mon.wait_packets(len(addrs))
    assert mon.drain() == [Packet(KEY_BASE | a) for a in addrs]


@cocotb.test()
async def packets_in_as_events(dut):
    rng = random.Random(config()["seed"] + 1)
    src, sink, mon, drv = ends(dut)
    await reset_and_ready(dut, drv)
    packets = [Packet(rng.getrandbits(32), rng.getrandbits(32) if i % 2 else None)
               for i in range(60)]
    for p in packets:
        await drv.send(p)
    await sink.wait_for(len(packets), timeout_ps=10_000_000)
    assert [e.address for e in sink.drain()] == [p.key & 0xffff for p in packets]


@cocotb.test()
async def errors_are_visible(dut):
    src, sink, mon, drv = ends(dut)
    await reset_and_ready(dut, drv)
    await drv.send_now(Packet(5, header=Packet(5).header_byte() ^ 1))
    await drv.send_raw(Packet(6).nibbles()[:3])
    await drv.send_raw([], extra=[0b0110000])
    await drv.send_now(Packet(7))
    await Timer(1, "us")
    await ReadOnly()
    assert errors(dut) == {"timeout": 0, "timeouts": 0, "parity": 1, "framing": 1, "symbol": 1,
                           "header": 0, "filtered": 0}
    assert [e.address for e in sink.drain()] == [7]


@cocotb.test()
async def delay_each_direction(dut):
    eop_edges = []
    src, sink, mon, drv = ends(dut, on_packet=lambda p: eop_edges.append(now(dut)))
    await reset_and_ready(dut, drv)
    # Outgoing: AER REQ in to EOP on the wires.
    tx = []
    for a in (0x0001, 0xBEEF, 0x0000):
        await settle(dut)
        dut.aer_in__data.value = a
        dut.aer_in__req_n.value = 0
        start = now(dut)
        await mon.wait_packets(mon.good + len(mon.errors) + 1)
        tx.append(eop_edges[-1] - start)
        await settle(dut)
        dut.aer_in__req_n.value = 1
        await Timer(1, "us")
    # Incoming: EOP on the wires to AER REQ out.
    rx = []
    for key in (0x00000003, 0xFFFF0017):
        for n in Packet(key).nibbles():
            await drv.send_symbol(SYMBOL_WIRES[n])
        req = cocotb.start_soon(edge_cycle(dut.aer_out__req_n, dut, rising=False))
        await ReadOnly()
        start = now(dut)                      # the EOP goes out after this edge
        await Timer(1, "ps")
        await drv.send_symbol(EOP_WIRES)
        rx.append(await req - start)
        await Timer(1, "us")
    tx_cycles, rx_cycles = max(tx), max(rx)
    loop = paths.build_dir("report", "link", "throughput.json")
    throughput = json.loads(loop.read_text()) if loop.exists() else None
    record_latency("aer_spinn", max(tx_cycles, rx_cycles), PAPER_CYCLES,
                   f"the slower direction, far end acking at once; out: {TX_DEF}; "
                   f"in: {RX_DEF}",
                   tx_cycles=tx_cycles, rx_cycles=rx_cycles, tx_definition=TX_DEF,
                   rx_definition=RX_DEF, throughput=throughput)
    logging.getLogger(__name__).info(f"link delay: out {tx} in {rx}")
    assert tx_cycles <= PAPER_CYCLES and rx_cycles <= PAPER_CYCLES



@pytest.mark.report
def test_aer_spinn():
    clk_hz = Config().clk_hz
    Simulation(AerSpinn(clk_hz, key_base=KEY_BASE), "aer_spinn", clk_hz=clk_hz,
               params={"seed": 51}).run("npod.testbench.test_aer_spinn")


@pytest.mark.parametrize("kwargs, error, message", [
    ({"key_base": -1}, ValueError, "key base must be a 32-bit unsigned integer, not -1"),
    ({"key_base": 1 << 32}, ValueError, "not 4294967296"),
    ({"key_base": True}, ValueError, "not True"),
    ({"tx_timeout_s": 0}, ValueError, "clock and timeout must be positive"),
    ({"rx_timeout_s": "10us"}, TypeError, "timeout_s must be a number, not '10us'"),
    ({"synchronise": None}, TypeError, "synchronise must be True or False, not None"),
])
def test_wrong_arguments_say_what_was_given(kwargs, error, message):
    with pytest.raises(error, match=re.escape(message)):
        AerSpinn(48e6, **kwargs)
