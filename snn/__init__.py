"""The spiking CPG of NeuroPod (placeholder; filled in below)."""
