"""The slow time base: one counter that strobes every T cycles, shared by the slow timers.

The debouncers (5 ms), the gait spacing (125 ms) and the gait refresh (0.5 s) do not need
cycle precision. Instead of a long counter each, they count the strobes of one
:class:`Prescaler`: the top makes one, and a block built alone makes its own.

Decisions (README, "Gait selector" and "The newest gait always reaches SpiNNaker"):

* **T** (``period``) is an eighth of the shortest of the times that share it, rounded down
  to whole cycles, and at least one cycle (then the strobe is high in every cycle and
  the timers count cycles). With the board's defaults that is 5 ms / 8 = 625 us, 30,000
  cycles at 48 MHz. An eighth keeps every time's rounding below 1/8 of it while its
  counter stays a few bits wide.
* A time is first turned into cycles, rounded up (:func:`cycles`), then into strobes,
  rounded up to whole T (:func:`strobes`): every "at least" of a timer holds for the time
  given; a time that is not a whole number of T waits up to T - 1 cycles longer.
* A timer that starts at an arbitrary cycle (a button's level changing, a request going
  out) cannot know how far the next strobe is: it counts one strobe more than its time
  holds, so that it ends between the time and the time + T after its start. Each timer's
  docstring states its bounds in cycles.
"""

import math

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["STEPS", "Prescaler", "StrobeCounter", "check_clock", "check_time", "check_period", "cycles", "period",
           "strobes"]

#: The period of the time base is the shortest of its times divided by this.
STEPS = 8


def check_clock(clk_hz):
    """Refuse a clock frequency that is not a positive number (a one-line error)."""
    if isinstance(clk_hz, bool) or not isinstance(clk_hz, (int, float)):
        raise TypeError(f"clk_hz must be a number, not {clk_hz!r}")
    if not clk_hz > 0:
        raise ValueError(f"clock frequency must be positive, not {clk_hz!r}")
    return clk_hz


def check_time(name, value, what):
    """Refuse a time (``name``, for the type error; ``what``, for the value error) that is
    not a positive number of seconds."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a number, not {value!r}")
    if not value > 0:
        raise ValueError(f"{what} must be positive, not {value!r}")
    return value


def cycles(clk_hz, seconds):
    """``seconds`` in clock cycles, rounded up (at least one cycle). A millionth of a cycle
    is forgiven, so that floating-point noise (5 ms * 48 MHz = 240000.00000000003) does
    not add a cycle."""
    return max(1, math.ceil(seconds * clk_hz - 1e-6))


def period(clk_hz, *seconds):
    """The time base's period T in cycles for timers of ``seconds`` (``None`` or 0 for a
    timer that is off): an eighth of the shortest, rounded down, at least 1."""
    times = [cycles(clk_hz, s) for s in seconds if s]
    if not times:
        return 1
    return max(1, min(times) // STEPS)


def check_period(period, time_cycles=None, what=None):
    """Refuse a period that is not a whole number of cycles >= 1, or (given
    ``time_cycles``) one longer than the time ``what`` it is to measure."""
    if isinstance(period, bool) or not isinstance(period, int) or period < 1:
        raise ValueError(f"a time base's period must be a whole number of cycles >= 1, "
                         f"not {period!r}")
    if time_cycles is not None and period > time_cycles:
        raise ValueError(f"the time base's period ({period} cycles) is longer than {what} "
                         f"({time_cycles} cycles)")
    return period


def strobes(time_cycles, period):
    """How many whole periods ``time_cycles`` needs, rounded up (at least one)."""
    return max(1, -(-time_cycles // period))


class Prescaler(wiring.Component):
    """A one-cycle strobe every ``period`` cycles: in the cycle after a reset, and then
    every ``period`` cycles (high in every cycle for a period of 1, with no counter).

    Parameters
    ----------
    period : int
        The strobe's period in cycles (>= 1).

    Members
    -------
    strobe : Out(1)
        High for one cycle every ``period`` cycles.
    """

    strobe: Out(1)

    def __init__(self, period):
        self.period = check_period(period)
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        if self.period == 1:
            m.d.comb += self.strobe.eq(1)
            return m
        # A StrobeCounter of `period` cycles, restarted by its own end: its carry chain
        # finds the end and the restart is the flip-flops' synchronous set/reset, so the
        # time base costs little logic beyond its flip-flops (a down-counter reloaded
        # through a multiplexer cost 20 LUTs at the board's 30,000 cycles). The cycle
        # after a reset strobes (`first`) and restarts the count with it, so that the
        # strobes fall at 0, period, 2 period, ...
        m.submodules.count = count = StrobeCounter(self.period, hold=False)
        first = Signal(init=1)
        m.d.sync += first.eq(0)
        m.d.comb += [count.strobe.eq(1), count.restart.eq(first | count.last),
                     self.strobe.eq(first | count.last)]
        return m


class StrobeCounter(wiring.Component):
    """Counts ``n`` strobes after a restart.

    A ``k``-bit counter starts at ``2**k - n`` (after a reset, and at ``restart``, which
    wins over a strobe in the same cycle) and counts strobes; the ``n``-th carries out of
    it. Restart and reset share the flip-flops' synchronous set/reset and the carry
    chain finds the end, so a long count costs little logic beyond its flip-flops.

    Parameters
    ----------
    n : int
        Strobes to count (>= 1).
    hold : bool
        Whether to stop after the ``n``-th strobe and say so on ``done`` (default). Without
        it the count goes on and wraps: for a user that always restarts it then.

    Members
    -------
    strobe : In(1)
        The time base's strobe.
    restart : In(1)
        Start counting again from the next cycle.
    last : Out(1)
        High in the cycle of the ``n``-th strobe since the restart (combinational).
    done : Out(1)
        Only with ``hold``: high from the cycle after the ``n``-th strobe until the next
        restart, and after a reset; no strobe is counted while it is high.
    """

    def __init__(self, n, hold=True):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"a strobe count must be a whole number >= 1, not {n!r}")
        self.n = n
        self.hold = bool(hold)
        members = {"strobe": In(1), "restart": In(1), "last": Out(1)}
        if self.hold:
            members["done"] = Out(1)
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        k = max(1, (self.n - 1).bit_length())
        counting = Module()
        low = Signal(k, init=(1 << k) - self.n)
        step = Signal(k + 1)                       # step[k]: the carry out of the n-th
        counting.d.comb += step.eq(low + 1)
        counted = self.strobe & ~self.done if self.hold else self.strobe
        with counting.If(counted):
            counting.d.sync += low.eq(step)
        m.submodules.counting = ResetInserter(self.restart)(counting)
        m.d.comb += self.last.eq(counted & step[k])
        if self.hold:
            done = Signal(init=1)
            with m.If(self.restart):
                m.d.sync += done.eq(0)
            with m.Elif(self.last):
                m.d.sync += done.eq(1)
            m.d.comb += self.done.eq(done)
        return m
