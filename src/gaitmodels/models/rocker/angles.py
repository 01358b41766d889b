"""Planar sagittal joint angles, the characteristic points of Xiang et al. 2023 Fig. 3 and their regressions on
ρ (Figs. 7–9)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from scipy import stats

from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError

if TYPE_CHECKING:
    pass


# --- sagittal joint angles and characteristic points (Fig. 3, Figs. 7–9) -------------------------------------------


@dataclass(frozen=True)
class SagittalAngles:
    """Sagittal joint angles [deg] per frame; see :func:`sagittal_joint_angles` for the definitions."""

    hip_deg: np.ndarray
    knee_deg: np.ndarray
    ankle_deg: np.ndarray


def _inclination(proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
    """Angle [rad] in the x–z plane of a segment from the downward vertical; positive when the distal end is ahead."""
    return np.arctan2(distal[:, 0] - proximal[:, 0], proximal[:, 2] - distal[:, 2])


def sagittal_joint_angles(
    hip: npt.ArrayLike,
    knee: npt.ArrayLike,
    ankle: npt.ArrayLike,
    heel: npt.ArrayLike,
    toe: npt.ArrayLike,
    *,
    asis: npt.ArrayLike | None = None,
    psis: npt.ArrayLike | None = None,
) -> SagittalAngles:
    """Sagittal hip, knee and ankle angles of one leg from (n, 3) joint-centre/marker arrays (lab frame, x forward).

    Segments are projected on the sagittal (x–z) plane; lateral (y) offsets are ignored.

    * thigh: hip joint centre → knee joint centre; shank: knee → ankle joint centre; foot: heel marker → toe marker;
      pelvis (optional): mid-PSIS → mid-ASIS (pass the midpoints of the left/right markers).
    * hip flexion = thigh inclination (knee ahead of hip > 0) + anterior pelvic tilt (PSIS above ASIS > 0); without
      pelvis markers the pelvis is taken as level, i.e. the hip angle is the thigh angle from the vertical.
    * knee flexion = thigh inclination − shank inclination (0 for a straight leg, > 0 flexed).
    * ankle dorsiflexion = foot (heel→toe) elevation above horizontal − shank inclination: 0 when the shank is
      perpendicular to the heel–toe line, > 0 dorsiflexion. The heel–toe line need not be parallel to the sole;
      subtract a standing-trial value for an anatomical zero.

    These are planar angles, close to but not identical with plug-in gait's YXZ Cardan angles used by the paper.
    """
    given = dict(hip=hip, knee=knee, ankle=ankle, heel=heel, toe=toe)
    arrs = {n: np.asarray(a, dtype=float) for n, a in given.items()}
    shape = arrs["hip"].shape
    for name, a in arrs.items():
        if a.ndim != 2 or a.shape[1] != 3 or a.shape != shape:
            raise InvalidParameterError(f"{name} must be an (n, 3) array like hip {shape}, got {a.shape}")
    thigh = _inclination(arrs["hip"], arrs["knee"])
    shank = _inclination(arrs["knee"], arrs["ankle"])
    foot_vec = arrs["toe"] - arrs["heel"]
    foot = np.arctan2(foot_vec[:, 2], foot_vec[:, 0])
    tilt = np.zeros_like(thigh)
    if (asis is None) != (psis is None):
        raise InvalidParameterError("give both asis and psis (mid-points) for the pelvis, or neither")
    if asis is not None:
        a, p = np.asarray(asis, dtype=float), np.asarray(psis, dtype=float)
        tilt = np.arctan2(p[:, 2] - a[:, 2], a[:, 0] - p[:, 0])
    return SagittalAngles(hip_deg=np.degrees(thigh + tilt), knee_deg=np.degrees(thigh - shank),
                          ankle_deg=np.degrees(foot - shank))


CHARACTERISTIC_POINTS: tuple[str, ...] = (
    "Hmax", "Hmin", "Hspan", "Kmax1", "Kmax2", "Amax1", "Amin1", "Amax2", "Amin2"
)

DEFAULT_WINDOWS: Mapping[str, tuple[str, str, float, float]] = {
    # name: (joint, "max"|"min", window start %, window end %); 0 % = heel strike, 100 % = next heel strike
    "Hmax": ("hip", "max", 0.0, 100.0),     # peak flexion of the thigh (terminal swing)
    "Hmin": ("hip", "min", 0.0, 100.0),     # peak extension of the thigh (terminal stance)
    "Kmax1": ("knee", "max", 0.0, 35.0),    # stance (loading-response) flexion peak, shock absorption
    "Kmax2": ("knee", "max", 50.0, 90.0),   # swing flexion peak, foot clearance
    "Amax1": ("ankle", "max", 0.0, 5.0),    # dorsiflexion at heel strike
    "Amin1": ("ankle", "min", 0.0, 20.0),   # plantar flexion at flat foot
    "Amax2": ("ankle", "max", 20.0, 55.0),  # dorsiflexion at heel-off
    "Amin2": ("ankle", "min", 50.0, 75.0),  # plantar flexion at toe-off
}
"""Search windows for the Fig. 3 characteristic points (a library choice; the paper only names the points)."""


@dataclass(frozen=True)
class CharacteristicPoints:
    """Fig. 3 characteristic points of one time-normalised gait cycle.

    Attributes
    ----------
    values_deg : name → angle [deg] (names in ``CHARACTERISTIC_POINTS``; Hspan = Hmax − Hmin, Fig. 7D).
    phase_percent : name → where in the cycle (0–100 %) the point lies (Hspan omitted).
    """

    values_deg: Mapping[str, float]
    phase_percent: Mapping[str, float]

    def to_dict(self) -> dict[str, object]:
        return {"values_deg": dict(self.values_deg), "phase_percent": dict(self.phase_percent)}


def characteristic_points(
    hip_deg: npt.ArrayLike,
    knee_deg: npt.ArrayLike,
    ankle_deg: npt.ArrayLike,
    *,
    windows: Mapping[str, tuple[str, str, float, float]] = DEFAULT_WINDOWS,
) -> CharacteristicPoints:
    """Hmax, Hmin, Kmax1, Kmax2, Amax1, Amin1, Amax2, Amin2 (Xiang Fig. 3) and Hspan of one cycle.

    Each input is one cycle sampled evenly from heel strike (first sample, 0 %) to the next heel strike of the same
    foot (last sample, 100 %). Each point is the max or min of its joint angle within its window of ``windows``
    (defaults in ``DEFAULT_WINDOWS``).
    """
    curves = {"hip": np.asarray(hip_deg, dtype=float), "knee": np.asarray(knee_deg, dtype=float),
              "ankle": np.asarray(ankle_deg, dtype=float)}
    n = curves["hip"].size
    for name, c in curves.items():
        if c.ndim != 1 or c.size != n or n < 21:
            raise InvalidParameterError(f"{name}_deg must be one time-normalised cycle (≥ 21 samples, all joints the "
                                        f"same length); got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise MissingDataError(
                f"{name}_deg contains NaN; fill or drop the cycle before taking characteristic points"
            )
    phase = np.linspace(0.0, 100.0, n)
    values: dict[str, float] = {}
    where: dict[str, float] = {}
    for name, (joint, kind, start, end) in windows.items():
        idx = np.flatnonzero((phase >= start) & (phase <= end))
        seg = curves[joint][idx]
        i = idx[np.argmax(seg) if kind == "max" else np.argmin(seg)]
        values[name], where[name] = float(curves[joint][i]), float(phase[i])
    if "Hmax" in values and "Hmin" in values:
        values["Hspan"] = values["Hmax"] - values["Hmin"]
    return CharacteristicPoints(values_deg=values, phase_percent=where)


@dataclass(frozen=True)
class RollFactorRegression:
    """Least-squares line ``value = slope·ρ + intercept`` with R² (Xiang Figs. 7–9; scipy.stats.linregress)."""

    slope: float
    intercept: float
    r_squared: float
    p_value: float
    slope_stderr: float
    n: int

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def regress_on_roll_factor(roll_factors: npt.ArrayLike, values: npt.ArrayLike) -> RollFactorRegression:
    """Linear regression of ``values`` on ρ with R² = 1 − RSS/TSS (Xiang §3.4); NaN pairs are dropped."""
    x = np.asarray(roll_factors, dtype=float).ravel()
    y = np.asarray(values, dtype=float).ravel()
    if x.shape != y.shape:
        raise InvalidParameterError(f"{x.size} roll factors but {y.size} values")
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0:
        raise InsufficientDataError(f"need ≥ 3 trials with distinct roll factors for a regression, got {ok.sum()}")
    res = stats.linregress(x[ok], y[ok])
    return RollFactorRegression(
        slope=float(res.slope), intercept=float(res.intercept), r_squared=float(res.rvalue**2),
        p_value=float(res.pvalue), slope_stderr=float(res.stderr), n=int(ok.sum()),
    )


def regress_characteristic_points(
    roll_factors: npt.ArrayLike, points: Sequence[CharacteristicPoints]
) -> dict[str, RollFactorRegression]:
    """Regress every characteristic point on ρ over a set of trials (one ρ and one CharacteristicPoints each)."""
    rho = np.asarray(roll_factors, dtype=float).ravel()
    if rho.size != len(points):
        raise InvalidParameterError(f"{rho.size} roll factors but {len(points)} sets of characteristic points")
    names = [n for n in CHARACTERISTIC_POINTS if all(n in p.values_deg for p in points)]
    return {n: regress_on_roll_factor(rho, [p.values_deg[n] for p in points]) for n in names}
