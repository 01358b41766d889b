"""Constants shared by every module: physics and the package version."""

G: float = 9.81
"""Gravitational acceleration [m/s²]; the value all three papers use (Kelly & Wensing 2024, Table 1)."""

VERSION: str = "0.1.0"
"""The package version (``gaitmodels.__version__``); stored with every study definition."""
