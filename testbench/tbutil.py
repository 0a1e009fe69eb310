"""Small helpers shared by the cocotb tests (run inside the simulator process)."""

from cocotb.triggers import FallingEdge, ReadOnly, RisingEdge, Timer

from .harness import config

__all__ = ["now", "settle", "wait_cycles", "reset", "edge_cycle"]


def now(dut):
    """The wrapper's cycle counter: rising clock edges since time 0."""
    return int(dut.cycle.value)


async def settle(dut):
    """Move to the next falling edge: inputs written here are sampled at the next rising edge."""
    await FallingEdge(dut.clk)


async def wait_cycles(dut, n):
    """Let ``n`` clock cycles pass without waking Python on each edge."""
    if n > 0:
        await Timer(n * config()["period_ps"], "ps")


async def reset(dut, cycles=3):
    """Hold the synchronous reset for ``cycles`` clock cycles, then release at a falling edge."""
    await settle(dut)
    dut.rst.value = 1
    await wait_cycles(dut, cycles)
    dut.rst.value = 0


async def edge_cycle(signal, dut, rising=True):
    """Wait for ``signal`` to rise (or fall) and return the clock edge number it changed at."""
    await (RisingEdge(signal) if rising else FallingEdge(signal))
    await ReadOnly()
    return now(dut)
