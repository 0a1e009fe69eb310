# amaranth: UnusedElaboratable=no
"""The NeuroPod top: button presses leave as packets, packets move servos, status, and
the FPGA's own share of the button-to-servo path.

Configuration: 48 MHz clock, 5 ms debounce, 50 Hz frame (the robot's), gait base 0x10 and
key base 0xABC00000 (non-zero, so the test sees both applied).
"""

import logging
import random
import re

import cocotb
import pytest
from amaranth.lib import data
from cocotb.triggers import First, ReadOnly, Timer
from cocotb.utils import get_sim_time
from npod.flow.report import record_latency
from npod.flow.verilator import Simulation
from npod.hdl.blocks import PAPER
from npod.hdl.calibration import CALIBRATION
from npod.hdl.pwm import Action
from npod.hdl.top import Config, NeuroPod, StatusLayout
from npod.testbench.bfm.pwm import PulseMonitor
from npod.testbench.bfm.spinnlink import EOP_WIRES, LinkBus, LinkSink, LinkSource, Packet
from npod.testbench.cycles import now, reset, settle
from npod.testbench.probe import Probe

#: The link as the tests drive it: gait packets as fast as the buttons make them and a
#: refresh every 250 us, so that a test sees many of both in microseconds. The board's
#: pacing (gait_spacing_s, gait_refresh_s: network ticks of wall time) is checked below.
CONFIG = Config(gait_base=0x10, key_base=0xABC00000, gait_spacing_s=0, gait_refresh_s=250e-6)
PAPER_CYCLES = PAPER["top"]["cycles"]
DEFINITION = ("the debounced button press (the edge at which the selector accepts it) to "
              "the new command latched in the PWM block for the servo SpiNNaker answered "
              "with; the far end acks every symbol at once and answers the gait packet at "
              "once with one servo packet")


def probed(cfg):
    """The top with the two internal signals the delay is measured between."""
    return Probe(NeuroPod(cfg), probes={"probe_buttons": lambda top: top.selector.buttons,
                                        "probe_command": lambda top: top.pwm_block.command})


def width(ch, action):
    """The calibration's width in cycles, converted here (the oracle)."""
    joint = CALIBRATION[ch]
    us = {Action.HOME: joint.home_us, Action.FW: joint.fw_us, Action.BW: joint.bw_us}[action]
    return round(us * CONFIG.clk_hz / 1e6)


def command(dut, ch):
    return data.ArrayLayout(Action, 12).from_bits(int(dut.probe_command.value))[ch]


async def press(dut, pin, hold_ms=7):
    rng = random.Random(now(dut))
    for _ in range(12):                           # bounce for ~1.5 ms
        getattr(dut, pin).value = rng.randint(0, 1)
        await Timer(rng.randint(20, 250), "us")
    getattr(dut, pin).value = 1
    await Timer(hold_ms, "ms")
    getattr(dut, pin).value = 0
    await Timer(7, "ms")


def ends(dut, **kw):
    mon = LinkSink(LinkBus.from_prefix(dut, "tx"), **kw)
    drv = LinkSource(LinkBus.from_prefix(dut, "rx"))
    return mon, drv


async def reset_and_ready(dut, drv):
    """Reset, and wait for the receiver's ready transition (docs/spec.md §5.3)."""
    ready = cocotb.start_soon(drv.wait_ready())
    await reset(dut)
    await ready
    await Timer(100, "ns")        # a far end reacts through its synchroniser


def status(dut):
    return StatusLayout.from_bits(int(dut.status.value))


def with_header(key, bits):
    """A 40-bit packet with header bits 7:2 = ``bits`` and the parity bit made right."""
    ones = bin(key).count("1") + bin(bits).count("1")
    return Packet(key, header=bits | (0 if ones % 2 else 1))


def collapse(packets):
    """The packets with repeats in a row merged (the gait refresh repeats the gait)."""
    return [p for i, p in enumerate(packets) if i == 0 or p != packets[i - 1]]


@cocotb.test()
async def button_presses_leave_as_packets(dut):
    mon, drv = ends(dut, delay_ps=300_000)
    await reset(dut)
    plan = [("down", None), ("up", 0), ("up", 1), ("up", 2), ("up", None), ("down", 1),
            ("down", 0), ("down", None)]
    gait_packet = lambda g: Packet(CONFIG.key_base | (CONFIG.gait_base + g))
    expected, got = [], []
    for pin, gait in plan:
        await press(dut, pin)
        if gait is not None:
            expected.append(gait_packet(gait))
        got += mon.drain()
        assert collapse(got) == expected, (pin, gait, got)
        if expected:
            assert got[-1] == gait_packet(int(dut.leds.value)), "the refresh sent another gait"
        else:
            assert got == [], "a packet before the first gait was chosen"
    assert int(dut.leds.value) == 0 and mon.errors == []


@cocotb.test()
async def every_address_moves_its_servo(dut):
    mon, drv = ends(dut)
    pulses = PulseMonitor.on(dut)
    await reset_and_ready(dut, drv)
    for action, base in ((Action.FW, 0), (Action.BW, 12)):
        for a in range(base, base + 12):
            await drv.send_now(Packet(CONFIG.rx_key_base | a))
            await Timer(2, "us")
            await ReadOnly()
            assert command(dut, a - base) == action, f"address {a}"
            assert all(command(dut, c) == (action if c <= a - base else
                                           (Action.FW if action == Action.BW else Action.HOME))
                       for c in range(12)), f"address {a} moved another servo"
            await settle(dut)
        pulses.clear()
        await Timer(45, "ms")
        for ch in range(12):
            assert pulses.widths(ch)[-2:] == [width(ch, action)] * 2, (ch, action)
    # Unknown addresses inside the key filter move nothing and light the decoder's LED.
    for a in (24, 25, 31):
        await drv.send_now(Packet(CONFIG.rx_key_base | a))
    await Timer(2, "us")
    await ReadOnly()
    assert all(command(dut, c) == Action.BW for c in range(12))
    assert (int(dut.status_leds.value) >> 1) & 1 == 1
    status = StatusLayout.from_bits(int(dut.status.value))
    assert int(status.decoder_errors) == 3, "decoder error count"


@cocotb.test()
async def link_errors_light_the_status_led(dut):
    mon, drv = ends(dut)
    await reset_and_ready(dut, drv)
    await ReadOnly()
    assert int(dut.status_leds.value) == 0
    await Timer(1, "ns")
    await drv.send_now(Packet(3, header=Packet(3).header_byte() ^ 1))
    await Timer(1, "us")
    await ReadOnly()
    assert int(dut.status_leds.value) & 1 == 1
    assert command(dut, 3) == Action.HOME, "a packet with bad parity moved a servo"


@cocotb.test()
async def delay_button_to_servo_command(dut):
    answer = 5                                      # SpiNNaker answers with servo 5, FW
    mon, drv = ends(dut, on_packet=lambda p: drv.send_nowait(Packet(answer)))
    await reset_and_ready(dut, drv)
    accepted = []

    async def watch():
        while True:
            await dut.probe_buttons.value_change
            await ReadOnly()
            if int(dut.probe_buttons.value) & 1:
                accepted.append(now(dut))
                return

    cocotb.start_soon(watch())
    latched = []

    async def watch_cmd():
        while command(dut, answer) != Action.FW:
            await dut.probe_command.value_change
            await ReadOnly()
        latched.append(now(dut))

    cocotb.start_soon(watch_cmd())
    await press(dut, "up")
    assert accepted and latched, "no press or no servo command seen"
    cycles = latched[0] - accepted[0]
    record_latency("top", cycles, PAPER_CYCLES, DEFINITION)
    logging.getLogger(__name__).info(f"button to servo command: {cycles} cycles")
    assert cycles <= PAPER_CYCLES, f"top takes {cycles} cycles; paper {PAPER_CYCLES}"



# -- issue 10: one test per defect (each failed on the code before the fix) -------------


def counters_say(dut):
    """What the status LEDs must show, from the counters of ``status`` (the oracle): the
    link's overdue ack or any link counter not zero; any decoder error."""
    s = status(dut)
    link = s.link
    counted = any(int(getattr(link, f)) for f in
                  ("timeouts", "parity", "framing", "symbol", "header", "filtered"))
    return (int(link.timeout) or counted) | (int(s.decoder_errors) != 0) << 1


async def watch_leds(dut, seen):
    """At every change of ``status`` or the LEDs, check the LEDs against the counters;
    collect the LED values seen in ``seen``."""
    while True:
        await First(dut.status.value_change, dut.status_leds.value_change)
        await ReadOnly()
        leds = int(dut.status_leds.value)
        assert leds == counters_say(dut), (now(dut), leds, status(dut))
        seen.add(leds)


@cocotb.test()
async def the_status_leds_show_what_the_counters_show(dut):
    """The LEDs are sticky flags of their own (so that the board's design, which shows
    no counter, needs none); they must light exactly when a counter leaves zero, each
    path alone: an unknown address, a bad packet, an overdue ack."""
    mon, drv = ends(dut)
    seen = set()
    cocotb.start_soon(watch_leds(dut, seen))

    async def leds_after(packet):
        await drv.send_now(packet)
        await Timer(2, "us")
        await ReadOnly()
        return int(dut.status_leds.value)

    async def reset_dark():
        await reset_and_ready(dut, drv)
        await ReadOnly()
        assert int(dut.status_leds.value) == 0
        await Timer(1, "ns")

    await reset_and_ready(dut, drv)
    assert await leds_after(Packet(CONFIG.rx_key_base | 24)) == 0b10
    await reset_dark()
    assert await leds_after(Packet(3, header=Packet(3).header_byte() ^ 1)) == 0b01
    await reset_dark()
    mon.drop_next_ack()
    await press(dut, "up")
    await ReadOnly()
    link = status(dut).link
    assert int(link.timeouts) >= 1, "no ack was overdue (no test)"
    assert (int(link.parity), int(link.framing), int(link.symbol)) == (0, 0, 0), link
    assert int(dut.status_leds.value) == 0b01
    assert {0b01, 0b10} <= seen, seen


async def commands_after(dut, drv, packets):
    for p in packets:
        await drv.send_now(p)
    await Timer(2, "us")
    await ReadOnly()
    return [command(dut, c) for c in range(12)]


@cocotb.test()
async def defect2_early_eop_leaves_no_phantom_command(dut):
    """An EOP after nibble 8 of a 72-bit packet (sent, or a 100 ns glitch on the two EOP
    wires) leaves a 10-nibble tail with odd parity; its key is outside the filter."""
    mon, drv = ends(dut)
    await reset_and_ready(dut, drv)
    # Tail = nibbles 8..17: header key[31:24] = 0 (multicast, no payload), key 0x00AB0003.
    packet = Packet(0x00123456, 0x00AB0003)
    tail = Packet.from_nibbles(packet.nibbles()[8:])
    assert tail == Packet(0x00AB0003), "the test's packet has no valid-looking tail"
    nib = packet.nibbles()
    await drv.send_raw(nib[:8], extra=[EOP_WIRES], eop=False)        # an early EOP
    await drv.send_raw(nib[8:])
    await drv.send_raw(nib[:8], eop=False)
    await drv.glitch(EOP_WIRES, 100_000)                              # 100 ns glitch
    await Timer(1, "us")
    await drv.send_raw(nib[8:])
    await Timer(2, "us")
    await ReadOnly()
    assert all(command(dut, c) == Action.HOME for c in range(12)), "a phantom command"
    assert int(status(dut).link.filtered) == 2
    await Timer(1, "ns")
    assert (await commands_after(dut, drv, [Packet(3)]))[3] == Action.FW, "link is stuck"


@cocotb.test()
async def defect6_only_normal_multicast_packets_are_taken(dut):
    """Point-to-point, nearest-neighbour, fixed-route and emergency-routed packets are
    dropped and counted; timestamp bits (3:2) are accepted (a router may stamp them)."""
    mon, drv = ends(dut)
    await reset_and_ready(dut, drv)
    dropped = [with_header(a, h) for a, h in
               ((0, 0b01 << 6), (1, 0b10 << 6), (2, 0b11 << 6), (3, 0b01 << 4), (4, 0b10 << 4),
                (5, 0b11 << 4))]
    taken = [with_header(a, t << 2) for a, t in ((6, 1), (7, 2), (8, 3))]
    got = await commands_after(dut, drv, dropped + taken)
    assert got == [Action.HOME] * 6 + [Action.FW] * 3 + [Action.HOME] * 3, got
    assert int(status(dut).link.header) == 6
    assert int(dut.status_leds.value) & 1 == 1


@cocotb.test()
async def defect7_keys_outside_the_filter_are_dropped(dut):
    """A key is taken only when key & rx_key_mask == rx_key_base, as key & ~mask."""
    mon, drv = ends(dut)
    await reset_and_ready(dut, drv)
    assert (CONFIG.rx_key_base, CONFIG.rx_key_mask) == (0, 0xFFFFFFE0)
    outside = [Packet(0x00FE0003), Packet(0x80000004), Packet(0x00000025), Packet(0x10006)]
    got = await commands_after(dut, drv, outside)
    assert got == [Action.HOME] * 12, got
    assert int(status(dut).link.filtered) == 4
    await Timer(1, "ns")
    got = await commands_after(dut, drv, [Packet(3), Packet(4)])
    assert got[3] == got[4] == Action.FW
    assert int(status(dut).link.filtered) == 4 and int(status(dut).decoder_errors) == 0


async def fault_in_gait_packet(dut, mon, pin, fault):
    """Press ``pin``; when the new gait's packet is 4 symbols out, inject ``fault``; return
    the time (us) from the fault's end until the far end has a good packet of the LEDs'
    gait."""
    old = int(dut.leds.value)
    presser = cocotb.start_soon(press(dut, pin))
    while int(dut.leds.value) == old:
        await Timer(100, "ns")
    before = sum(mon.symbol_counts.values())
    mon.drain()
    for _ in range(1000):
        if sum(mon.symbol_counts.values()) >= before + 4:
            break
        await Timer(100, "ns")
    else:
        raise AssertionError("the gait packet did not leave")
    errors = len(mon.errors)
    await fault()
    end = get_sim_time("us")
    gait = Packet(CONFIG.key_base | (CONFIG.gait_base + int(dut.leds.value)))
    while True:
        got = await mon.recv(timeout_ps=2_000_000_000)
        if got.packet == gait:
            break
    recovery = got.time_ps / 1e6 - end
    await presser
    return recovery, mon.errors[errors:]


@cocotb.test()
async def defect5_the_newest_gait_reaches_spinnaker(dut):
    """After an ack glitch, a duplicate ack or a far-end reset in the gait packet, the
    far end holds the LEDs' gait within 1 ms (resend and refresh, docs/spec.md §5.5)."""
    mon, drv = ends(dut, delay_ps=1_000_000)     # a slow far end: 1 us per ack
    await reset(dut)
    await press(dut, "up")                       # walk
    recoveries = {}
    for name, pin, fault in (("far-end reset", "up", lambda: mon.reset_far_end()),
                             ("ack glitch", "up", lambda: mon.glitch_ack(60_000)),
                             ("duplicate ack", "down", lambda: mon.extra_ack()),
                             ("lost ack", "down", lambda: settle_then(mon.drop_next_ack))):
        recoveries[name] = await fault_in_gait_packet(dut, mon, pin, fault)
        await Timer(1, "ms")
    dut._log.info(f"gait recovery after a fault (us), and the far "
                                     f"end's errors: {recoveries}")
    assert recoveries["far-end reset"][1], "the reset did not cost the gait packet (no test)"
    assert max(r for r, _ in recoveries.values()) < 1000, recoveries


async def settle_then(action):
    action()


@pytest.mark.report
def test_top():
    Simulation(probed(CONFIG), "top", clk_hz=CONFIG.clk_hz, params={"seed": 61}).run(
        "npod.testbench.test_top")


def test_the_board_paces_gait_packets_by_its_network_tick():
    """The defaults: gait packets more than one network tick of wall time apart, and the
    refresh no sooner than two ticks after a gait's start (snn/README.md: a repeated
    spike of the running gait is a no-op from then on)."""
    from npod.spinnaker import keys
    top = NeuroPod(Config())
    tick_cycles = keys.TICK_S * Config().clk_hz
    assert top.aer_out.spacing_cycles > tick_cycles
    assert top.refresh_cycles >= 2 * tick_cycles


@pytest.mark.parametrize("config, error, message", [
    ("48e6", TypeError, "config must be a top.Config, not '48e6'"),
    (Config(clk_hz=-1.0), ValueError, "clock frequency must be positive, not -1.0"),
    (Config(gait_base=0x10000), ValueError, "AER base address must be an integer"),
    (Config(key_base=-5), ValueError, "key base must be a 32-bit unsigned integer, not -5"),
    (Config(frame_hz=5000.0), ValueError, "does not fit in a 200.0 us frame"),
])
def test_wrong_configuration_says_what_was_given(config, error, message):
    with pytest.raises(error, match=re.escape(message)):
        NeuroPod(config)
