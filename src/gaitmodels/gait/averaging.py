"""The averaged gait cycle every model consumes: :class:`AverageCycle`, built by :func:`average_cycle`.

Following Kelly & Wensing 2024 §2.2 (and the authors' code, SPEC_NOTES §5): the cycles of one steady-state window
are each resampled onto a common normalised time (``n_points`` samples, 1001 as in the authors' code), averaged
(mean ± SD), and the time axis is rescaled to the mean cycle duration. Signals: CoM fore-aft (from the cycle start;
in the belt frame on a treadmill, x_hum = x_lab + v_belt·t, SPEC_NOTES §3.3 item 5) and vertical, per-foot vertical
and fore-aft GRF, and the height of every marker. The mean CoM is fitted with 8 harmonics (vertical) and a linear
term plus 8 harmonics (fore-aft).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable, jsonable
from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError
from gaitmodels.gait import com as com_mod
from gaitmodels.gait import plausibility as pl
from gaitmodels.gait.cycles import (
    PHASES,
    CycleOptions,
    GaitCycle,
    GaitEvents,
    SteadyWindow,
    detect_gait_events,
    sample_sd,
)
from gaitmodels.gait.fourier import FourierSeries, fit_fourier
from gaitmodels.markers import find_marker
from gaitmodels.trial import Subject, Trial

ComMethod = Literal["auto", "pelvis", "grf"]


@dataclass(frozen=True)
class MeanSd:
    """Mean and standard deviation (ddof=1) across cycles of one signal on the normalised cycle: the mean NaN where no
    cycle has the signal (e.g. a foot's force during a stance off the force plates), the SD NaN where fewer than two
    cycles have it (a one-cycle recording has no SD)."""

    mean: np.ndarray
    sd: np.ndarray


@dataclass(frozen=True)
class BeltSpeed:
    """Treadmill belt speed [m/s] and where it came from: ``"given"``, ``"foot markers"`` or
    ``"centre of pressure"``.

    Attributes
    ----------
    value_m_s : float
    source : str
    estimates : dict source → m/s
        Every source the trial offers (the one used included), cross-checked by :func:`check_belt_speed`.
    flags : tuple of str
        Disagreements beyond the stated tolerances, and the known bias of a centre-of-pressure estimate used alone
        (said in the notes and in ``belt_speed_check`` of the JSON).
    """

    value_m_s: float
    source: str
    estimates: dict[str, float] = field(default_factory=dict, compare=False)
    flags: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"used": self.source, "value_m_s": self.value_m_s, "estimates_m_s": dict(self.estimates),
                "cross_checked": len(self.estimates) > 1, "flagged": bool(self.flags), "flags": list(self.flags),
                "tolerance": {"direct_sources_rel": pl.BELT_SPEED_TOLERANCE,
                              "cop_over_direct": list(pl.COP_BELT_RATIO_LIMITS),
                              "cop_bias_measured": list(pl.COP_BELT_RATIO)}}


@dataclass(frozen=True)
class AverageCycle(Plottable):
    """A subject's averaged gait cycle (one steady-state window).

    Attributes
    ----------
    source : Path
    subject : Subject
    lead_foot : str
        Foot A, whose heel strikes start the cycle; the other foot is B.
    window : SteadyWindow
    window_index : int
    n_cycles : int
    time : (n,) array, s, from 0 to the mean cycle duration
    duration_s, duration_sd_s : float
    phase_durations_s, phase_durations_sd_s : (4,) arrays, s (DS1, SS1, DS2, SS2)
    com_x, com_z : MeanSd, m (fore-aft from the cycle start, belt frame on a treadmill; vertical absolute)
    force_z, force_x : dict foot → MeanSd, N (per-foot vertical and fore-aft GRF)
    heights : dict marker → MeanSd, m (vertical position of every marker)
    com_fourier_x, com_fourier_z : FourierSeries (linear + 8 harmonics; 8 harmonics)
    speed_m_s : float
        Walking speed (belt speed on a treadmill, mean CoM progression overground).
    belt_speed : BeltSpeed or None
    treadmill : bool
    com_method : str
    notes : tuple of str
    marker_cycles : dict marker → int
        Cycles each marker's height was averaged over: those where it is seen over the whole cycle once the gaps of
        at most ``max_gap_s`` are bridged (a longer gap leaves the cycle out of that marker's average only; a marker
        seen in fewer than half the cycles has no height).
    max_gap_s : float
        Longest marker gap bridged by a cubic spline [s] (``--max-gap``).
    interpolated_gaps : dict marker → dict
        The bridged gaps inside the averaged cycles, per marker: ``spans``, ``frames``, ``longest_s`` (also said in
        the notes).
    com_excursion_ratios : dict int → float
        GRF CoM only: each cycle's (index in the window) vertical excursion ÷ the pelvis markers' where they cover
        it; outside :data:`~gaitmodels.gait.plausibility.COM_EXCURSION_RATIO_LIMITS` the cycle is left out.
    derived_markers : dict name → str
        Markers computed rather than recorded (a hip-joint centre from the pelvis markers,
        :func:`~gaitmodels.gait.kinematics.derive_hip_centres`), with how.
    per_cycle : dict name → (n_cycles, n) array
        Every cycle on the normalised time (0–100% of its own duration, the same grid as ``time``): ``com_x_m``,
        ``com_z_m``, ``force_z_<foot>_n`` (NaN inside stances no plate saw), ``height_<marker>_m`` (float32; a row
        of NaN where the cycle does not see the marker whole) and ``phase_durations_s`` (n_cycles, 4); the mean and SD
        above are over these rows (:mod:`gaitmodels.gait.bootstrap` resamples them).
    events : GaitEvents
        The events the cycles came from (the models reuse them: no event is detected twice).
    trial : Trial
        The recording the cycle was averaged from, with its marker gaps of at most ``max_gap_s`` bridged and the
        derived markers added (the models that need more than the averaged signals read it).
    """

    __repr__ = short_repr

    source: Path
    subject: Subject
    lead_foot: str
    window: SteadyWindow
    window_index: int
    n_cycles: int
    time: np.ndarray
    duration_s: float
    duration_sd_s: float
    phase_durations_s: np.ndarray
    phase_durations_sd_s: np.ndarray
    com_x: MeanSd
    com_z: MeanSd
    force_z: dict[str, MeanSd]
    force_x: dict[str, MeanSd]
    heights: dict[str, MeanSd]
    com_fourier_x: FourierSeries
    com_fourier_z: FourierSeries
    speed_m_s: float
    belt_speed: BeltSpeed | None
    treadmill: bool
    com_method: str
    notes: tuple[str, ...] = field(default=())
    per_cycle: dict[str, np.ndarray] = field(default_factory=dict, repr=False, compare=False)
    marker_cycles: dict[str, int] = field(default_factory=dict, repr=False, compare=False)
    max_gap_s: float = 0.1
    interpolated_gaps: dict[str, dict[str, float]] = field(default_factory=dict, repr=False, compare=False)
    derived_markers: dict[str, str] = field(default_factory=dict, repr=False, compare=False)
    com_excursion_ratios: dict[int, float] = field(default_factory=dict, repr=False, compare=False)
    events: GaitEvents | None = field(default=None, repr=False, compare=False)
    trial: Trial | None = field(default=None, repr=False, compare=False)

    @property
    def other_foot(self) -> str:
        return "left" if self.lead_foot == "right" else "right"

    @property
    def duty_factor(self) -> float:
        """Stance time of one foot / cycle time = (DS1 + SS1 + DS2) / T."""
        return float(self.phase_durations_s[:3].sum() / self.phase_durations_s.sum())

    @property
    def cycle_fraction(self) -> np.ndarray:
        return self.time / self.duration_s

    def to_dataframe(self) -> pd.DataFrame:
        """One row per normalised sample: time, CoM, per-foot GRF and marker heights, each mean and SD (SI units)."""
        cols: dict[str, np.ndarray] = {"time_s": self.time, "cycle_fraction": self.cycle_fraction}
        cols |= {"com_x_m": self.com_x.mean, "com_x_sd_m": self.com_x.sd}
        cols |= {"com_z_m": self.com_z.mean, "com_z_sd_m": self.com_z.sd}
        cols["com_x_fourier_m"] = self.com_fourier_x(self.time)
        cols["com_z_fourier_m"] = self.com_fourier_z(self.time)
        for foot in self.force_z:
            cols |= {f"grf_{foot}_z_n": self.force_z[foot].mean, f"grf_{foot}_z_sd_n": self.force_z[foot].sd}
            cols |= {f"grf_{foot}_x_n": self.force_x[foot].mean, f"grf_{foot}_x_sd_n": self.force_x[foot].sd}
        for name, ms in self.heights.items():
            cols |= {f"height_{name}_m": ms.mean, f"height_{name}_sd_m": ms.sd}
        return pd.DataFrame(cols)

    def to_dict(self) -> dict[str, Any]:
        """Scalar description, JSON-safe (the ``gaitmodels cycles --json`` payload)."""
        return jsonable({
            "source": str(self.source),
            "n_cycles": self.n_cycles,
            "lead_foot": self.lead_foot,
            "cycle_duration_s": self.duration_s,
            "cycle_duration_sd_s": self.duration_sd_s,
            "phase_names": list(PHASES),
            "phase_durations_s": self.phase_durations_s.tolist(),
            "phase_durations_sd_s": self.phase_durations_sd_s.tolist(),
            "duty_factor": self.duty_factor,
            "double_support_fraction": (self.phase_durations_s[[0, 2]] / self.duration_s).tolist(),
            "speed_m_s": self.speed_m_s,
            "treadmill": self.treadmill,
            "belt_speed_m_s": None if self.belt_speed is None else self.belt_speed.value_m_s,
            "belt_speed_source": None if self.belt_speed is None else self.belt_speed.source,
            "belt_speed_check": None if self.belt_speed is None else self.belt_speed.to_dict(),
            "com_method": self.com_method,
            "com_vertical_range_m": float(np.ptp(self.com_z.mean)),
            "grf_com_vs_pelvis": None if not self.com_excursion_ratios else {
                "excursion_ratio": {str(k): r for k, r in self.com_excursion_ratios.items()},
                "plausible": list(pl.COM_EXCURSION_RATIO_LIMITS),
                "implausible_cycles": [k for k, r in self.com_excursion_ratios.items()
                                       if not pl.COM_EXCURSION_RATIO_LIMITS[0] <= r <= pl.COM_EXCURSION_RATIO_LIMITS[1]]},
            "partial_stances": [] if self.events is None else [s.to_dict() for s in self.events.partial_stances],
            "window_index": self.window_index,
            "pass": None if self.events is None or self.window.pass_index is None
            else self.events.passes[self.window.pass_index].to_dict() | {"index": self.window.pass_index},
            "marker_cycles": dict(self.marker_cycles),
            "max_gap_s": self.max_gap_s,
            "interpolated_gaps": dict(self.interpolated_gaps),
            "derived_markers": dict(self.derived_markers),
            "subject": {k: v for k, v in vars(self.subject).items() if k != "sources"}
            | {"sources": dict(self.subject.sources)},
            "notes": list(self.notes),
        })


def _resample(t: np.ndarray, y: np.ndarray, t0: float, t1: float, n_points: int) -> np.ndarray:
    """``y`` (n, ...) sampled at ``t`` onto ``n_points`` equally spaced times over [t0, t1] (linear)."""
    grid = np.linspace(t0, t1, n_points)
    if y.ndim == 1:
        return np.interp(grid, t, y, left=np.nan, right=np.nan)
    return np.column_stack([np.interp(grid, t, y[:, k], left=np.nan, right=np.nan) for k in range(y.shape[1])])


def _mean_sd(stack: np.ndarray) -> MeanSd:
    """Mean and SD over cycles (axis 0), ignoring cycles where a sample is NaN; NaN where no cycle has it."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(stack, axis=0)
        sd = np.nanstd(stack, axis=0, ddof=1)  # NaN where fewer than two cycles have the sample
    return MeanSd(mean, sd)


def _single_supports(cycles: list[GaitCycle], lead: str) -> dict[str, list[tuple[float, float]]]:
    """Single-support intervals per stance foot: SS1 has foot A on the ground, SS2 foot B."""
    other = "left" if lead == "right" else "right"
    return {lead: [(c.events_s[1], c.events_s[2]) for c in cycles],
            other: [(c.events_s[3], c.events_s[4]) for c in cycles]}


def belt_speed_estimates(trial: Trial, events: GaitEvents, cycles: list[GaitCycle]) -> dict[str, float]:
    """Every belt-speed estimate the trial offers: ``"foot markers"`` (the stance foot's heel marker in mid single
    support, mean of both feet) and ``"centre of pressure"`` (its velocity there; biased low,
    :data:`~gaitmodels.gait.plausibility.COP_BELT_RATIO`)."""
    ss = _single_supports(cycles, events.lead_foot)
    out: dict[str, float] = {}
    m = trial.markers
    if m is not None:
        heels = {f: find_marker(m, c) for f, c in (("right", "RHEE"), ("left", "LHEE"))}
        if all(heels.values()):
            try:
                v = [com_mod.belt_speed_from_markers(m.time, m.positions[heels[f]][:, 0], ss[f]) for f in ss]
                out["foot markers"] = float(np.mean(v))
            except InsufficientDataError:
                pass
    ff = events.foot_forces
    if ff is not None and all(np.isfinite(ff.cop[f][:, 0]).any() for f in ss):
        try:
            v = [com_mod.belt_speed_from_cop(ff.time, ff.cop[f][:, 0], ss[f]) for f in ss]
            out["centre of pressure"] = float(np.mean(v))
        except InsufficientDataError:
            pass
    return out


def check_belt_speed(value_m_s: float, source: str, estimates: dict[str, float]) -> tuple[str, ...]:
    """Flags on the belt speed used: a direct source (given, recorded, foot markers) more than
    :data:`~gaitmodels.gait.plausibility.BELT_SPEED_TOLERANCE` from another; the centre-of-pressure estimate outside
    :data:`~gaitmodels.gait.plausibility.COP_BELT_RATIO_LIMITS` of the direct source used; and, when the COP
    estimate is used alone, its known bias."""
    flags = []
    cop = estimates.get("centre of pressure")
    lo, hi = pl.COP_BELT_RATIO
    fix = ("check the --belt-speed value" if source == "given"
           else "give the treadmill's belt speed with --belt-speed M_PER_S")
    if source == "centre of pressure":
        flags.append(f"belt speed {value_m_s:.3f} m/s is the centre-of-pressure estimate alone (no belt speed given "
                     "or recorded, no heel markers to cross-check it): it is biased low, the COP rolling forward "
                     f"along the foot — measured {lo:.2f}–{hi:.2f} of the true speed, so the belt likely ran at "
                     f"{value_m_s / hi:.2f}–{value_m_s / lo:.2f} m/s; {fix}")
        return tuple(flags)
    for other, v in estimates.items():
        if other == source:
            continue
        if other == "centre of pressure":
            r = v / value_m_s
            if not pl.COP_BELT_RATIO_LIMITS[0] <= r <= pl.COP_BELT_RATIO_LIMITS[1]:
                flags.append(f"belt speed sources disagree: the centre of pressure gives {v:.3f} m/s, {r:.2f} of the "
                             f"{value_m_s:.3f} m/s used ({source}); its known bias puts it at {lo:.2f}–{hi:.2f} "
                             f"(limits {pl.COP_BELT_RATIO_LIMITS[0]:.2f}–{pl.COP_BELT_RATIO_LIMITS[1]:.2f}): check the "
                             f"plates' frame and the {source} speed; {fix}")
        elif abs(v - value_m_s) > pl.BELT_SPEED_TOLERANCE * v:
            flags.append(f"belt speed sources disagree: {source} {value_m_s:.3f} m/s against {other} {v:.3f} m/s "
                         f"({abs(value_m_s / v - 1):.0%} apart, tolerance {pl.BELT_SPEED_TOLERANCE:.0%}); the "
                         f"{source} speed is used; {fix}")
    return tuple(flags)


def estimate_belt_speed(trial: Trial, events: GaitEvents, cycles: list[GaitCycle], given_m_s: float | None = None,
                        given_source: str = "given") -> BeltSpeed:
    """The belt speed used, cross-checked: the given or recorded speed when there is one, else the stance foot's
    heel marker in mid single support, else the centre of pressure (each estimate the trial offers is kept in
    ``estimates``; disagreements and the COP's bias in ``flags``, :func:`check_belt_speed`)."""
    est = belt_speed_estimates(trial, events, cycles)
    if given_m_s is not None:
        value, source = float(given_m_s), given_source
    elif est:
        source = "foot markers" if "foot markers" in est else "centre of pressure"
        value = est[source]
    else:
        raise MissingDataError(
            f"{trial.source}: treadmill belt speed is not recorded and cannot be estimated (no heel markers, no "
            "centre of pressure); pass --belt-speed M_PER_S"
        )
    return BeltSpeed(value, source, {source: value} | est, check_belt_speed(value, source, est))


def _excursion_ratio(grf_z: np.ndarray, pelvis: Any, cycle: GaitCycle, n_points: int) -> float | None:
    """Vertical excursion of a cycle's GRF CoM ÷ the pelvis markers' (None where the pelvis does not cover it)."""
    if pelvis is None:
        return None
    z = _resample(pelvis.time, pelvis.position[:, 2], cycle.start_s, cycle.end_s, n_points)
    if not np.isfinite(z).all() or np.ptp(z) <= 0:
        return None
    return float(np.ptp(grf_z) / np.ptp(z))


def _unseen_reason(feet: list[str], cycle: GaitCycle, ev: GaitEvents) -> str:
    """Why a cycle's force is not whole: a stance no plate saw, or one the foot partly left (named)."""
    part = [s for s in ev.partial_stances if s.foot in feet and s.touchdown_s < cycle.end_s
            and (np.isnan(s.liftoff_s) or s.liftoff_s > cycle.start_s)]
    rest = [f for f in feet if f not in {s.foot for s in part}]
    why = [f"the {s.foot} foot partly off {s.plate} ({s.touchdown_s:.3f} s –: vertical impulse {s.ratio:.0%} of "
           "the expected)" for s in part]
    if rest:
        why.append(f"a {' and '.join(rest)} foot stance no force plate saw")
    return "; ".join(why)


def _progression_track(trial: Trial, pelvis: Any, lead_foot: str, direction: np.ndarray | None = None
                       ) -> tuple[str, np.ndarray, np.ndarray] | None:
    """(what, time, fore-aft position) of the pelvis centroid, else of the lead foot's heel or toe marker (the
    cycles start at that foot's heel strikes, so one stride apart it is at the same place in its cycle). Fore-aft
    is along ``direction`` (the pass's heading; default lab +x)."""
    u = np.array([1.0, 0.0]) if direction is None else direction
    if pelvis is not None:
        x = pelvis.position[:, :2] @ u
        ok = np.isfinite(x)
        return "the pelvis centroid", pelvis.time[ok], x[ok]
    if trial.markers is not None:
        side = "R" if lead_foot == "right" else "L"
        for canon in (f"{side}HEE", f"{side}TOE"):
            name = find_marker(trial.markers, canon)
            if name is not None:
                x = trial.markers.positions[name][:, :2] @ u
                ok = np.isfinite(x)
                if ok.sum() >= 2:
                    return f"the {lead_foot} foot's marker {name}", trial.markers.time[ok], x[ok]
    return None


def _treadmill_from_progression(trial: Trial, pelvis: Any, cycles: list[GaitCycle], ev: GaitEvents,
                                belt_speed_m_s: float | None, win: SteadyWindow) -> tuple[bool, str]:
    """Treadmill or overground, when the source does not say: overground when the window lies in a straight pass
    (walking ≥ 0.3 m/s); else from the net forward speed over the window's cycles of the pelvis, else (gaps) of the
    lead foot's marker between its own heel strikes (< 0.3 m/s: a treadmill), or, without markers, from the plates
    (a belt records every stance, an overground plate one or two). Never from a marker gap alone, nor from a
    heading reversal (a pass back is another pass); refuses when nothing tells."""
    if belt_speed_m_s is not None:
        return True, "a belt speed was given"
    if win.pass_index is not None:
        p = ev.passes[win.pass_index]
        return False, f"the window lies in straight pass {win.pass_index}, {p.describe()} (from the {p.source})"
    track = _progression_track(trial, pelvis, ev.lead_foot)
    if track is not None:
        what, t, x = track
        starts, ends = np.array([c.start_s for c in cycles]), np.array([c.end_s for c in cycles])
        inside = (starts >= t[0]) & (ends <= t[-1])
        if inside.any():
            v = float(np.mean((np.interp(ends[inside], t, x) - np.interp(starts[inside], t, x))
                              / (ends[inside] - starts[inside])))
            return abs(v) < 0.3, f"{what} progresses at {v:.2f} m/s over {int(inside.sum())} cycle(s)"
    if ev.plate_stances:
        most = max(len(st.touchdown_s) for st in ev.plate_stances.values())
        if most >= 3:
            return True, f"one plate records {most} stances"
        return False, f"each plate records at most {most} stance(s)"
    raise MissingDataError(
        f"{trial.source}: cannot tell a treadmill from an overground trial (no pelvis or foot marker covers the "
        "cycles, and the plates say nothing); for a treadmill give the belt speed (--belt-speed M/S)")


def height_key(marker: str) -> str:
    """The ``per_cycle`` key of a marker's per-cycle heights."""
    return f"height_{marker}_m"


def _marker_heights(trial: Trial, cycles: list[GaitCycle], n_points: int, notes: list[str], per_cycle: dict
                    ) -> tuple[dict[str, MeanSd], dict[str, int]]:
    """Each marker's height, averaged over the cycles where it is seen throughout (at least half the cycles, at
    least one); the cycles used per marker; notes naming the markers with gaps. Each averaged marker's heights per
    cycle go into ``per_cycle`` (:func:`height_key`; a cycle that does not see it whole is a row of NaN)."""
    heights: dict[str, MeanSd] = {}
    counts: dict[str, int] = {}
    if trial.markers is None:
        return heights, counts
    m, n, need = trial.markers, len(cycles), max(1, (len(cycles) + 1) // 2)
    too_few = []
    for name, p in m.positions.items():
        st = np.array([_resample(m.time, p[:, 2], c.start_s, c.end_s, n_points) for c in cycles])
        seen = np.isfinite(st).all(axis=1)
        if seen.sum() >= need:
            heights[name], counts[name] = _mean_sd(st[seen]), int(seen.sum())
            st[~seen] = np.nan
            per_cycle[height_key(name)] = st.astype(np.float32)  # ≤ 0.1 µm at human heights, half the memory
        elif np.isfinite(st).any():
            too_few.append(f"{name} {int(seen.sum())}/{n}")
    partial = [f"{k} {c}/{n}" for k, c in counts.items() if c < n]
    if partial:
        notes.append("marker heights with gaps, averaged over the cycles that see them whole: " + ", ".join(partial))
    if too_few:
        notes.append(f"marker heights left out (seen whole in fewer than {need} of {n} cycles): "
                     + ", ".join(too_few))
    return heights, counts


def _interpolated_in(bridged: com_mod.BridgedMarkers | None, cycles: list[GaitCycle], notes: list[str]
                     ) -> dict[str, dict[str, float]]:
    """Per marker, the bridged gaps inside the averaged cycles (spans, frames, longest [s]); a note saying so."""
    out: dict[str, dict[str, float]] = {}
    if bridged is None:
        return out
    for g in bridged.bridged:
        if any(g.start_s < c.end_s and g.end_s > c.start_s for c in cycles):
            d = out.setdefault(g.marker, {"spans": 0, "frames": 0, "longest_s": 0.0})
            d["spans"] += 1
            d["frames"] += g.frames
            d["longest_s"] = max(d["longest_s"], round(g.duration_s, 6))
    if out:
        notes.append(f"marker gaps interpolated by a cubic spline inside the averaged cycles (≤ --max-gap "
                     f"{bridged.max_gap_s:g} s): " + ", ".join(
                         f"{m} {int(d['spans'])} span(s), {int(d['frames'])} frame(s), longest {d['longest_s']:.3f} s"
                         for m, d in out.items()))
    return out


def _com_fix(com: str, cycles: list[GaitCycle], why: dict[int, str], pelvis: Any, ev: GaitEvents, trial: Trial
             ) -> str:
    """What to do when no cycle of the window has the CoM: only the advice that can help."""
    fixes = []
    if com == "pelvis" and pelvis is not None and pelvis.long_gaps and why:
        longest = max(g.duration_s for g in pelvis.long_gaps if any(g.describe() in w for w in why.values()))
        fixes.append(f"accept a spline over the gap with --max-gap {com_mod._above(longest)} (Python: "
                     f"max_gap_s={com_mod._above(longest)})")
        ff = ev.foot_forces
        if ff is not None and any(all(known[(ff.time >= c.start_s) & (ff.time <= c.end_s)].all()
                                      for known in ff.complete.values()) for c in cycles):
            fixes.append("use the GRF CoM (--com grf)")  # only where a cycle is whole on the plates
    if com == "grf" and trial.markers is not None:
        fixes.append("use the pelvis-marker CoM (--com pelvis)")
    if len(ev.windows) > 1:
        fixes.append("pick another window (--window; `gaitmodels cycles --json` → windows)")
    return "; or ".join(fixes) if fixes else "record the cycles whole (no other window or CoM method can help)"


MAX_GAP_S = 0.1
"""Longest marker gap bridged by a cubic spline by default [s] (``--max-gap``; docs/methods.md, "Gait cycles and
averaging")."""

MAX_BELT_SPEED_M_S = 5.0
"""Fastest belt speed accepted [m/s] (walking and slow running; a larger value is almost surely another unit)."""


def average_cycle(
    trial: Trial,
    *,
    options: CycleOptions | None = None,
    events: GaitEvents | None = None,
    window: int | None = None,
    com: ComMethod = "auto",
    belt_speed_m_s: float | None = None,
    com_height_m: float | None = None,
    n_points: int = 1001,
    max_gap_s: float | None = None,
    required_cycles: int = 1,
) -> AverageCycle:
    """Average the cycles of one steady-state window of ``trial``.

    Parameters
    ----------
    trial : Trial
    options : CycleOptions, optional
    events : GaitEvents, optional
        Reuse detected events (else :func:`~gaitmodels.gait.cycles.detect_gait_events` runs).
    window : int, optional
        Index into ``events.windows``; default the window with the most cycles (the longest).
    com : {"auto", "pelvis", "grf"}
        CoM method (module :mod:`gaitmodels.gait.com`); ``"auto"`` = pelvis markers when present, else GRF.
    belt_speed_m_s : float, optional
        Treadmill belt speed; estimated (and reported) when not given and not in the trial.
    com_height_m : float, optional
        Mean CoM height for the GRF method; default the mean pelvis-marker height, else the leg length (noted).
    n_points : int
        Samples of the normalised cycle.
    max_gap_s : float, optional
        Default :data:`MAX_GAP_S`. Longest marker gap bridged by a cubic spline [s] (``--max-gap``), in every marker. A longer gap matters
        only inside the window's cycles: such a cycle is left out of the CoM (pelvis method) or of that marker's
        height; the bridged gaps inside the averaged cycles are counted (``interpolated_gaps``) and noted.
    required_cycles : int
        Fewest cycles the average must hold (:class:`InsufficientDataError` otherwise).
    """
    opt = options or CycleOptions()
    max_gap_s = MAX_GAP_S if max_gap_s is None else max_gap_s
    if isinstance(required_cycles, bool) or int(required_cycles) != required_cycles or required_cycles < 1:
        raise InvalidParameterError(
            f"required_cycles (--require) must be a whole number ≥ 1, got {required_cycles!r}")
    if belt_speed_m_s is not None and not (np.isfinite(belt_speed_m_s) and 0 < belt_speed_m_s <= MAX_BELT_SPEED_M_S):
        raise InvalidParameterError(f"{trial.source}: the belt speed (--belt-speed) must be a treadmill speed in m/s,"
                                    " "
                                    f"0–{MAX_BELT_SPEED_M_S:g}, got {belt_speed_m_s!r}")
    ev = events or detect_gait_events(trial, opt)
    if window is None:
        window = max(range(len(ev.windows)), key=lambda i: ev.windows[i].n_cycles)
    if not 0 <= window < len(ev.windows):
        raise InvalidParameterError(
            f"{trial.source}: window {window} does not exist; the trial has {len(ev.windows)} steady window(s) "
            f"(0..{len(ev.windows) - 1}); see `gaitmodels cycles --json` → windows"
        )
    win = ev.windows[window]
    cycles = [ev.cycles[i] for i in win.cycle_indices]
    notes = list(ev.notes)
    label = str(trial.source)
    bridged, derived = None, {}
    if trial.markers is not None:  # short gaps bridged once, for every use below and the models reading the trial
        from gaitmodels.gait.kinematics import derive_hip_centres

        bridged = com_mod.bridge_gaps(trial.markers, max_gap_s)
        markers, derived = derive_hip_centres(bridged.markers)
        trial = replace(trial, markers=markers)
        notes += [f"{name} derived: {how}" for name, how in derived.items()]
    u = ev.direction(win)  # fore-aft: the heading of the window's pass (lab +x without passes)
    if len(ev.passes) > 1:
        notes.append(f"averaged: window {window} in pass {win.pass_index} ({ev.passes[win.pass_index].describe()})"
                     f" of {len(ev.passes)} passes; others: --window (`gaitmodels cycles --json` → windows, passes)")

    if com == "auto":
        com = "pelvis" if trial.markers is not None else "grf"
    pelvis = None
    if trial.markers is not None:  # the pelvis CoM, its height for the GRF CoM, or the GRF CoM's cross-check
        try:
            pelvis = com_mod.pelvis_centroid(trial.markers, max_gap_s=max_gap_s, label=label)  # gaps > max: NaN
        except (MissingDataError, InsufficientDataError):
            if com == "pelvis":
                raise
    if pelvis is not None and com == "pelvis":
        notes.append(f"CoM: pelvis centroid ({pelvis.method}: {', '.join(pelvis.markers_used)})")

    treadmill = trial.treadmill
    if treadmill is None:
        treadmill, evidence = _treadmill_from_progression(trial, pelvis, cycles, ev, belt_speed_m_s, win)
        notes.append("treadmill/overground not stated by the source: taken as "
                     f"{'treadmill' if treadmill else 'overground'} ({evidence})")
    belt = None
    if treadmill:
        given = belt_speed_m_s if belt_speed_m_s is not None else trial.belt_speed_m_s
        belt = estimate_belt_speed(trial, ev, cycles, given)
        if belt.source != "given":
            notes.append(f"belt speed {belt.value_m_s:.3f} m/s estimated from {belt.source}")
        notes += [f"⚠ {f}" for f in belt.flags]

    # --- per-cycle signals on the normalised time ---
    comx, comz = [], []
    excursion_ratios: dict[int, float] = {}  # GRF CoM: cycle → GRF ÷ pelvis-marker vertical excursion
    why_dropped: dict[int, str] = {}  # cycle index in the window → why its CoM is unknown
    if com == "pelvis":
        if pelvis is None:
            raise MissingDataError(f"{label}: the pelvis CoM needs a markers file with pelvis markers; use --com grf")
        for k, c in enumerate(cycles):
            inside = [g for g in pelvis.long_gaps if g.start_s < c.end_s and g.end_s > c.start_s]
            if inside:
                why_dropped[k] = "a pelvis-marker gap longer than the --max-gap " + f"{max_gap_s:g} s (" + "; ".join(
                    g.describe() for g in inside) + ")"
            p = _resample(pelvis.time, pelvis.position, c.start_s, c.end_s, n_points)
            rel_t = np.linspace(0.0, c.duration_s, n_points)
            comx.append((p[:, :2] - p[0, :2]) @ u + (belt.value_m_s * rel_t if belt else 0.0))
            comz.append(p[:, 2])
    elif com == "grf":
        mass = com_mod.require_mass(trial.subject.mass_kg, label)
        ff = ev.foot_forces
        if ff is None:
            raise MissingDataError(f"{label}: the GRF CoM needs force plates; use --com pelvis")
        spans = [(np.searchsorted(ff.time, c.start_s, "left"), np.searchsorted(ff.time, c.end_s, "right"))
                 for c in cycles]  # the samples in [start, end]
        # a cycle with a stance no plate saw cannot be integrated (its CoM would fall freely there): left out
        unseen = {k: [foot for foot, known in ff.complete.items() if not known[i0:i1].all()]
                  for k, (i0, i1) in enumerate(spans)}
        unseen = {k: feet for k, feet in unseen.items() if feet}
        why_dropped = {k: _unseen_reason(feet, cycles[k], ev) for k, feet in unseen.items()}
        if com_height_m is None:
            if pelvis is not None:
                com_height_m = float(np.nanmean(pelvis.position[:, 2]))
                notes.append("GRF CoM: mean height set to the mean pelvis-marker height")
            elif trial.subject.leg_length_m is not None:
                com_height_m = trial.subject.leg_length_m
                notes.append("GRF CoM: mean height set to the leg length (no markers; the fits optimise ℓ0)")
            else:
                raise MissingDataError(
                    f"{label}: the GRF CoM needs a reference height and there are no usable pelvis markers (absent, "
                    "or a gap longer than 0.1 s): pass "
                    "--leg-length M (Python: average_cycle(..., com_height_m=H))"
                )
        progression = None  # overground: the forward speed of each cycle, from the pelvis or a foot
        if not treadmill:
            progression = _progression_track(trial, pelvis, ev.lead_foot, u)
            if progression is None:
                raise MissingDataError(f"{label}: the overground GRF CoM needs the walking speed, from the pelvis "
                                       "or a heel/toe marker of the lead foot, and the trial has neither")
            notes.append(f"GRF CoM: walking speed of each cycle from {progression[0]}")
        worst = 0.0
        for k, c in enumerate(cycles):
            if k in unseen:
                comx.append(np.full(n_points, np.nan))
                comz.append(np.full(n_points, np.nan))
                continue
            # integrate over the samples bracketing the cycle, then sample the exact cycle interval
            i0 = max(int(np.searchsorted(ff.time, c.start_s)) - 1, 0)
            i1 = min(int(np.searchsorted(ff.time, c.end_s)) + 1, len(ff.time))
            sel = slice(i0, i1)
            if progression is None:
                v = belt.value_m_s
            else:  # the same point one stride later (a foot marker at its own heel strikes): stride / duration
                _, t_track, x_track = progression
                v = float(np.diff(np.interp([c.start_s, c.end_s], t_track, x_track))[0] / c.duration_s)
            g = com_mod.com_from_grf(ff.time[sel], ff.total[sel], mass, mean_forward_speed_m_s=v,
                                     mean_height_m=com_height_m)
            worst = max(worst, abs(g.mean_acceleration_removed[2]))
            pos = _resample(g.time + ff.time[i0], g.position, c.start_s, c.end_s, n_points)
            pos[:, 0] -= pos[0, 0]
            # periodic height over the exact cycle: remove the (sub-millimetre) end-to-end drift of the bracket
            pos[:, 2] -= np.linspace(0.0, pos[-1, 2] - pos[0, 2], n_points) - 0.5 * (pos[-1, 2] - pos[0, 2])
            ratio = _excursion_ratio(pos[:, 2], pelvis, c, n_points)
            if ratio is not None:
                excursion_ratios[k] = ratio
                lo, hi = pl.COM_EXCURSION_RATIO_LIMITS
                if not lo <= ratio <= hi:
                    why_dropped[k] = (f"its GRF CoM rises and falls {ratio:.2f}× as much as the pelvis markers' "
                                      f"({100 * np.ptp(pos[:, 2]):.1f} vs {100 * np.ptp(pos[:, 2]) / ratio:.1f} cm; "
                                      f"plausible {lo:.2f}–{hi:.2f}×): the force is not the whole body's")
                    pos[:] = np.nan
            comx.append(pos[:, 0])
            comz.append(pos[:, 2])
        if excursion_ratios:
            notes.append("GRF CoM cross-check: vertical excursion ÷ the pelvis markers' " + ", ".join(
                f"cycle {k} {r:.2f}" for k, r in excursion_ratios.items())
                + f" (plausible {pl.COM_EXCURSION_RATIO_LIMITS[0]:.2f}–{pl.COM_EXCURSION_RATIO_LIMITS[1]:.2f})")
        notes.append(f"CoM: double integration of the GRF (largest mean vertical acceleration removed "
                     f"{worst:.3f} m/s², i.e. mass off by {100 * worst / 9.81:.1f}%)")
    else:
        raise InvalidParameterError(f"unknown CoM method {com!r}; use 'pelvis', 'grf' or 'auto'")

    comx, comz = np.array(comx), np.array(comz)
    bad = ~(np.isfinite(comx).all(axis=1) & np.isfinite(comz).all(axis=1))
    reasons = [f"cycle {k} ({cycles[k].start_s:.2f}–{cycles[k].end_s:.2f} s): "
               + why_dropped.get(k, "the CoM is not seen over the whole cycle") for k in np.flatnonzero(bad)]
    if bad.any():
        notes.append(f"{int(bad.sum())} cycle(s) dropped from the {com} CoM: " + "; ".join(reasons))
    keep = ~bad
    if keep.sum() == 0:
        fix = _com_fix(com, cycles, why_dropped, pelvis, ev, trial)
        raise InsufficientDataError(f"{label}: no cycle of window {window} has the {com} CoM over its whole duration"
                                    f" — {'; '.join(reasons)}; {fix}")
    cycles = [c for c, k in zip(cycles, keep) if k]
    comx, comz = comx[keep], comz[keep]
    if len(cycles) < required_cycles:
        raise InsufficientDataError(
            f"{label}: {len(cycles)} usable gait cycle(s) in window {window}, fewer than the {required_cycles} "
            "required; record a longer trial, pick another window (--window), or lower the requirement (--require)"
        )

    durations = np.array([c.duration_s for c in cycles])
    phases = np.array([c.phase_durations_s for c in cycles])
    t_mean = float(durations.mean())
    time = np.linspace(0.0, t_mean, n_points)

    per_cycle: dict[str, np.ndarray] = {}
    force_z, force_x = {}, {}
    if ev.foot_forces is not None:
        ff = ev.foot_forces
        for foot, f in ff.force.items():
            known = np.where(ff.complete[foot][:, None], f, np.nan)  # NaN inside stances no plate saw
            st = np.array([_resample(ff.time, known, c.start_s, c.end_s, n_points) for c in cycles])
            force_z[foot], force_x[foot] = _mean_sd(st[:, :, 2]), _mean_sd(st[:, :, :2] @ u)
            per_cycle[f"force_z_{foot}_n"] = st[:, :, 2]
            if np.isnan(force_z[foot].mean).any():
                notes.append(f"{foot} foot force unknown over {np.isnan(force_z[foot].mean).mean():.0%} of the cycle "
                             "(a stance off the force plates): NaN there")
    heights, marker_cycles = _marker_heights(trial, cycles, n_points, notes, per_cycle)
    interpolated = _interpolated_in(bridged, cycles, notes)

    cx, cz = _mean_sd(comx), _mean_sd(comz)
    per_cycle |= {"com_x_m": comx, "com_z_m": comz, "phase_durations_s": phases}
    if treadmill:
        speed_m_s = belt.value_m_s
    else:
        speed_m_s = float(np.mean(comx[:, -1] / durations))
    return AverageCycle(
        source=trial.source,
        subject=trial.subject,
        lead_foot=ev.lead_foot,
        window=win,
        window_index=window,
        n_cycles=len(cycles),
        time=time,
        duration_s=t_mean,
        duration_sd_s=sample_sd(durations),
        phase_durations_s=phases.mean(axis=0),
        phase_durations_sd_s=sample_sd(phases, axis=0),
        com_x=cx,
        com_z=cz,
        force_z=force_z,
        force_x=force_x,
        heights=heights,
        marker_cycles=marker_cycles,
        max_gap_s=float(max_gap_s),
        interpolated_gaps=interpolated,
        derived_markers=derived,
        com_excursion_ratios=excursion_ratios,
        com_fourier_x=fit_fourier(time, cx.mean, t_mean, 8, linear=True),
        com_fourier_z=fit_fourier(time, cz.mean, t_mean, 8),
        speed_m_s=float(speed_m_s),
        belt_speed=belt,
        treadmill=bool(treadmill),
        com_method=com,
        notes=tuple(notes),
        per_cycle=per_cycle,
        events=ev,
        trial=trial,
    )
