"""CPG pattern decoder: AER address to the 24 servo action enables.

Ref: docs/spec.md §3. Address a < 12 is "forward" for servo a, 12 <= a < 24 is
"backward" for servo a - 12, in the joint order of :mod:`.calibration`.
"""

from amaranth import *
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

__all__ = ["N_ACTIONS", "PatternDecoder"]

#: Number of servo actions: 12 forward (bits 0..11) then 12 backward (bits 12..23).
N_ACTIONS = 24


class PatternDecoder(wiring.Component):
    """Turns each AER event into a one-cycle pulse on one of 24 action enables.

    The decoder is combinational (always ready): the enable pulses in the same cycle as
    the event's transfer and is registered by the PWM block. An address of 24 or more
    moves nothing and counts in ``errors``, which saturates at its maximum instead of
    wrapping, so that a flood of bad events never reads as none.

    Parameters
    ----------
    error_bits : int
        Width of the error counter (default 8: up to 255).

    Members
    -------
    events : In(stream.Signature(16))
        AER events (from AER in).
    enables : Out(24)
        Bit a pulses for one cycle when address a arrives.
    errors : Out(error_bits)
        Events dropped because their address is 24 or more (saturating).
    error : Out(1)
        High in the cycle of each such event (for a flag that needs no counter).
    """

    def __init__(self, error_bits=8):
        if not isinstance(error_bits, int) or error_bits < 1:
            raise ValueError(f"error counter width must be a positive integer, not {error_bits!r}")
        super().__init__({
            "events": In(stream.Signature(16)),
            "enables": Out(N_ACTIONS),
            "errors": Out(error_bits),
            "error": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        addr = self.events.payload
        fire = self.events.valid & self.events.ready
        known = addr < N_ACTIONS
        m.d.comb += self.events.ready.eq(1)
        # One comparison per enable maps to one LUT6 each (addr[4:0] and `hit`), where
        # a shifter would cost half as much again.
        hit = fire & known
        m.d.comb += self.enables.eq(Cat(hit & (addr[:5] == a) for a in range(N_ACTIONS)))
        m.d.comb += self.error.eq(fire & ~known)
        with m.If(self.error & (self.errors != (1 << len(self.errors)) - 1)):
            m.d.sync += self.errors.eq(self.errors + 1)
        return m
