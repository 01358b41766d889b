"""Per-subject harmonic coefficients (eq. 7, atan2) and the cohort mean table (the step that produced Table 1)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Literal

import numpy as np

from gaitmodels.errors import InvalidParameterError
from gaitmodels.gait.fourier import FourierSeries, fit_fourier
from gaitmodels.models.mass_spring.equations import (
    Signal,
    cycle_grid,
)
from gaitmodels.models.mass_spring.table1 import HarmonicCoefficients, Scale

# --- harmonics and the cohort table (eq. 7, Table 1 generalisation) ------------------------------------------------


def harmonic_coefficients(
    signal: Signal,
    scale_value: float,
    *,
    scale: Scale = "leg_length",
    cycle_period_s: float | None = None,
    n_harmonics: int = 6,
) -> HarmonicCoefficients:
    """Eq. 7 (with atan2): amplitudes per leg length [m] (or per body weight [N]) and sine phases of one signal.

    ``signal`` is a FourierSeries or samples on the uniform cycle grid (then fitted with ``n_harmonics``; the period
    only sets time units, the default 1 = cycle fraction).
    """
    if not (np.isfinite(scale_value) and scale_value > 0):
        raise InvalidParameterError(f"scale_value ({scale}) must be positive, got {scale_value!r}")
    if not isinstance(signal, FourierSeries):
        y = np.asarray(signal, dtype=float)
        period = cycle_period_s or 1.0
        signal = fit_fourier(cycle_grid(y.size) * period, y, period, n_harmonics)
    amp, ph = signal.amplitudes_phases()
    return HarmonicCoefficients(amp / scale_value, ph, scale)


def cohort_coefficients(
    subjects: Sequence[HarmonicCoefficients], method: Literal["amplitude_phase", "complex"] = "amplitude_phase"
) -> HarmonicCoefficients:
    """Cohort mean of one signal's coefficients (the generalisation step that produced Table 1).

    ``"amplitude_phase"`` (default, the paper's step: "the mean of the ratio and the initial phase"): arithmetic mean
    of the amplitudes and the *circular* mean of the phases (an arithmetic mean of angles breaks at ±π).
    ``"complex"``: mean of the complex harmonics A e^{iφ} (the mean waveform; amplitudes shrink where phases
    scatter). Subjects with fewer harmonics are zero-padded.
    """
    if not subjects:
        raise InvalidParameterError("cohort_coefficients needs at least one subject")
    if method not in ("amplitude_phase", "complex"):
        raise InvalidParameterError(f"method must be 'amplitude_phase' or 'complex', got {method!r}")
    scales = {c.scale for c in subjects}
    if len(scales) > 1:
        raise InvalidParameterError(f"cannot average coefficients with different scales {sorted(scales)}")
    n = max(c.amplitudes.size for c in subjects)
    amp = np.array([np.pad(c.amplitudes, (0, n - c.amplitudes.size)) for c in subjects])
    ph = np.array([np.pad(c.phases, (0, n - c.phases.size)) for c in subjects])
    if method == "complex":
        mean = np.mean(amp * np.exp(1j * ph), axis=0)
        return HarmonicCoefficients(np.abs(mean), np.angle(mean), scales.pop())
    return HarmonicCoefficients(amp.mean(axis=0), np.angle(np.mean(np.exp(1j * ph), axis=0)), scales.pop())


def cohort_table(
    subject_tables: Sequence[Mapping[str, HarmonicCoefficients]],
    method: Literal["amplitude_phase", "complex"] = "amplitude_phase",
) -> Mapping[str, HarmonicCoefficients]:
    """A Table-1-like mapping for a population: :func:`cohort_coefficients` per signal present in every subject."""
    if not subject_tables:
        raise InvalidParameterError("cohort_table needs at least one subject table")
    keys = set.intersection(*(set(t) for t in subject_tables))
    return MappingProxyType({k: cohort_coefficients([t[k] for t in subject_tables], method) for k in sorted(keys)})
