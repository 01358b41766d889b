"""Multi-mass-spring model of vertical knee and hip stiffness over the whole gait cycle (Zhao, Cao & Liao 2023).

Five vertical masses (pelvis/HAT ``m``, thighs ``m_t``, shanks+feet ``m_s``; de Leva 1996) joined by zero-rest-length
springs on displacements (hip ``k_h``: pelvis–thigh, knee ``k_k``: thigh–shank), the vertical GRF acting on the shank
masses (eq. 1). Implemented:

* segment masses (SPEC_NOTES §1.2), the universal equations from Table 1 (eq. 8; VGRF eq. 10 with the explicit
  A₀ = 0.5 Mg offset per foot, SPEC_NOTES §1.3), the contralateral limb by the half-cycle shift (eqs. 9/11 corrected:
  harmonic n × (−1)ⁿ; the printed ``+(i−1)π`` returns the same limb);
* knee stiffness (eq. 3 corrected: shank, not knee, series), hip stiffness (eq. 5), and the pelvis from the
  whole-body Newton law (eq. 4 corrected, periodic zero-mean solution harmonic by harmonic). The printed quadratic of
  eq. 4 (with the C-coefficient typo kept) is :func:`paper_eq4_literal`, for reproduction only: it returns (nearly)
  a thigh displacement, x_lt or x_rt (SPEC_NOTES §1.1);
* validation metrics (eq. 13 literal with a guard, and the recommended E_pp, SPEC_NOTES §1.4 item 4);
* per-subject harmonic coefficients (eq. 7 with atan2) and the cohort mean table (the step that produced Table 1).

Coordinates. Inputs are z-up displacements [m] (Table 1 comes from Vicon). Internally the equations are written in the
paper's down-positive model coordinate ``x``: by default x = −z (physically consistent, SPEC_NOTES §1.4 item 1);
with ``paper_literal=True`` the z-up series are used as x unchanged, which is what printed eq. 12 does. Stiffness is a
ratio and needs no conversion; the pelvis is returned in the frame of the inputs.

Stiffness values change sign and pass through poles where the spring length (thigh–shank or pelvis–thigh
displacement difference) vanishes; the paper calls them "discontinuities of the first kind". They are masked, not
hidden: masks and pole locations (cycle fractions) are part of :class:`StiffnessProfile`. All core functions
broadcast over leading batch dimensions (time/cycle on the last axis).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Literal

import numpy as np
import pandas as pd

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable, jsonable
from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError, MissingDataError
from gaitmodels.gait.fourier import FourierSeries, fit_fourier
from gaitmodels.models.zhao_table1 import TABLE1, HarmonicCoefficients, Scale
from gaitmodels.trial import HUMAN_RANGES, Sex

ArrayLike = float | np.ndarray
Signal = np.ndarray | FourierSeries
PelvisMethod = Literal["newton", "paper_eq4_literal"]
VgrfNegative = Literal["keep", "clip", "stance_mask"]
Symmetry = Literal["paper", "measured"]
SYMMETRIES = ("paper", "measured")

# --- segment masses (de Leva 1996 as used by the paper, SPEC_NOTES §1.2) -----------------------------------------

DE_LEVA_1996: Mapping[str, Mapping[str, tuple[float, float]]] = MappingProxyType(
    {
        "male": MappingProxyType({"thigh": (0.1416, 0.4095), "shank": (0.0433, 0.4459), "foot": (0.0137, 0.4415)}),
        "female": MappingProxyType({"thigh": (0.1478, 0.3612), "shank": (0.0481, 0.4416), "foot": (0.0129, 0.4014)}),
    }
)
"""de Leva 1996 Table 4, lower limb: (mass fraction of body mass, centre-of-mass location as a fraction of the
segment length from the proximal endpoint). Endpoints: thigh hip joint centre → knee joint centre; shank knee joint
centre → lateral malleolus; foot heel → tip of the longest toe."""

SEGMENT_FRACTIONS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        sex: MappingProxyType({"thigh": d["thigh"][0], "shank_foot": d["shank"][0] + d["foot"][0]})
        for sex, d in DE_LEVA_1996.items()
    }
)
"""Per-segment mass fractions (one limb). HAT = head + trunk + 2·(upper arm + forearm + hand) is the remainder
1 − 2·(thigh + shank_foot): 0.6028 (male, = de Leva) and 0.5824 (female, the paper's value, which absorbs the
0.0001 rounding remainder of de Leva's female table)."""


@dataclass(frozen=True)
class SegmentMasses:
    """Masses of the five-mass model [kg]: ``hat_kg + 2·thigh_kg + 2·shank_kg == total_kg``.

    ``shank_kg`` is shank + foot (one limb); arrays when the body mass was an array.
    """

    total_kg: ArrayLike
    hat_kg: ArrayLike
    thigh_kg: ArrayLike
    shank_kg: ArrayLike
    sex: Sex


def _check_sex(sex: str) -> Sex:
    if sex not in SEGMENT_FRACTIONS:
        raise InvalidParameterError(f"sex must be 'male' or 'female' (de Leva 1996 fractions), got {sex!r}")
    return sex  # type: ignore[return-value]


def _check_range(name: str, value: ArrayLike, lo: float, hi: float, unit: str, hint: str = "") -> np.ndarray:
    v = np.asarray(value, dtype=float)
    bad = ~np.isfinite(v) | (v < lo) | (v > hi)
    if np.any(bad):
        shown = v[bad].ravel()[0] if v.ndim else float(v)
        raise InvalidParameterError(
            f"{name} must be within {lo:g}–{hi:g} {unit}, got {shown!r}{hint}"
        )
    return v


def _check_mass(mass_kg: ArrayLike) -> np.ndarray:
    lo, hi, unit = HUMAN_RANGES["mass_kg"]
    return _check_range("mass_kg", mass_kg, lo, hi, unit, " (a human body mass in kg)")


def segment_masses(mass_kg: ArrayLike, sex: Sex = "male") -> SegmentMasses:
    """Segment masses after de Leva 1996 as used by Zhao et al. 2023 (SPEC_NOTES §1.2).

    Parameters
    ----------
    mass_kg : float or array
        Body mass M [kg] (> 0).
    sex : {"male", "female"}

    Returns
    -------
    SegmentMasses
        70 kg male: 42.196 / 9.912 / 3.990 kg; female: 40.768 / 10.346 / 4.270 kg.
    """
    fr = SEGMENT_FRACTIONS[_check_sex(sex)]
    m = _check_mass(mass_kg)
    thigh = fr["thigh"] * m
    shank = fr["shank_foot"] * m
    hat = (1.0 - 2.0 * (fr["thigh"] + fr["shank_foot"])) * m
    as_out = (lambda a: float(a)) if m.ndim == 0 else (lambda a: a)
    return SegmentMasses(as_out(m), as_out(hat), as_out(thigh), as_out(shank), sex)


# --- inputs ------------------------------------------------------------------------------------------------------

CADENCE_RANGE_STEPS_PER_MIN = (40.0, 200.0)
LEG_LENGTH_RANGE_M = (0.5, 1.3)


def stride_frequency_from_cadence(cadence_steps_per_min: ArrayLike) -> ArrayLike:
    """Stride frequency f [Hz = strides/s] of eq. 8 from cadence [steps/min]: f = cadence / 120 (SPEC_NOTES §1.4.5).

    Raises
    ------
    InvalidParameterError
        Cadence outside 40–200 steps/min.
    """
    c = _check_range("cadence_steps_per_min", cadence_steps_per_min, *CADENCE_RANGE_STEPS_PER_MIN, "steps/min")
    f = c / 120.0
    return float(f) if f.ndim == 0 else f


def validate_universal_inputs(mass_kg: ArrayLike, leg_length_m: ArrayLike, stride_frequency_hz: ArrayLike) -> None:
    """Check the inputs of the universal equations; raise :class:`InvalidParameterError` naming the field."""
    _check_mass(mass_kg)
    _check_range("leg_length_m", leg_length_m, *LEG_LENGTH_RANGE_M, "m")
    lo, hi = (c / 120.0 for c in CADENCE_RANGE_STEPS_PER_MIN)
    _check_range("stride_frequency_hz", stride_frequency_hz, lo, hi, "Hz", " (= 40–200 steps/min ÷ 120)")


def cycle_grid(n_points: int) -> np.ndarray:
    """Uniform cycle fractions t/T = k/n, k = 0..n−1 (periodic grid, endpoint excluded)."""
    if n_points < 16:
        raise InvalidParameterError(f"n_points must be at least 16 samples per cycle, got {n_points}")
    return np.arange(n_points) / n_points


# --- universal equations (eqs. 8–11) -----------------------------------------------------------------------------


def contralateral(series: FourierSeries) -> FourierSeries:
    """The contralateral limb, y(t − T/2): harmonic n multiplied by (−1)ⁿ
    (eqs. 9 and 11 corrected, SPEC_NOTES §1.1)."""
    sign = (-1.0) ** np.arange(1, series.n_harmonics + 1)
    return replace(series, a=series.a * sign, b=series.b * sign)


def _unit_series(signal: str, side: str, table: Mapping[str, HarmonicCoefficients]) -> FourierSeries:
    if signal not in table:
        raise InvalidParameterError(f"signal must be one of {sorted(table)}, got {signal!r}")
    if side not in ("left", "right"):
        raise InvalidParameterError(f"side must be 'left' or 'right', got {side!r}")
    fs = table[signal].unit_series()
    return contralateral(fs) if side == "right" else fs


def _col(v: ArrayLike) -> np.ndarray:
    """Batch parameter → shape (..., 1) so it broadcasts against the cycle axis."""
    return np.asarray(v, dtype=float)[..., None]


def universal_displacement(
    signal: str,
    leg_length_m: ArrayLike,
    stride_frequency_hz: ArrayLike,
    cycle_fraction: np.ndarray,
    *,
    side: str = "left",
    deriv: int = 0,
    table: Mapping[str, HarmonicCoefficients] = TABLE1,
) -> np.ndarray:
    """Eq. 8 (left) or eq. 9 corrected (right): z-up displacement [m] (or its time derivative) of a Table-1 signal.

    ``y(t) = l Σ A_n sin(2πn f t + φ_n)`` evaluated at t = cycle_fraction / f; derivative ``k`` carries ``f^k``.
    Returns shape ``broadcast(l, f).shape + cycle_fraction.shape``.
    """
    unit = _unit_series(signal, side, table)(np.asarray(cycle_fraction, dtype=float), deriv)
    return _col(leg_length_m) * _col(stride_frequency_hz) ** deriv * unit


def _longest_run_circular(on: np.ndarray) -> np.ndarray:
    """Mask of the longest contiguous (periodic) run of True samples."""
    n = on.size
    if on.all() or not on.any():
        return on.copy()
    start = int(np.argmin(on))  # rotate so the sequence starts with a False sample
    rolled = np.roll(on, -start)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], rolled.astype(int), [0]])))
    runs = edges.reshape(-1, 2)
    a, b = runs[np.argmax(runs[:, 1] - runs[:, 0])]
    keep = np.zeros(n, dtype=bool)
    keep[a:b] = True
    return np.roll(keep, start)


STANCE_THRESHOLD_BW = 0.01
"""Stance = the longest contiguous window with VGRF > 1 % body weight (``vgrf_negative="stance_mask"``)."""


def universal_vgrf(
    mass_kg: ArrayLike,
    cycle_fraction: np.ndarray,
    *,
    side: str = "left",
    offset_bw: float = 0.5,
    phase_offset: float = 0.0,
    negative: VgrfNegative = "keep",
    table: Mapping[str, HarmonicCoefficients] = TABLE1,
) -> np.ndarray:
    """Vertical GRF of one foot [N] from eq. 10 (left) / eq. 11 corrected (right), with the explicit offset.

    ``F = M g (A₀ + Σ A_n sin(2πn (t/T + phase_offset) + φ_n))``.

    Parameters
    ----------
    offset_bw : float
        A₀ in body weights. The printed series has zero mean; 0.5 per foot is required by momentum balance
        (SPEC_NOTES §1.3). 0 reproduces printed eq. 12.
    phase_offset : float
        Cycle fraction added to t/T for the VGRF only (``vgrf_phase_offset``; SPEC_NOTES §1.4.6: Table 1's VGRF lags
        its kinematics by ≈ 0.25–0.29 T; default 0 = common t, as in the paper).
    negative : {"keep", "clip", "stance_mask"}
        Keep the truncated series (default; dips to −0.07 BW in swing), clip it at 0, or zero it outside the stance
        window (longest run above 1 % BW). Clipping/masking breaks the mean-force balance (mean 0.507 / 0.480 BW).
    """
    if negative not in ("keep", "clip", "stance_mask"):
        raise InvalidParameterError(f"vgrf_negative must be 'keep', 'clip' or 'stance_mask', got {negative!r}")
    s = np.asarray(cycle_fraction, dtype=float)
    unit = offset_bw + _unit_series("vgrf", side, table)(s + phase_offset)
    if negative == "clip":
        unit = np.maximum(unit, 0.0)
    elif negative == "stance_mask":
        unit = np.where(_longest_run_circular(unit > STANCE_THRESHOLD_BW), unit, 0.0)
    return _col(_check_mass(mass_kg)) * G * unit


# --- model equations (down-positive model coordinate x) ------------------------------------------------------------


def knee_spring_force(shank_mass_kg: ArrayLike, shank_acc: np.ndarray, vgrf_n: np.ndarray) -> np.ndarray:
    """Knee spring force k_k (x_s − x_t) = m_s g − F − m_s ẍ_s [N] (eq. 2 rows 4–5, model coordinate x down)."""
    ms = _col(shank_mass_kg)
    return ms * G - vgrf_n - ms * shank_acc


def knee_stiffness(
    shank_mass_kg: ArrayLike, thigh_x: np.ndarray, shank_x: np.ndarray, shank_acc: np.ndarray, vgrf_n: np.ndarray
) -> np.ndarray:
    """Eq. 3 (corrected: shank x_s, ẍ_s instead of the printed knee): k_k = (m_s g − F − m_s ẍ_s)/(x_s − x_t) [N/m].

    Model coordinate x is down-positive; pass x = −z for the physical form, or the z-up series themselves for the
    paper-literal eq. 12. Poles where x_s = x_t give ±inf (division by zero is not hidden).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return knee_spring_force(shank_mass_kg, shank_acc, vgrf_n) / (shank_x - thigh_x)


def hip_stiffness(
    thigh_mass_kg: ArrayLike,
    pelvis_x: np.ndarray,
    thigh_x: np.ndarray,
    thigh_acc: np.ndarray,
    knee_force_n: np.ndarray,
) -> np.ndarray:
    """Eq. 5: k_h = (m_t g − m_t ẍ_t + k_k (x_s − x_t)) / (x_t − x) [N/m].

    ``knee_force_n`` is k_k (x_s − x_t) from :func:`knee_spring_force` (finite at the knee poles, so the hip has no
    spurious 0/0 there).
    """
    mt = _col(thigh_mass_kg)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (mt * G - mt * thigh_acc + knee_force_n) / (thigh_x - pelvis_x)


def pelvis_newton(
    masses: SegmentMasses,
    stride_frequency_hz: ArrayLike,
    vgrf_left_n: np.ndarray,
    vgrf_right_n: np.ndarray,
    thigh_acc: tuple[np.ndarray, np.ndarray],
    shank_acc: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis from the whole-body Newton law (eq. 4 corrected, SPEC_NOTES §1.1), model coordinate x down-positive.

    ``m ẍ = M g − F_l − F_r − m_t (ẍ_lt + ẍ_rt) − m_s (ẍ_ls + ẍ_rs)`` on the uniform periodic cycle grid (last axis);
    periodic zero-mean solution harmonic by harmonic, ``x_n = −(ẍ)_n / (2πnf)²`` (via the real FFT).

    Returns
    -------
    pelvis_x : array
        Pelvis displacement [m] (zero mean).
    net_force_mean_n : array
        Cycle mean of the right-hand side [N]; the model is consistent only if it is ≈ 0 (mean ΣF = M g).
    """
    rhs = (
        _col(masses.total_kg) * G
        - vgrf_left_n
        - vgrf_right_n
        - _col(masses.thigh_kg) * (thigh_acc[0] + thigh_acc[1])
        - _col(masses.shank_kg) * (shank_acc[0] + shank_acc[1])
    )
    n = rhs.shape[-1]
    spec = np.fft.rfft(rhs, axis=-1)
    harm = np.arange(spec.shape[-1])
    w2 = (2.0 * np.pi * harm * _col(stride_frequency_hz)) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = np.where(harm > 0, -spec / (_col(masses.hat_kg) * w2), 0.0)
    return np.fft.irfft(xs, n=n, axis=-1), spec[..., 0].real / n


def paper_eq4_literal(
    thigh_mass_kg: ArrayLike,
    thigh_x: tuple[np.ndarray, np.ndarray],
    shank_x: tuple[np.ndarray, np.ndarray],
    thigh_acc: tuple[np.ndarray, np.ndarray],
    knee_k: tuple[np.ndarray, np.ndarray],
    *,
    printed_typo: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """The printed quadratic of eq. 4, A x² + B x + C = 0, for reproduction only (SPEC_NOTES §1.1, §1.4.2).

    Coefficients transcribed as printed (left, right tuples); with ``printed_typo=True`` the 6th term of C keeps
    the printed ``k_lk x_lt x_rt²`` (should be ``k_rk``).
    With the typo fixed, A x² + B x + C ≡ A (x − x_lt)(x − x_rt):
    the roots are exactly the two thigh displacements, which is why this is not the default. The trunk mass m
    does not appear (the paper used m_t g − m_t ẍ_lt where m g − m ẍ belongs).

    Returns
    -------
    root_plus, root_minus : arrays
        (−B ± √(B² − 4AC)) / 2A; NaN where the roots are complex.
    """
    mt = _col(thigh_mass_kg)
    (xlt, xrt), (xls, xrs), (alt, art), (klk, krk) = thigh_x, shank_x, thigh_acc, knee_k
    g = G
    a = -2 * mt * g + 2 * mt * alt - klk * (xls - xlt) - mt * g + mt * art - krk * (xrs - xrt)
    b = (
        mt * g * xrt - mt * alt * xrt + klk * (xls - xlt) * xrt + mt * g * xlt - mt * art * xlt
        + krk * (xrs - xrt) * xlt + mt * g * xlt - mt * alt * xlt + klk * xls * xlt - klk * xlt**2
        + mt * g * xrt - mt * art * xrt + krk * xrs * xrt - krk * xrt**2 + (mt * g - mt * alt) * (xlt + xrt)
    )  # fmt: skip
    k6 = klk if printed_typo else krk
    c = (
        -2 * xlt * xrt * mt * g + mt * xlt * xrt * (alt + art) - klk * xlt * xrt * xls + klk * xlt**2 * xrt
        - krk * xlt * xrt * xrs + k6 * xlt * xrt**2 - xlt * xrt * (mt * g - mt * alt)
    )  # fmt: skip
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(b * b - 4 * a * c)  # NaN for complex roots
        return (-b + root) / (2 * a), (-b - root) / (2 * a)


# --- poles -------------------------------------------------------------------------------------------------------


def pole_mask(denominator: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Samples masked as (near-)poles: |spring length| < tolerance, either side of a sign change, or non-finite."""
    d = np.asarray(denominator, dtype=float)
    nxt = np.roll(d, -1, axis=-1)
    crossing = d * nxt < 0  # sign change between sample k and k+1 (periodic)
    return (np.abs(d) < tolerance_m) | crossing | np.roll(crossing, 1, axis=-1) | ~np.isfinite(d)


def pole_locations(denominator: np.ndarray, cycle_fraction: np.ndarray) -> np.ndarray:
    """Cycle fractions where a 1-D periodic spring length crosses zero (linear interpolation), sorted."""
    d = np.asarray(denominator, dtype=float)
    s = np.asarray(cycle_fraction, dtype=float)
    nxt = np.roll(d, -1)
    step = np.diff(np.append(s, s[0] + 1.0))
    k = np.flatnonzero(d * nxt < 0)
    exact = np.flatnonzero(d == 0)
    loc = np.concatenate([s[k] + step[k] * d[k] / (d[k] - nxt[k]), s[exact]]) % 1.0
    return np.sort(loc)


# --- result ------------------------------------------------------------------------------------------------------

PERRY_PHASES: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "initial_contact": (0.00, 0.02),
        "loading_response": (0.02, 0.12),
        "mid_stance": (0.12, 0.31),
        "terminal_stance": (0.31, 0.50),
        "pre_swing": (0.50, 0.62),
        "initial_swing": (0.62, 0.75),
        "mid_swing": (0.75, 0.87),
        "terminal_swing": (0.87, 1.00),
    }
)
"""Perry gait-phase boundaries (cycle fraction of the leg's own cycle from initial contact; SPEC_NOTES §1.4.7 — the
paper's Fig. 6 percentages sum to 98 %, so Perry's are used)."""

SUMMARY_WINDOWS: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "loading_response": PERRY_PHASES["loading_response"],
        "mid_stance": PERRY_PHASES["mid_stance"],
        "terminal_stance": PERRY_PHASES["terminal_stance"],
        "swing": (PERRY_PHASES["initial_swing"][0], 1.0),
    }
)


@dataclass(frozen=True)
class StiffnessSummary:
    """Stiffness of one joint of one leg [N/m]: median over the cycle and medians over Perry phase windows.

    Masked (pole) samples are excluded; NaN if a window has no unmasked sample.
    """

    median: ArrayLike
    loading_response: ArrayLike
    mid_stance: ArrayLike
    terminal_stance: ArrayLike
    swing: ArrayLike


def _masked_median(k: np.ma.MaskedArray, sel: np.ndarray | None = None) -> ArrayLike:
    data = np.ma.masked_invalid(k)
    if sel is not None:
        data = data[..., sel]
    med = np.ma.median(data, axis=-1)
    out = np.ma.filled(np.ma.asarray(med, dtype=float), np.nan)
    return float(out) if np.ndim(out) == 0 else out


def summarize_stiffness(
    stiffness: np.ma.MaskedArray, cycle_fraction: np.ndarray, initial_contact: float = 0.0
) -> StiffnessSummary:
    """Median and phase-window medians of a stiffness profile; phases from the leg's own initial contact.

    ``initial_contact`` is the cycle fraction of the leg's heel strike (0 for the left leg, 0.5 for the right leg
    of the universal equations, where the paper takes t = 0 as left heel strike).
    """
    phase = (np.asarray(cycle_fraction) - initial_contact) % 1.0
    vals = {
        name: _masked_median(stiffness, (phase >= lo) & (phase < hi)) for name, (lo, hi) in SUMMARY_WINDOWS.items()
    }
    return StiffnessSummary(median=_masked_median(stiffness), **vals)


def check_symmetry(symmetry: str) -> Symmetry:
    """``symmetry`` must be ``"paper"`` (eqs. 9, 11: the other leg half a cycle later) or ``"measured"``."""
    if symmetry not in SYMMETRIES:
        raise InvalidParameterError(
            f"symmetry must be 'paper' (the other leg as the T/2 shift, eqs. 9 and 11) or 'measured' (each leg "
            f"from its own signals), got {symmetry!r}"
        )
    return symmetry  # type: ignore[return-value]


@dataclass(frozen=True)
class StiffnessOptions:
    """Model options (see :func:`universal_stiffness_profile`); ``None`` fields resolve from ``paper_literal``."""

    paper_literal: bool = False
    pelvis_method: PelvisMethod | None = None
    vgrf_offset_bw: float | None = None
    vgrf_phase_offset: float = 0.0
    vgrf_negative: VgrfNegative = "keep"
    pole_tolerance_m: float = 1e-3
    symmetry: Symmetry = "paper"
    """``"paper"``: the other leg / a stance no plate saw by the half-cycle shift (eqs. 9, 11); ``"measured"``: each
    leg from its own signals only (subject data)."""

    def resolved(self) -> StiffnessOptions:
        check_symmetry(self.symmetry)
        if self.pelvis_method not in (None, "newton", "paper_eq4_literal"):
            raise InvalidParameterError(
                f"pelvis_method must be 'newton' or 'paper_eq4_literal', got {self.pelvis_method!r}"
            )
        if not (self.pole_tolerance_m >= 0):
            raise InvalidParameterError(f"pole_tolerance_m must be >= 0 m, got {self.pole_tolerance_m!r}")
        lit = self.paper_literal
        return replace(
            self,
            pelvis_method=self.pelvis_method or ("paper_eq4_literal" if lit else "newton"),
            vgrf_offset_bw=(0.0 if lit else 0.5) if self.vgrf_offset_bw is None else float(self.vgrf_offset_bw),
        )


@dataclass(frozen=True)
class StiffnessProfile(Plottable):
    """Knee and hip vertical stiffness of both legs over one gait cycle (arrays: batch dims ..., cycle last).

    Displacements are in the frame of the inputs (z-up, or the Table-1 "y used as x" frame with
    ``paper_literal``); stiffness [N/m] is a masked array (mask = poles, see :func:`pole_mask`).

    Attributes
    ----------
    cycle_fraction : (n,) array
        t/T on the periodic grid.
    time_s : (..., n) array
    stride_frequency_hz, leg_length_m : float or array (leg length None for subject data)
    masses : SegmentMasses
        Holds the body mass and sex.
    knee_left_n_per_m, knee_right_n_per_m, hip_left_n_per_m, hip_right_n_per_m : masked arrays
    pelvis_z_m : array
        Model pelvis (Newton or the printed eq. 4 '+' root).
    reference_pelvis_z_m : array or None
        Pelvis to validate against (Table-1 pelvis for the universal equations, measured for a subject).
    thigh_left_z_m, thigh_right_z_m, shank_left_z_m, shank_right_z_m, vgrf_left_n, vgrf_right_n : arrays
        The model inputs on the grid.
    net_force_mean_n : array
        Cycle mean of M g − ΣF − Σ m a [N] (≈ 0 for a consistent input; only used by the Newton pelvis).
    pole_locations_cycle_fraction : mapping
        ``{"knee_left": array, ...}`` zero crossings of each spring length (1-D profiles only; empty for batches).
    options : StiffnessOptions (resolved)
    source : str
    notes : tuple of str
        What was filled or assumed (e.g. a VGRF filled by half-cycle symmetry).
    fit_r2 : mapping
        R² of the Fourier fits of sampled subject signals (empty for the universal equations).
    """

    __repr__ = short_repr

    cycle_fraction: np.ndarray
    time_s: np.ndarray
    stride_frequency_hz: ArrayLike
    leg_length_m: ArrayLike | None
    masses: SegmentMasses
    knee_left_n_per_m: np.ma.MaskedArray
    knee_right_n_per_m: np.ma.MaskedArray
    hip_left_n_per_m: np.ma.MaskedArray
    hip_right_n_per_m: np.ma.MaskedArray
    pelvis_z_m: np.ndarray
    reference_pelvis_z_m: np.ndarray | None
    thigh_left_z_m: np.ndarray
    thigh_right_z_m: np.ndarray
    shank_left_z_m: np.ndarray
    shank_right_z_m: np.ndarray
    vgrf_left_n: np.ndarray
    vgrf_right_n: np.ndarray
    net_force_mean_n: ArrayLike
    pole_locations_cycle_fraction: Mapping[str, np.ndarray]
    options: StiffnessOptions
    source: str
    notes: tuple[str, ...] = ()
    fit_r2: Mapping[str, float] = field(default_factory=dict)

    def stiffness(self, joint: str, side: str) -> np.ma.MaskedArray:
        """``joint`` in {"knee", "hip"}, ``side`` in {"left", "right"}."""
        if joint not in ("knee", "hip") or side not in ("left", "right"):
            raise InvalidParameterError(f"joint/side must be knee|hip and left|right, got {joint!r}, {side!r}")
        return getattr(self, f"{joint}_{side}_n_per_m")

    def summary(self, initial_contact: tuple[float, float] = (0.0, 0.5)) -> dict[str, dict[str, StiffnessSummary]]:
        """``{"knee": {"left": StiffnessSummary, "right": ...}, "hip": {...}}``; see :func:`summarize_stiffness`.

        ``initial_contact`` = (left, right) heel-strike cycle fractions; default: left at t = 0, right half a cycle
        later (the paper's convention for Table 1).
        """
        ic = dict(zip(("left", "right"), initial_contact))
        return {
            j: {s: summarize_stiffness(self.stiffness(j, s), self.cycle_fraction, ic[s]) for s in ("left", "right")}
            for j in ("knee", "hip")
        }

    def pelvis_at(self, t_s: np.ndarray, reference: bool = False) -> np.ndarray:
        """Model (or reference) pelvis at arbitrary times [s] by periodic linear interpolation (1-D profiles)."""
        y = self.reference_pelvis_z_m if reference else self.pelvis_z_m
        if y is None or y.ndim != 1:
            raise InvalidParameterError("pelvis_at needs a 1-D profile (and a reference pelvis when reference=True)")
        s = np.asarray(t_s, dtype=float) * float(self.stride_frequency_hz)
        return np.interp(s % 1.0, self.cycle_fraction, y, period=1.0)

    def negative_fraction(self) -> dict[str, float]:
        """Fraction of the unmasked cycle where each stiffness is negative (``"knee_left"`` …; 1-D profiles)."""
        out = {}
        for j in ("knee", "hip"):
            for sd in ("left", "right"):
                k = np.ma.masked_invalid(self.stiffness(j, sd))
                n = int(k.count())
                out[f"{j}_{sd}"] = float((k < 0).sum() / n) if n else float("nan")
        return out

    def to_dict(self) -> dict[str, object]:
        """JSON-safe summary (1-D profiles; NaN → None): source, inputs with units in the keys, options, segment
        masses, per-leg summaries [N/m], poles (cycle fractions), negative fractions, net force, notes, fit R²."""
        from dataclasses import asdict

        if self.time_s.ndim != 1:
            raise InvalidParameterError("to_dict needs a 1-D profile; index the batch first")
        summ = self.summary()
        return jsonable({
            "source": self.source,
            "inputs": {"mass_kg": float(self.masses.total_kg), "sex": self.masses.sex,
                       "leg_length_m": None if self.leg_length_m is None else float(self.leg_length_m),
                       "stride_frequency_hz": float(self.stride_frequency_hz)},
            "options": asdict(self.options),
            "segment_masses_kg": {k: v for k, v in asdict(self.masses).items() if k != "sex"},
            **{f"{j}_stiffness_n_per_m": {sd: {w: float(v) for w, v in asdict(summ[j][sd]).items()}
                                         for sd in ("left", "right")} for j in ("knee", "hip")},
            "pole_locations_cycle_fraction": {k: [float(x) for x in v]
                                              for k, v in self.pole_locations_cycle_fraction.items()},
            "negative_fraction": self.negative_fraction(),
            "net_force_mean_n": float(self.net_force_mean_n),
            "notes": list(self.notes),
            "fit_r2": {k: float(v) for k, v in self.fit_r2.items()},
        })  # fmt: skip

    def to_dataframe(self) -> pd.DataFrame:
        """One row per cycle sample; masked stiffness as NaN plus boolean ``*_masked`` columns (1-D profiles)."""
        if self.time_s.ndim != 1:
            raise InvalidParameterError("to_dataframe needs a 1-D profile; index the batch first")
        cols: dict[str, np.ndarray] = {"time_s": self.time_s, "cycle_fraction": self.cycle_fraction}
        for j in ("knee", "hip"):
            for s in ("left", "right"):
                k = self.stiffness(j, s)
                cols[f"{j}_{s}_n_per_m"] = np.ma.filled(k.astype(float), np.nan)
                cols[f"{j}_{s}_masked"] = np.ma.getmaskarray(k)
        for name in ("pelvis_z_m", "reference_pelvis_z_m", "thigh_left_z_m", "thigh_right_z_m", "shank_left_z_m",
                     "shank_right_z_m", "vgrf_left_n", "vgrf_right_n"):  # fmt: skip
            v = getattr(self, name)
            if v is not None:
                cols[name] = v
        return pd.DataFrame(cols)


# --- profile assembly --------------------------------------------------------------------------------------------


def _assemble(
    *,
    s: np.ndarray,
    f: ArrayLike,
    masses: SegmentMasses,
    z: Mapping[str, np.ndarray],
    zdd: Mapping[str, np.ndarray],
    vgrf: tuple[np.ndarray, np.ndarray],
    opts: StiffnessOptions,
    leg_length_m: ArrayLike | None,
    reference_pelvis: np.ndarray | None,
    source: str,
    notes: tuple[str, ...] = (),
    fit_r2: Mapping[str, float] | None = None,
) -> StiffnessProfile:
    """Eqs. 3, 4, 5 on the grid; ``z``/``zdd`` keys ``thigh_left`` … ``shank_right`` (input frame)."""
    sign = 1.0 if opts.paper_literal else -1.0  # model x = sign · input
    x = {k: sign * v for k, v in z.items()}
    xdd = {k: sign * v for k, v in zdd.items()}
    sides = ("left", "right")
    knee_force = {sd: knee_spring_force(masses.shank_kg, xdd[f"shank_{sd}"], vgrf[i]) for i, sd in enumerate(sides)}
    with np.errstate(divide="ignore", invalid="ignore"):  # eq. 3, as knee_stiffness but reusing the spring force
        knee = {sd: knee_force[sd] / (x[f"shank_{sd}"] - x[f"thigh_{sd}"]) for sd in sides}
    if opts.pelvis_method == "newton":
        pelvis_x, net = pelvis_newton(
            masses, f, vgrf[0], vgrf[1], (xdd["thigh_left"], xdd["thigh_right"]),
            (xdd["shank_left"], xdd["shank_right"]),
        )  # fmt: skip
    else:
        pelvis_x, _ = paper_eq4_literal(
            masses.thigh_kg, (x["thigh_left"], x["thigh_right"]), (x["shank_left"], x["shank_right"]),
            (xdd["thigh_left"], xdd["thigh_right"]), (knee["left"], knee["right"]),
        )  # fmt: skip
        net = np.asarray(masses.total_kg) * G - np.mean(vgrf[0] + vgrf[1], axis=-1)
    hip = {
        sd: hip_stiffness(masses.thigh_kg, pelvis_x, x[f"thigh_{sd}"], xdd[f"thigh_{sd}"], knee_force[sd])
        for sd in sides
    }
    dens = {}
    for sd in sides:
        dens[f"knee_{sd}"] = x[f"shank_{sd}"] - x[f"thigh_{sd}"]
        dens[f"hip_{sd}"] = x[f"thigh_{sd}"] - pelvis_x
    masked = {
        key: np.ma.MaskedArray(val, mask=pole_mask(dens[key], opts.pole_tolerance_m) | ~np.isfinite(val))
        for key, val in {**{f"knee_{k}": v for k, v in knee.items()},
                         **{f"hip_{k}": v for k, v in hip.items()}}.items()
    }
    poles = {k: pole_locations(d, s) for k, d in dens.items()} if np.ndim(dens["knee_left"]) == 1 else {}
    squeeze = (lambda a: float(a)) if np.ndim(net) == 0 else (lambda a: a)
    return StiffnessProfile(
        cycle_fraction=s,
        time_s=s / _col(f) if np.ndim(f) else s / float(f),
        stride_frequency_hz=f,
        leg_length_m=leg_length_m,
        masses=masses,
        knee_left_n_per_m=masked["knee_left"],
        knee_right_n_per_m=masked["knee_right"],
        hip_left_n_per_m=masked["hip_left"],
        hip_right_n_per_m=masked["hip_right"],
        pelvis_z_m=sign * pelvis_x,
        reference_pelvis_z_m=reference_pelvis,
        thigh_left_z_m=z["thigh_left"],
        thigh_right_z_m=z["thigh_right"],
        shank_left_z_m=z["shank_left"],
        shank_right_z_m=z["shank_right"],
        vgrf_left_n=vgrf[0],
        vgrf_right_n=vgrf[1],
        net_force_mean_n=squeeze(net),
        pole_locations_cycle_fraction=MappingProxyType(poles),
        options=opts,
        source=source,
        notes=notes,
        fit_r2=MappingProxyType(dict(fit_r2 or {})),
    )


def universal_stiffness_profile(
    mass_kg: ArrayLike,
    leg_length_m: ArrayLike,
    stride_frequency_hz: ArrayLike,
    *,
    sex: Sex = "male",
    n_points: int = 1000,
    paper_literal: bool = False,
    pelvis_method: PelvisMethod | None = None,
    vgrf_offset_bw: float | None = None,
    vgrf_phase_offset: float = 0.0,
    vgrf_negative: VgrfNegative = "keep",
    pole_tolerance_m: float = 1e-3,
    table: Mapping[str, HarmonicCoefficients] = TABLE1,
) -> StiffnessProfile:
    """Knee/hip stiffness of both legs from body mass, leg length and stride frequency (Table 1, eqs. 3–5, 8–12).

    Parameters
    ----------
    mass_kg, leg_length_m, stride_frequency_hz : float or arrays (broadcast to a batch)
        M > 0 [kg]; l in 0.5–1.3 m; f = 1/T [strides/s] (use :func:`stride_frequency_from_cadence` for steps/min).
    sex : {"male", "female"}
    n_points : int
        Samples per cycle (periodic grid, endpoint excluded).
    paper_literal : bool
        Reproduce printed eq. 12 (Table-1 z-up series used as the down-positive model x, no VGRF offset) and the
        printed eq. 4 for the pelvis. Default False: x = −z, A₀ = 0.5, Newton pelvis.
    pelvis_method : {"newton", "paper_eq4_literal"}, optional
        Override the pelvis equation (default from ``paper_literal``).
    vgrf_offset_bw : float, optional
        A₀ per foot in body weights (default 0.5, or 0 with ``paper_literal``).
    vgrf_phase_offset, vgrf_negative
        See :func:`universal_vgrf`.
    pole_tolerance_m : float
        Spring lengths below this are masked as near-poles (default 1 mm); sign changes are always masked.
    table : mapping
        Coefficient table (default :data:`TABLE1`; a :func:`cohort_table` result works the same way).

    Raises
    ------
    InvalidParameterError
        Mass ≤ 0, leg length outside 0.5–1.3 m, stride frequency outside 40–200 steps/min ÷ 120, bad option.
    """
    validate_universal_inputs(mass_kg, leg_length_m, stride_frequency_hz)
    opts = StiffnessOptions(
        paper_literal, pelvis_method, vgrf_offset_bw, vgrf_phase_offset, vgrf_negative, pole_tolerance_m
    ).resolved()
    masses = segment_masses(mass_kg, sex)
    s = cycle_grid(n_points)
    z, zdd = {}, {}
    for seg in ("thigh", "shank"):
        for sd in ("left", "right"):
            z[f"{seg}_{sd}"] = universal_displacement(seg, leg_length_m, stride_frequency_hz, s, side=sd, table=table)
            zdd[f"{seg}_{sd}"] = universal_displacement(
                seg, leg_length_m, stride_frequency_hz, s, side=sd, deriv=2, table=table
            )
    vg = tuple(
        universal_vgrf(
            mass_kg, s, side=sd, offset_bw=opts.vgrf_offset_bw, phase_offset=opts.vgrf_phase_offset,
            negative=opts.vgrf_negative, table=table,
        )
        for sd in ("left", "right")
    )  # fmt: skip
    batch = np.broadcast_shapes(np.shape(mass_kg), np.shape(leg_length_m), np.shape(stride_frequency_hz))
    z = {k: np.broadcast_to(v, batch + s.shape) for k, v in z.items()}
    zdd = {k: np.broadcast_to(v, batch + s.shape) for k, v in zdd.items()}
    vg = tuple(np.broadcast_to(v, batch + s.shape) for v in vg)
    ref = universal_displacement("pelvis", leg_length_m, stride_frequency_hz, s, table=table)
    return _assemble(
        s=s, f=stride_frequency_hz, masses=masses, z=z, zdd=zdd, vgrf=vg, opts=opts, leg_length_m=leg_length_m,
        reference_pelvis=np.broadcast_to(ref, batch + s.shape),
        source="universal equations (Zhao et al. 2023 Table 1)",
    )  # fmt: skip


# --- from a subject's own signals --------------------------------------------------------------------------------


def r_squared(y: np.ndarray, fit: np.ndarray) -> float:
    """Coefficient of determination of ``fit`` against the samples ``y`` (NaN samples of ``y`` ignored)."""
    ok = np.isfinite(y)
    ss = np.sum((y[ok] - y[ok].mean()) ** 2)
    return float(1.0 - np.sum((y[ok] - fit[ok]) ** 2) / ss) if ss > 0 else float("nan")


def _as_series(
    name: str, sig: Signal, t: np.ndarray, period_s: float, n_harmonics: int
) -> tuple[FourierSeries, float]:
    if isinstance(sig, FourierSeries):
        if not np.isclose(sig.period_s, period_s, rtol=1e-6):
            raise InvalidParameterError(
                f"{name}: FourierSeries period {sig.period_s:g} s differs from cycle_period_s {period_s:g} s"
            )
        return sig, float("nan")
    y = np.asarray(sig, dtype=float)
    if y.shape != t.shape:
        raise InvalidParameterError(f"{name}: expected {t.size} samples on the cycle grid, got shape {y.shape}")
    fs = fit_fourier(t, y, period_s, n_harmonics)
    return fs, r_squared(y, fs(t))


def subject_stiffness_profile(
    *,
    thigh_left_z_m: Signal,
    shank_left_z_m: Signal,
    vgrf_left_n: Signal | None,
    mass_kg: float,
    cycle_period_s: float,
    sex: Sex = "male",
    thigh_right_z_m: Signal | None = None,
    shank_right_z_m: Signal | None = None,
    vgrf_right_n: Signal | None = None,
    pelvis_z_m: Signal | None = None,
    leg_length_m: float | None = None,
    n_points: int | None = None,
    n_harmonics: int = 6,
    paper_literal: bool = False,
    pelvis_method: PelvisMethod | None = None,
    pole_tolerance_m: float = 1e-3,
    symmetry: Symmetry = "paper",
) -> StiffnessProfile:
    """Knee/hip stiffness from a subject's own averaged cycle (the array-level entry of the recording path).

    Parameters
    ----------
    thigh_*_z_m, shank_*_z_m : (n,) arrays or FourierSeries
        Vertical (z-up) segment centre-of-mass displacement over one cycle [m]. Arrays are samples at t/T = k/n
        (k = 0..n−1, endpoint excluded); NaN samples are ignored in the fit. Each displacement is fitted with
        ``n_harmonics`` harmonics (eqs. 6–7) and its mean removed (eq. 8 has no A₀); accelerations are the fitted
        series' second derivatives.
    vgrf_left_n, vgrf_right_n : (n,) arrays or FourierSeries
        Vertical GRF of each foot [N] (used as sampled, not smoothed; their mean must balance M g for the Newton
        pelvis, reported as ``net_force_mean_n``). NaN samples (a foot off the plate in a short overground trial)
        or a missing foot are filled from the other foot shifted by half a cycle (eq. 11 symmetry); noted in
        ``notes``.
    mass_kg, sex, cycle_period_s
        Body mass [kg], de Leva sex, mean cycle duration T [s].
    thigh_right_z_m, shank_right_z_m : optional
        Missing right signals are filled by the half-cycle shift (eq. 9 corrected), noted in ``notes``.
    pelvis_z_m : optional
        Measured pelvis (reference for validation; mean removed).
    n_points : int, optional
        Grid size when every signal is a FourierSeries (default 1000); otherwise the arrays' length.
    symmetry : {"paper", "measured"}
        ``"paper"`` (default): a missing right signal or force sample comes from the other leg half a cycle later
        (eqs. 9, 11). ``"measured"``: each leg from its own signals only; a missing one is an error.

    Raises
    ------
    MissingDataError
        No left force and no right force; with ``symmetry="measured"`` any missing right signal or force sample.
    InvalidParameterError
        Bad mass/period/grid, arrays of different lengths, an odd grid where a half-cycle fill is needed.
    """
    _check_mass(mass_kg)
    if not (np.isfinite(cycle_period_s) and cycle_period_s > 0):
        raise InvalidParameterError(f"cycle_period_s must be a positive duration in s, got {cycle_period_s!r}")
    opts = StiffnessOptions(paper_literal, pelvis_method, None, 0.0, "keep", pole_tolerance_m, symmetry).resolved()
    signals = {"thigh_left": thigh_left_z_m, "shank_left": shank_left_z_m, "thigh_right": thigh_right_z_m,
               "shank_right": shank_right_z_m, "vgrf_left": vgrf_left_n, "vgrf_right": vgrf_right_n,
               "pelvis": pelvis_z_m}  # fmt: skip
    sizes = {np.asarray(v).size for v in signals.values() if v is not None and not isinstance(v, FourierSeries)}
    if len(sizes) > 1:
        raise InvalidParameterError(f"sampled subject signals must share one cycle grid, got lengths {sorted(sizes)}")
    n = sizes.pop() if sizes else (n_points or 1000)
    s = cycle_grid(n)
    t = s * cycle_period_s
    notes: list[str] = []
    fits: dict[str, FourierSeries] = {}
    r2: dict[str, float] = {}
    for key in ("thigh_left", "shank_left", "thigh_right", "shank_right", "pelvis"):
        if signals[key] is not None:
            fits[key], r2_val = _as_series(key, signals[key], t, cycle_period_s, n_harmonics)
            if np.isfinite(r2_val):
                r2[key] = r2_val
    if symmetry == "measured":
        _require_measured(signals, n)
    for seg in ("thigh", "shank"):
        if f"{seg}_right" not in fits:
            fits[f"{seg}_right"] = contralateral(fits[f"{seg}_left"])
            notes.append(f"{seg}_right filled from {seg}_left by the half-cycle shift (eq. 9)")
    z = {k: fs(t) - fs.a0 for k, fs in fits.items() if k != "pelvis"}
    zdd = {k: fs(t, 2) for k, fs in fits.items() if k != "pelvis"}
    vgrf = fill_vgrf_half_cycle(vgrf_left_n, vgrf_right_n, t, n, notes)
    ref = fits["pelvis"](t) - fits["pelvis"].a0 if "pelvis" in fits else None
    return _assemble(
        s=s, f=1.0 / cycle_period_s, masses=segment_masses(mass_kg, sex), z=z, zdd=zdd, vgrf=vgrf, opts=opts,
        leg_length_m=leg_length_m, reference_pelvis=ref, source="subject signals", notes=tuple(notes), fit_r2=r2,
    )  # fmt: skip


def _require_measured(signals: Mapping[str, Signal | None], n: int) -> None:
    """``symmetry="measured"``: every leg signal and every force sample must be the subject's own."""
    absent = [k for k in ("thigh_right", "shank_right", "vgrf_left", "vgrf_right") if signals[k] is None]
    gaps = {k: int((~np.isfinite(np.asarray(v, dtype=float))).sum()) for k, v in signals.items()
            if k.startswith("vgrf") and v is not None and not isinstance(v, FourierSeries)}
    gaps = {k: g for k, g in gaps.items() if g}
    if absent or gaps:
        what = [f"{k} not given" for k in absent] + [f"{k}: {g}/{n} samples NaN" for k, g in gaps.items()]
        raise MissingDataError(
            f"symmetry='measured' takes each leg from its own signals, but {'; '.join(what)}; give the measured "
            "signal (a recording fills a stance no plate saw from the same foot one stride away) or use "
            "symmetry='paper' (half-cycle shift, eqs. 9 and 11)"
        )


def fill_vgrf_half_cycle(
    left: Signal | None, right: Signal | None, t: np.ndarray, n: int, notes: list[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Per-foot VGRF on the grid, NaN gaps or a missing foot filled by the half-cycle symmetry (eq. 11)."""
    if left is None and right is None:
        raise MissingDataError(
            "per-foot vertical GRF is missing for both feet; the stiffness model needs at least one"
        )
    raw = {}
    for name, sig in (("vgrf_left", left), ("vgrf_right", right)):
        if sig is None:
            raw[name] = np.full(n, np.nan)
        else:
            raw[name] = sig(t) if isinstance(sig, FourierSeries) else np.asarray(sig, dtype=float).copy()
    for name, other in (("vgrf_left", "vgrf_right"), ("vgrf_right", "vgrf_left")):
        gap = ~np.isfinite(raw[name])
        if gap.any():
            if n % 2:
                raise InvalidParameterError(f"{name}: filling by half-cycle symmetry needs an even grid, got n={n}")
            donor = np.roll(raw[other], n // 2)
            if not np.all(np.isfinite(donor[gap])):
                raise MissingDataError(
                    f"{name}: {int(gap.sum())} samples missing and the other foot cannot fill them half a cycle later"
                )
            raw[name][gap] = donor[gap]
            notes.append(f"{name}: {int(gap.sum())}/{n} samples filled from the other foot shifted by T/2 (eq. 11)")
    return raw["vgrf_left"], raw["vgrf_right"]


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
