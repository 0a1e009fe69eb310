# amaranth: UnusedElaboratable=no
"""2-of-7 link transmitter against the SpiNNaker-side monitor.

Configurations: the robot's 48 MHz clock and 100 MHz (the timeout is a time: it must
not change), ack timeout 100 us (the default).
"""

import random
import re

import cocotb
import pytest
from cocotb.triggers import ReadOnly, Timer, with_timeout
from npod.flow.verilator import Simulation, config
from npod.hdl import spinnlink
from npod.hdl.spinnlink import Transmitter
from npod.hdl.top import Config
from npod.testbench.bfm.spinnlink import (
    LinkBus,
    LinkSink,
    Packet,
    jitter,
    random_packet,
)
from npod.testbench.bfm.stream import StreamSource
from npod.testbench.cycles import reset, settle

ROBOT_HZ = Config().clk_hz


def monitor(dut, **kw):
    return LinkSink(LinkBus.from_prefix(dut, "link"), **kw)


def source(dut):
    return StreamSource.on(dut, "packets")


@cocotb.test()
async def random_packets_with_jittery_acks(dut):
    rng = random.Random(config()["seed"])
    mon = monitor(dut, delay_ps=jitter(rng, 0, 3_000_000))
    src = source(dut)
    await reset(dut)
    sent = [random_packet(rng) for _ in range(250)]
    sent += [Packet(0), Packet(0xffffffff, 0xffffffff), Packet(0x12345678, 0)]
    for p in sent:
        await src.send(p.to_stream())
    await mon.wait_packets(len(sent))
    assert mon.drain() == sent
    assert mon.errors == [] and mon.illegal == []
    assert set(mon.symbol_counts) == set(range(16)) | {"EOP"}, "not every symbol was sent"
    await ReadOnly()
    assert int(dut.timeouts.value) == 0


@cocotb.test()
async def acks_from_zero_to_several_microseconds(dut):
    for delay in (0, 1, 20_000, 1_000_000, 5_000_000):
        mon = monitor(dut, delay_ps=delay)
        src = source(dut)
        await reset(dut)
        sent = [Packet(0xABCD0000 | delay & 0xffff), Packet(0x55, 0xAA)]
        for p in sent:
            await src.send(p.to_stream())
        await mon.wait_packets(2)
        assert mon.drain() == sent, delay
        mon.kill()
        src.kill()


@cocotb.test()
async def missing_acks_flag_a_timeout_and_recover(dut):
    """The recovery policy (docs/spec.md §5.5): an overdue ack is counted, taken as it
    is, and answered with an EOP; while the far end stays silent, a filler symbol and
    an EOP alternate, one per timeout; the first ack resumes the transmitter, which
    ends the far end's packet with an EOP and sends the packet again."""
    mon = monitor(dut)
    src = source(dut)
    await reset(dut)
    mon.pause()                                  # SpiNNaker unplugged
    await src.send(Packet(0xC0FFEE, 7).to_stream())
    await Timer(50, "us")
    await ReadOnly()
    assert int(dut.timeout.value) == 0 and int(dut.timeouts.value) == 0, \
        "flagged before the timeout"
    wires = int(dut.link__data.value)
    await Timer(60, "us")
    await ReadOnly()
    assert int(dut.timeouts.value) == 1
    assert int(dut.link__data.value) == wires ^ spinnlink.EOP, "no recovery EOP"
    await Timer(100, "us")
    await ReadOnly()
    assert int(dut.timeouts.value) == 2, "the recovery EOP's ack is overdue too"
    assert int(dut.link__data.value) == wires ^ spinnlink.EOP ^ spinnlink.CODE[0], \
        "no filler after the overdue EOP"
    await Timer(100, "us")
    await ReadOnly()
    assert int(dut.timeouts.value) == 3
    assert int(dut.link__data.value) == wires ^ spinnlink.CODE[0], "no EOP after the filler"
    await settle(dut)
    mon.resume()                                 # plugged back in
    await src.wait()
    await mon.wait_packets(2)
    assert mon.drain() == [Packet(0xC0FFEE, 7)]
    assert len(mon.errors) == 1, mon.errors      # the packet begun before the pause
    await ReadOnly()
    assert int(dut.timeout.value) == 0


@cocotb.test()
async def reset_mid_packet_resynchronises_the_far_end(dut):
    mon = monitor(dut, delay_ps=1_000_000)
    src = source(dut)
    await reset(dut)
    await src.send(Packet(0x11111111, 0x22222222).to_stream())
    await Timer(6, "us")                         # a few symbols out
    assert 0 < sum(mon.symbol_counts.values()) < 19
    await reset(dut)
    await src.send(Packet(0x600DF00D).to_stream())
    await mon.wait_packets(2)
    assert mon.illegal == [], "the reset put an illegal transition on the wires"
    assert len(mon.errors) == 1 and mon.errors[0].startswith("framing"), mon.errors
    assert mon.drain() == [Packet(0x600DF00D)]


# -- issue 10: one test per defect (each failed on the code before the fix) -------------


async def symbols_out(mon, n, timeout_us=100):
    """Wait until the far end has seen ``n`` symbols (fail after ``timeout_us``)."""
    for _ in range(timeout_us * 10):
        if sum(mon.symbol_counts.values()) >= n:
            return
        await Timer(100, "ns")
    raise AssertionError(f"the transmitter sent fewer than {n} symbols in {timeout_us} us")


@cocotb.test()
async def defect4_a_lost_ack_is_recovered(dut):
    """A lost ack: after the timeout the transmitter sends an EOP (the far end drops the
    partial packet) and the packet again; the next packets follow."""
    mon = monitor(dut, delay_ps=200_000)
    src = source(dut)
    await reset(dut)
    sent = [Packet(0xA5A5A5A5, 0x5A5A5A5A), Packet(0x12345678), Packet(0x9ABCDEF0)]
    await src.send(sent[0].to_stream())
    await symbols_out(mon, 5)
    mon.drop_next_ack()
    for p in sent[1:]:
        await src.send(p.to_stream())
    await with_timeout(mon.wait_packets(4), 200, "us")     # timeout 100 us + the packets
    assert mon.drain() == sent
    assert len(mon.errors) == 1 and mon.errors[0].startswith("framing"), mon.errors
    await ReadOnly()
    assert int(dut.timeouts.value) == 1 and int(dut.timeout.value) == 0


@cocotb.test()
async def defect4_a_reset_frees_a_waiting_transmitter(dut):
    """A reset while the transmitter waits for a lost ack frees it at once: it sends an
    EOP (the far end drops the partial packet), then the next packet, long before the
    ack timeout."""
    mon = monitor(dut, delay_ps=200_000)
    src = source(dut)
    await reset(dut)
    await src.send(Packet(0x0F0F0F0F).to_stream())
    await symbols_out(mon, 4)
    mon.drop_next_ack()
    await Timer(10, "us")                        # waiting for the lost ack
    await reset(dut)
    await src.send(Packet(0x600DF00D).to_stream())
    await with_timeout(mon.wait_packets(2), 40, "us")      # well before the 100 us timeout
    assert mon.drain() == [Packet(0x600DF00D)]
    assert len(mon.errors) == 1 and mon.errors[0].startswith("framing"), mon.errors


@cocotb.test()
async def ready_transition_is_not_an_ack(dut):
    """A far end that makes a ready transition (after its reset) whenever it likes --
    before the first symbol, or just after it -- is not taken for a symbol's ack; one
    that makes none needs nothing."""
    period = config()["period_ps"]
    for offset in (None, 0, 1, 2, 3, 50):
        mon = monitor(dut, delay_ps=2_000_000)   # its real acks come 2 us after a symbol
        src = source(dut)
        await reset(dut)
        await Timer(1, "us")
        await settle(dut)
        await src.send(Packet(0x13579BDF).to_stream())
        if offset is not None:
            if offset:
                await Timer(offset * period, "ps")
            await mon.extra_ack()                # the ready transition
        await with_timeout(mon.wait_packets(1), 100, "us")
        assert mon.drain() == [Packet(0x13579BDF)] and mon.errors == [], (offset, mon.errors)
        if offset is None or offset < 2:
            await ReadOnly()
            assert int(dut.timeouts.value) == 0, offset
            await Timer(1, "ns")
        mon.kill()
        src.kill()
        await Timer(10, "us")


@pytest.mark.parametrize("clk_hz", [ROBOT_HZ, 100e6])
def test_link_tx(clk_hz):
    name = "link_tx" if clk_hz == ROBOT_HZ else f"link_tx_{clk_hz / 1e6:g}mhz"
    Simulation(Transmitter(clk_hz), name, clk_hz=clk_hz, params={"seed": 21}).run(
        "npod.testbench.test_link_tx")


@pytest.mark.parametrize("block", ["Transmitter", "Receiver"])
@pytest.mark.parametrize("args, error, message", [
    ((0,), ValueError, "clock and timeout must be positive, not 0 Hz and"),
    ((48e6, 0), ValueError, "not 48000000.0 Hz and 0 s"),
    ((48e6, -1e-6), ValueError, "and -1e-06 s"),
    (("fast",), TypeError, "clk_hz must be a number, not 'fast'"),
    ((48e6, "1 ms"), TypeError, "timeout_s must be a number, not '1 ms'"),
])
def test_wrong_arguments_say_what_was_given(block, args, error, message):
    with pytest.raises(error, match=re.escape(message)):
        getattr(spinnlink, block)(*args)
