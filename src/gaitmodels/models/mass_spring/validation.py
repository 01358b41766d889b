"""Validation of a model pelvis against the measured one: eq. 13 literal with a guard, and E_pp (SPEC_NOTES
§1.4 item 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitmodels.errors import InvalidParameterError, MissingDataError
from gaitmodels.models.mass_spring.profile import (
    StiffnessProfile,
)

# --- validation (eq. 13 and SPEC_NOTES §1.4.4) -------------------------------------------------------------------


@dataclass(frozen=True)
class PelvisErrors:
    """Model pelvis vs measured: ``e_pp`` = mean|x_meas − x_sol| / p-p(x_meas) (primary), ``rmse_pp`` = RMSE / p-p,
    ``e_paper`` = eq. 13 literal (signed mean of (x_meas − x_sol)/x_meas over samples with |x_meas| > eps), sample
    counts."""

    e_pp: float
    rmse_pp: float
    e_paper: float
    n_samples: int
    n_excluded_paper: int


def pelvis_errors(measured: np.ndarray, model: np.ndarray, eps_m: float = 1e-4) -> PelvisErrors:
    """Eq. 13 (kept for reproduction, guarded where |x_meas| ≤ ``eps_m``) and the recommended E_pp and RMSE/p-p.

    Samples where either signal is NaN are ignored. Golden (Table-1 pelvis vs z-up Newton pelvis, 350 samples):
    E_pp = 0.207, RMSE/p-p = 0.240, literal 0.655.
    """
    xm = np.asarray(measured, dtype=float)
    xs = np.asarray(model, dtype=float)
    ok = np.isfinite(xm) & np.isfinite(xs)
    xm, xs = xm[ok], xs[ok]
    if xm.size < 2:
        raise InvalidParameterError("pelvis_errors needs at least two finite sample pairs")
    pp = np.ptp(xm)
    if pp <= 0:
        raise InvalidParameterError("measured pelvis has zero peak-to-peak; the normalised errors are undefined")
    err = xm - xs
    keep = np.abs(xm) > eps_m
    return PelvisErrors(
        e_pp=float(np.mean(np.abs(err)) / pp),
        rmse_pp=float(np.sqrt(np.mean(err**2)) / pp),
        e_paper=float(np.mean(err[keep] / xm[keep])) if keep.any() else float("nan"),
        n_samples=int(xm.size),
        n_excluded_paper=int((~keep).sum()),
    )


def pelvis_validation(
    profile: StiffnessProfile, duration_s: float = 3.5, sample_rate_hz: float = 100.0, eps_m: float = 1e-4
) -> PelvisErrors:
    """Reference vs model pelvis at t = k/F_s, k = 1..duration·F_s (the paper's 3.5 s at 100 Hz = 350 samples).

    The periodic profiles are repeated over the window (SPEC_NOTES §1.4.9).
    """
    if profile.reference_pelvis_z_m is None:
        raise MissingDataError("the profile has no reference (measured) pelvis to validate against")
    t = np.arange(1, int(round(duration_s * sample_rate_hz)) + 1) / sample_rate_hz
    return pelvis_errors(profile.pelvis_at(t, reference=True), profile.pelvis_at(t), eps_m)
