"""Constants shared by every module: physics and the package version."""

G: float = 9.81
"""Gravitational acceleration [m/s²]; the value all three papers use (Kelly & Wensing 2024, Table 1)."""

VERSION: str = "0.1.0"
"""The package version (``gaitmodels.__version__``); stored with every study definition."""

BLAS_THREAD_VARS: tuple[str, ...] = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that set the BLAS/OpenMP thread count; the study's workers and the CLI run one thread
unless the user set one of them (the problems here are small: a thread pool only busy-waits)."""
