"""Gait selector: debounce, saturating counter, new_mode strobe, LEDs, delay.

Configuration: 48 MHz clock, 5 ms debounce (the defaults, i.e. the real robot's).
"""

import random

import cocotb
from cocotb.triggers import FallingEdge, ReadOnly, RisingEdge, Timer

from npod.hdl.selector import GaitSelector
from npod.testbench.harness import Bench, config, record_latency
from npod.testbench.tbutil import now, reset, settle, wait_cycles

PAPER_CYCLES = 1
DEFINITION = ("debounced press (the clock edge at which `buttons` shows the button "
              "pressed) to the `new_mode` strobe (the edge at which it rises)")


class Strobes:
    """Counts `new_mode` pulses and checks each is exactly one cycle long."""

    def __init__(self, dut):
        self.dut, self.count, self.cycles = dut, 0, []
        cocotb.start_soon(self._watch())

    async def _watch(self):
        while True:
            await RisingEdge(self.dut.new_mode)
            await ReadOnly()
            start = now(self.dut)
            self.count += 1
            self.cycles.append(start)
            await FallingEdge(self.dut.new_mode)
            await ReadOnly()
            assert now(self.dut) - start == 1, "new_mode lasted more than one cycle"


async def bounce(dut, pin, level, rng, bounce_us=2000):
    """Drive `pin` to `level` the way a tactile switch does: chatter, then steady."""
    t = 0.0
    while t < bounce_us:
        step = rng.uniform(5, 300)
        getattr(dut, pin).value = rng.randint(0, 1)
        await Timer(round(step * 1e6), "ps")
        t += step
    getattr(dut, pin).value = level


async def press(dut, pin, rng, hold_ms=8, rest_ms=8):
    await bounce(dut, pin, 1, rng)
    await Timer(hold_ms, "ms")
    await bounce(dut, pin, 0, rng)
    await Timer(rest_ms, "ms")


def gait(dut):
    return int(dut.gait.value)


async def start(dut):
    await reset(dut)
    return Strobes(dut), random.Random(config()["seed"])


HOME = 3


@cocotb.test()
async def resets_to_home(dut):
    await reset(dut)
    await wait_cycles(dut, 10)
    await ReadOnly()
    assert gait(dut) == HOME and int(dut.leds.value) == HOME
    assert int(dut.new_mode.value) == 0


@cocotb.test()
async def bouncing_presses_step_once_each_and_saturate(dut):
    strobes, rng = await start(dut)
    await press(dut, "down", rng)
    assert gait(dut) == HOME and strobes.count == 0, "down at home must do nothing"
    seen = []
    for _ in range(4):
        await press(dut, "up", rng)
        seen.append((gait(dut), int(dut.leds.value)))
    assert seen == [(0, 0), (1, 1), (2, 2), (2, 2)], seen
    assert strobes.count == 3, "up at run must not strobe new_mode"
    for _ in range(3):
        await press(dut, "down", rng)
    assert gait(dut) == 0
    assert strobes.count == 5, "down at walk must not strobe new_mode"


@cocotb.test()
async def short_glitch_is_ignored(dut):
    strobes, rng = await start(dut)
    dut.up.value = 1
    await Timer(4, "ms")          # shorter than the 5 ms debounce time
    dut.up.value = 0
    await Timer(10, "ms")
    assert gait(dut) == HOME and strobes.count == 0


@cocotb.test()
async def both_buttons_together_cancel(dut):
    strobes, rng = await start(dut)
    await press(dut, "up", rng)
    await press(dut, "up", rng)
    assert gait(dut) == 1 and strobes.count == 2
    strobes.count = 1
    await settle(dut)
    dut.up.value = 1
    dut.down.value = 1
    await Timer(8, "ms")
    dut.up.value = 0
    dut.down.value = 0
    await Timer(8, "ms")
    assert gait(dut) == 1 and strobes.count == 1
    # One held (its own press counts), then the other pressed: that press counts too.
    dut.down.value = 1
    await Timer(8, "ms")
    assert gait(dut) == 0 and strobes.count == 2
    await press(dut, "up", rng)
    dut.down.value = 0
    await Timer(8, "ms")
    assert gait(dut) == 1 and strobes.count == 3


@cocotb.test()
async def reset_mid_press_returns_home(dut):
    strobes, rng = await start(dut)
    await press(dut, "up", rng)
    dut.up.value = 1
    await Timer(3, "ms")          # debounce under way
    await reset(dut)
    await Timer(1, "ms")          # still held, but the debounce restarted
    assert gait(dut) == HOME and strobes.count == 1
    await Timer(6, "ms")          # the held button now counts as a new press
    assert gait(dut) == 0 and strobes.count == 2
    dut.up.value = 0


@cocotb.test()
async def delay_debounced_press_to_new_mode(dut):
    strobes, rng = await start(dut)
    pressed_at = []

    async def watch_buttons():
        while True:
            await dut.buttons.value_change
            await ReadOnly()
            if int(dut.buttons.value) & 1:
                pressed_at.append(now(dut))
                return

    cocotb.start_soon(watch_buttons())
    await press(dut, "up", rng)
    assert len(pressed_at) == 1 and len(strobes.cycles) == 1
    cycles = strobes.cycles[0] - pressed_at[0]
    record_latency("selector", cycles, PAPER_CYCLES, DEFINITION)
    assert 0 <= cycles <= PAPER_CYCLES, f"selector takes {cycles} cycles; paper {PAPER_CYCLES}"


def test_selector():
    Bench(GaitSelector(clk_hz=48e6), "selector", params={"seed": 7}).run(
        "npod.testbench.test_selector")
