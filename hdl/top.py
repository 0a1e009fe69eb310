# amaranth: UnusedElaboratable=no
"""The NeuroPod top module: the six blocks of the paper's FPGA, wired as in its Fig. 2.

Ref: Gutierrez-Galan et al. 2020, section 3; docs/spec.md §1::

    buttons -> GaitSelector -> aer.Sender =AER=> AerSpinn ==2-of-7==> SpiNNaker
    servos  <- PWMBlock <- PatternDecoder <- aer.Receiver <=AER= AerSpinn <==2-of-7==

Every parameter lives in one :class:`Config`. The AER hops between blocks are on-chip and
on one clock, so they are built without synchronisers (a synchroniser there only adds
delay); the pins that come from outside -- buttons and both 2-of-7 links -- are all
synchronised.
"""

from dataclasses import dataclass, field

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ..spinnaker import keys
from . import aer, prescaler
from .calibration import CALIBRATION
from .decoder import PatternDecoder
from .pwm import N_SERVOS, PWMBlock
from .selector import Gait, GaitSelector
from .spinnlink import AerSpinn, Link

__all__ = ["Config", "NeuroPod", "StatusLayout"]


@dataclass(frozen=True)
class Config:
    """Everything a user may change about the top, in one place.

    Attributes
    ----------
    clk_hz : the board's clock (the ZTEX 2.13c's 48 MHz oscillator, docs/spec.md §7.3):
        the one place the project states it; everything else derives it from here.
    debounce_s, buttons_active_low : the gait buttons (see ``selector.GaitSelector``).
        The debounce, the gait spacing and the gait refresh count the strobes of one
        shared time base (``prescaler``) of period T = an eighth of the shortest of the
        three (rounded down to whole cycles, at least one): 625 us at the defaults. Each
        time is rounded up to whole T; it then holds as at least that long and at most
        T longer (each block states its bounds in cycles).
    gait_base : AER address of walk; gait g is sent as ``gait_base + g``.
    key_base : routing-key bits ORed onto every event sent to SpiNNaker. With the
        defaults, gait g leaves as key ``keys.GAIT.base | g``, the key the sPyNNaker
        application's input device on SpiNNaker link 0 declares.
    rx_key_base, rx_key_mask : the receive key filter (issue 10 item 7, built in the
        link's gateware): a key ``k`` from SpiNNaker is taken only when
        ``k & rx_key_mask == rx_key_base``, as address ``(k & ~mask)[15:0]``; any
        other key is dropped and counted (``status.link.filtered``). Defaults: ``keys.OUTPUT``, the
        block sPyNNaker allocates to the network's output population (checked by
        ``make test`` on virtual boards, and by the script on the real one).
    tx_timeout_s : how long SpiNNaker may take to ack before ``status.timeout``.
    rx_timeout_s : how long a lone changed wire waits for its partner.
    rx_far_end_waits : the far end sends each symbol only once the last one's ack has
        reached it, as a SpiNNaker chip does (default). The receiver then holds a
        symbol that comes sooner than any such far end could answer (a glitch, or a far
        end a fault put one ack ahead; docs/spec.md §5.5). False for a sender that runs
        ahead of the acks by design (spI/O's predictive sender): the receiver without
        these rules, 20 LUTs and 11 FFs fewer in the whole top (Yosys: 377 / 288
        against 357 / 277).
    gait_spacing_s : the least time between two gait packets (default 125 ms, 1.25
        network ticks at the board's time_scale_factor, ``keys.TICK_S``): on SpiNNaker
        every packet is one spike, and two gait spikes in one tick add their weights,
        which the network is not built for; changes closer than this go out as one
        packet of the newest gait (``aer.Sender``). 0 turns it off.
    gait_refresh_s : the period, in seconds, at which the current gait is sent again
        (default 0.5 s, five ticks; docs/spec.md §5.5): a gait packet lost on the link
        (a fault, a far-end reset) is replaced within one period, and SpiNNaker's
        network takes a repeated spike of the running gait as a no-op from two ticks
        after the gait's start on -- hence no faster than that. The first refresh comes
        1 cycle to T after the period from the change, the next ones exactly one period
        apart. ``None`` turns it off.
        Both assume the board's ``keys.TIME_SCALE_FACTOR``: run the board at another
        factor and scale them with it.
    frame_hz, calibration : the servos (see ``pwm.PWMBlock``, ``calibration``).
    """

    clk_hz: float = 48e6
    debounce_s: float = 5e-3
    buttons_active_low: bool = False
    # Ref: docs/spec.md §5. One home for the keys: spinnaker/keys.py.
    gait_base: int = keys.fpga_config()["gait_base"]
    key_base: int = keys.fpga_config()["key_base"]
    rx_key_base: int = keys.fpga_config()["rx_key_base"]
    rx_key_mask: int = keys.fpga_config()["rx_key_mask"]
    tx_timeout_s: float = 100e-6
    rx_timeout_s: float = 10e-6
    rx_far_end_waits: bool = True
    gait_spacing_s: float = 1.25 * keys.TICK_S
    gait_refresh_s: float | None = 5 * keys.TICK_S
    frame_hz: float = 50.0
    calibration: tuple = field(default=CALIBRATION)


#: The status port: everything the top can show about itself.
StatusLayout = data.StructLayout({
    "gait": 2,
    "link": AerSpinn.ErrorLayout,
    "decoder_errors": 8,
})


class NeuroPod(wiring.Component):
    """The whole FPGA design.

    Members
    -------
    up, down : In(1)
        Gait buttons (asynchronous, bouncing).
    leds : Out(2)
        The gait in binary.
    status_leds : Out(2)
        Bit 0: the link has seen an error, dropped a packet or an overdue ack; bit 1: the decoder has
        dropped an event with an unknown address.
    tx : Out(Link)
        Outgoing 2-of-7 link to SpiNNaker (7 data out, ack in).
    rx : In(Link)
        Incoming 2-of-7 link from SpiNNaker (7 data in, ack out).
    pwm : Out(1).array(12)
        Servo pins, in the joint order of ``calibration.JOINT_ORDER``.
    status : Out(StatusLayout)
        Counters and state for a debugger or a status display.
    """

    up: In(1)
    down: In(1)
    leds: Out(2)
    status_leds: Out(2)
    tx: Out(Link)
    rx: In(Link)
    pwm: Out(1).array(N_SERVOS)
    status: Out(StatusLayout)

    def __init__(self, config=None):
        self.config = config = config or Config()
        if not isinstance(config, Config):
            raise TypeError(f"config must be a top.Config, not {config!r}")
        # The blocks are made here, not in elaborate, so that a test bench can probe them.
        # They are used exactly when the top is: if a later block refuses its part of the
        # configuration, the earlier ones are dropped unused, which is not worth a warning
        # (hence the linter option on this file's first line; the top itself still warns).
        #
        # The three slow timers (debounce, gait spacing, gait refresh) count the strobes
        # of one shared time base (``prescaler``), period T = an eighth of the shortest.
        prescaler.check_clock(config.clk_hz)
        prescaler.check_time("debounce_s", config.debounce_s, "debounce time")
        aer.check_spacing(config.gait_spacing_s)
        refresh = config.gait_refresh_s
        if refresh is not None and (isinstance(refresh, bool) or
                                    not isinstance(refresh, (int, float)) or
                                    not 1e-6 <= refresh <= 60.0):
            raise ValueError(f"gait refresh period must be None or 1e-6..60 s, "
                             f"not {refresh!r}")
        period = prescaler.period(config.clk_hz, config.debounce_s, config.gait_spacing_s,
                                  refresh)
        self.time_base = prescaler.Prescaler(period)
        self.refresh_cycles = None if refresh is None else prescaler.cycles(config.clk_hz,
                                                                            refresh)
        self.refresh_strobes = None if refresh is None else prescaler.strobes(
            self.refresh_cycles, period)
        self.selector = GaitSelector(config.clk_hz, config.debounce_s,
                                     config.buttons_active_low, strobe_period=period)
        self.aer_out = aer.Sender(base=config.gait_base, synchronise=False,
                                  clk_hz=config.clk_hz, spacing_s=config.gait_spacing_s,
                                  strobe_period=period)
        self.aer_spinn = AerSpinn(config.clk_hz, config.key_base, config.tx_timeout_s,
                                  config.rx_timeout_s, synchronise=False,
                                  rx_key_base=config.rx_key_base,
                                  rx_key_mask=config.rx_key_mask,
                                  rx_far_end_waits=config.rx_far_end_waits)
        self.aer_in = aer.Receiver(synchronise=False)
        self.decoder = PatternDecoder(error_bits=8)
        self.pwm_block = PWMBlock(config.clk_hz, config.frame_hz, config.calibration)
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        m.submodules.time_base = time_base = self.time_base
        m.submodules.selector = sel = self.selector
        m.submodules.aer_out = out = self.aer_out
        m.submodules.aer_spinn = link = self.aer_spinn
        m.submodules.aer_in = inp = self.aer_in
        m.submodules.decoder = dec = self.decoder
        m.submodules.pwm = pwm = self.pwm_block

        m.d.comb += [
            sel.up.eq(self.up), sel.down.eq(self.down), self.leds.eq(sel.leds),
            out.gait.eq(sel.gait),
            sel.strobe.eq(time_base.strobe), out.strobe.eq(time_base.strobe),
        ]
        # The gait refresh: the current gait is sent again every refresh period (the
        # period restarts at each gait change); nothing at home, before the first gait
        # was chosen (the network stays idle until told one). Ref: docs/spec.md §5.5.
        # It counts strobes of the time base: R = refresh_strobes periods T (the refresh
        # time rounded up to whole T). A gait change comes at any cycle, so the strobe
        # after it is skipped: the first refresh comes R + 1 to R + T cycles after the
        # change; a refresh comes at a strobe, so the next comes exactly R later.
        if self.refresh_cycles is None:
            m.d.comb += out.new_mode.eq(sel.new_mode)
        else:
            m.submodules.refresh = refresh = prescaler.StrobeCounter(self.refresh_strobes)
            skip = Signal()                     # the first strobe after a change
            with m.If(sel.new_mode):
                m.d.sync += skip.eq(1)
            with m.Elif(time_base.strobe):
                m.d.sync += skip.eq(0)
            tick = refresh.last & (sel.gait != Gait.HOME)
            m.d.comb += [refresh.strobe.eq(time_base.strobe & ~skip),
                         refresh.restart.eq(sel.new_mode | tick)]
            m.d.comb += out.new_mode.eq(sel.new_mode | tick)
        wiring.connect(m, out.aer, link.aer_in)
        wiring.connect(m, link.tx, wiring.flipped(self.tx))
        wiring.connect(m, wiring.flipped(self.rx), link.rx)
        wiring.connect(m, link.aer_out, inp.aer)
        wiring.connect(m, inp.events, dec.events)
        m.d.comb += pwm.enables.eq(dec.enables)
        m.d.comb += [self.pwm[i].eq(pwm.pwm[i]) for i in range(N_SERVOS)]

        e = link.errors
        # The status LEDs are sticky flags, set where a counter counts: they show what
        # the counters' "not zero" would, cycle for cycle, without needing the counters.
        # The board gives `status` no pins, so the synthesis of the board's design drops
        # the counters (README, "Status"); a design that shows `status` keeps them.
        link_seen = Signal()                    # an error counted, an ack overdue
        decoder_seen = Signal()                 # an event dropped
        with m.If(e.timeout | e.error):
            m.d.sync += link_seen.eq(1)
        with m.If(dec.error):
            m.d.sync += decoder_seen.eq(1)
        m.d.comb += [
            self.status.gait.eq(sel.gait),
            self.status.link.eq(e),
            self.status.decoder_errors.eq(dec.errors),
            self.status_leds[0].eq(e.timeout | link_seen),
            self.status_leds[1].eq(decoder_seen),
        ]
        return m
