"""Truncated Fourier series fitted to periodic (or periodic-plus-linear) gait signals.

Used for the human reference of Kelly & Wensing 2024 (§2.2: vertical CoM ``fourier8``; fore-aft CoM a linear
treadmill term plus ``fourier8``) and for the harmonic amplitudes/phases of Zhao et al. 2023 (eqs. 6–7, with the
SPEC_NOTES §1.1 correction φ_n = atan2(a_n, b_n)).

Series form (t in seconds, ω = 2π/T)::

    y(t) = a0 + c1·t + Σ_{n=1..N} [a_n cos(nωt) + b_n sin(nωt)]
         = a0 + c1·t + Σ_n C_n sin(nωt + φ_n),   C_n = √(a_n² + b_n²),  φ_n = atan2(a_n, b_n)

Note ``a0`` here is the mean itself (the paper's a0/2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitmodels.errors import InsufficientDataError, InvalidParameterError


@dataclass(frozen=True)
class FourierSeries:
    """A fitted series; call it to evaluate the value or a time derivative.

    Attributes
    ----------
    period_s : float
        Fundamental period T [s].
    a0 : float
        Constant term (signal units).
    a, b : (N,) arrays
        Cosine and sine coefficients of harmonics 1..N.
    slope : float
        Linear-trend coefficient c1 [units/s]; 0 for a purely periodic series.
    """

    period_s: float
    a0: float
    a: np.ndarray
    b: np.ndarray
    slope: float = 0.0

    @property
    def n_harmonics(self) -> int:
        return int(len(self.a))

    @property
    def omega(self) -> float:
        return 2.0 * np.pi / self.period_s

    def __call__(self, t: np.ndarray | float, deriv: int = 0) -> np.ndarray:
        """Evaluate the series (``deriv=0``) or its first/second time derivative at times ``t`` [s]."""
        if deriv not in (0, 1, 2):
            raise InvalidParameterError(f"FourierSeries derivative order must be 0, 1 or 2, got {deriv}")
        t = np.asarray(t, dtype=float)
        n = np.arange(1, self.n_harmonics + 1)
        w = n * self.omega  # (N,)
        arg = np.multiply.outer(t, w)
        c, s = np.cos(arg), np.sin(arg)
        if deriv == 0:
            return self.a0 + self.slope * t + c @ self.a + s @ self.b
        if deriv == 1:
            return self.slope + (-s * w) @ self.a + (c * w) @ self.b
        return (-c * w**2) @ self.a + (-s * w**2) @ self.b

    def amplitudes_phases(self) -> tuple[np.ndarray, np.ndarray]:
        """Zhao et al. 2023 eq. 7: amplitudes C_n and phases φ_n = atan2(a_n, b_n) [rad] (SPEC_NOTES §1.1 fix)."""
        return np.hypot(self.a, self.b), np.arctan2(self.a, self.b)

    @classmethod
    def from_amplitudes_phases(
        cls, amplitudes: np.ndarray, phases: np.ndarray, period_s: float, a0: float = 0.0
    ) -> FourierSeries:
        """Build ``a0 + Σ C_n sin(nωt + φ_n)`` (Zhao eq. 8 form) as a series."""
        amp = np.asarray(amplitudes, dtype=float)
        ph = np.asarray(phases, dtype=float)
        return cls(period_s=float(period_s), a0=float(a0), a=amp * np.sin(ph), b=amp * np.cos(ph))


def fit_fourier(
    t: np.ndarray, y: np.ndarray, period_s: float, n_harmonics: int = 8, *, linear: bool = False
) -> FourierSeries:
    """Least-squares fit of a truncated Fourier series (optionally plus a linear trend) to samples ``y(t)``.

    Parameters
    ----------
    t : (n,) array, s
    y : (n,) array
    period_s : float
        Fundamental period [s] (the mean gait-cycle duration).
    n_harmonics : int
        Number of harmonics N (8 in Kelly & Wensing 2024).
    linear : bool
        Add a c1·t term (fore-aft CoM on a treadmill in the belt frame, Kelly & Wensing 2024 §2.2).

    Raises
    ------
    InsufficientDataError
        Fewer finite samples than coefficients.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if period_s <= 0 or not np.isfinite(period_s):
        raise InvalidParameterError(f"Fourier fit needs a positive period, got {period_s!r} s")
    ok = np.isfinite(t) & np.isfinite(y)
    n_coef = 1 + 2 * n_harmonics + int(linear)
    if ok.sum() < n_coef:
        raise InsufficientDataError(
            f"Fourier fit with {n_harmonics} harmonics needs at least {n_coef} finite samples, got {int(ok.sum())}"
        )
    t, y = t[ok], y[ok]
    w = 2.0 * np.pi / period_s * np.arange(1, n_harmonics + 1)
    arg = np.multiply.outer(t, w)
    cols = [np.ones_like(t)] + ([t] if linear else []) + [np.cos(arg), np.sin(arg)]
    design = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    k = 1 + int(linear)
    return FourierSeries(
        period_s=float(period_s),
        a0=float(coef[0]),
        a=coef[k : k + n_harmonics],
        b=coef[k + n_harmonics :],
        slope=float(coef[1]) if linear else 0.0,
    )
