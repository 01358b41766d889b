"""Zhao, Cao & Liao 2023 multi-mass-spring model from a subject's own recording (issue 4 items 4–5).

From a :class:`~gaitmodels.trial.Trial` (markers + per-foot force) through its averaged gait cycle
(:func:`~gaitmodels.gait.averaging.average_cycle`) to the model inputs, their harmonics (eqs. 6–7, φ = atan2,
SPEC_NOTES §1.1), the subject's own knee/hip stiffness (eqs. 3–5 as corrected in
:mod:`gaitmodels.models.mass_spring`) and the validation of the model pelvis against the measured pelvis over the
trial's strides (eq. 13 literal with its guard, and E_pp / RMSE-p-p, SPEC_NOTES §1.4 item 4).

Segment centres of mass (vertical position only; de Leva 1996 Table 4,
:data:`~gaitmodels.models.mass_spring.DE_LEVA_1996`):

* **hip** = hip joint centre ``RHJC``/``LHJC``; documented substitute: greater trochanter ``RGTR``/``LGTR``;
* **knee** = mean of the lateral and medial epicondyle markers ``RKNE``+``RKNM`` where both exist, else ``RKNE``;
* **lateral malleolus** ``RANK`` = de Leva's distal shank endpoint; the **ankle** signal (Table 1's ankle column) is
  the mean of ``RANK``+``RMED`` where both exist, else ``RANK``;
* **thigh CoM** = hip + c_thigh·(knee − hip); **shank CoM** = knee + c_shank·(lateral malleolus − knee);
* **shank mass = shank + foot** (the paper's m_s, SPEC_NOTES §1.2), so by default (``shank_com="shank_foot"``) the
  shank signal is the mass-weighted CoM of shank and foot, foot CoM = heel + c_foot·(toe − heel) from ``RHEE`` and
  ``RTOE`` (the alias table may substitute the second metatarsal head for the toe tip, and without a toe marker
  the midpoint of ``RMT1`` and ``RMT5`` stands in, as in the WBDS marker set; both noted).
  ``shank_com="shank"`` uses the shank CoM alone (no foot markers needed).

Pelvis: the pelvis-marker centroid (:func:`gaitmodels.gait.com.pelvis_centroid`, the paper's Vicon pelvis), averaged
over the cycles and, for validation, as recorded over the strides. Per-foot vertical GRF: the averaged per-foot force;
where a foot's force is unknown (a stance off the plates: NaN in the average) it is filled from the other foot half a
cycle later (eq. 11 symmetry), which the result's notes state.

Time origin: every averaged signal is rotated so that t = 0 is the **left** heel strike (the paper's convention for
Table 1; resolution one grid sample); the right heel strike then falls at ``right_initial_contact`` (≈ 0.5). The
harmonic coefficients of each leg are referred to that leg's own heel strike, so a cohort of them is a Table-1-like
table usable as ``table=`` for :func:`~gaitmodels.models.mass_spring.universal_stiffness_profile`.

Leg length, when neither given nor in the subject: the mean height above the floor (lab z = 0) of the hip marker
(HJC, else GTR) at each leg's mid single support, averaged over both legs (within ~1–2 cm of the standing
trochanter height; noted).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np
import pandas as pd

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable, jsonable
from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError, MissingDataError
from gaitmodels.gait.averaging import AverageCycle, average_cycle
from gaitmodels.gait.cycles import CycleOptions, GaitEvents, detect_gait_events
from gaitmodels.gait.fourier import FourierSeries, fit_fourier
from gaitmodels.gait.kinematics import LEG_MARKER_ROLES, LegMarkers, leg_length, leg_markers
from gaitmodels.markers import SIDE_PREFIX, find_marker, normalise
from gaitmodels.models.mass_spring import (
    DE_LEVA_1996,
    PelvisErrors,
    StiffnessProfile,
    StiffnessSummary,
    Symmetry,
    check_symmetry,
    cohort_table,
    contralateral,
    cycle_grid,
    fill_vgrf_half_cycle,
    pelvis_errors,
    r_squared,
    subject_stiffness_profile,
    universal_stiffness_profile,
)
from gaitmodels.models.mass_spring.table1 import TABLE1, HarmonicCoefficients
from gaitmodels.trial import Markers, Sex, Trial

ShankCom = Literal["shank_foot", "shank"]
SIDES = tuple(SIDE_PREFIX)  # ("left", "right")
LEG_SIGNALS = ("thigh", "knee", "shank", "ankle", "vgrf")
_MT2 = {normalise(n) for n in ("RMT2", "R.MT2", "R_2meta", "LMT2", "L.MT2", "L_2meta")}


# --- markers -----------------------------------------------------------------------------------------------------


def _require_leg_markers(
    names: Markers | Iterable[str], where: str, shank_com: ShankCom, aliases: Mapping[str, Iterable[str]] | None,
    gappy: Sequence[str] = (),
) -> dict[str, LegMarkers]:
    """The leg markers of both sides, or a MissingDataError naming the missing ones and the markers present
    (``gappy``: markers in the recording left out of the averaged heights by gaps, listed as present with gaps)."""
    out, missing = {}, []
    for side in SIDES:
        lm, miss = leg_markers(names, side, foot=shank_com == "shank_foot", aliases=aliases)
        missing += miss
        if lm is not None:
            out[side] = lm
    pelvis_ok = all(find_marker(names, c, aliases) for c in ("RASI", "LASI")) and (
        all(find_marker(names, c, aliases) for c in ("RPSI", "LPSI")) or find_marker(names, "SACR", aliases)
    )
    if not pelvis_ok:
        missing.append("pelvis markers RASI, LASI and RPSI+LPSI (or SACR)")
    if missing:
        present = list(names.names if isinstance(names, Markers) else names)
        foot = any(m[1:4] in ("HEE", "TOE") for m in missing)
        hint = (" (or do without the foot markers: --shank-com shank, Python: shank_com='shank')"
                if foot else "")
        gaps = (f"; present with gaps longer than --max-gap in the averaged cycles (raise it to interpolate them): "
                f"{', '.join(gappy)}" if gappy else "")
        raise MissingDataError(
            f"{where}: the segment centres of mass of the stiffness model need markers that are missing: "
            f"{', '.join(missing)}{hint}. Markers present: {', '.join(present) or 'none'}{gaps}. Joint-centre markers "
            "are required (thigh/shank cluster markers alone are not used); map your names with --alias RKNE=NAME "
            "(Python: aliases=)"
        )
    return out


def _segment_z(h: Mapping[str, np.ndarray], lm: LegMarkers, sex: Sex, shank_com: ShankCom) -> dict[str, np.ndarray]:
    """Vertical positions [m] of the hip, knee, ankle and the thigh and shank(+foot) centres of mass (de Leva 1996
    fractions along hip → knee, knee → lateral malleolus, heel → toe)."""
    dl = DE_LEVA_1996[sex]
    c = lm.centres(h)
    thigh = c["hip"] + dl["thigh"][1] * (c["knee"] - c["hip"])
    shank = c["knee"] + dl["shank"][1] * (c["lateral_malleolus"] - c["knee"])
    if shank_com == "shank_foot":
        foot = c["heel"] + dl["foot"][1] * (c["toe"] - c["heel"])
        ms, mf = dl["shank"][0], dl["foot"][0]
        shank = (ms * shank + mf * foot) / (ms + mf)
    return {"hip": c["hip"], "thigh": thigh, "knee": c["knee"], "shank": shank, "ankle": c["ankle"]}


# --- the averaged cycle as model signals ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordingSignals:
    """A subject's averaged cycle as model signals, t = 0 at the left heel strike (module docstring).

    Attributes
    ----------
    cycle_fraction : (n,) array
        Periodic grid k/n.
    duration_s : float
        Mean cycle duration T [s].
    signals : mapping
        ``pelvis``, ``{thigh,knee,shank,ankle}_{left,right}`` vertical positions [m] (z-up, means not removed),
        ``vgrf_{left,right}`` [N] (NaN where the foot's force is unknown).
    right_initial_contact : float
        Cycle fraction of the right heel strike.
    left_shift : float
        Cycle fraction of the left heel strike in the source average (0 when its lead foot is the left).
    mass_kg, leg_length_m, sex
    markers_used : mapping
        Role → source marker name(s).
    notes : tuple of str
    event_fractions : mapping
        The trial's own mean events as cycle fractions from the left heel strike: ``left_heel_strike`` (0),
        ``right_toe_off``, ``right_heel_strike``, ``left_toe_off``.
    """

    __repr__ = short_repr

    cycle_fraction: np.ndarray
    duration_s: float
    signals: Mapping[str, np.ndarray]
    right_initial_contact: float
    left_shift: float
    mass_kg: float
    leg_length_m: float
    sex: Sex
    markers_used: Mapping[str, str]
    notes: tuple[str, ...] = ()
    event_fractions: Mapping[str, float] = field(default_factory=dict)


def _event_fractions(avg: AverageCycle) -> np.ndarray:
    """TD_A, LO_B, TD_B, LO_A, TD_A' as cycle fractions of the average."""
    ph = np.asarray(avg.phase_durations_s, dtype=float)
    return np.concatenate([[0.0], np.cumsum(ph) / ph.sum()])


def recording_signals(
    avg: AverageCycle,
    *,
    sex: Sex | None = None,
    mass_kg: float | None = None,
    leg_length_m: float | None = None,
    shank_com: ShankCom = "shank_foot",
    aliases: Mapping[str, Iterable[str]] | None = None,
) -> RecordingSignals:
    """Thigh/knee/shank/ankle vertical positions per leg, pelvis and per-foot VGRF from an averaged cycle.

    Parameters
    ----------
    avg : AverageCycle
        Averaged with the pelvis-marker CoM (``com="pelvis"``); its ``com_z`` is the measured pelvis.
    sex : {"male", "female"}, optional
        de Leva fractions; default the subject's, else male (noted).
    mass_kg, leg_length_m : float, optional
        Default the subject's; the leg length is otherwise derived from the markers
        (:func:`gaitmodels.gait.kinematics.leg_length`, noted).
    shank_com : {"shank_foot", "shank"}
        Shank signal = CoM of shank + foot (default, the paper's shank mass) or of the shank alone.
    aliases : mapping, optional
        Extra marker names (see :mod:`gaitmodels.markers`).

    Raises
    ------
    MissingDataError
        Joint/pelvis markers absent from the averaged cycle (names listed), no per-foot force, unknown mass.
    """
    where = str(avg.source)
    notes: list[str] = []
    if shank_com not in ("shank_foot", "shank"):
        raise InvalidParameterError(f"shank_com must be 'shank_foot' or 'shank', got {shank_com!r}")
    if sex is not None and sex not in DE_LEVA_1996:
        raise InvalidParameterError(f"sex must be 'male' or 'female' (de Leva 1996 fractions), got {sex!r}")
    if avg.com_method != "pelvis":
        raise MissingDataError(
            f"{where}: the measured pelvis is the pelvis-marker centroid, but the cycle was averaged with the "
            f"{avg.com_method!r} CoM; average it with com='pelvis' (needs RASI, LASI and RPSI+LPSI or SACR)"
        )
    recorded = avg.trial.markers.names if avg.trial is not None and avg.trial.markers is not None else ()
    legs = _require_leg_markers(list(avg.heights), f"{where} (averaged cycle)", shank_com, aliases,
                                gappy=[n for n in recorded if n not in avg.heights])
    if not avg.force_z or all(np.isnan(avg.force_z[f].mean).all() for f in SIDES if f in avg.force_z):
        raise MissingDataError(
            f"{where}: per-foot vertical GRF is missing (no force plates or no stance on them); the stiffness model "
            "needs the vertical force of at least one foot (give the forces file with --forces)"
        )
    subj = avg.subject
    mass = mass_kg if mass_kg is not None else subj.mass_kg
    if mass is None:
        raise MissingDataError(f"{where}: body mass is unknown; pass --mass KG or a subjects table")
    if sex is None:
        sex = subj.sex or "male"
        if subj.sex is None:
            notes.append("sex not given: de Leva male fractions used (pass --sex female to change)")
    for side, lm in legs.items():
        p = SIDE_PREFIX[side]
        if lm.hip_is_trochanter:
            notes.append(f"{p}HJC absent: greater trochanter {lm.hip} stands for the hip joint centre")
        if lm.knee_medial is None:
            notes.append(f"{p}KNM absent: knee joint centre height = lateral knee marker {lm.knee_lateral}")
        if lm.toe_mt5 is not None:
            notes.append(f"{p}TOE absent: foot CoM from heel to the midpoint of the metatarsal heads {lm.toe} and "
                         f"{lm.toe_mt5} (not the toe tip)")
        elif lm.toe is not None and normalise(lm.toe) in _MT2:
            notes.append(f"{p}TOE absent: foot CoM from heel to the 2nd metatarsal head {lm.toe} (not the toe tip)")
    if leg_length_m is None:
        length = leg_length(subj, cycle=avg)  # the gait layer's one rule, as the roll factor's
        if length is None:
            raise MissingDataError(f"{where}: leg length unknown and not derivable from the markers; pass "
                                   "--leg-length M")
        leg_length_m = length.value_m
        if subj.leg_length_m is None:
            notes.append(f"leg length {leg_length_m:.3f} m derived from the {length.source}")

    n = avg.time.size - 1  # drop the endpoint: periodic grid k/n
    used_names = {getattr(lm, r) for lm in legs.values() for r in LEG_MARKER_ROLES} - {None}
    drift = {k: abs(float(v.mean[-1] - v.mean[0])) for k, v in avg.heights.items() if k in used_names}
    drift["pelvis"] = abs(float(avg.com_z.mean[-1] - avg.com_z.mean[0]))
    worst = max(drift, key=drift.get)
    if drift[worst] > 5e-3:
        notes.append(f"averaged cycle not periodic: {worst} ends {1e3 * drift[worst]:.1f} mm from its start (few "
                     "cycles, speed change); kept as measured, the periodic fits smooth the jump")  # fmt: skip
    heights = {k: v.mean[:n] for k, v in avg.heights.items()}
    raw: dict[str, np.ndarray] = {"pelvis": np.asarray(avg.com_z.mean[:n], dtype=float)}
    for side, lm in legs.items():
        for key, z in _segment_z(heights, lm, sex, shank_com).items():
            if key != "hip":
                raw[f"{key}_{side}"] = z
    for side in SIDES:
        fz = avg.force_z.get(side)
        raw[f"vgrf_{side}"] = np.full(n, np.nan) if fz is None else np.asarray(fz.mean[:n], dtype=float)

    ev = _event_fractions(avg)
    left_shift = 0.0 if avg.lead_foot == "left" else float(ev[2])
    k = int(round(left_shift * n)) % n
    right_ic = float(ev[2]) if avg.lead_foot == "left" else (1.0 - k / n) % 1.0
    if k:
        notes.append(f"cycle rotated to start at the left heel strike ({k}/{n} samples; the average starts at the "
                     f"{avg.lead_foot} heel strike)")  # fmt: skip
    signals = {key: np.roll(v, -k) for key, v in raw.items()}
    # TD_A, LO_B, TD_B, LO_A of the average, moved to the frame that starts at the left heel strike
    a, b = avg.lead_foot, avg.other_foot
    events = {f"{a}_heel_strike": ev[0], f"{b}_toe_off": ev[1], f"{b}_heel_strike": ev[2], f"{a}_toe_off": ev[3]}
    events = {name: float((v - k / n) % 1.0) for name, v in events.items()}
    used = {"pelvis": "pelvis-marker centroid (averaged CoM)"}
    for side, lm in legs.items():
        for role in LEG_MARKER_ROLES:
            name = getattr(lm, role)
            if name is not None:
                used[f"{role}_{side}"] = name
    return RecordingSignals(
        cycle_fraction=cycle_grid(n), duration_s=float(avg.duration_s), signals=MappingProxyType(signals),
        right_initial_contact=right_ic, left_shift=left_shift, mass_kg=float(mass), leg_length_m=float(leg_length_m),
        sex=sex, markers_used=MappingProxyType(used), notes=tuple(notes),
        event_fractions=MappingProxyType(dict(sorted(events.items(), key=lambda kv: kv[1]))),
    )  # fmt: skip


def own_stride_vgrf(
    avg: AverageCycle, events: GaitEvents, rs: RecordingSignals
) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    """Per-foot VGRF of ``rs`` with each unknown sample (a stance no plate saw) taken from the **same** foot one
    stride later, else one stride earlier, at the same cycle fraction (the trial's own measurement, no left/right
    symmetry); samples no stride covers stay NaN. Returns the arrays and the number of samples filled per foot."""
    ff = events.foot_forces
    n = rs.cycle_fraction.size
    k = int(round(rs.left_shift * n)) % n
    out, filled = {}, {}
    for foot in SIDES:
        y = np.asarray(rs.signals[f"vgrf_{foot}"], dtype=float).copy()
        gap = ~np.isfinite(y)
        if gap.any() and ff is not None and foot in ff.force:
            known = np.where(ff.complete[foot], ff.force[foot][:, 2], np.nan)
            rows = []
            for i in avg.window.cycle_indices:
                c = events.cycles[i]
                g = np.roll(np.linspace(c.start_s, c.end_s, n + 1)[:n], -k)  # same rotation as the signals
                row = np.full(n, np.nan)
                for shift in (c.duration_s, -c.duration_s):
                    todo = gap & ~np.isfinite(row)
                    row[todo] = np.interp(g[todo] + shift, ff.time, known, left=np.nan, right=np.nan)
                rows.append(row)
            y[gap] = _nanmean0(np.array(rows))[gap]
        filled[foot] = int((gap & np.isfinite(y)).sum())
        out[foot] = y
    return out, filled


def _nanmean0(stack: np.ndarray) -> np.ndarray:
    """Mean over axis 0 ignoring NaN; NaN where every row is NaN (without the all-NaN warning)."""
    ok = np.isfinite(stack)
    cnt = ok.sum(axis=0)
    tot = np.where(ok, stack, 0.0).sum(axis=0)
    return np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan)


# --- validation over the strides -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class StridePelvis:
    """Measured pelvis over the strides of the averaged window vs the periodic model pelvis.

    ``measured_z_m`` is the pelvis-marker centroid height with its mean over these samples removed;
    ``cycle_fraction`` is each sample's fraction of its own cycle, from the left heel strike; ``model_z_m`` maps a
    model name to the model pelvis at those fractions.
    """

    time_s: np.ndarray
    measured_z_m: np.ndarray
    cycle_fraction: np.ndarray
    model_z_m: Mapping[str, np.ndarray]


def stride_pelvis(
    trial: Trial,
    events: GaitEvents,
    avg: AverageCycle,
    left_shift: float,
    models: Mapping[str, tuple[np.ndarray, np.ndarray]],
) -> StridePelvis:
    """The measured pelvis over the cycles of ``avg``'s window and each model at the same cycle fractions.

    ``models`` maps a name to ``(cycle_fraction, z)`` of a periodic model profile (t = 0 at left heel strike).
    Cycle fractions are piecewise linear in time between the lead foot's heel strikes, as in the average.
    """
    from gaitmodels.gait.com import pelvis_centroid

    if trial.markers is None:
        raise MissingDataError(f"{trial.source}: the pelvis validation needs markers (pelvis-marker centroid)")
    pc = pelvis_centroid(trial.markers, label=str(trial.source))
    t, z = pc.time, pc.position[:, 2]
    ts, zs, fs = [], [], []
    for i in avg.window.cycle_indices:
        c = events.cycles[i]
        sel = (t >= c.start_s) & (t < c.end_s) & np.isfinite(z)
        ts.append(t[sel])
        zs.append(z[sel])
        fs.append(((t[sel] - c.start_s) / c.duration_s - left_shift) % 1.0)
    time, zm, frac = np.concatenate(ts), np.concatenate(zs), np.concatenate(fs)
    if time.size < 2:
        raise MissingDataError(f"{trial.source}: no pelvis samples inside the averaged cycles")
    model = {name: np.interp(frac, s, y, period=1.0) for name, (s, y) in models.items()}
    return StridePelvis(time, zm - zm.mean(), frac, MappingProxyType(model))


# --- pelvis error budget -------------------------------------------------------------------------------------------

BUDGET_TOLERANCE = 1e-9
"""The budget's rows telescope: baseline E_pp = Σ delta_e_pp + floor_e_pp to this tolerance (test)."""

FULL_HARMONICS = 50
"""'No truncation' in the budget: 50 harmonics (≈ 45 Hz for a 1.1 s stride; markers carry nothing above)."""


@dataclass(frozen=True)
class BudgetRow:
    """One assumption of the subject model and what removing it does to the pelvis E_pp over the strides.

    ``e_pp`` = error with this and every row above removed (cumulative); ``delta_e_pp`` = the E_pp of the row above
    minus ``e_pp`` (what the assumption costs, > 0 = it made the error larger); ``alone_e_pp`` = error with only
    this assumption removed from the baseline; ``detail`` = the numbers behind it.
    """

    assumption: str
    removed_by: str
    e_pp: float
    delta_e_pp: float
    alone_e_pp: float
    detail: str


@dataclass(frozen=True)
class PelvisErrorBudget:
    """Pelvis error E_pp of the subject model with its assumptions removed in turn (issue 15).

    ``baseline_e_pp`` (the result's ``validation["subject"]``) = Σ ``delta_e_pp`` + ``floor_e_pp`` within
    :data:`BUDGET_TOLERANCE`; the floor is the averaged measured pelvis against its own strides
    (``validation["measured_average"]``: stride-to-stride variability, no model left).
    """

    baseline_e_pp: float
    rows: tuple[BudgetRow, ...]
    floor_e_pp: float
    tolerance: float = BUDGET_TOLERANCE

    @property
    def largest(self) -> BudgetRow:
        """The row that costs the most."""
        return max(self.rows, key=lambda r: r.delta_e_pp)

    def to_dict(self) -> dict[str, object]:
        """JSON-safe: baseline, rows (as dicts), floor, the sum check and the tolerance."""
        from dataclasses import asdict

        total = sum(r.delta_e_pp for r in self.rows) + self.floor_e_pp
        return {"baseline_e_pp": self.baseline_e_pp, "rows": [asdict(r) for r in self.rows],
                "floor_e_pp": self.floor_e_pp, "sum_of_rows_plus_floor": total, "tolerance": self.tolerance,
                "largest": self.largest.assumption}  # fmt: skip

    def to_dataframe(self) -> pd.DataFrame:
        """One row per assumption (E_pp columns dimensionless, fraction of the measured peak-to-peak)."""
        from dataclasses import asdict

        return pd.DataFrame([asdict(r) for r in self.rows])


def _step_masks(s: np.ndarray, right_ic: float) -> tuple[np.ndarray, np.ndarray]:
    first = s < right_ic
    return first, ~first


def _budget(
    trial: Trial, events: GaitEvents, avg: AverageCycle, rs: RecordingSignals, strides: StridePelvis,
    vgrf: Mapping[str, np.ndarray], *, n_harmonics: int, symmetry: Symmetry, paper_literal: bool, eps_m: float,
) -> PelvisErrorBudget:
    """Remove, in turn: harmonic truncation, the half-cycle fill, the left/right symmetry, body weight vs the
    measured VGRF, the segment-mass model (Newton pelvis) — see :class:`PelvisErrorBudget`."""
    s, T, sig = rs.cycle_fraction, rs.duration_s, rs.signals
    t, n = s * T, s.size
    weight = rs.mass_kg * G
    keys = ("thigh_left", "shank_left", "thigh_right", "shank_right")

    def e_pp(z: np.ndarray) -> float:
        return pelvis_errors(strides.measured_z_m, np.interp(strides.cycle_fraction, s, z, period=1.0), eps_m).e_pp

    def model(nh: int, forces: tuple[np.ndarray, np.ndarray], symmetric: bool = False) -> float:
        fits = {k: fit_fourier(t, sig[k], T, nh) for k in keys}
        left, right = forces
        if symmetric:
            fits["thigh_right"], fits["shank_right"] = contralateral(fits["thigh_left"]), contralateral(
                fits["shank_left"])
            right = np.roll(left, n // 2)
        prof = subject_stiffness_profile(
            thigh_left_z_m=fits["thigh_left"], shank_left_z_m=fits["shank_left"], thigh_right_z_m=fits["thigh_right"],
            shank_right_z_m=fits["shank_right"], vgrf_left_n=left, vgrf_right_n=right, mass_kg=rs.mass_kg,
            cycle_period_s=T, sex=rs.sex, n_harmonics=nh, paper_literal=paper_literal,
        )  # fmt: skip
        return e_pp(prof.pelvis_z_m)

    base_f = (vgrf["left"], vgrf["right"])
    gaps = {f: int((~np.isfinite(sig[f"vgrf_{f}"])).sum()) for f in SIDES}
    if symmetry == "paper" and any(gaps.values()):
        own, n_own = own_stride_vgrf(avg, events, rs)
        scratch: list[str] = []
        own_f = fill_vgrf_half_cycle(own["left"], own["right"], t, n, scratch)
        fill_detail = (f"stance no plate saw: {gaps['left']} (left) / {gaps['right']} (right) of {n} samples; "
                       f"{n_own['left'] + n_own['right']} taken from the same foot one stride away"
                       + ("; the rest still by the half-cycle shift" if scratch else ""))  # fmt: skip
    else:
        own_f = base_f
        fill_detail = ("no stance off the plates" if not any(gaps.values())
                       else "already removed (symmetry='measured': the same foot one stride away)")
    full = min(FULL_HARMONICS, n // 2 - 1)
    first, second = _step_masks(s, rs.right_initial_contact)

    def balanced(forces: tuple[np.ndarray, np.ndarray]) -> tuple[tuple[np.ndarray, np.ndarray], list[float]]:
        tot = forces[0] + forces[1]
        means = [float(np.mean(tot[m]) / weight) for m in (first, second)]
        c = np.where(first, 1.0 / means[0], 1.0 / means[1])
        return (forces[0] * c, forces[1] * c), means

    bal_f, step_means = balanced(own_f)
    base = model(n_harmonics, base_f)
    cumulative = [
        ("harmonic_truncation", f"{n_harmonics} → {full} harmonics for the segment displacements",
         model(full, base_f), f"displacement fits with {n_harmonics} harmonics (eqs. 6–8)"),
        ("half_cycle_fill", "the same foot's own force one stride away (eq. 11 not used)",
         model(full, own_f), fill_detail),
    ]
    sym_e = model(n_harmonics, base_f, symmetric=True)
    sym_detail = (f"the subject model already uses both legs' own displacements; imposing eqs. 9/11 (right = left "
                  f"half a cycle later, displacements and force) would give E_pp {sym_e:.3f}")
    cumulative.append(("left_right_symmetry", "each leg's own measured displacements (eq. 9 not used)",
                       cumulative[-1][2], sym_detail))
    bw_detail = (f"mean ΣF per step (left heel strike → right, right → left): {step_means[0]:.3f}, "
                 f"{step_means[1]:.3f} body weights (M = {rs.mass_kg:.1f} kg); a steady step needs 1 (a 1% excess "
                 f"over a step is a vertical velocity change of {0.01 * G * T / 2:.3f} m/s)")
    cumulative.append(("body_weight_vs_mean_vgrf", "each step's force scaled to a mean of M g", model(full, bal_f),
                       bw_detail))
    floor = e_pp(sig["pelvis"] - np.mean(sig["pelvis"]))
    h1 = _first_harmonic_n(bal_f[0] + bal_f[1], n)
    h1_kin = _first_harmonic_n(_implied_force(rs, t, T, n_harmonics), n)
    mm = 1e3 * abs(h1 - h1_kin) / (_hat(rs) * (2 * np.pi / T) ** 2)
    seg_detail = (f"first harmonic of ΣF {h1:.1f} N against {h1_kin:.1f} N implied by the measured pelvis and "
                  f"segments (M g + Σ m z̈); the Newton pelvis turns the difference into {mm:.1f} mm once per "
                  "stride (upper bound)")
    cumulative.append(("segment_mass_model", "the measured (averaged) pelvis instead of the Newton pelvis", floor,
                       seg_detail))
    alone = {
        "harmonic_truncation": cumulative[0][2],
        "half_cycle_fill": model(n_harmonics, own_f),
        "left_right_symmetry": base,
        "body_weight_vs_mean_vgrf": model(n_harmonics, balanced(base_f)[0]),
        "segment_mass_model": floor,
    }
    rows, before = [], base
    for name, how, after, detail in cumulative:
        rows.append(BudgetRow(name, how, float(after), float(before - after), float(alone[name]), detail))
        before = after
    return PelvisErrorBudget(float(base), tuple(rows), float(floor))


def _first_harmonic_n(y: np.ndarray, n: int) -> float:
    """Amplitude [units of y] of the first harmonic of a periodic signal on the grid."""
    return float(2.0 * np.abs(np.fft.rfft(y)[1]) / n)


def _hat(rs: RecordingSignals) -> float:
    from gaitmodels.models.mass_spring import segment_masses

    return float(segment_masses(rs.mass_kg, rs.sex).hat_kg)


def _implied_force(rs: RecordingSignals, t: np.ndarray, T: float, nh: int) -> np.ndarray:
    """M g + m z̈_pelvis + m_t Σ z̈_t + m_s Σ z̈_s [N]: the total VGRF the measured kinematics require (z up)."""
    from gaitmodels.models.mass_spring import segment_masses

    m = segment_masses(rs.mass_kg, rs.sex)
    acc = {k: fit_fourier(t, rs.signals[k], T, nh)(t, 2) for k in ("pelvis", "thigh_left", "thigh_right",
                                                                   "shank_left", "shank_right")}  # fmt: skip
    return (rs.mass_kg * G + m.hat_kg * acc["pelvis"] + m.thigh_kg * (acc["thigh_left"] + acc["thigh_right"])
            + m.shank_kg * (acc["shank_left"] + acc["shank_right"]))  # fmt: skip


def left_right_asymmetry(res: RecordingStiffness) -> dict[str, object]:
    """Left/right asymmetry as numbers: per joint the medians [N/m], their difference and the symmetry index
    SI = 2 (L − R) / (|L| + |R|) (0 symmetric, ±2 opposite signs); mean VGRF per foot [BW]; double-support
    durations after each heel strike [fraction of the cycle]; per-step mean ΣF [BW]."""
    out: dict[str, object] = {}
    for joint, sides in res.summary().items():
        lft, rgt = float(sides["left"].median), float(sides["right"].median)
        den = abs(lft) + abs(rgt)
        out[f"{joint}_median_n_per_m"] = {"left": lft, "right": rgt, "left_minus_right": lft - rgt,
                                          "symmetry_index": 2 * (lft - rgt) / den if den else float("nan")}
    ev = res.signals.event_fractions
    if ev:
        out["double_support_cycle_fraction"] = {"after_left_heel_strike": ev["right_toe_off"],
                                                "after_right_heel_strike": ev["left_toe_off"]
                                                - ev["right_heel_strike"]}  # fmt: skip
    out["vgrf_mean_bw"] = dict(res.vgrf_mean_bw)
    p, s = res.profile, res.profile.cycle_fraction
    tot = (p.vgrf_left_n + p.vgrf_right_n) / (res.signals.mass_kg * G)
    first, second = _step_masks(s, res.signals.right_initial_contact)
    out["step_mean_vgrf_bw"] = {"left_step": float(tot[first].mean()), "right_step": float(tot[second].mean())}
    return out


STIFFNESS_MEANING = (
    "k = spring force / spring length of a zero-rest-length spring on zero-mean displacements (eqs. 3, 5): the "
    "static preload (body weight on the leg) has no displacement to divide, so k is a force/displacement ratio, not "
    "a material stiffness. k < 0: the joint's vertical force and the separation of its two masses have opposite "
    "signs (the segments approach while the joint pushes them apart, or the reverse); the model then needs a spring "
    "that pushes when compressed, i.e. the joint is doing work (muscles), not storing it. A sign change through a "
    "pole (±inf) is where the two masses pass the same height (spring length 0), not a change of tissue."
)


# --- the whole recording analysis ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordingStiffness(Plottable):
    """The Zhao et al. analysis of one recording.

    Attributes
    ----------
    signals : RecordingSignals
    profile : StiffnessProfile
        The subject's own stiffness profile (:func:`subject_stiffness_profile`; reference pelvis = measured average).
    universal : StiffnessProfile
        Table 1 (universal equations) at the subject's mass, leg length and stride frequency.
    fits : mapping
        Signal key → FourierSeries fitted to the averaged signal (``n_harmonics``); VGRF fitted after the half-cycle
        fill.
    fit_r2 : mapping
        Signal key → R² of the fit against the measured averaged samples (filled VGRF samples excluded).
    coefficients : mapping
        ``{"left"|"right": {"pelvis"|"thigh"|"knee"|"shank"|"ankle"|"vgrf": HarmonicCoefficients}}``; amplitudes per
        leg length (VGRF per body weight), phases referred to that leg's heel strike.
    vgrf_mean_bw : mapping
        Cycle-mean VGRF per foot in body weights (the A₀ the table omits; 0.5 by symmetry).
    strides : StridePelvis or None
    validation : mapping
        ``"universal"``, ``"subject"`` (model pelvis of each) and ``"measured_average"`` (the averaged measured pelvis
        itself: the floor set by stride-to-stride variability) → PelvisErrors over the strides.
    notes : tuple of str
    """

    __repr__ = short_repr

    signals: RecordingSignals
    profile: StiffnessProfile
    universal: StiffnessProfile
    fits: Mapping[str, FourierSeries]
    fit_r2: Mapping[str, float]
    coefficients: Mapping[str, Mapping[str, HarmonicCoefficients]]
    vgrf_mean_bw: Mapping[str, float]
    strides: StridePelvis | None
    validation: Mapping[str, PelvisErrors]
    notes: tuple[str, ...] = ()
    n_cycles: int = 0
    source: str = ""
    symmetry: Symmetry = "paper"
    pelvis_error_budget: PelvisErrorBudget | None = None

    def to_dict(self) -> dict[str, object]:
        """JSON-safe document (NaN → None): the subject profile's :meth:`StiffnessProfile.to_dict`, the recording's
        inputs, pelvis errors (E_pp, RMSE/p-p, eq. 13 literal) per model, fit R², harmonics, the error budget, left/right
        asymmetry, the meaning of the stiffness values and the notes."""
        from dataclasses import asdict

        doc = self.profile.to_dict()
        rs = self.signals
        summ = self.summary()  # each leg's Perry windows from its own heel strike, not the table's 0.5
        doc |= {f"{j}_stiffness_n_per_m": {sd: {w: float(v) for w, v in asdict(summ[j][sd]).items()}
                                           for sd in SIDES} for j in ("knee", "hip")}
        doc |= {
            "source": self.source,
            "symmetry": self.symmetry,
            "inputs": doc["inputs"] | {"cycle_duration_s": rs.duration_s, "cycles_averaged": self.n_cycles,
                                       "right_initial_contact_cycle_fraction": rs.right_initial_contact},
            "events_cycle_fraction": dict(rs.event_fractions),
            "markers_used": dict(rs.markers_used),
            "pelvis_errors": {k: asdict(v) for k, v in self.validation.items()},
            "harmonics": {leg: {sig: {"amplitudes": [float(a) for a in c.amplitudes],
                                      "phases_rad": [float(a) for a in c.phases], "scale": c.scale}
                                for sig, c in table.items()} for leg, table in self.coefficients.items()},
            "vgrf_mean_bw": dict(self.vgrf_mean_bw),
            "pelvis_error_budget": None if self.pelvis_error_budget is None else self.pelvis_error_budget.to_dict(),
            "left_right_asymmetry": left_right_asymmetry(self),
            "stiffness_meaning": STIFFNESS_MEANING,
            "notes": list(self.notes),
        }  # fmt: skip
        doc["fit_r2"] = {k: float(v) for k, v in self.fit_r2.items()}
        return jsonable(doc)

    def to_dataframe(self) -> pd.DataFrame:
        """The subject profile per cycle sample (:meth:`StiffnessProfile.to_dataframe`, units in the column
        names) with the universal profile's stiffness and pelvis beside it (``universal_*`` columns) and the
        cycle in percent (``gait_cycle_pct``)."""
        df = self.profile.to_dataframe()
        uni = self.universal.to_dataframe()
        keep = [c for c in uni.columns if c.endswith("_n_per_m") or c == "pelvis_z_m"]
        df = df.join(uni[keep].add_prefix("universal_"))
        df.insert(2, "gait_cycle_pct", 100.0 * df["cycle_fraction"])
        return df

    @property
    def initial_contact(self) -> tuple[float, float]:
        """(left, right) heel-strike cycle fractions."""
        return 0.0, self.signals.right_initial_contact

    def summary(self) -> dict[str, dict[str, StiffnessSummary]]:
        """The subject's knee/hip stiffness summaries, Perry windows from each leg's own heel strike."""
        return self.profile.summary(self.initial_contact)

    def table(self, leg: Literal["left", "right"] = "left") -> Mapping[str, HarmonicCoefficients]:
        """A Table-1-like coefficient table of this subject (one leg), usable as ``table=``."""
        if leg not in SIDES:
            raise InvalidParameterError(f"leg must be 'left' or 'right', got {leg!r}")
        return self.coefficients[leg]


def _wrap(phase: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * phase))


def _coefficients(
    fits: Mapping[str, FourierSeries], right_ic: float, leg_length_m: float, weight_n: float
) -> dict[str, dict[str, HarmonicCoefficients]]:
    """Eq. 7 per signal and leg, phases referred to the leg's heel strike (right: φ + 2πn·t_ic/T)."""
    out: dict[str, dict[str, HarmonicCoefficients]] = {}
    for leg in SIDES:
        shift = 0.0 if leg == "left" else right_ic
        table = {}
        for sig in ("pelvis", *LEG_SIGNALS):
            fs = fits["pelvis" if sig == "pelvis" else f"{sig}_{leg}"]
            amp, ph = fs.amplitudes_phases()
            n = np.arange(1, amp.size + 1)
            scale, value = ("body_weight", weight_n) if sig == "vgrf" else ("leg_length", leg_length_m)
            table[sig] = HarmonicCoefficients(amp / value, _wrap(ph + 2 * np.pi * n * shift), scale)
        out[leg] = MappingProxyType(table)
    return out


def pelvis_cycle(trial: Trial, cycle: AverageCycle | None = None, *, window: int | None = None,
                 options: CycleOptions | None = None, max_gap_s: float | None = None) -> AverageCycle:
    """The averaged cycle of ``trial`` with the pelvis-marker CoM that the model needs: ``cycle`` itself when it is
    one, else averaged again with ``cycle``'s events and window (or detected afresh without a ``cycle``)."""
    if cycle is not None and cycle.com_method == "pelvis" and cycle.events is not None:
        return cycle
    ev = cycle.events if cycle is not None and cycle.events is not None else detect_gait_events(trial, options)
    window = cycle.window_index if cycle is not None and window is None else window
    return average_cycle(trial, options=options, events=ev, window=window, com="pelvis", max_gap_s=max_gap_s)


def recording_stiffness(
    trial: Trial,
    *,
    window: int | None = None,
    sex: Sex | None = None,
    leg_length_m: float | None = None,
    n_harmonics: int = 6,
    shank_com: ShankCom = "shank_foot",
    paper_literal: bool = False,
    aliases: Mapping[str, Iterable[str]] | None = None,
    options: CycleOptions | None = None,
    eps_m: float = 1e-4,
    table: Mapping[str, HarmonicCoefficients] = TABLE1,
    cycle: AverageCycle | None = None,
    symmetry: Symmetry = "paper",
    budget: bool = True,
    max_gap_s: float | None = None,
) -> RecordingStiffness:
    """Subject's own stiffness, harmonics and pelvis validation from a recording (issue 4 items 4–5).

    Steps: check markers and force → :func:`detect_gait_events` → :func:`average_cycle` (pelvis CoM, the steady
    window ``window``, default the longest) → :func:`recording_signals` → harmonic fits (``n_harmonics`` each, R²
    against the averaged samples) → :func:`subject_stiffness_profile` (fitted displacements, sampled VGRF with the
    half-cycle fill) and :func:`universal_stiffness_profile` (``table``, default Table 1, at the subject's M, l,
    f = 1/T) → the model pelvis of each against the measured pelvis over the window's strides
    (:func:`pelvis_errors`: E_pp primary, RMSE/p-p, eq. 13 literal guarded at ``eps_m``).

    ``symmetry``: ``"paper"`` (default, reproduction) fills a stance no plate saw from the other foot half a cycle
    later (eq. 11); ``"measured"`` takes it from the same foot one stride away (:func:`own_stride_vgrf`; samples no
    stride covers fall back to the half-cycle shift, said in the notes). Both legs' displacements are always the
    measured ones. ``budget``: compute the :class:`PelvisErrorBudget` (default True). ``max_gap_s``: the longest
    marker gap interpolated in the averaged cycle (:func:`~gaitmodels.gait.averaging.average_cycle`).

    ``cycle``: an averaged cycle of ``trial`` with the pelvis CoM (:func:`~gaitmodels.gait.averaging.average_cycle`
    with ``com="pelvis"``) to use as it is — its events and window — instead of detecting and averaging again.

    Raises
    ------
    MissingDataError
        No markers, joint or pelvis markers missing (names listed), no force plates / per-foot force, no mass.
    """
    where = str(trial.source)
    if trial.markers is None:
        raise MissingDataError(f"{where}: the stiffness model needs marker trajectories (joint and pelvis markers)")
    _require_leg_markers(trial.markers, where, shank_com, aliases)
    if not trial.plates:
        raise MissingDataError(
            f"{where}: per-foot vertical GRF is missing (no force plates in the recording); give the forces file "
            "with --forces"
        )
    if n_harmonics < 1:
        raise InvalidParameterError(f"n_harmonics must be at least 1, got {n_harmonics}")
    avg = pelvis_cycle(trial, cycle, window=window, options=options, max_gap_s=max_gap_s)
    ev = avg.events
    check_symmetry(symmetry)
    rs = recording_signals(avg, sex=sex, leg_length_m=leg_length_m, shank_com=shank_com, aliases=aliases)
    sig, s, T = rs.signals, rs.cycle_fraction, rs.duration_s
    t = s * T
    fits = {k: fit_fourier(t, y, T, n_harmonics) for k, y in sig.items() if not k.startswith("vgrf")}
    r2 = {k: r_squared(sig[k], fs(t)) for k, fs in fits.items()}
    disp = {k: fs for k, fs in fits.items() if k != "pelvis"}
    forces = (sig["vgrf_left"], sig["vgrf_right"])
    pre_notes: list[str] = []
    if symmetry == "measured":
        own, n_own = own_stride_vgrf(avg, ev, rs)
        for foot, k in n_own.items():
            if k:
                pre_notes.append(f"vgrf_{foot}: {k}/{s.size} samples of a stance no plate saw taken from the same "
                                 "foot one stride away (symmetry='measured')")  # fmt: skip
        fallback: list[str] = []
        forces = fill_vgrf_half_cycle(own["left"], own["right"], t, s.size, fallback)
        pre_notes += [f"{n} — FALLBACK: no stride of the same foot covers these samples" for n in fallback]
    profile = subject_stiffness_profile(
        thigh_left_z_m=disp["thigh_left"], shank_left_z_m=disp["shank_left"], thigh_right_z_m=disp["thigh_right"],
        shank_right_z_m=disp["shank_right"], vgrf_left_n=forces[0], vgrf_right_n=forces[1],
        pelvis_z_m=fits["pelvis"], mass_kg=rs.mass_kg, cycle_period_s=T, sex=rs.sex, leg_length_m=rs.leg_length_m,
        n_harmonics=n_harmonics, paper_literal=paper_literal, symmetry=symmetry,
    )  # fmt: skip
    if pre_notes:
        from dataclasses import replace as _replace

        profile = _replace(profile, notes=(*pre_notes, *profile.notes))
    weight = rs.mass_kg * G
    vgrf_mean = {}
    for side in SIDES:
        filled = getattr(profile, f"vgrf_{side}_n")
        fits[f"vgrf_{side}"] = fit_fourier(t, filled, T, n_harmonics)
        r2[f"vgrf_{side}"] = r_squared(sig[f"vgrf_{side}"], fits[f"vgrf_{side}"](t))
        vgrf_mean[side] = float(np.mean(filled) / weight)
    universal = universal_stiffness_profile(
        rs.mass_kg, rs.leg_length_m, 1.0 / T, sex=rs.sex, n_points=s.size, paper_literal=paper_literal, table=table
    )
    models = {
        "universal": (universal.cycle_fraction, universal.pelvis_z_m),
        "subject": (profile.cycle_fraction, profile.pelvis_z_m),
        "measured_average": (s, sig["pelvis"] - np.mean(sig["pelvis"])),
    }
    strides = stride_pelvis(trial, ev, avg, rs.left_shift, models)
    validation = {name: pelvis_errors(strides.measured_z_m, z, eps_m) for name, z in strides.model_z_m.items()}
    notes = [*rs.notes, *profile.notes, *(f"cycles: {n}" for n in avg.notes)]
    notes.append(f"pelvis validation over {strides.time_s.size} samples of {avg.window.n_cycles} stride(s) "
                 f"({strides.time_s[-1] - strides.time_s[0]:.2f} s); the paper uses 3.5 s at 100 Hz")  # fmt: skip
    bud = None
    if budget:
        vg = {"left": profile.vgrf_left_n, "right": profile.vgrf_right_n}
        bud = _budget(trial, ev, avg, rs, strides, vg, n_harmonics=n_harmonics, symmetry=symmetry,
                      paper_literal=paper_literal, eps_m=eps_m)  # fmt: skip
    notes += _meaning_notes(validation, bud, profile)
    return RecordingStiffness(
        signals=rs, profile=profile, universal=universal, fits=MappingProxyType(fits), fit_r2=MappingProxyType(r2),
        coefficients=MappingProxyType(_coefficients(fits, rs.right_initial_contact, rs.leg_length_m, weight)),
        vgrf_mean_bw=MappingProxyType(vgrf_mean), strides=strides, validation=MappingProxyType(validation),
        notes=tuple(notes), n_cycles=avg.n_cycles, source=where, symmetry=symmetry, pelvis_error_budget=bud,
    )  # fmt: skip


def _meaning_notes(
    validation: Mapping[str, PelvisErrors], bud: PelvisErrorBudget | None, profile: StiffnessProfile
) -> list[str]:
    """What the numbers mean: the subject model worse than the universal one, once-per-stride pelvis, sign."""
    out = []
    sub, uni = validation["subject"].e_pp, validation["universal"].e_pp
    if sub > uni:
        why = "" if bud is None else (f"; the largest row of pelvis_error_budget is {bud.largest.assumption} "
                                      f"({bud.largest.delta_e_pp:+.3f}: {bud.largest.detail})")
        out.append(f"WARNING: the subject's own signals predict the pelvis worse than the universal equations "
                   f"(E_pp {sub:.3f} vs {uni:.3f}){why}")  # fmt: skip
    amp = 2e3 * np.abs(np.fft.rfft(profile.pelvis_z_m)[1:3]) / profile.pelvis_z_m.size  # mm
    if amp[0] > 0.5 * amp[1]:
        out.append(f"WARNING: the subject model's pelvis oscillates once per stride (first harmonic {amp[0]:.1f} mm "
                   f"against a second of {amp[1]:.1f} mm; a walking pelvis rises twice per stride): the double "
                   "integration turns an imbalance of the two steps' VGRF into it, see pelvis_error_budget")
    neg = {k: v for k, v in profile.negative_fraction().items() if v > 0}
    if neg:
        out.append("negative stiffness over " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in neg.items())
                   + " of the unmasked cycle: see stiffness_meaning (not a material stiffness)")
    return out


def recording_cohort_table(
    results: Sequence[RecordingStiffness],
    leg: Literal["left", "right"] = "left",
    method: Literal["amplitude_phase", "complex"] = "amplitude_phase",
) -> Mapping[str, HarmonicCoefficients]:
    """Cohort mean coefficient table over recordings (the paper's step that produced Table 1), usable as ``table=``.

    One subject table per recording (:meth:`RecordingStiffness.table`); see
    :func:`~gaitmodels.models.mass_spring.cohort_coefficients` for the averaging (mean amplitude, circular-mean
    phase).
    """
    if not results:
        raise InvalidParameterError("recording_cohort_table needs at least one recording result")
    return cohort_table([r.table(leg) for r in results], method)


__all__ = [
    "BudgetRow",
    "LegMarkers",
    "PelvisErrorBudget",
    "RecordingSignals",
    "RecordingStiffness",
    "StridePelvis",
    "left_right_asymmetry",
    "leg_markers",
    "own_stride_vgrf",
    "recording_cohort_table",
    "recording_signals",
    "recording_stiffness",
    "stride_pelvis",
]
