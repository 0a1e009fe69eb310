# amaranth: UnusedElaboratable=no
"""The shared slow time base (hdl/prescaler.py) and the bounds of the three timers that
count its strobes -- debounce, gait spacing, gait refresh -- measured cycle by cycle in
Amaranth's simulator.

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
from npod.hdl.aer import Sender
from npod.hdl.prescaler import Prescaler, StrobeCounter
from npod.hdl.selector import GaitSelector
from npod.hdl.top import Config, NeuroPod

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


# -- the debounce -----------------------------------------------------------------------

@pytest.mark.parametrize("debounce_us, period, rounded", [
    (64, 8, 64),    # a whole number of periods: T = 64 / 8
    (60, 7, 63),    # not: T = 60 / 8 rounded down, 60 rounded up to 9 periods
])
def test_debounce_accepts_after_at_least_its_time_and_at_most_a_period_more(
        debounce_us, period, rounded):
    """Press and release at every phase of the time base: the debounced level follows
    the synchronised one rounded + 1 .. rounded + T cycles after it settled, and both
    ends are reached."""
    dut = GaitSelector(CLK, debounce_s=debounce_us * 1e-6)
    assert dut.time_base.period == period
    delays = {"press": [], "release": []}

    async def bench(ctx):
        await wait(ctx, 5)
        for phase in range(2 * period):
            for edge, level in (("press", 1), ("release", 0)):
                await to_strobe(ctx, dut.time_base.strobe)
                await wait(ctx, phase)
                ctx.set(dut.up, level)
                delays[edge].append(await until(
                    ctx, lambda: (ctx.get(dut.buttons) & 1) == level, 4 * rounded))

    simulate(dut, bench)
    for edge, got in delays.items():
        assert min(got) >= SYNC + debounce_us + 1, (edge, got)      # at least debounce_s
        assert sorted(set(got)) == list(range(SYNC + rounded + 1,
                                              SYNC + rounded + period + 1)), (edge, got)


def test_a_bounce_restarts_the_debounce():
    """A one-cycle dropout at any point before the acceptance restarts the count: the
    level is accepted only once it has held the whole time again after the dropout."""
    D, T = 64, 8
    dut = GaitSelector(CLK, debounce_s=D * 1e-6)
    after = []

    async def bench(ctx):
        for drop_at in (1, D // 2, D - 1, D + SYNC - 1):
            await wait(ctx, 3 * D)           # released and accepted as released
            assert (ctx.get(dut.buttons) & 1) == 0
            ctx.set(dut.up, 1)
            await wait(ctx, drop_at)
            assert (ctx.get(dut.buttons) & 1) == 0
            ctx.set(dut.up, 0)
            await ctx.tick()
            ctx.set(dut.up, 1)
            after.append(await until(ctx, lambda: ctx.get(dut.buttons) & 1, 4 * D))
            ctx.set(dut.up, 0)

    simulate(dut, bench)
    assert all(SYNC + D + 1 <= k <= SYNC + D + T for k in after), after


# -- the gait spacing -------------------------------------------------------------------

@pytest.mark.parametrize("spacing_us, period, rounded", [(64, 8, 64), (60, 7, 63)])
def test_spacing_keeps_requests_at_least_its_time_and_at_most_a_period_more_apart(
        spacing_us, period, rounded):
    """A second gait change just after a request waits; the two requests start
    rounded + 1 .. rounded + T cycles apart, both ends reached over every phase."""
    dut = Sender(synchronise=False, clk_hz=CLK, spacing_s=spacing_us * 1e-6)
    assert dut.time_base.period == period
    gaps = []

    async def pulse(ctx, gait):
        ctx.set(dut.gait, gait)
        ctx.set(dut.new_mode, 1)
        await ctx.tick()
        ctx.set(dut.new_mode, 0)

    async def far_end(ctx):                        # acks at once: ack_n follows req_n
        async for _, _, req_n in ctx.tick().sample(dut.aer.req_n):
            ctx.set(dut.aer.ack_n, req_n)

    async def bench(ctx):
        await wait(ctx, 3 * rounded)
        for phase in range(2 * period):
            await to_strobe(ctx, dut.time_base.strobe)
            await wait(ctx, phase)
            await pulse(ctx, 1)                    # starts at once (bus free, spaced)
            assert ctx.get(dut.aer.req_n) == 0
            await pulse(ctx, 2)                    # waits for the spacing
            gap = 1 + await until(ctx, lambda: ctx.get(dut.aer.req_n) == 0 and
                                  ctx.get(dut.aer.data) == 2, 4 * rounded)
            gaps.append(gap)
            await wait(ctx, 3 * rounded)

    simulate(dut, bench, far_end)
    assert len(gaps) == 2 * period
    assert min(gaps) >= spacing_us + 1, gaps
    assert sorted(set(gaps)) == list(range(rounded + 1, rounded + period + 1)), gaps


# -- the gait refresh -------------------------------------------------------------------

def test_refresh_first_comes_a_period_after_a_change_then_every_period():
    """The top, with a 64 us debounce (T = 8 cycles) and a 400 us refresh: nothing at
    home; after a gait change the first refresh within R + 1 .. R + T cycles, the next
    ones exactly R apart; a new change restarts the period."""
    R, T = 400, 8
    top = NeuroPod(Config(clk_hz=CLK, debounce_s=64e-6, gait_spacing_s=0,
                          gait_refresh_s=R * 1e-6, frame_hz=400.0))
    assert top.time_base.period == T
    events = []                                    # (cycle, "change" or "refresh")

    async def bench(ctx):
        for k in range(7 * R):
            if k == 3 * R // 2:
                ctx.set(top.up, 1)                 # walk
            if k == 3 * R // 2 + 200:
                ctx.set(top.up, 0)
            if k == 3 * R // 2 + 3 * R + 150:
                ctx.set(top.up, 1)                 # trot, between two refreshes
            if ctx.get(top.aer_out.new_mode):
                events.append((k, "change" if ctx.get(top.selector.new_mode) else "refresh"))
            await ctx.tick()

    simulate(top, bench)
    kinds = [kind for _, kind in events]
    assert kinds == ["change", "refresh", "refresh", "refresh", "change", "refresh"], events
    t = [k for k, _ in events]
    assert t[0] > 3 * R // 2, "nothing is sent at home"
    assert R + 1 <= t[1] - t[0] <= R + T, events
    assert t[2] - t[1] == R and t[3] - t[2] == R, events
    assert R + 1 <= t[5] - t[4] <= R + T, events


def test_the_board_time_base_is_an_eighth_of_its_debounce():
    """At the defaults T = 5 ms / 8 = 30,000 cycles of 48 MHz; the debounce is 8 of them,
    the spacing 125 ms / 625 us = 200, the refresh 0.5 s / 625 us = 800."""
    top = NeuroPod(Config())
    assert top.time_base.period == 30_000
    assert top.selector.debounce_strobes == 8
    assert top.aer_out.spacing_strobes == 200
    assert top.refresh_strobes == 800
    # The shortest time sets T: a 250 us refresh (the link tests') makes it 1,500 cycles.
    assert NeuroPod(Config(gait_refresh_s=250e-6)).time_base.period == 1_500


@pytest.mark.parametrize("make, message", [
    (lambda: Prescaler(0), "a time base's period must be a whole number of cycles >= 1, "
                           "not 0"),
    (lambda: Prescaler(2.5), "not 2.5"),
    (lambda: StrobeCounter(0), "a strobe count must be a whole number >= 1, not 0"),
    (lambda: GaitSelector(CLK, debounce_s=64e-6, strobe_period=65),
     "the time base's period (65 cycles) is longer than the debounce time (64 cycles)"),
    (lambda: Sender(clk_hz=CLK, spacing_s=10e-6, strobe_period=11),
     "the time base's period (11 cycles) is longer than the spacing (10 cycles)"),
    (lambda: Sender(clk_hz=CLK, spacing_s=10e-6, strobe_period=True), "not True"),
])
def test_wrong_time_bases_say_what_was_given(make, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        make()


def test_a_shared_strobe_is_a_port():
    """A block given a shared time base has a ``strobe`` input and no time base of its
    own; built alone it has its own and no such port."""
    alone, shared = GaitSelector(CLK), GaitSelector(CLK, strobe_period=100)
    assert "strobe" not in alone.signature.members and alone.time_base is not None
    assert "strobe" in shared.signature.members and shared.time_base is None
