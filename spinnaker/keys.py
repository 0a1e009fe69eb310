"""The routing keys between NeuroPod's FPGA and SpiNNaker: the one table.

Ref: docs/spec.md §5 (a multicast packet carries a 32-bit routing key; the SpiNNaker
team's AER bridge sends key = virtual key | AER address and decodes key[15:0]),
docs/spec.md §3 (the 24 output addresses), docs/spinnaker.md.

Two key blocks, each a SpiNNaker (key, mask) pair: a key ``k`` is in the block when
``k & mask == base``.

``GAIT``
    What the FPGA sends for gait ``g`` (0 walk, 1 trot, 2 run): key ``GAIT.base | g``.
    The sPyNNaker script's input device on SpiNNaker link 0 declares this block as its
    fixed key and mask, so the board routes those keys to selector neuron ``g``.
    ``hdl.top.Config`` sends it as ``key_base | (gait_base + g)``.
``OUTPUT``
    What the FPGA accepts from SpiNNaker (the receive key filter of the link, issue 10
    item 7): a key in the block is the output address ``k & ~mask`` (here also
    ``k[15:0]``, what ``AerSpinn`` decodes today); any other key is dropped and counted.
    Address ``s`` is servo ``s`` forward (FW), ``12 + s`` servo ``s`` backward (BW).

sPyNNaker 1!7.4.1 allocates a neuron population's keys itself: it has no supported
way to fix them (its old partition constraints are gone; only devices declare fixed
keys). The generated script therefore lays out the graph so that the allocator gives
the output population this block (its edge to the FPGA is the first in the graph, with
no colour bits), and checks the keys sPyNNaker allocated after mapping, before the
network starts. The key check of ``make test`` does the same on virtual SpiNN-3 and
SpiNN-5 boards from sPyNNaker's own reports. If another sPyNNaker allocates another
block whose low 16 bits are 0, change ``OUTPUT`` here, then ``make bitstream`` (the
FPGA's Config takes its filter from this table) and ``make spinnaker``; a block with
other low bits needs the filter to pass ``key & ~mask`` as the address, which
``AerSpinn`` (``key[15:0]``) does not do yet: see docs/spinnaker.md.

The blocks must not overlap. The trap this check guards against: with the outputs
pinned at base 0 and the gait keys at 0..2, sPyNNaker maps without an error in its
default mode, while on a board outputs 0..2 would be routed back into the selector;
only its Debug mode's compression check notices.
"""

from collections import namedtuple

__all__ = ["KeyBlock", "KeyTableError", "N_GAITS", "N_SERVOS", "N_ADDRESSES",
           "GAIT", "OUTPUT", "address", "check", "fpga_config"]

FULL = 0xFFFF_FFFF

#: Gait codes 0 walk, 1 trot, 2 run (docs/spec.md §1).
N_GAITS = 3
#: Servos, in the joint order of docs/spec.md §3.
N_SERVOS = 12
#: Output addresses: FW ``s`` is ``s``, BW ``s`` is ``12 + s`` (docs/spec.md §3).
N_ADDRESSES = 2 * N_SERVOS

#: The board's default time_scale_factor: a 1 ms network tick takes this many ms of wall
#: time (the robot's, docs/spinnaker.md). The sPyNNaker application runs at it unless
#: told otherwise, and the FPGA paces its gait packets by it (``hdl.top.Config``): on
#: SpiNNaker every packet is one spike, and two gait spikes in one tick add up.
TIME_SCALE_FACTOR = 100
#: One network tick of wall time at that factor, in seconds.
TICK_S = 1e-3 * TIME_SCALE_FACTOR



class KeyTableError(ValueError):
    """A key table that cannot work; the message is one line naming the problem."""


class KeyBlock(namedtuple("KeyBlock", "name base mask n")):
    """``n`` consecutive keys from ``base`` in the aligned block ``(base, mask)``."""

    __slots__ = ()

    @property
    def size(self):
        """Keys in the block (``~mask + 1``)."""
        return (~self.mask & FULL) + 1

    def __contains__(self, key):
        return key & self.mask == self.base

    def key(self, index):
        """The key of ``index`` (0 <= index < n)."""
        if not isinstance(index, int) or not 0 <= index < self.n:
            raise ValueError(f"{self.name}: index {index!r} is not in 0..{self.n - 1}")
        return self.base | index

    def index(self, key):
        """The index a key stands for, or None if the key is not one of the ``n``."""
        if key not in self:
            return None
        i = key & ~self.mask & FULL
        return i if i < self.n else None

    def overlaps(self, other):
        """Whether some key is in both blocks: true when the bases agree on every bit
        that both masks cover."""
        both = self.mask & other.mask
        return self.base & both == other.base & both

    def __str__(self):
        return f"{self.name} 0x{self.base:08X}/0x{self.mask:08X} ({self.n} of {self.size} keys)"


#: The gait spikes the FPGA sends (the input device's fixed key and mask).
GAIT = KeyBlock("gait", 0x0001_0000, 0xFFFF_FFFC, N_GAITS)
#: The output keys the FPGA accepts (its receive filter); address = key & ~mask.
OUTPUT = KeyBlock("output", 0x0000_0000, 0xFFFF_FFE0, N_ADDRESSES)


def address(servo, direction):
    """The output address of ``servo`` (0..11) moving ``"FW"`` or ``"BW"``."""
    if not isinstance(servo, int) or not 0 <= servo < N_SERVOS:
        raise ValueError(f"servo {servo!r} is not in 0..{N_SERVOS - 1}")
    if direction not in ("FW", "BW"):
        raise ValueError(f"direction {direction!r} is not 'FW' or 'BW'")
    return servo + (N_SERVOS if direction == "BW" else 0)


def _check_block(b):
    for field in ("base", "mask"):
        v = getattr(b, field)
        if not isinstance(v, int) or not 0 <= v <= FULL:
            raise KeyTableError(f"{b.name}: {field} {v!r} is not a 32-bit unsigned integer")
    inv = ~b.mask & FULL
    if inv & (inv + 1):
        raise KeyTableError(f"{b.name}: mask 0x{b.mask:08X} is not ones followed by zeros")
    if b.base & inv:
        raise KeyTableError(f"{b.name}: base 0x{b.base:08X} has bits outside mask "
                            f"0x{b.mask:08X} (not aligned to its block)")
    if not isinstance(b.n, int) or not 0 < b.n <= b.size:
        raise KeyTableError(f"{b.name}: {b.n!r} keys do not fit in a block of {b.size}")


def check(gait=GAIT, output=OUTPUT):
    """Refuse a table that cannot work: raise :class:`KeyTableError` (one line).

    Each block must be a 32-bit aligned (key, mask) block holding its keys; the FPGA
    must be able to send each gait key as ``key_base | address`` with a 16-bit
    address; each output key's address (``key & ~mask``) must be its ``key[15:0]``;
    and the two blocks must not overlap (a key of both would loop between the
    selector and the FPGA)."""
    _check_block(gait)
    _check_block(output)
    if gait.n != N_GAITS:
        raise KeyTableError(f"gait: {gait.n} keys, but there are {N_GAITS} gaits")
    if output.n != N_ADDRESSES:
        raise KeyTableError(f"output: {output.n} keys, but there are {N_ADDRESSES} "
                            "output addresses")
    if (gait.base & 0xFFFF) + gait.n > 0x1_0000:
        raise KeyTableError(f"gait: keys 0x{gait.base:08X}.. cross a 16-bit boundary; "
                            "the FPGA sends key_base | 16-bit address")
    if output.base & 0xFFFF or output.size > 0x1_0000:
        raise KeyTableError(f"output: base 0x{output.base:08X} / mask 0x{output.mask:08X}"
                            ": the address (key & ~mask) must be key[15:0]")
    if gait.overlaps(output):
        raise KeyTableError(f"{gait} and {output} overlap: a key in both would be "
                            "routed from the FPGA back to it, or from the outputs into "
                            "the selector")


def fpga_config(gait=GAIT, output=OUTPUT):
    """The FPGA's key settings (``hdl.top.Config`` fields) for a checked table."""
    check(gait, output)
    return {"key_base": gait.base & 0xFFFF_0000, "gait_base": gait.base & 0xFFFF,
            "rx_key_base": output.base, "rx_key_mask": output.mask}


check()
