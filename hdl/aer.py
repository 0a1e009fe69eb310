# amaranth: UnusedElaboratable=no
"""AER out and AER in: 16-bit address events over a 4-phase REQ/ACK handshake.

Ref: docs/spec.md §6 (the SpiNNaker team's AER bridge): 16-bit data, 4-phase
handshake, REQ and ACK both active low, data stable from REQ asserted until ACK asserted.

The two ends are declared once, from the initiator's side (:data:`Bus`), and flipped at
the receiver. Inside the FPGA events move as :mod:`amaranth.lib.stream` streams; the
asynchronous handshake lives only on these block boundaries, as in the paper.

A :class:`Sender` with a spacing and no shared time base makes its own
(``prescaler.Prescaler``) when it is made, so that a test bench can probe it; one that
is made and never used is not worth a warning (hence the linter option on this file's
first line).
"""

from amaranth import *
from amaranth.lib import cdc, stream, wiring
from amaranth.lib.wiring import In, Out

from . import prescaler

__all__ = ["Bus", "Sender", "Receiver", "EventSender", "check_spacing"]

#: An AER bus seen from the sender: ``req_n`` and ``data`` out, ``ack_n`` in.
Bus = wiring.Signature({
    "req_n": Out(1, init=1),
    "ack_n": In(1, init=1),
    "data": Out(16),
})


def _check_synchronise(synchronise):
    if not isinstance(synchronise, bool):
        raise TypeError(f"synchronise must be True or False, not {synchronise!r}")
    return synchronise


def _synchronised(m, name, i, synchronise, flushed=True):
    """``i`` through a 2-flop synchroniser (or as is, for a same-clock on-chip hop), and
    a flag that is high once the synchroniser can be trusted after a reset.

    The synchroniser is not reset (it carries the far end's state), so for its depth
    after a reset it can still show an ACK from before the reset: a far end that acked
    and released a request the reset withdrew would then look idle, and an ACK still in
    the pipeline would be taken for the next request's. (The formal proof in
    testbench/test_formal.py found this.) Waiting out the pipeline after a reset fixes it
    and costs nothing at other times.
    """
    if not synchronise:
        return i, C(1)
    o = Signal(init=1, name=f"{name}_s")
    m.submodules[f"{name}_sync"] = cdc.FFSynchronizer(i, o, init=1)
    if not flushed:
        return o, C(1)
    flush = Signal(range(3), init=2, name=f"{name}_flush")
    with m.If(flush != 0):
        m.d.sync += flush.eq(flush - 1)
    return o, flush == 0


def check_spacing(spacing_s):
    """Refuse a spacing (:class:`Sender`) that is not a time >= 0 s (a one-line error)."""
    if isinstance(spacing_s, bool) or not isinstance(spacing_s, (int, float)) or \
            not spacing_s >= 0:
        raise ValueError(f"spacing must be a time >= 0 s, not {spacing_s!r}")
    return spacing_s


class Sender(wiring.Component):
    """AER out: sends the selected gait as one AER event per gait change.

    On ``new_mode`` the event ``base + gait`` is sent. While a handshake is in flight a
    further gait change is remembered (one flag, not a queue): when the bus is free, the
    gait then selected -- the newest -- is sent. Intermediate gaits that were overtaken
    are not sent: SpiNNaker only needs to know the gait the user finally chose.

    With ``spacing_s`` two events start at least that long apart; a change in between
    is remembered the same way and the newest gait goes out when the time is up. (On
    SpiNNaker every packet is one spike, and two gait spikes in one network tick add up:
    the top spaces them by more than a tick.) The spacing counts strobes of a time base
    of period T (``prescaler``): with S = ``spacing_s`` in cycles rounded up to whole
    periods T, two requests start S + 1 to S + T cycles apart when the second was
    waiting (125.00002 to 125.625 ms in the top at the defaults).

    The ``ack_n`` input comes from another clock domain and passes a 2-flop synchroniser.
    A new request starts only once ``ack_n`` is seen released, so after a reset in the
    middle of a handshake the far end finishes its half before the next event.

    Parameters
    ----------
    base : int
        AER address of gait 0 (walk); gait g is sent as ``base + g``.
    synchronise : bool
        Pass ``ack_n`` through a 2-flop synchroniser (default). Only a hop between two
        blocks on the same clock, as inside the top module, may turn it off.
    clk_hz, spacing_s : float
        The clock, and the least time from one request to the next (default 0: none;
        then ``clk_hz`` is not needed).
    strobe_period : int or None
        ``None`` (default): with a spacing, the sender makes its own time base, of period
        T = ``spacing_s`` / 8 (``prescaler.period``). An int T: it takes the strobe of a
        shared time base of that period on its ``strobe`` port (the top's); T must not be
        longer than the spacing.

    Members
    -------
    gait : In(2)
        The selected gait (from the selector).
    new_mode : In(1)
        One-cycle strobe: the gait changed.
    strobe : In(1)
        Only with ``strobe_period``: high for one cycle every ``strobe_period`` cycles.
    aer : Out(Bus)
        The AER bus.
    busy : Out(1)
        A handshake is in flight.
    """

    def __init__(self, base=0, synchronise=True, clk_hz=None, spacing_s=0,
                 strobe_period=None):
        if not isinstance(base, int) or not 0 <= base <= 0xffff - 3:
            raise ValueError(f"AER base address must be an integer in 0..0xfffc, not {base!r}")
        self.base = base
        self.synchronise = _check_synchronise(synchronise)
        check_spacing(spacing_s)
        if spacing_s and (isinstance(clk_hz, bool) or not isinstance(clk_hz, (int, float))
                          or not clk_hz > 0):
            raise ValueError(f"a spacing needs the clock: clk_hz must be > 0, not {clk_hz!r}")
        self.spacing_cycles = prescaler.cycles(clk_hz, spacing_s) if spacing_s else 0
        self.own_time_base = strobe_period is None
        if self.own_time_base:
            strobe_period = prescaler.period(clk_hz, spacing_s) if spacing_s else 1
        prescaler.check_period(strobe_period, self.spacing_cycles or None, "the spacing")
        self.strobe_period = strobe_period
        #: The sender's own time base (``None`` without a spacing or with a shared one).
        self.time_base = (prescaler.Prescaler(strobe_period)
                          if self.own_time_base and spacing_s else None)
        self.spacing_strobes = (prescaler.strobes(self.spacing_cycles, strobe_period)
                                if spacing_s else 0)
        members = {"gait": In(2), "new_mode": In(1)}
        if not self.own_time_base:
            members["strobe"] = In(1)
        members.update({"aer": Out(Bus), "busy": Out(1)})
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        ack, trusted = _synchronised(m, "ack", self.aer.ack_n, self.synchronise)

        pending = Signal()                         # a gait change not yet sent
        sent = Signal(2)                           # the gait on the bus
        release = Signal()                         # waiting for ack_n to go high
        m.d.comb += [
            self.aer.data.eq(self.base + sent),
            self.busy.eq(~self.aer.req_n | release),
        ]

        # The spacing: strobes until the next request may start. A request starts at
        # any cycle, and the next strobe may be 1 to T cycles later: the wait counts
        # spacing_strobes + 1 of them, and the request may go in the cycle of the last.
        if self.spacing_strobes:
            if self.time_base is not None:
                m.submodules.time_base = self.time_base
                strobe = self.time_base.strobe
            else:
                strobe = self.strobe
            m.submodules.wait = wait = prescaler.StrobeCounter(self.spacing_strobes + 1)
            m.d.comb += wait.strobe.eq(strobe)
            spaced = wait.done | wait.last
        else:
            wait, spaced = None, C(1)

        with m.If(self.new_mode):
            m.d.sync += pending.eq(1)
        with m.If(self.aer.req_n & ~release):
            # Idle: start when there is something to send and the far end is idle.
            with m.If((self.new_mode | pending) & ack & trusted & spaced):
                m.d.sync += [sent.eq(self.gait), self.aer.req_n.eq(0), pending.eq(0)]
                if wait is not None:
                    m.d.comb += wait.restart.eq(1)
        with m.Elif(~self.aer.req_n):
            with m.If(~ack):                       # acknowledged: withdraw the request
                m.d.sync += [self.aer.req_n.eq(1), release.eq(1)]
        with m.Else():
            with m.If(ack):                        # far end released: bus free
                m.d.sync += release.eq(0)
        return m


class Receiver(wiring.Component):
    """AER in: receives events over the 4-phase handshake and streams them out.

    ``req_n`` passes a 2-flop synchroniser. The data wires are not synchronised: by the
    protocol they are stable from REQ asserted until ACK asserted, and they are read
    only in that window, two cycles after REQ was seen. The event is offered on
    ``events`` (``valid`` for one cycle when the consumer is ready, as the decoder always
    is); ``ack_n`` is asserted in the cycle after the transfer, and released once the
    sender withdraws REQ. A consumer that is not ready holds the sender off.

    After a reset nothing is delivered until REQ has been seen released: a request held
    across the reset is acked and dropped (its sender may have changed the data since
    the ACK it saw before the reset), so a reset can lose the event in flight but never
    invent one.

    Parameters
    ----------
    synchronise : bool
        Pass ``req_n`` through a 2-flop synchroniser (default); see :class:`Sender`.

    Members
    -------
    aer : In(Bus)
        The AER bus (the receiving end).
    events : Out(stream.Signature(16))
        One transfer per received event (``payload`` = AER address).
    """

    aer: In(Bus)
    events: Out(stream.Signature(16))

    def __init__(self, synchronise=True):
        self.synchronise = _check_synchronise(synchronise)
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        req, _ = _synchronised(m, "req", self.aer.req_n, self.synchronise, flushed=False)
        # After a reset, a request may be in flight that this end acked before the reset:
        # its sender may already have changed the data (allowed once ACK is seen), so it
        # must not be delivered again (the formal proof in testbench/test_formal.py found
        # that a reset then invented an event). `armed` says REQ has been seen released
        # since the reset began; it follows REQ through the reset (the synchroniser runs
        # on), so a sender idle during the reset is served at once after it. Until armed,
        # a request is acked and dropped, never delivered.
        armed = Signal(init=1, reset_less=True)    # at power-up the bus is idle
        with m.If(ResetSignal() | ~armed):
            m.d.sync += armed.eq(req)
        m.d.comb += [
            self.events.payload.eq(self.aer.data),
            self.events.valid.eq(armed & ~req & self.aer.ack_n),
        ]
        with m.If(self.events.valid & self.events.ready):
            m.d.sync += self.aer.ack_n.eq(0)
        with m.Elif(~armed & ~req):
            m.d.sync += self.aer.ack_n.eq(0)           # the request in flight: dropped
        with m.Elif(req):
            m.d.sync += self.aer.ack_n.eq(1)
        return m


class EventSender(wiring.Component):
    """Sends a stream of 16-bit events over the 4-phase AER handshake.

    ``ready`` is high while the bus is idle and the far end has released ACK; the event
    is held on ``data`` from REQ asserted until ACK is seen, then REQ is withdrawn.

    Parameters
    ----------
    synchronise : bool
        Pass ``ack_n`` through a 2-flop synchroniser (default); see :class:`Sender`.

    Members
    -------
    events : In(stream.Signature(16))
    aer : Out(Bus)
    """

    events: In(stream.Signature(16))
    aer: Out(Bus)

    def __init__(self, synchronise=True):
        self.synchronise = _check_synchronise(synchronise)
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        ack, trusted = _synchronised(m, "ack", self.aer.ack_n, self.synchronise)
        release = Signal()
        m.d.comb += self.events.ready.eq(self.aer.req_n & ~release & ack & trusted)
        with m.If(self.events.valid & self.events.ready):
            m.d.sync += [self.aer.data.eq(self.events.payload), self.aer.req_n.eq(0)]
        with m.If(~self.aer.req_n & ~ack):
            m.d.sync += [self.aer.req_n.eq(1), release.eq(1)]
        with m.If(release & ack):
            m.d.sync += release.eq(0)
        return m
