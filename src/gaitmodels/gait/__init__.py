"""Gait layer: events, cycles, centre of mass, averaged cycles and Fourier fits (no file reading here)."""
