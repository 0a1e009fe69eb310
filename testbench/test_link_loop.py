"""A transmitter looped back into a receiver: every packet through, and the throughput.

Configuration: 48 MHz clock; the two ends share the clock but each still synchronises
the other's wires, as across a cable.
"""

import json
import logging
import random

import cocotb
import pytest
from amaranth import Module
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out
from cocotb.triggers import Timer
from npod.flow.verilator import Simulation, config
from npod.hdl.spinnlink import PacketLayout, Receiver, Transmitter
from npod.hdl.top import Config
from npod.testbench.bfm.spinnlink import Packet, random_packet
from npod.testbench.bfm.stream import StreamSink, StreamSource
from npod.testbench.cycles import reset

from npod import paths


class LinkLoop(wiring.Component):
    tx_in: In(stream.Signature(PacketLayout))
    rx_out: Out(stream.Signature(PacketLayout))

    def __init__(self, clk_hz):
        self.clk_hz = clk_hz
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        m.submodules.tx = tx = Transmitter(self.clk_hz)
        m.submodules.rx = rx = Receiver(self.clk_hz)
        wiring.connect(m, tx.link, rx.link)
        wiring.connect(m, wiring.flipped(self.tx_in), tx.packets)
        wiring.connect(m, rx.packets, wiring.flipped(self.rx_out))
        return m


@cocotb.test()
async def loopback_round_trip_and_throughput(dut):
    rng = random.Random(config()["seed"])
    sink = StreamSink.on(dut, "rx_out", ready=1)
    src = StreamSource.on(dut, "tx_in")
    await reset(dut)
    # The receiver's ready transition (3 cycles after reset) must come before the first
    # symbol: one that arrives after it would be taken for its ack, and the two ends would
    # run one symbol out of step (twice as fast, and not the protocol being measured).
    await Timer(1, "us")
    sent = [random_packet(rng, payload_share=0.0) for _ in range(200)]
    for p in sent:
        await src.send(p.to_stream())
    while sink.count() < len(sent):
        await Timer(1, "us")
    got = sink.drain()
    assert [Packet.from_stream(t.payload) for t in got] == sent
    cycles = got[-1].edge - src.edges[0]
    per_packet = cycles / (len(sent) - 1)
    clk = config()["clk_hz"]
    out = paths.build_dir("report", "link")
    out.mkdir(parents=True, exist_ok=True)
    result = {"packets": len(sent), "cycles": cycles,
              "cycles_per_40bit_packet": round(per_packet, 2),
              "packets_per_s": round(clk / per_packet),
              "symbols_per_s": round(11 * clk / per_packet),
              "clk_hz": clk, "setup": "transmitter looped into receiver, both synchronising"}
    (out / "throughput.json").write_text(json.dumps(result, indent=2) + "\n")
    logging.getLogger(__name__).info(f"loopback throughput: {result}")


@cocotb.test()
async def loopback_72bit_packets(dut):
    rng = random.Random(config()["seed"] + 1)
    sink = StreamSink.on(dut, "rx_out", ready=1)
    src = StreamSource.on(dut, "tx_in")
    await reset(dut)
    await Timer(1, "us")
    sent = [random_packet(rng, payload_share=1.0) for _ in range(100)]
    for p in sent:
        await src.send(p.to_stream())
    while sink.count() < len(sent):
        await Timer(1, "us")
    assert [Packet.from_stream(t.payload) for t in sink.drain()] == sent



@pytest.mark.report
def test_link_loop():
    clk_hz = Config().clk_hz
    Simulation(LinkLoop(clk_hz), "link_loop", clk_hz=clk_hz, params={"seed": 41}).run(
        "npod.testbench.test_link_loop")
