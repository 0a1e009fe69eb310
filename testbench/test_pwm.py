"""PWM generator block: widths and frame exact to the cycle at the pins, commands at the
frame boundary, no pulse cut short or doubled, reset mid-frame, delay.

Configuration: 48 MHz clock, 50 Hz frame (960 000 cycles), the default calibration.
"""

import random

import cocotb
from cocotb.triggers import ReadOnly, RisingEdge, Timer

from npod.hdl.servo import Action, PWMBlock
from npod.testbench.harness import Bench, config, record_latency
from npod.testbench.pwmbfm import PulseMonitor
from npod.testbench.tbutil import now, reset, settle, wait_cycles

PAPER_CYCLES = 91
DEFINITION = ("action enable sampled (the clock edge at which it is high) to the channel's "
              "new command latched in the PWM block (`command`); the pin follows at the "
              "next frame boundary")
N = 12


def block():
    return PWMBlock(clk_hz=48e6, frame_hz=50.0)


MODEL = block()                     # the same widths, computed in Python for the checks
MODEL._MustUse__silence = True      # never elaborated: only its width table is used
F = MODEL.frame_cycles


def width(ch, action):
    return MODEL.widths[ch][action]


def pins(dut):
    return [getattr(dut, f"pwm__{i}") for i in range(N)]


def command(dut, ch):
    return Action((int(dut.command.value) >> (2 * ch)) & 3)


async def pulse(dut, bits):
    """One-cycle enable pulse with the given 24-bit vector."""
    await settle(dut)
    dut.enables.value = bits
    await wait_cycles(dut, 1)
    dut.enables.value = 0


async def frame_start(dut):
    """Wait for the first cycle of a frame; return its edge number."""
    await RisingEdge(dut.frame)
    await ReadOnly()
    return now(dut)


@cocotb.test()
async def home_after_reset_exact_frame_and_widths(dut):
    mon = PulseMonitor(dut, pins(dut))
    await reset(dut)
    await Timer(3 * 20 + 5, "ms")
    for ch in range(N):
        assert mon.widths(ch)[:3] == [width(ch, Action.HOME)] * 3, f"channel {ch}"
        assert mon.periods(ch)[:2] == [F, F], f"channel {ch} frame"
        assert command(dut, ch) == Action.HOME


@cocotb.test()
async def every_action_at_the_next_frame(dut):
    mon = PulseMonitor(dut, pins(dut))
    await reset(dut)
    rng = random.Random(config()["seed"])
    expected = [Action.HOME] * N
    for step in range(4):
        await frame_start(dut)
        # Mid-pulse for every channel (the calibration's shortest width is longer).
        assert min(min(w.values()) for w in MODEL.widths) > 50_000
        await wait_cycles(dut, rng.randint(1, 50_000))
        bits = 0
        old = list(expected)
        for ch in range(N):
            act = rng.choice([Action.FW, Action.BW]) if step < 3 else Action.FW
            if step == 1 and ch % 3 == 0:
                continue                                   # some keep their command
            bits |= 1 << (ch if act == Action.FW else N + ch)
            expected[ch] = act
        mon.clear()
        await pulse(dut, bits)
        await Timer(45, "ms")                              # this frame and two more
        for ch in range(N):
            w = mon.widths(ch)
            assert w[0] == width(ch, old[ch]), (ch, step, w)
            assert command(dut, ch) == expected[ch]
            # The pulse in progress when the command came kept its old width, then the
            # new one: never a pulse of any other length.
            assert w[1:3] == [width(ch, expected[ch])] * 2, (ch, step, w)
            assert all(p == F for p in mon.periods(ch)), (ch, mon.periods(ch))


@cocotb.test()
async def command_in_last_cycle_of_frame_counts(dut):
    mon = PulseMonitor(dut, pins(dut))
    await reset(dut)
    await frame_start(dut)
    mon.clear()
    await wait_cycles(dut, F - 1)
    await pulse(dut, 1 << 0)               # sampled at the frame boundary's edge
    await Timer(21, "ms")
    assert mon.widths(0)[:2] == [width(0, Action.HOME), width(0, Action.FW)]


@cocotb.test()
async def fw_and_bw_together_keep_the_command(dut):
    await reset(dut)
    await pulse(dut, 1 << (N + 4))          # channel 4 backward
    await pulse(dut, (1 << 4) | (1 << (N + 4)))
    await wait_cycles(dut, 2)
    await ReadOnly()
    assert command(dut, 4) == Action.BW


@cocotb.test()
async def last_command_in_a_frame_wins(dut):
    mon = PulseMonitor(dut, pins(dut))
    await reset(dut)
    await frame_start(dut)
    mon.clear()
    await pulse(dut, 1 << 7)
    await wait_cycles(dut, 1000)
    await pulse(dut, 1 << (N + 7))
    await Timer(45, "ms")
    assert mon.widths(7)[:3] == [width(7, Action.HOME)] + [width(7, Action.BW)] * 2


@cocotb.test()
async def reset_mid_frame_restarts_at_home(dut):
    mon = PulseMonitor(dut, pins(dut))
    await reset(dut)
    await pulse(dut, (1 << 12) - 1)          # everything forward
    await Timer(45, "ms")
    await frame_start(dut)
    await wait_cycles(dut, 30_000)           # in the middle of every pulse
    mon.clear()
    await reset(dut)
    await ReadOnly()
    assert all(int(p.value) == 0 for p in pins(dut)), "reset must drive the pins low"
    await Timer(45, "ms")
    for ch in range(N):
        assert command(dut, ch) == Action.HOME
        done = mon.widths(ch)
        # The pulse reset interrupted is the only short one; after it, home widths.
        assert done[-2:] == [width(ch, Action.HOME)] * 2, (ch, done)


@cocotb.test()
async def delay_enable_to_command(dut):
    await reset(dut)
    worst = 0
    for ch in range(N):
        for act, bit in ((Action.FW, ch), (Action.BW, N + ch)):
            await settle(dut)
            raised = now(dut)                 # the enable rises after this edge
            dut.enables.value = 1 << bit
            while command(dut, ch) != act:
                await dut.command.value_change
                await ReadOnly()
            worst = max(worst, now(dut) - raised)
            await settle(dut)
            dut.enables.value = 0
    record_latency("pwm", worst, PAPER_CYCLES, DEFINITION)
    assert worst <= PAPER_CYCLES


def test_pwm():
    Bench(block(), "pwm", params={"seed": 13}).run("npod.testbench.test_pwm")
