"""Zhao, Cao & Liao 2023: segment masses, the universal equations (eqs. 8–11, Table 1), the knee and hip
stiffness (eqs. 3, 5), the pelvis from the whole-body Newton law (eq. 4 corrected) and the printed eq. 4, poles."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Literal

import numpy as np

from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError
from gaitmodels.gait.fourier import FourierSeries
from gaitmodels.models.mass_spring.table1 import TABLE1, HarmonicCoefficients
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
