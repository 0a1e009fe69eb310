"""The NeuroPod top: button presses leave as packets, packets move servos, status, and
the FPGA's own share of the button-to-servo path.

Configuration: 48 MHz clock, 5 ms debounce, 50 Hz frame (the robot's), gait base 0x10 and
key base 0xABC00000 (non-zero, so the test sees both applied).
"""

import random

import cocotb
from amaranth import Module
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out
from cocotb.triggers import ReadOnly, Timer

from npod.hdl.servo import Action
from npod.hdl.spinnlink import Link
from npod.hdl.top import Config, NeuroPod
from npod.testbench.harness import Bench, record_latency
from npod.testbench.pwmbfm import PulseMonitor
from npod.testbench.spinnbfm import LinkDriver, LinkMonitor, Packet
from npod.testbench.tbutil import now, reset, settle

CONFIG = Config(clk_hz=48e6, gait_base=0x10, key_base=0xABC00000)
PAPER_CYCLES = 166
DEFINITION = ("the debounced button press (the edge at which the selector accepts it) to "
              "the new command latched in the PWM block for the servo SpiNNaker answered "
              "with; the far end acks every symbol at once and answers the gait packet at "
              "once with one servo packet")


class Probe(wiring.Component):
    """The top with a few internal signals brought out, for measuring; nothing else."""

    def __init__(self, cfg):
        self.top = NeuroPod(cfg)
        super().__init__({
            "up": In(1), "down": In(1), "leds": Out(2), "status_leds": Out(2),
            "tx": Out(Link), "rx": In(Link), "pwm": Out(1).array(12),
            "status": Out(self.top.status.shape()),
            "probe_buttons": Out(2), "probe_command": Out(data.ArrayLayout(Action, 12)),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.top = top = self.top
        m.d.comb += [top.up.eq(self.up), top.down.eq(self.down)]
        wiring.connect(m, wiring.flipped(self.rx), top.rx)
        wiring.connect(m, top.tx, wiring.flipped(self.tx))
        m.d.comb += [self.leds.eq(top.leds), self.status_leds.eq(top.status_leds),
                     self.status.eq(top.status),
                     self.probe_buttons.eq(top.selector.buttons),
                     self.probe_command.eq(top.pwm_block.command)]
        m.d.comb += [self.pwm[i].eq(top.pwm[i]) for i in range(12)]
        return m


def command(dut, ch):
    return Action((int(dut.probe_command.value) >> (2 * ch)) & 3)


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
    mon = LinkMonitor(dut.tx__data, dut.tx__ack, **kw)
    drv = LinkDriver(dut.rx__data, dut.rx__ack)
    return mon, drv


@cocotb.test()
async def button_presses_leave_as_packets(dut):
    mon, drv = ends(dut, delay_ps=300_000)
    await reset(dut)
    plan = [("down", None), ("up", 0), ("up", 1), ("up", 2), ("up", None), ("down", 1),
            ("down", 0), ("down", None)]
    expected = []
    for pin, gait in plan:
        await press(dut, pin)
        if gait is not None:
            expected.append(Packet(CONFIG.key_base | (CONFIG.gait_base + gait)))
        assert mon.got() == expected, (pin, gait, mon.got())
        if gait is not None:
            assert int(dut.leds.value) == gait
    assert int(dut.leds.value) == 0 and mon.errors == []


@cocotb.test()
async def every_address_moves_its_servo(dut):
    mon, drv = ends(dut)
    pins = [getattr(dut, f"pwm__{i}") for i in range(12)]
    pulses = PulseMonitor(dut, pins)
    await reset(dut)
    top = NeuroPod(CONFIG)
    top._MustUse__silence = True
    widths = top.pwm_block.widths
    for action, base in ((Action.FW, 0), (Action.BW, 12)):
        for a in range(base, base + 12):
            await drv.send(Packet(0x00FE0000 | a))   # high key bits are SpiNNaker's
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
            assert pulses.widths(ch)[-2:] == [widths[ch][action]] * 2, (ch, action)
    # Unknown addresses move nothing and light the decoder's LED.
    for a in (24, 25, 0x1234):
        await drv.send(Packet(a))
    await Timer(2, "us")
    await ReadOnly()
    assert all(command(dut, c) == Action.BW for c in range(12))
    assert (int(dut.status_leds.value) >> 1) & 1 == 1
    assert (int(dut.status.value) >> 35) & 0xff == 3, "decoder error count"


@cocotb.test()
async def link_errors_light_the_status_led(dut):
    mon, drv = ends(dut)
    await reset(dut)
    await ReadOnly()
    assert int(dut.status_leds.value) == 0
    await Timer(1, "ns")
    await drv.send(Packet(3, header=Packet(3).header_byte() ^ 1))
    await Timer(1, "us")
    await ReadOnly()
    assert int(dut.status_leds.value) & 1 == 1
    assert command(dut, 3) == Action.HOME, "a packet with bad parity moved a servo"


@cocotb.test()
async def delay_button_to_servo_command(dut):
    answer = 5                                      # SpiNNaker answers with servo 5, FW
    mon, drv = ends(dut, on_packet=lambda p: cocotb.start_soon(drv.send(Packet(answer))))
    await reset(dut)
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
    dut._log.info(f"button to servo command: {cycles} cycles")
    assert cycles <= PAPER_CYCLES, f"top takes {cycles} cycles; paper {PAPER_CYCLES}"


def test_top():
    Bench(Probe(CONFIG), "top", params={"seed": 61}).run("npod.testbench.test_top")
