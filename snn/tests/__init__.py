"""Tests of the spiking CPG (pytest; plain Python)."""
