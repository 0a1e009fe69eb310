# amaranth: UnusedElaboratable=no
"""The shared slow time base (hdl/prescaler.py), measured cycle by cycle in Amaranth's
simulator.

Configuration: a 1 MHz clock (a cycle is a microsecond) and times of tens to hundreds
of cycles, so that every phase between an input and the time base can be tried. The
expected figures are worked out here from the documented rules (README, "Gait
selector"; ``prescaler``): the period T is an eighth of the shortest time, rounded down
to whole cycles; each time is rounded up to whole T, then holds as at least that long
and at most T longer.
"""

import re

import pytest
from amaranth import ClockDomain, Module
from amaranth.sim import Simulator
from npod.hdl.prescaler import Prescaler, StrobeCounter

CLK = 1e6
#: The button synchroniser's stages (cdc.FFSynchronizer): the debouncer sees a pin
#: change this many cycles after it.
SYNC = 2


def simulate(dut, bench, *background):
    """Run ``bench`` against ``dut`` on a 1 MHz ``sync`` clock (declared here, so that a
    purely combinational block runs too), with ``background`` processes."""
    m = Module()
    m.domains.sync = ClockDomain()
    m.submodules.dut = dut
    sim = Simulator(m)
    sim.add_clock(1 / CLK)
    for process in background:
        sim.add_process(process)
    sim.add_testbench(bench)
    sim.run()


async def wait(ctx, cycles):
    if cycles:
        await ctx.tick().repeat(cycles)


async def until(ctx, condition, limit):
    """Ticks until ``condition()`` holds after a tick; their number."""
    for k in range(1, limit + 1):
        await ctx.tick()
        if condition():
            return k
    raise AssertionError(f"not within {limit} cycles")


async def to_strobe(ctx, strobe, limit=10_000):
    """Ticks until ``strobe`` is high; the next tick is the strobe's edge."""
    for _ in range(limit):
        if ctx.get(strobe):
            return
        await ctx.tick()
    raise AssertionError("no strobe")


@pytest.mark.parametrize("period", [1, 2, 7])
def test_prescaler_strobes_once_every_period(period):
    dut = Prescaler(period)
    seen = []

    async def bench(ctx):
        for k in range(5 * period + 1):
            if ctx.get(dut.strobe):
                seen.append(k)
            await ctx.tick()

    simulate(dut, bench)
    assert seen == [period * i for i in range(6)]


@pytest.mark.parametrize("n", [1, 2, 5, 8, 9])
def test_strobe_counter_ends_at_the_nth_strobe_and_restarts(n):
    dut = StrobeCounter(n)
    lasts, dones = [], []

    async def bench(ctx):
        assert ctx.get(dut.done) == 1, "done after a reset"
        ctx.set(dut.restart, 1)
        await ctx.tick()
        ctx.set(dut.restart, 0)
        for k in range(3 * n + 6):
            ctx.set(dut.strobe, k % 2)          # a strobe every second cycle
            if ctx.get(dut.last):
                lasts.append(k)
            dones.append(ctx.get(dut.done))
            await ctx.tick()

    simulate(dut, bench)
    # Strobes at k = 1, 3, 5, ...: the n-th at 2n - 1, held done from then on.
    assert lasts == [2 * n - 1]
    assert dones == [0] * (2 * n) + [1] * (n + 6)


@pytest.mark.parametrize("make, message", [
    (lambda: Prescaler(0), "a time base's period must be a whole number of cycles >= 1, "
                           "not 0"),
    (lambda: Prescaler(2.5), "not 2.5"),
    (lambda: StrobeCounter(0), "a strobe count must be a whole number >= 1, not 0"),
])
def test_wrong_time_bases_say_what_was_given(make, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        make()
