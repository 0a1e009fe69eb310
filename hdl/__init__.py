"""Amaranth 0.5 gateware of the NeuroPod FPGA top module (XC7A75T, 48 MHz).

One concept per module, so the module is the namespace:

* :mod:`.selector` -- ``selector.GaitSelector``: buttons, debounce, gait counter, LEDs;
* :mod:`.aer` -- ``aer.Sender`` (AER out) and ``aer.Receiver`` (AER in), 4-phase, active low;
* :mod:`.decoder` -- ``decoder.PatternDecoder``: AER address to the 24 servo actions;
* :mod:`.servo` -- ``servo.PWMBlock``: the 12 servo pulse generators;
* :mod:`.calibration` -- the one table a user edits: per-joint pulse widths and limits.
"""
