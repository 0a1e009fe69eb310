"""SpiNNaker 2-of-7 link: transmitter, receiver and the AER-SpiNN interface.

Ref: docs/spec.md §5; the SpiNNaker team's spI/O link RTL (the design the paper used).

A packet is 40 bits (8-bit header, 32-bit key) or 72 bits (plus a 32-bit payload); the
header's bit 0 makes the parity of the whole packet odd, bit 1 flags a payload, bits 7:6
are the type (00 = multicast). It travels as 4-bit symbols, least significant nibble
first, then an end-of-packet (EOP) symbol. Each symbol is a transition on exactly two of
seven wires (non-return-to-zero); the receiver answers every symbol with one transition
on its ack wire. The link is delay-insensitive: no clock crosses it.
"""

from amaranth import *
from amaranth.lib import cdc, data, stream, wiring
from amaranth.lib.wiring import In, Out

from . import aer

__all__ = ["CODE", "EOP", "PacketLayout", "Link", "Transmitter", "Receiver",
           "AerSpinn", "packet_parity"]

#: Wires (bit i = wire i) that toggle for each data symbol 0..15 (docs/spec.md §5).
CODE = (0b0010001, 0b0010010, 0b0010100, 0b0011000,
        0b0100001, 0b0100010, 0b0100100, 0b0101000,
        0b1000001, 0b1000010, 0b1000100, 0b1001000,
        0b0000011, 0b0000110, 0b0001100, 0b0001001)
#: Wires that toggle for end-of-packet.
EOP = 0b1100000

#: A packet as it moves inside the FPGA (the header is made and checked by the link).
PacketLayout = data.StructLayout({"key": 32, "payload": 32, "has_payload": 1})

#: One direction of a link, seen from the transmitter.
Link = wiring.Signature({"data": Out(7), "ack": In(1)})


def packet_parity(key, payload=None):
    """Python model: the header of a multicast packet (odd parity over the whole packet)."""
    header = 0b10 if payload is not None else 0
    ones = bin(key).count("1") + bin(header).count("1")
    if payload is not None:
        ones += bin(payload).count("1")
    return header | (0 if ones % 2 else 1)


def _timeout_cycles(clk_hz, timeout_s):
    """A timeout in clock cycles (at least 2); both arguments must be positive."""
    for name, value in (("clk_hz", clk_hz), ("timeout_s", timeout_s)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"{name} must be a number, not {value!r}")
    if not clk_hz > 0 or not timeout_s > 0:
        raise ValueError(f"clock and timeout must be positive, not {clk_hz!r} Hz and "
                         f"{timeout_s!r} s")
    return max(2, round(clk_hz * timeout_s))


def _key_filter(key_base, key_mask):
    """Check a receive key filter: two 32-bit integers, the base inside the mask."""
    for name, value in (("key base", key_base), ("key mask", key_mask)):
        if isinstance(value, bool) or not isinstance(value, int) or \
                not 0 <= value < 1 << 32:
            raise ValueError(f"receive {name} must be a 32-bit unsigned integer, "
                             f"not {value!r}")
    if key_base & ~key_mask:
        raise ValueError(f"receive key base {key_base:#010x} has bits outside the mask "
                         f"{key_mask:#010x}: no key would pass")
    return key_base, key_mask


def _saturating_inc(m, counter, when, counted=None):
    """Count ``when`` in ``counter``, holding at its maximum. With ``counted`` (a list), a
    signal high in the cycles where this call counts (saturated or not) is appended to
    it: the calls' conditions, for a flag that needs no counter."""
    with m.If(when & (counter != (1 << len(counter)) - 1)):
        m.d.sync += counter.eq(counter + 1)
    if counted is not None:
        pulse = Signal(name=f"{counter.name}_counts")
        m.d.comb += pulse.eq(when)
        counted.append(pulse)


class Transmitter(wiring.Component):
    """Sends packets as 2-of-7 symbols, one symbol per ack transition.

    The first symbol leaves at the edge that accepts the packet; each next one at the
    edge after the synchronised ack shows its transition (3 cycles per symbol with a far
    end that acks at once: two synchroniser stages and the edge that sends).

    Acks (Ref: docs/spec.md §5.3, §5.5):

    * Only a transition that reaches the ack pin after a symbol is on the wires is that
      symbol's ack. The synchronised ack is absorbed (taken as the current level) in the
      two cycles after each symbol leaves, which is exactly the time a transition that
      was at the pin before the symbol takes to come through the synchroniser, and at any
      time no symbol is waiting for its ack. So a far end's "ready" transition after its
      reset is absorbed whether or not it comes, and costs no cycle per symbol.
    * Recovery. If no ack comes within ``timeout_s`` of a symbol, ``timeout`` rises and
      ``timeouts`` counts it; the ack is taken as it is, an EOP is sent so that the far
      end drops the partial packet, and once that EOP is acked the ack wire must stay
      quiet for ``quiet_cycles`` (1/16 of the timeout, at least 16 cycles; any late
      transition restarts the wait and is absorbed);
      then the whole packet is sent again. If the recovery EOP's ack is overdue too, a
      filler symbol (symbol 0, no wire in common with EOP) goes out, and after its ack
      an EOP again; while the far end stays silent, EOP and filler alternate, one per
      timeout (each counted): a far end left with one changed wire by a fault on a data
      wire is so given a second wire whichever wire it was. The first ack transition (a
      far end that wakes up, or its ready transition after a reset) resumes it: after a
      filler or more than one recovery symbol, one more EOP goes out first (the far end
      may have slept through the others, which cancel on its wires).
    * A reset frees a waiting transmitter: it forgets the ack it waited for and the
      packet; the wire state survives (it is the far end's state too), and if a packet
      was begun an EOP goes out first, recovered as above, so the far end is in step.

    Interface for a formal harness: ``link.data`` changes only at the edge where a symbol
    is sent, by exactly one code of ``CODE`` or ``EOP``; a symbol is sent only when no
    symbol is waiting for its ack (``waiting`` low) -- the first of a packet at the edge
    that takes ``packets`` (valid & ready), the others when ``waiting`` ends.

    Parameters
    ----------
    clk_hz : float
    timeout_s : float
        How long an ack may take before it is overdue (default 100 us).

    Members
    -------
    packets : In(stream.Signature(PacketLayout))
    link : Out(Link)
    timeout : Out(1)
        An ack is overdue now.
    timeouts : Out(8)
        Overdue acks so far (saturating); each started one recovery.
    """

    def __init__(self, clk_hz, timeout_s=100e-6):
        self.timeout_cycles = _timeout_cycles(clk_hz, timeout_s)
        # Quiet time before a resend: late acks of a slow far end are absorbed, not taken
        # for the resent packet's (1/16 of the timeout, at least 16 cycles).
        # (The timeout's counter times it, so it is at most the timeout.)
        self.quiet_cycles = min(self.timeout_cycles, max(16, self.timeout_cycles // 16))
        super().__init__({
            "packets": In(stream.Signature(PacketLayout)),
            "link": Out(Link),
            "timeout": Out(1),
            "timeouts": Out(8),
        })

    def elaborate(self, platform):
        m = Module()
        ack = Signal()
        m.submodules.ack_sync = cdc.FFSynchronizer(self.link.ack, ack)

        # State shared with the far end: not reset.
        wires = Signal(7, reset_less=True)
        partial = Signal(reset_less=True)      # a packet was begun and not ended
        m.d.comb += self.link.data.eq(wires)

        ack_seen = Signal()
        blind = Signal(range(3), init=2)       # cycles left in which acks are absorbed
        waiting = Signal()                     # a symbol is out, its ack not yet seen
        recovering = Signal()                  # the recovery EOP is out
        quiet = Signal()                       # the quiet wait before a resend

        ack_now = waiting & (blind == 0) & (ack != ack_seen)
        with m.If(blind != 0):
            m.d.sync += blind.eq(blind - 1)
        with m.If((blind != 0) | ~waiting | ack_now):
            m.d.sync += ack_seen.eq(ack)       # an ack nobody asked for is absorbed
        with m.If(ack_now):
            m.d.sync += waiting.eq(0)

        # Overdue acks; the same counter times the quiet wait (no symbol is out then).
        count = Signal(range(self.timeout_cycles + 1))
        overdue = count == self.timeout_cycles
        with m.If(waiting & ~ack_now):
            with m.If(~overdue):
                m.d.sync += count.eq(count + 1)
        with m.Elif(quiet):
            with m.If(ack != ack_seen):
                m.d.sync += count.eq(0)        # a late ack: absorbed, the wait restarts
            with m.Elif(count == self.quiet_cycles - 1):
                m.d.sync += [count.eq(0), quiet.eq(0)]
            with m.Else():
                m.d.sync += count.eq(count + 1)
        with m.Else():
            m.d.sync += count.eq(0)
        m.d.comb += self.timeout.eq(overdue)
        expire = waiting & ~ack_now & (count == self.timeout_cycles - 1)
        _saturating_inc(m, self.timeouts, expire)
        need_eop = Signal()                    # the recovery EOP is still to be sent
        need_filler = Signal()                 # a filler symbol is still to be sent
        filler = Signal()                      # the last recovery symbol was the filler
        retried = Signal()                     # this recovery sent more than one symbol
        with m.If(expire):
            m.d.sync += waiting.eq(0)          # the ack taken as it is (absorbed)
            with m.If(recovering & ~filler):
                # The recovery EOP is overdue too: the far end may hold one changed wire
                # that the EOP's cancelled; the filler (symbol 0, no wire in common with
                # EOP) completes it into a symbol it takes.
                m.d.sync += [need_filler.eq(1), recovering.eq(0)]
            with m.Else():
                m.d.sync += [need_eop.eq(1), recovering.eq(0)]

        # The quiet wait after the recovery EOP's ack (ack_seen follows the ack meanwhile:
        # nothing waits).
        with m.If(recovering & ack_now):
            with m.If(filler | retried):
                # The far end may have slept through part of the recovery: an EOP now,
                # that it sees as one, ends whatever it holds.
                m.d.sync += [recovering.eq(0), need_eop.eq(1), retried.eq(0)]
            with m.Else():
                m.d.sync += [recovering.eq(0), quiet.eq(1)]

        # Nothing is sent while the reset is held: the wires are not reset, and the state
        # that would follow a symbol (waiting, recovering) is.
        free = ((~waiting | ack_now) & ~recovering & ~quiet & ~expire &
                ~ResetSignal("sync"))

        # The packet being sent, as 18 nibbles; `last` is the index of its last nibble.
        busy = Signal()
        index = Signal(range(19))
        nibbles = Signal(72)
        last = Signal(range(18))
        p = self.packets.payload
        header = Signal(8)
        m.d.comb += header.eq(Cat(~(p.key.xor() ^ (p.payload.xor() & p.has_payload) ^
                                    p.has_payload),
                                  p.has_payload))
        incoming = Cat(header, p.key, p.payload)

        def send(code):
            m.d.sync += [wires.eq(wires ^ code), waiting.eq(1), blind.eq(2)]

        def code_of(nibble, name):
            code = Signal(7, name=name)
            with m.Switch(nibble):
                for value, wires_ in enumerate(CODE):
                    with m.Case(value):
                        m.d.comb += code.eq(wires_)
            return code

        current = Signal(4)                    # nibbles[index], for 0 <= index <= 17
        with m.Switch(index):
            for i in range(18):
                with m.Case(i):
                    m.d.comb += current.eq(nibbles[4 * i:4 * i + 4])
        first_code = code_of(incoming[:4], "first_code")
        current_code = code_of(current, "current_code")

        m.d.comb += self.packets.ready.eq(~busy & ~partial & ~need_eop & ~need_filler & free)
        with m.If(self.packets.valid & self.packets.ready):
            m.d.sync += [nibbles.eq(incoming), index.eq(1), busy.eq(1), partial.eq(1),
                         last.eq(Mux(p.has_payload, 17, 9))]
            send(first_code)
        with m.Elif(free & need_filler):
            send(CODE[0])
            m.d.sync += [need_filler.eq(0), recovering.eq(1), filler.eq(1), retried.eq(1)]
        with m.Elif(free & (need_eop | (~busy & partial))):
            send(EOP)                          # recovery, or after a reset mid-packet
            m.d.sync += [partial.eq(0), need_eop.eq(0), recovering.eq(1), filler.eq(0),
                         index.eq(0)]
        with m.Elif(busy & free):
            with m.If(index > last):
                send(EOP)
                m.d.sync += [busy.eq(0), partial.eq(0)]
            with m.Else():
                send(current_code)
                m.d.sync += [index.eq(index + 1), partial.eq(1)]
        return m


class Receiver(wiring.Component):
    """Receives 2-of-7 symbols, acks each, and delivers whole, checked packets.

    Wires. Every wire passes a 2-flop synchroniser and then a per-wire filter: a wire's
    filtered level follows it once two successive samples agree, so a glitch shorter
    than a clock (which a synchroniser shows for at most one sample) never gets through,
    while the two wires of a symbol may arrive skewed. A symbol is taken when the
    filtered wires differ from their state at the last symbol in two or more places:
    exactly two changed wires of the code table give a nibble or EOP; anything else is
    an illegal symbol. A wire that changed alone for longer than ``timeout_s`` is taken
    as the current state (an illegal symbol). Every symbol is acked with one transition.
    A packet begun and followed by no symbol for ``timeout_s`` (a sender sends a
    packet's symbols back to back: it waits for an ack that a fault lost or made late,
    or its EOP was lost in a fault) is answered with one ack transition, which a sender
    waiting for a lost ack takes and one that is not waiting absorbs. The packet is
    kept if the far end's next symbol comes within ``RESUME_CYCLES`` (16) of that
    transition, as a far end that was waiting sends it: a lost ack costs nothing. It is
    dropped as a framing error if no symbol comes by then, and at once if it has all
    its nibbles, is bad already, or began after a packet was dropped: then its EOP may
    have been the symbol lost, and the next symbol begins the next packet.

    Reset (Ref: docs/spec.md §5.3, §5.5). Leaving reset, the receiver makes one "ready"
    transition on its ack wire at the third edge, and takes the wires as they are as the
    last symbol's state until the cycle the transition is at the ack pin (its synchroniser
    and filter are 3 deep): a symbol that crossed the transition on the cable is the one
    it acks. So the transition acks what was on the wires at the reset: a far end waiting
    for the ack of a symbol, or of an EOP the receiver held back, is never stuck, and none
    is acked twice. The pins of the cycle after the transition are ambiguous: a symbol
    that crossed it, or the answer of a far end faster than a clock. They are taken as
    usual when the far end must have been waiting for the transition (an EOP's ack was
    held back, or a whole symbol was at the pins before the transition left: the wires
    then differ in two or more places from the state the last ack acked), and absorbed
    otherwise (after power-up the wires' state means nothing: always absorbed).

    Packets. Nibbles fill the packet in place and its parity is kept as they arrive. At
    EOP a packet is good when it has 10 or 18 nibbles, its payload flag agrees with its
    length, its parity is odd, its header is normal multicast (bits 7:6 type 00, bits
    5:4 emergency routing 00; the timestamp bits 3:2 are accepted whatever they hold, as
    a router may stamp them) and its key passes the filter ``key & key_mask ==
    key_base``. A good packet moves to the output register (``packets``) at once; if
    the output still holds the packet before, it waits where it was assembled and its
    EOP's ack is held back until the output is free (back-pressure to the far end).
    So the receiver keeps taking symbols while one finished packet waits: it stops only
    at the EOP of the second. Any other packet is dropped and counted, in the first of
    ``symbol_errors`` (illegal symbols, counted as they come), ``framing_errors`` (EOP
    at the wrong place, too many nibbles, a flag that disagrees with the length),
    ``parity_errors``, ``header_errors`` (a packet type other than multicast, or
    emergency routed) and ``key_drops`` (a key outside the filter). Every symbol is
    acked, so the far end is never stuck, and the next EOP brings the receiver back in
    step by itself. An illegal symbol where the packet has all its nibbles is its EOP hit
    by a fault (a sender that keeps the protocol sends nothing else there): that packet
    is dropped and the next one starts clean. A packet a reset cut is dropped at its EOP
    as a framing error, even if its tail looks like a whole packet. An EOP that would
    end no good packet (early, repeated, or a pulse on the two EOP wires) is taken only
    once it has held for ``EOP_HOLD_CYCLES`` (8): a pulse that goes back sooner is no
    symbol and costs no ack; a good packet's EOP is taken at once.

    A far end that waits for each ack (``far_end_waits``, a SpiNNaker chip) cannot
    answer an ack transition sooner than 3 cycles after it (the pins' synchroniser and
    filter). A symbol that appears sooner is a glitch, or the next symbol of a far end
    that a forged ack (a glitch or bounce on the ack wire, an ack later than the far
    end's timeout) put one symbol ahead; it is held. If it goes back within
    ``EOP_HOLD_CYCLES``, it was a glitch: no symbol, no ack. If the wires move on from it
    (the far end took our last ack for this symbol's and sent the next), it is taken as
    it was and not acked, which puts the far end back in step. If it holds, it is taken
    as usual. One that went back may also have been a far end one ahead whose next
    symbol was the same and cancelled it: if nothing comes within ``timeout_s``, one ack
    transition answers it, between packets too. A sender that runs ahead of the acks by
    design (spI/O's predictive one) needs ``far_end_waits=False``, which leaves these
    rules out.

    Interface for a formal harness: ``link.ack`` toggles only at a symbol taken (at the
    edge that takes it), at the edge where a held-back EOP's packet moves to the output,
    once at the third edge after reset, and once after ``timeout_s`` of
    silence inside a packet; ``packets`` follows the
    stream rules (payload stable while valid and not ready).

    Parameters
    ----------
    clk_hz : float
    timeout_s : float
        How long a lone changed wire may wait for its partner, and a begun packet for its
        next symbol (default 10 us).
    key_base, key_mask : int
        The key filter (default 0, 0: every key passes).
    far_end_waits : bool
        The far end sends a symbol only once the last one's ack has reached it (default
        True; see above). False for a sender that runs ahead of the acks by design.

    Members
    -------
    link : In(Link)
    packets : Out(stream.Signature(PacketLayout))
    parity_errors, framing_errors, symbol_errors, header_errors, key_drops : Out(8)
        Saturating counts of dropped packets and bad symbols.
    error : Out(1)
        High in each cycle in which one of those counts counts (saturated or not): for a
        flag that needs no counter (the top's status LED).
    """

    #: How long an EOP that ends no good packet must hold before it is taken (cycles).
    EOP_HOLD_CYCLES = 8
    #: How soon after the silence rule's ack the far end's next symbol must come for the
    #: packet begun to go on (cycles; see above).
    RESUME_CYCLES = 16

    def __init__(self, clk_hz, timeout_s=10e-6, key_base=0, key_mask=0,
                 far_end_waits=True):
        if not isinstance(far_end_waits, bool):
            raise TypeError(f"far_end_waits must be True or False, not {far_end_waits!r}")
        self.far_end_waits = far_end_waits
        self.timeout_cycles = _timeout_cycles(clk_hz, timeout_s)
        self.key_base, self.key_mask = _key_filter(key_base, key_mask)
        super().__init__({
            "link": In(Link),
            "packets": Out(stream.Signature(PacketLayout)),
            "parity_errors": Out(8),
            "framing_errors": Out(8),
            "symbol_errors": Out(8),
            "header_errors": Out(8),
            "key_drops": Out(8),
            "error": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        counted = []                           # when each counter counts (`error`)
        synced = Signal(7)
        m.submodules.data_sync = cdc.FFSynchronizer(self.link.data, synced)
        prev = Signal(7, reset_less=True)
        held = Signal(7, reset_less=True)
        m.d.sync += prev.eq(synced)
        # Per-wire filter: a wire's level counts once two successive samples agree.
        stable = ~(synced ^ prev)
        wires = Signal(7)
        m.d.comb += wires.eq((synced & stable) | (held & ~stable))
        m.d.sync += held.eq(wires)

        # State shared with the far end: not reset.
        last = Signal(7, reset_less=True)      # the wires as of the last symbol taken
        ack = Signal(reset_less=True)
        m.d.comb += self.link.ack.eq(ack)

        diff = wires ^ last
        ones = Signal(3)
        m.d.comb += ones.eq(sum(diff[i] for i in range(7)))

        # Leaving reset: the wires as they are are the last symbol's state for 7 cycles;
        # the ready transition is made after 2 of them, so that the 4 after it absorb
        # what was at the pins until and including the cycle it is at the ack pin (a
        # symbol that crossed it on the cable is the one it acks), and a symbol sent in
        # answer to it is taken.
        # Which way the one ambiguous sample goes: the pins of the cycle after the
        # transition hold either a symbol that crossed it on the cable (the far end will
        # take the transition for its ack: absorb it) or the far end's answer to it (a
        # far end faster than a clock: take it). It can be an answer only if the far end
        # was waiting for this transition: when an EOP's ack was held back at the reset
        # (`owed`), or when a whole new symbol was at the pins before the transition left
        # (`moved`: the wires then differ from the last symbol's state in two or more
        # places). Then the last cycle of the window takes symbols as usual. `known`:
        # `last` holds the state the last ack transition acked (not after power-up, where
        # the wires' state is whatever the far end left, nor after a reset that cut a
        # window between its transition and its end).
        owed = Signal(reset_less=True)         # a held-back EOP's ack is not yet made
        known = Signal(reset_less=True)
        trusted = Signal()                     # `known` as the transition was made
        moved = Signal()
        starting = Signal(range(8), init=7)
        with m.If(starting != 0):
            m.d.sync += starting.eq(starting - 1)
            with m.If(starting == 5):
                m.d.sync += [ack.eq(~ack), owed.eq(0), moved.eq(owed), known.eq(0),
                             trusted.eq(known)]
            with m.If(starting == 2):
                # (`last` still holds the state before the reset.)
                m.d.sync += [last.eq(wires), moved.eq(moved | (trusted & (ones >= 2)))]
            with m.If((starting == 1) & ~moved):
                m.d.sync += last.eq(wires)
            with m.If(starting == 1):
                m.d.sync += known.eq(1)

        nibble = nibble_w = Signal(4)          # the symbol on the wires
        is_data = is_data_w = Signal()
        is_eop = is_eop_w = Signal()
        with m.Switch(diff):
            for value, code in enumerate(CODE):
                with m.Case(code):
                    m.d.comb += [nibble_w.eq(value), is_data_w.eq(1)]
            with m.Case(EOP):
                m.d.comb += is_eop_w.eq(1)
        waits = self.far_end_waits
        if waits:
            # The symbol taken: the one on the wires, or (`run_ahead`, below) the one
            # that was on them in the cycle before (its decoding, kept for one cycle).
            run_ahead = Signal()
            nibble_d = Signal(4, reset_less=True)
            is_data_d = Signal(reset_less=True)
            is_eop_d = Signal(reset_less=True)
            m.d.sync += [nibble_d.eq(nibble_w), is_data_d.eq(is_data_w),
                         is_eop_d.eq(is_eop_w)]
            nibble = Mux(run_ahead, nibble_d, nibble_w)
            is_data = Mux(run_ahead, is_data_d, is_data_w)
            is_eop = Mux(run_ahead, is_eop_d, is_eop_w)

        done = Signal()                        # a good packet waits in the assembly
        out = self.packets
        taken = out.valid & out.ready

        index = Signal(range(19))
        nibbles = Signal(72)
        parity = Signal()
        bad = Signal()                         # an illegal symbol (already counted)
        long = Signal()                        # more than 18 nibbles
        tainted = Signal()                     # the rest of a packet a reset cut
        inside = (index != 0) | bad | long     # a packet was begun

        # Something waits for too long: a lone changed wire (taken as an illegal symbol),
        # or a packet begun and no symbol since (its EOP was lost in a fault, or the far
        # end waits for an ack it lost): the packet is dropped and one ack transition made.
        wait = Signal(range(self.timeout_cycles + 1))
        expired = wait == self.timeout_cycles
        stuck = expired & (ones == 1)
        if waits:
            vanished = Signal()                # a symbol too soon went back (below)
            silence = expired & (ones == 0) & (inside | vanished)
        else:
            silence = expired & (ones == 0) & inside
        eop_ok = Signal()                      # an EOP on the wires may be taken now
        # A symbol too soon (`far_end_waits` only). A far end that waits for each ack
        # (a SpiNNaker chip) answers an ack transition at the earliest in the cycle
        # after it, and the answer comes through the pins' synchroniser and filter: 3
        # cycles after the transition at the earliest, even from a far end that answers
        # at once. A symbol that appears sooner (`young`) is a glitch, or the next
        # symbol of a far end that a forged ack put one symbol ahead. It is held
        # (`early`): if it goes back within EOP_HOLD_CYCLES it was a glitch (no symbol,
        # no ack); if the wires move on from it, the far end ran ahead and took our last
        # ack for this symbol's: it is taken as it was (`run_ahead`: its decoding from
        # the cycle before) without an ack, which puts the far end back in step; if it
        # holds, it is taken as usual.
        if waits:
            early = Signal()
            early_start = Signal()
            early_ok = Signal()
            take = (starting == 0) & ~done & (
                ((ones >= 2) & (~is_eop | eop_ok) & early_ok) | run_ahead | stuck)
            restart_wait = early_start | ((ones == 0) & ~inside & ~vanished)
        else:
            take = (starting == 0) & ~done & (((ones >= 2) & (~is_eop | eop_ok)) | stuck)
            restart_wait = (ones == 0) & ~inside
        # (`wait` also times how long a held symbol has held.)
        suspect = Signal()
        suspected = Signal()
        m.d.sync += suspected.eq(suspect)
        with m.If(take | silence | done | (starting != 0) | restart_wait |
                  (suspect & ~suspected)):
            m.d.sync += wait.eq(0)
        with m.Elif(~expired):
            m.d.sync += wait.eq(wait + 1)
        hold = min(self.EOP_HOLD_CYCLES, self.timeout_cycles)
        if waits:
            ack_d = Signal(reset_less=True)
            since_ack = Signal(range(4), reset_less=True)
            made = ack != ack_d
            m.d.sync += [ack_d.eq(ack),
                         since_ack.eq(Mux(made, 0, Mux(since_ack == 3, 3, since_ack + 1)))]
            young = made | (since_ack < 2)
            changed = wires != held
            m.d.comb += [
                early_start.eq((ones >= 2) & (starting == 0) & ~done & ~early & young),
                run_ahead.eq(early & changed & (ones != 0)),
                early_ok.eq(~early_start & (~early | (~changed & (wait >= hold - 1)))),
            ]
            with m.If(take | (ones < 2) | done | (starting != 0)):
                m.d.sync += early.eq(0)
            with m.Elif(early_start):
                m.d.sync += early.eq(1)
            # A symbol too soon that went back was a glitch, or a far end one ahead whose
            # next symbol was the same and cancelled it: that far end now waits for an
            # ack. If no symbol comes within the timeout, the silence rule answers it
            # (between packets too), as it does a far end that lost an ack.
            with m.If(take | silence | (starting != 0)):
                m.d.sync += vanished.eq(0)
            with m.Elif(early & (ones == 0)):
                m.d.sync += vanished.eq(1)
        flag = nibbles[1]
        # The header and the key filter are checked nibble by nibble as they arrive, so
        # only the key bits outside the filter's mask are kept: a key that passes has the
        # base in the others.
        header_ok = Signal(init=1)             # multicast, not emergency routed, so far
        key_ok = Signal(init=1)                # the key's nibbles so far pass the filter
        key = (nibbles[8:40] & (~self.key_mask & 0xffffffff)) | self.key_base

        clean = Signal(init=1)                 # the packet began after a good packet's EOP

        def restart():
            m.d.sync += [index.eq(0), parity.eq(0), bad.eq(0), long.eq(0), tainted.eq(0),
                         header_ok.eq(1), key_ok.eq(1), clean.eq(0)]

        def deliver():
            m.d.sync += [out.valid.eq(1), out.payload.key.eq(key),
                         out.payload.payload.eq(nibbles[40:72]),
                         out.payload.has_payload.eq(flag)]

        with m.If(taken):
            m.d.sync += out.valid.eq(0)
        good_length = Mux(flag, index == 18, index == 10)
        complete = ~bad & ~long & good_length
        # An EOP that would end no good packet (a glitch on the EOP wires looks like one)
        # is taken only once it has held for EOP_HOLD_CYCLES: a pulse that goes back
        # before then was no symbol, costs no ack and breaks no packet. A good packet's
        # EOP is taken at once (no cost to throughput).
        m.d.comb += suspect.eq(is_eop & ~complete & (starting == 0) & ~done)
        m.d.comb += eop_ok.eq(complete | (suspected & (wait >= hold - 1)))
        framing = ~bad & (long | ~good_length)
        odd = ~bad & ~framing & parity
        with m.If(take):
            m.d.sync += last.eq(Mux(run_ahead, held, wires) if waits else wires)
            with m.If(is_data):
                m.d.sync += ack.eq(~ack)
                with m.If(index == 18):
                    m.d.sync += long.eq(1)           # too long: wait for the EOP
                with m.Else():
                    m.d.sync += [parity.eq(parity ^ nibble.xor()), index.eq(index + 1)]
                    with m.Switch(index):
                        for i in range(18):
                            with m.Case(i):
                                m.d.sync += nibbles[4 * i:4 * i + 4].eq(nibble)
                                if i == 1:                 # header bits 7:4
                                    m.d.sync += header_ok.eq(nibble == 0)
                                elif 2 <= i <= 9:          # key bits 4(i-2) + 3:0
                                    mask = self.key_mask >> 4 * (i - 2) & 0xf
                                    base = self.key_base >> 4 * (i - 2) & 0xf
                                    if mask:
                                        m.d.sync += key_ok.eq(
                                            key_ok & ((nibble & mask) == base))
            with m.Elif(is_eop):
                restart()
                with m.If(tainted):
                    m.d.sync += ack.eq(~ack)         # dropped: a framing error
                    _saturating_inc(m, self.framing_errors, 1, counted)
                with m.Elif(odd & header_ok & key_ok):
                    m.d.sync += clean.eq(1)
                    with m.If(~out.valid | taken):
                        deliver()
                        m.d.sync += ack.eq(~ack)
                    with m.Else():
                        m.d.sync += [done.eq(1), owed.eq(1)]  # ack when the output is free
                with m.Else():
                    m.d.sync += ack.eq(~ack)
                    _saturating_inc(m, self.framing_errors, framing, counted)
                    _saturating_inc(m, self.parity_errors, ~bad & ~framing & ~parity, counted)
                    _saturating_inc(m, self.header_errors, odd & ~header_ok, counted)
                    _saturating_inc(m, self.key_drops, odd & header_ok & ~key_ok, counted)
            with m.Else():
                m.d.sync += ack.eq(~ack)
                _saturating_inc(m, self.symbol_errors, 1, counted)
                with m.If(complete):
                    # The packet had all its nibbles, so a sender that keeps the protocol
                    # sent its EOP: this was that EOP, hit by a fault. The packet is
                    # dropped and the next one starts clean (not merged into this one).
                    restart()
                with m.Else():
                    m.d.sync += bad.eq(1)
        if waits:
            with m.If(take & run_ahead):
                m.d.sync += ack.eq(ack)        # the far end took our last ack for it
        # A packet cut by a reset: its tail must not pass for a packet (`cut`: a packet
        # was begun at the last symbol taken; not reset), so it is dropped at its EOP
        # (`tainted`) as a framing error, as it would be without `cut` but for a tail
        # that looks like a whole packet. A symbol the start
        # window absorbs is still a symbol, acked by the ready transition: its nibble
        # begins the next packet, or it ends the cut one.
        cut = Signal(reset_less=True)
        with m.If(take):
            m.d.sync += cut.eq(~is_eop & (is_data | ~complete))
        absorbed = (((starting == 2) & trusted) | ((starting == 1) & ~moved)) & \
            ~ResetSignal("sync")
        with m.If(absorbed & is_eop):
            m.d.sync += cut.eq(0)
        with m.If(absorbed & is_data & ~cut):
            m.d.sync += [nibbles[0:4].eq(nibble), index.eq(1), parity.eq(nibble.xor()),
                         cut.eq(1)]
        with m.If((starting == 1) & cut & (index == 0) & ~(absorbed & is_eop)):
            m.d.sync += tainted.eq(1)
        # The silence rule inside a packet that has not all its nibbles: the far end waits
        # for an ack a fault lost (or made late), or its EOP was lost (a sender that
        # keeps the protocol sends no early EOP, so then a fault also hid nibbles). The
        # ack is made and the packet kept (`resume`): a far end that waited answers the
        # ack at once, and its next symbol, within RESUME_CYCLES, goes on with the packet
        # (a lost ack then costs nothing); if none comes by then, the packet is dropped
        # and the next symbol starts a new one. A packet with all its nibbles, a bad one,
        # or one begun after a packet was dropped (`clean`: a fault may have cut the
        # packets' bounds) is dropped at once, as before: its EOP may have been sent and
        # lost, and the far end's next symbol may begin the next packet.
        resume = Signal()
        resumable = inside & ~bad & ~long & ~complete & clean
        window = min(self.RESUME_CYCLES, self.timeout_cycles)
        with m.If(silence & ~take):
            m.d.sync += ack.eq(~ack)
            with m.If(resumable):
                m.d.sync += resume.eq(1)
            with m.Else():
                m.d.sync += cut.eq(0)
                restart()
                _saturating_inc(m, self.framing_errors, inside if waits else 1, counted)
        with m.If(take | (starting != 0)):
            m.d.sync += resume.eq(0)
        with m.Elif(resume & (wait == window - 1)):
            m.d.sync += [resume.eq(0), cut.eq(0)]
            restart()
            _saturating_inc(m, self.framing_errors, 1, counted)
        with m.If(done & taken):
            deliver()
            m.d.sync += [done.eq(0), ack.eq(~ack), owed.eq(0)]
        m.d.comb += self.error.eq(Cat(counted).any())
        return m


class AerSpinn(wiring.Component):
    """The AER-SpiNN interface: AER events to SpiNNaker packets and back.

    Outgoing, an AER event becomes a 40-bit multicast packet with key
    ``key_base | address``. Incoming, a normal multicast packet whose key passes the
    filter ``key & rx_key_mask == rx_key_base`` becomes the AER event
    ``(key & ~rx_key_mask)[15:0]`` (40- and 72-bit packets alike; the payload is not
    used by NeuroPod); any other packet is dropped and counted (see :class:`Receiver`).

    Parameters
    ----------
    clk_hz : float
    key_base : int
        Key bits ORed onto every outgoing event's 16-bit address.
    rx_key_base, rx_key_mask : int
        The receive key filter (default 0, 0: every key passes, address ``key[15:0]``).
    tx_timeout_s, rx_timeout_s : float
        See :class:`Transmitter` and :class:`Receiver`.
    synchronise : bool
        Synchronise the AER handshakes (off for the on-chip hops inside the top).
    rx_far_end_waits : bool
        See :class:`Receiver` (``far_end_waits``).

    Members
    -------
    aer_in : In(aer.Bus)
        Events to send to SpiNNaker.
    aer_out : Out(aer.Bus)
        Events received from SpiNNaker.
    tx : Out(Link)
        The outgoing 2-of-7 link.
    rx : In(Link)
        The incoming 2-of-7 link.
    errors : Out(StructLayout)
        The link's error counters and the overdue-ack flag: ``header`` counts packets
        dropped for a type other than multicast or emergency routing, ``filtered`` those
        whose key is outside the filter; ``error`` is high in each cycle in which one of
        the receive counters counts (:class:`Receiver`'s ``error``).
    """

    ErrorLayout = data.StructLayout({
        "timeout": 1, "timeouts": 8, "parity": 8, "framing": 8, "symbol": 8,
        "header": 8, "filtered": 8, "error": 1,
    })

    def __init__(self, clk_hz, key_base=0, tx_timeout_s=100e-6, rx_timeout_s=10e-6,
                 synchronise=True, rx_key_base=0, rx_key_mask=0, rx_far_end_waits=True):
        _timeout_cycles(clk_hz, tx_timeout_s)
        _timeout_cycles(clk_hz, rx_timeout_s)
        if not isinstance(rx_far_end_waits, bool):
            raise TypeError(f"rx_far_end_waits must be True or False, not "
                            f"{rx_far_end_waits!r}")
        self.rx_far_end_waits = rx_far_end_waits
        if isinstance(key_base, bool) or not isinstance(key_base, int) or \
                not 0 <= key_base < 1 << 32:
            raise ValueError(f"key base must be a 32-bit unsigned integer, not {key_base!r}")
        self.clk_hz = clk_hz
        self.key_base = key_base
        self.rx_key_base, self.rx_key_mask = _key_filter(rx_key_base, rx_key_mask)
        self.tx_timeout_s = tx_timeout_s
        self.rx_timeout_s = rx_timeout_s
        if not isinstance(synchronise, bool):
            raise TypeError(f"synchronise must be True or False, not {synchronise!r}")
        self.synchronise = synchronise
        super().__init__({
            "aer_in": In(aer.Bus),
            "aer_out": Out(aer.Bus),
            "tx": Out(Link),
            "rx": In(Link),
            "errors": Out(self.ErrorLayout),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.aer_rx = aer_rx = aer.Receiver(synchronise=self.synchronise)
        m.submodules.link_tx = tx = Transmitter(self.clk_hz, self.tx_timeout_s)
        m.submodules.link_rx = rx = Receiver(self.clk_hz, self.rx_timeout_s,
                                             self.rx_key_base, self.rx_key_mask,
                                             self.rx_far_end_waits)
        m.submodules.aer_tx = aer_tx = aer.EventSender(synchronise=self.synchronise)
        wiring.connect(m, wiring.flipped(self.aer_in), aer_rx.aer)
        wiring.connect(m, aer_tx.aer, wiring.flipped(self.aer_out))
        wiring.connect(m, tx.link, wiring.flipped(self.tx))
        wiring.connect(m, wiring.flipped(self.rx), rx.link)

        m.d.comb += [
            tx.packets.valid.eq(aer_rx.events.valid),
            tx.packets.payload.key.eq(self.key_base | aer_rx.events.payload),
            tx.packets.payload.has_payload.eq(0),
            aer_rx.events.ready.eq(tx.packets.ready),

            aer_tx.events.valid.eq(rx.packets.valid),
            aer_tx.events.payload.eq((rx.packets.payload.key &
                                      (~self.rx_key_mask & 0xffffffff))[:16]),
            rx.packets.ready.eq(aer_tx.events.ready),

            self.errors.timeout.eq(tx.timeout),
            self.errors.timeouts.eq(tx.timeouts),
            self.errors.parity.eq(rx.parity_errors),
            self.errors.framing.eq(rx.framing_errors),
            self.errors.symbol.eq(rx.symbol_errors),
            self.errors.header.eq(rx.header_errors),
            self.errors.filtered.eq(rx.key_drops),
            self.errors.error.eq(rx.error),
        ]
        return m
