"""Physical constants shared by every module."""

G: float = 9.81
"""Gravitational acceleration [m/s²]; the value all three papers use (Kelly & Wensing 2024, Table 1)."""
