"""The top as the co-simulation sees it: NeuroPod's ports, with the 12 servo pins as one
bus (one watched signal instead of twelve keeps the simulation fast)."""

from amaranth import Cat, Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from npod.hdl.spinnlink import Link
from npod.hdl.top import NeuroPod

__all__ = ["SimTop"]


class SimTop(wiring.Component):
    def __init__(self, config=None):
        self.top = NeuroPod(config)
        super().__init__({
            "up": In(1), "down": In(1), "leds": Out(2), "status_leds": Out(2),
            "tx": Out(Link), "rx": In(Link), "pwm_bus": Out(12),
            "status": Out(self.top.status.shape()),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.top = top = self.top
        m.d.comb += [top.up.eq(self.up), top.down.eq(self.down),
                     self.leds.eq(top.leds), self.status_leds.eq(top.status_leds),
                     self.status.eq(top.status),
                     self.pwm_bus.eq(Cat(top.pwm[i] for i in range(12)))]
        wiring.connect(m, top.tx, wiring.flipped(self.tx))
        wiring.connect(m, wiring.flipped(self.rx), top.rx)
        return m
