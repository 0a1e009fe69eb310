"""cocotb test benches (under Verilator) for the NeuroPod gateware, run from pytest."""
