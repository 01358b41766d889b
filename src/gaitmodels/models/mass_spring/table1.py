"""Table 1 of Zhao, Cao & Liao 2023 as data: harmonic coefficients of the universal equations (eqs. 8 and 10).

Each entry is ``y(t) = scale · Σ_n A_n sin(2π n f t + φ_n)`` with A_n dimensionless (per metre of leg length for the
displacements, per body weight M·g for the VGRF of one foot), φ_n in rad, f the stride frequency [Hz]. There is no
A_0 (SPEC_NOTES §1.1, eq. 8); the VGRF needs the explicit offset of SPEC_NOTES §1.3 (applied in
:mod:`gaitmodels.models.mass_spring`, not here). Values transcribed as printed; the Knee/Ankle columns share the
Thigh/Shank phases exactly and the Shank has A4 = 0.006 with φ4 = 0 (possible copy artefacts, kept as printed).
Displacements are z-up (Vicon), SPEC_NOTES §1.1 "sign-convention clash".
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

import numpy as np
import pandas as pd

from gaitmodels.errors import InvalidParameterError
from gaitmodels.gait.fourier import FourierSeries

Scale = Literal["leg_length", "body_weight"]


@dataclass(frozen=True)
class HarmonicCoefficients:
    """Dimensionless harmonic amplitudes and sine phases of one signal (one column of Table 1, eq. 7 form).

    Attributes
    ----------
    amplitudes : (N,) array
        A_n per unit of ``scale`` (per metre of leg length, or per body weight M·g).
    phases : (N,) array
        φ_n [rad] of ``sin(2π n t/T + φ_n)``.
    scale : {"leg_length", "body_weight"}
    """

    amplitudes: np.ndarray
    phases: np.ndarray
    scale: Scale = "leg_length"

    def __post_init__(self) -> None:
        amp = np.asarray(self.amplitudes, dtype=float)
        ph = np.asarray(self.phases, dtype=float)
        if amp.shape != ph.shape or amp.ndim != 1:
            raise InvalidParameterError(
                f"harmonic amplitudes {amp.shape} and phases {ph.shape} must be 1-D arrays of the same length"
            )
        object.__setattr__(self, "amplitudes", amp)
        object.__setattr__(self, "phases", ph)

    def unit_series(self) -> FourierSeries:
        """The series per unit scale over one cycle of normalised time (period 1, argument t/T)."""
        return FourierSeries.from_amplitudes_phases(self.amplitudes, self.phases, period_s=1.0)


def _entry(amp: list[float], ph: list[float], scale: Scale = "leg_length") -> HarmonicCoefficients:
    return HarmonicCoefficients(np.array(amp), np.array(ph), scale)


TABLE1: Mapping[str, HarmonicCoefficients] = MappingProxyType(
    {
        "pelvis": _entry([0.007, 0.018], [-0.93, -0.49]),
        "thigh": _entry([0.014, 0.014, 0.009], [-0.59, -1.04, -2.14]),
        "knee": _entry([0.019, 0.017, 0.011], [-0.59, -1.04, -2.14]),
        "shank": _entry([0.022, 0.019, 0.016, 0.006], [1.08, 0.61, 0.10, 0.0]),
        "ankle": _entry([0.073, 0.040, 0.018, 0.006], [1.08, 0.61, 0.10, 0.0]),
        "vgrf": _entry([0.58, 0.08, 0.22, 0.03, 0.07, 0.03], [2.47, 3.18, 0.98, 3.13, -0.42, 1.15], "body_weight"),
    }
)
"""Zhao et al. 2023 Table 1 (14 healthy adults): displacement signals per leg length,
VGRF (one foot) per body weight."""

#: Columns of a coefficient table as a flat table (CSV): one row per (signal, harmonic).
TABLE_COLUMNS = ("signal", "harmonic", "amplitude", "phase_rad", "scale")


def table_to_frame(table: Mapping[str, HarmonicCoefficients]) -> pd.DataFrame:
    """A coefficient table (e.g. :data:`TABLE1` or a cohort table) as rows ``signal, harmonic (1…N), amplitude,
    phase_rad, scale`` — the CSV layout :func:`table_from_frame` and ``gaitmodels stiffness --table`` read."""
    rows = [{"signal": sig, "harmonic": n + 1, "amplitude": a, "phase_rad": ph, "scale": c.scale}
            for sig, c in table.items() for n, (a, ph) in enumerate(zip(c.amplitudes, c.phases))]
    return pd.DataFrame(rows, columns=list(TABLE_COLUMNS))


def table_from_frame(df: pd.DataFrame, *, source: str = "coefficient table") -> Mapping[str, HarmonicCoefficients]:
    """The inverse of :func:`table_to_frame`. Every signal of :data:`TABLE1` must be present, with harmonics
    numbered 1…N without gaps, finite values and the scale of its Table 1 entry; InvalidParameterError naming
    ``source``, the signal and the fix otherwise."""
    missing = [c for c in TABLE_COLUMNS if c not in df.columns]
    if missing:
        raise InvalidParameterError(f"{source}: columns {missing} are missing; expected {list(TABLE_COLUMNS)}")
    out = {}
    for sig, ref in TABLE1.items():
        rows = df[df["signal"] == sig].sort_values("harmonic")
        if rows.empty:
            raise InvalidParameterError(f"{source}: no rows for signal {sig!r}; a table needs {sorted(TABLE1)}")
        n = pd.to_numeric(rows["harmonic"], errors="coerce").to_numpy(float)
        amp = pd.to_numeric(rows["amplitude"], errors="coerce").to_numpy(float)
        ph = pd.to_numeric(rows["phase_rad"], errors="coerce").to_numpy(float)
        if not np.array_equal(n, np.arange(1, len(rows) + 1)) or not np.isfinite(np.r_[amp, ph]).all():
            raise InvalidParameterError(f"{source}: signal {sig!r} needs harmonics 1…N with numeric amplitude and "
                                        "phase_rad on every row")
        scales = set(rows["scale"])
        if scales != {ref.scale}:
            raise InvalidParameterError(f"{source}: signal {sig!r} has scale {sorted(scales)}; it must be "
                                        f"{ref.scale!r} (per leg length for displacements, per body weight for vgrf)")
        out[sig] = HarmonicCoefficients(amp, ph, ref.scale)
    return MappingProxyType(out)
