"""The blocks of the top module in their default (robot) configuration, by report key.

Lint, synthesis and the report iterate over this one table.
"""

from .aer import Receiver, Sender
from .decoder import PatternDecoder
from .selector import GaitSelector
from .servo import PWMBlock
from .spinnlink import AerSpinn
from .top import NeuroPod

__all__ = ["BLOCKS", "PAPER"]

#: Report key -> factory of a fresh component (conversion elaborates it).
BLOCKS = {
    "selector": lambda: GaitSelector(clk_hz=48e6),
    "aer_out": lambda: Sender(),
    "aer_spinn": lambda: AerSpinn(clk_hz=48e6),
    "aer_in": lambda: Receiver(),
    "decoder": lambda: PatternDecoder(),
    "pwm": lambda: PWMBlock(clk_hz=48e6),
    "top": lambda: NeuroPod(),
}

#: The paper's table (SPEC.md section 2): LUTs, registers, delay in cycles.
PAPER = {
    "selector": {"luts": 2, "regs": 4, "cycles": 1, "name": "CPG pattern selector"},
    "aer_out": {"luts": 7, "regs": 5, "cycles": 5, "name": "AER out"},
    "aer_spinn": {"luts": 213, "regs": 272, "cycles": 66, "name": "AER-SpiNN interface"},
    "aer_in": {"luts": 7, "regs": 10, "cycles": 2, "name": "AER in"},
    "decoder": {"luts": 12, "regs": 24, "cycles": 1, "name": "CPG pattern decoder"},
    "pwm": {"luts": 720, "regs": 576, "cycles": 91, "name": "PWM generator block"},
    "top": {"luts": 986, "regs": 893, "cycles": 166, "name": "NeuroPod top"},
}
