# amaranth: UnusedElaboratable=no
"""CPG pattern selector: two push buttons choose the gait, two LEDs show it.

Ref: Gutierrez-Galan et al. 2020, section 3.1 ("CPG pattern selector"); docs/spec.md §1.

A block built alone makes its own time base (``prescaler.Prescaler``) when it is made,
so that a test bench can probe it; one that is made and never used is not worth a
warning (hence the linter option on this file's first line).
"""

from amaranth import *
from amaranth.lib import cdc, enum, wiring
from amaranth.lib.wiring import In, Out

from . import prescaler

__all__ = ["Gait", "Debouncer", "GaitSelector"]


class Gait(enum.Enum, shape=2):
    """Gait codes, as sent to SpiNNaker and shown on the LEDs in binary.

    ``HOME`` (both LEDs lit) is the state after reset, before any gait was chosen: the
    robot stands at home and nothing has been sent. It is never sent.
    """
    WALK = 0
    TROT = 1
    RUN = 2
    HOME = 3


class Debouncer(wiring.Component):
    """Synchronise an asynchronous, bouncing switch and accept only a steady level.

    The input passes a 2-flop synchroniser; the output takes the synchronised level once
    it has differed from the output in every cycle for ``strobes`` + 1 strobes of the
    time base (``prescaler.Prescaler``, period T cycles). Any cycle in which the
    synchronised input agrees with the output again restarts the count, so a bounce
    still restarts it. The first strobe may come at once or T - 1 cycles later, hence
    one strobe more: with the level settled (synchronised) from cycle c on, the output
    shows it from cycle c + d, ``strobes * T + 1 <= d <= strobes * T + T``. The counter
    counts only while the input disagrees with the output, so a switch at rest costs no
    toggling (which keeps simulation fast).

    Parameters
    ----------
    strobes : int
        Whole periods T the input must stay steady for (>= 1).

    Members
    -------
    i : In(1)
        The raw switch level (asynchronous).
    strobe : In(1)
        The time base: high for one cycle every T cycles.
    o : Out(1)
        The debounced level.
    accept : Out(1)
        High in the one cycle in which the debouncer decides that the level changed;
        ``o`` shows the new level from the next cycle.
    """

    i: In(1)
    strobe: In(1)
    o: Out(1)
    accept: Out(1)

    def __init__(self, strobes):
        if isinstance(strobes, bool) or not isinstance(strobes, int) or strobes < 1:
            raise ValueError(f"debounce strobes must be a positive integer, not {strobes!r}")
        self._strobes = strobes
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        synced = Signal()
        m.submodules.sync = cdc.FFSynchronizer(self.i, synced)
        m.submodules.steady = steady = prescaler.StrobeCounter(self._strobes + 1,
                                                                 hold=False)
        # Restarted by a cycle that agrees with the output and at the acceptance itself
        # (the count does not hold; the next level starts from zero).
        m.d.comb += [steady.strobe.eq(self.strobe),
                     steady.restart.eq((synced == self.o) | steady.last),
                     self.accept.eq((synced != self.o) & steady.last)]
        with m.If(self.accept):
            m.d.sync += self.o.eq(synced)
        return m


class GaitSelector(wiring.Component):
    """Up and down buttons step a gait counter 0..2 (walk, trot, run).

    Decisions (README, "Gait selector"):

    * After reset the robot is at home (``gait`` = ``HOME``, both LEDs lit) and nothing
      has been sent: the network on SpiNNaker stays idle until told a gait. The first
      ``up`` chooses walk; ``down`` at home does nothing. The robot cannot be sent home
      again (the network has no such command): reset does that.
    * Saturating: ``up`` at run and ``down`` at walk change nothing (a robot that wraps
      from run to walk on one more press would surprise its user).
    * A press that changes nothing gives no ``new_mode``; so does pressing both buttons
      in the same cycle (they cancel). Pressing one while the other is held works.
    * Buttons act on press, not on release.

    Parameters
    ----------
    clk_hz : float
        Clock frequency (the board's is ``top.Config.clk_hz``, 48 MHz).
    debounce_s : float
        How long a button must be steady before it counts (default 5 ms, which covers
        the bounce of common tactile switches; a parameter for other switches). A level
        is accepted only after it has been steady for at least ``debounce_s``: with D =
        ``debounce_s`` in cycles rounded up to whole periods T of the time base, ``buttons``
        shows it D + 1 to D + T cycles after the synchronised level settled (5.00002 to
        5.625 ms at the defaults); any cycle in which the button reads the old level
        again restarts the wait.
    active_low : bool
        Whether a pressed button reads 0 (default: pressed reads 1).
    strobe_period : int or None
        ``None`` (default): the selector makes its own time base, of period T =
        ``debounce_s`` / 8 (``prescaler.period``). An int T: the selector takes the strobe
        of a shared time base of that period on its ``strobe`` port (the top's); T must
        not be longer than the debounce time.

    Members
    -------
    up, down : In(1)
        Raw button levels, asynchronous and bouncing.
    strobe : In(1)
        Only with ``strobe_period``: high for one cycle every ``strobe_period`` cycles.
    buttons : Out(2)
        Debounced levels (bit 0 up, bit 1 down), pressed = 1.
    gait : Out(Gait)
        The selected gait (``HOME`` after reset).
    new_mode : Out(1)
        High for one cycle whenever ``gait`` changes.
    leds : Out(2)
        The gait in binary, for the two gait LEDs.
    """

    def __init__(self, clk_hz, debounce_s=5e-3, active_low=False, strobe_period=None):
        prescaler.check_clock(clk_hz)
        prescaler.check_time("debounce_s", debounce_s, "debounce time")
        self.clk_hz = clk_hz
        self.debounce_s = debounce_s
        self.debounce_cycles = prescaler.cycles(clk_hz, debounce_s)
        self.own_time_base = strobe_period is None
        if self.own_time_base:
            strobe_period = prescaler.period(clk_hz, debounce_s)
        prescaler.check_period(strobe_period, self.debounce_cycles, "the debounce time")
        self.strobe_period = strobe_period
        #: The selector's own time base (``None`` when it takes a shared one).
        self.time_base = prescaler.Prescaler(strobe_period) if self.own_time_base else None
        self.debounce_strobes = prescaler.strobes(self.debounce_cycles, strobe_period)
        self.active_low = active_low
        members = {"up": In(1), "down": In(1)}
        if not self.own_time_base:
            members["strobe"] = In(1)
        members.update({"buttons": Out(2), "gait": Out(Gait, init=Gait.HOME),
                        "new_mode": Out(1), "leds": Out(2)})
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        if self.own_time_base:
            m.submodules.time_base = self.time_base
            strobe = self.time_base.strobe
        else:
            strobe = self.strobe
        m.submodules.db_up = db_up = Debouncer(self.debounce_strobes)
        m.submodules.db_down = db_down = Debouncer(self.debounce_strobes)
        m.d.comb += [db_up.strobe.eq(strobe), db_down.strobe.eq(strobe)]
        if self.active_low:
            m.d.comb += [db_up.i.eq(~self.up), db_down.i.eq(~self.down)]
        else:
            m.d.comb += [db_up.i.eq(self.up), db_down.i.eq(self.down)]
        m.d.comb += self.buttons.eq(Cat(db_up.o, db_down.o))

        # A press is the debouncer accepting a new level of 1; it is acted on in the
        # same edge at which the debounced level rises (delay 0 from `buttons`).
        press_up = db_up.accept & ~db_up.o
        press_down = db_down.accept & ~db_down.o
        m.d.sync += self.new_mode.eq(0)
        with m.If(press_up & ~press_down & (self.gait != Gait.RUN)):
            # 2-bit wrap: HOME (3) + 1 is WALK (0).
            m.d.sync += [self.gait.eq(self.gait.as_value() + 1), self.new_mode.eq(1)]
        with m.Elif(press_down & ~press_up & (self.gait != Gait.WALK) &
                    (self.gait != Gait.HOME)):
            m.d.sync += [self.gait.eq(self.gait.as_value() - 1), self.new_mode.eq(1)]
        m.d.comb += self.leds.eq(self.gait)
        return m
