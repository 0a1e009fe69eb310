"""2-of-7 link transmitter against the SpiNNaker-side monitor.

Configuration: 48 MHz clock, ack timeout 100 us (the default).
"""

import random

import cocotb
from cocotb.triggers import ReadOnly, Timer

from npod.hdl.spinnlink import Transmitter
from npod.testbench.harness import Bench, config
from npod.testbench.linkutil import to_stream
from npod.testbench.spinnbfm import LinkMonitor, Packet, jitter, random_packet
from npod.testbench.tbutil import reset, settle, stream_send


def monitor(dut, **kw):
    return LinkMonitor(dut.link__data, dut.link__ack, **kw)


@cocotb.test()
async def random_packets_with_jittery_acks(dut):
    rng = random.Random(config()["seed"])
    mon = monitor(dut, delay_ps=jitter(rng, 0, 3_000_000))
    await reset(dut)
    sent = [random_packet(rng) for _ in range(250)]
    sent += [Packet(0), Packet(0xffffffff, 0xffffffff), Packet(0x12345678, 0)]
    for p in sent:
        await stream_send(dut, "packets", to_stream(p))
    await mon.wait_packets(len(sent))
    assert mon.got() == sent
    assert mon.errors == [] and mon.illegal == []
    assert set(mon.symbols) == set(range(16)) | {"EOP"}, "not every symbol was sent"
    await ReadOnly()
    assert int(dut.timeouts.value) == 0


@cocotb.test()
async def acks_from_zero_to_several_microseconds(dut):
    for delay in (0, 1, 20_000, 1_000_000, 5_000_000):
        mon = monitor(dut, delay_ps=delay)
        await reset(dut)
        sent = [Packet(0xABCD0000 | delay & 0xffff), Packet(0x55, 0xAA)]
        for p in sent:
            await stream_send(dut, "packets", to_stream(p))
        await mon.wait_packets(2)
        assert mon.got() == sent, delay
        mon._task.cancel()


@cocotb.test()
async def missing_acks_flag_a_timeout_and_resume(dut):
    mon = monitor(dut)
    await reset(dut)
    mon.pause()                                  # SpiNNaker unplugged
    task = cocotb.start_soon(stream_send(dut, "packets", to_stream(Packet(0xC0FFEE, 7))))
    await Timer(50, "us")
    await ReadOnly()
    assert int(dut.timeout.value) == 0, "flagged before the timeout"
    wires = int(dut.link__data.value)
    await Timer(100, "us")
    await ReadOnly()
    assert int(dut.timeout.value) == 1 and int(dut.timeouts.value) == 1
    assert int(dut.link__data.value) == wires, "the wires moved without an ack"
    await Timer(300, "us")
    await ReadOnly()
    assert int(dut.timeouts.value) == 1, "one overdue ack is one timeout"
    await settle(dut)
    mon.resume()                                 # plugged back in
    await task
    await mon.wait_packets(1)
    assert mon.got() == [Packet(0xC0FFEE, 7)] and mon.errors == []
    await ReadOnly()
    assert int(dut.timeout.value) == 0


@cocotb.test()
async def reset_mid_packet_resynchronises_the_far_end(dut):
    mon = monitor(dut, delay_ps=1_000_000)
    await reset(dut)
    cocotb.start_soon(stream_send(dut, "packets", to_stream(Packet(0x11111111, 0x22222222))))
    await Timer(6, "us")                         # a few symbols out
    assert 0 < len(mon.symbols) < 19
    await reset(dut)
    await stream_send(dut, "packets", to_stream(Packet(0x600DF00D)))
    await mon.wait_packets(2)
    assert mon.illegal == [], "the reset put an illegal transition on the wires"
    assert len(mon.errors) == 1 and mon.errors[0].startswith("framing"), mon.errors
    assert mon.got() == [Packet(0x600DF00D)]


def test_link_tx():
    Bench(Transmitter(clk_hz=48e6), "link_tx", params={"seed": 21}).run(
        "npod.testbench.test_link_tx")
