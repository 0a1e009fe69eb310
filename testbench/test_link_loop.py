"""A transmitter looped back into a receiver: every packet through, and the throughput.

Configuration: 48 MHz clock; the two ends share the clock but each still synchronises
the other's wires, as across a cable.
"""

import json
import random

import cocotb
from amaranth import Module
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out
from cocotb.triggers import Timer

from npod.hdl.spinnlink import PacketLayout, Receiver, Transmitter
from npod.testbench.harness import BUILD, Bench, config
from npod.testbench.linkutil import PacketSink, to_stream
from npod.testbench.spinnbfm import random_packet
from npod.testbench.tbutil import reset, stream_send


class LinkLoop(wiring.Component):
    tx_in: In(stream.Signature(PacketLayout))
    rx_out: Out(stream.Signature(PacketLayout))

    def elaborate(self, platform):
        m = Module()
        m.submodules.tx = tx = Transmitter()
        m.submodules.rx = rx = Receiver()
        wiring.connect(m, tx.link, rx.link)
        wiring.connect(m, wiring.flipped(self.tx_in), tx.packets)
        wiring.connect(m, rx.packets, wiring.flipped(self.rx_out))
        return m


@cocotb.test()
async def loopback_round_trip_and_throughput(dut):
    rng = random.Random(config()["seed"])
    dut.rx_out__ready.value = 1
    sink = PacketSink(dut, "rx_out")
    await reset(dut)
    sent = [random_packet(rng, payload_share=0.0) for _ in range(200)]
    start = None
    for p in sent:
        edge = await stream_send(dut, "tx_in", to_stream(p))
        start = edge if start is None else start
    while len(sink.got) < len(sent):
        await Timer(1, "us")
    assert sink.got == sent
    cycles = sink.edges[-1] - start
    per_packet = cycles / (len(sent) - 1)
    clk = config()["clk_hz"]
    out = BUILD / "report" / "link"
    out.mkdir(parents=True, exist_ok=True)
    result = {"packets": len(sent), "cycles": cycles,
              "cycles_per_40bit_packet": round(per_packet, 2),
              "packets_per_s": round(clk / per_packet),
              "symbols_per_s": round(11 * clk / per_packet),
              "clk_hz": clk, "setup": "transmitter looped into receiver, both synchronising"}
    (out / "throughput.json").write_text(json.dumps(result, indent=2) + "\n")
    dut._log.info(f"loopback throughput: {result}")


@cocotb.test()
async def loopback_72bit_packets(dut):
    rng = random.Random(config()["seed"] + 1)
    dut.rx_out__ready.value = 1
    sink = PacketSink(dut, "rx_out")
    await reset(dut)
    sent = [random_packet(rng, payload_share=1.0) for _ in range(100)]
    for p in sent:
        await stream_send(dut, "tx_in", to_stream(p))
    while len(sink.got) < len(sent):
        await Timer(1, "us")
    assert sink.got == sent


def test_link_loop():
    Bench(LinkLoop(), "link_loop", params={"seed": 41}).run("npod.testbench.test_link_loop")
