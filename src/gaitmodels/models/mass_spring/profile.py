"""Stiffness profiles over the gait cycle: from the universal equations (:func:`universal_stiffness_profile`)
or from a subject's own signals (:func:`subject_stiffness_profile`), with poles masked and summaries per phase."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import pandas as pd

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable, jsonable
from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError, MissingDataError
from gaitmodels.gait.fourier import FourierSeries, fit_fourier
from gaitmodels.models.mass_spring.equations import (
    SYMMETRIES,
    ArrayLike,
    PelvisMethod,
    SegmentMasses,
    Signal,
    Symmetry,
    VgrfNegative,
    _check_mass,
    _col,
    contralateral,
    cycle_grid,
    hip_stiffness,
    knee_spring_force,
    paper_eq4_literal,
    pelvis_newton,
    pole_locations,
    pole_mask,
    segment_masses,
    universal_displacement,
    universal_vgrf,
    validate_universal_inputs,
)
from gaitmodels.models.mass_spring.table1 import TABLE1, HarmonicCoefficients
from gaitmodels.trial import Sex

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
