"""Roll-factor analysis of a recording, step by step (Xiang et al. 2023 §3.3–3.4): a Trial → :mod:`rocker` inputs.

The model lives in :mod:`gaitmodels.models.rocker`; this module only measures its inputs and comparison values on a
:class:`~gaitmodels.trial.Trial` (it reads no files: a static trial is passed as a Trial too).

* **Heel strikes** and **leg length** L (needed only for the predictions) are the gait layer's
  (:mod:`gaitmodels.gait.kinematics`): the heel marker's lowest point after swing among the events of the averaged
  cycle (else of the trial, detected once), heel position = the heel marker's x there; without heel markers, force
  touchdowns with the heel position from the centre of pressure. L: the subject's, else a static trial's markers,
  else the averaged cycle's hip-marker height at mid single support (the length the stiffness model uses). Without
  any, the predictions are omitted with a note (never a guessed L).
* **Step length** (:func:`rocker.analyse_steps`): heel-to-heel distance along x between consecutive strikes of
  opposite feet (half the heel-to-heel stride); on a treadmill plus belt speed × step time (the distance in the belt
  frame). The belt speed is the one given, else the averaged cycle's (its treadmill decision, recorded or estimated
  belt speed), else the recorded one, else estimated from the events as
  :func:`~gaitmodels.gait.averaging.average_cycle` does, and reported.
* **Foot length** f, first found of: given; ``Subject.foot_length_m``; a static trial (horizontal heel-to-toe marker
  distance, median over frames, mean of both feet); the walking trial itself (3-D heel-to-toe distance, invariant to
  foot tilt). The toe marker is the toe tip where the marker set has one; the 2nd-metatarsal-head substitute (MT2,
  BMC/WBDS sets) underestimates f by ~3–5 cm and so overestimates ρ — a note says so.
* **End steps** (:func:`rocker.end_steps`): a first or last step much shorter or slower than the others (a closing
  step, a heel strike at the edge of the capture volume) is listed and flagged, but kept out of the median ρ, the
  style shares and every measured value below; the notes and ``end_steps`` of the JSON say which.
* **Measured values** beside the predictions for the trial's median ρ: step length = median per-step step length;
  cadence = 60 × steps / their total time (the paper's counting definition); speed = total step length / total
  time (belt frame on a treadmill); CoM vertical excursion = median over steps of the peak-to-peak height of the
  pelvis-marker centroid (:func:`~gaitmodels.gait.com.pelvis_centroid`) between the heel strikes that bound the step
  (the model's Δh is the rise from double support to mid-stance, once per step); without pelvis markers, the range of
  the averaged cycle's CoM height (GRF integration), when a cycle is given.
* **Joint angles** (:func:`rocker.sagittal_joint_angles`) per gait cycle (heel strike to the next of the same foot
  with exactly one strike of the other foot between), resampled to 101 points, then
  :func:`rocker.characteristic_points`. Joint centres: hip = HJC marker, else the GTR marker (substitute: lateral
  skin marker over the trochanter, ~at hip-centre height); knee = midpoint of lateral and medial knee markers, else
  the lateral marker; ankle = midpoint of the malleoli, else the lateral malleolus; foot = heel → toe marker; pelvis
  tilt from mid-PSIS (or the sacral marker) → mid-ASIS when present, else a level pelvis. Missing markers → omitted
  with a note.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable
from gaitmodels.errors import GaitModelsError, InsufficientDataError, InvalidParameterError, MissingDataError
from gaitmodels.gait.averaging import AverageCycle, BeltSpeed
from gaitmodels.gait.cycles import GaitEvents
from gaitmodels.gait.kinematics import (
    HeelStrikes,
    Length,
    heel_strikes,
    leg_length,
    leg_markers,
    marker_pair,
    walking_frame,
)
from gaitmodels.markers import SIDE_PREFIX, find_marker, normalise, toe_markers
from gaitmodels.models import rocker
from gaitmodels.trial import Markers, Trial

if TYPE_CHECKING:
    import pandas as pd

SIDES = tuple(SIDE_PREFIX.items())  # (("left", "L"), ("right", "R"))
N_CYCLE_POINTS = 101


@dataclass(frozen=True)
class CycleCharacteristicPoints:
    """Fig. 3 characteristic points of one gait cycle of one foot."""

    foot: str
    start_s: float
    end_s: float
    points: rocker.CharacteristicPoints

    def to_dict(self) -> dict[str, Any]:
        return {"foot": self.foot, "start_s": self.start_s, "end_s": self.end_s, **self.points.to_dict()}


# --- foot and leg length -----------------------------------------------------------------------------------------


def _is_mt2(name: str) -> bool:
    n = normalise(name)
    return "mt2" in n or "2meta" in n


#: Foot length per body height (Winter 2009, Biomechanics and Motor Control of Human Movement, Fig. 4.1, after
#: Drillis & Contini 1966): the opt-in estimate where no foot length is measured and no toe marker gives one.
FOOT_LENGTH_PER_HEIGHT = 0.152
#: Relative difference between a predicted and the measured cadence or speed above which a recording's analysis
#: says the model does not describe the walking (issue 11: flagged, never silently reported as agreement).
MODEL_MISMATCH = 0.15


def foot_length_from_height(height_m: float) -> Length:
    """The anthropometric estimate f = 0.152 × body height (:data:`FOOT_LENGTH_PER_HEIGHT`), said in its source;
    used only when asked for (``foot_length_from_height`` of the study's roll-factor analysis)."""
    if not (np.isfinite(height_m) and 1.0 <= height_m <= 2.3):
        raise InvalidParameterError(f"body height must be in metres (1.0–2.3 m), got {height_m}")
    return Length(FOOT_LENGTH_PER_HEIGHT * float(height_m),
                  f"estimated as {FOOT_LENGTH_PER_HEIGHT} × body height {height_m:.3f} m (Winter 2009; not measured)")


def foot_length(trial: Trial, *, static: Trial | None = None, given_m: float | None = None) -> Length:
    """Foot length f (see the module docstring for the order of sources and the marker caveats).

    Raises
    ------
    MissingDataError
        Not given and no trial has heel and toe markers: pass ``--foot-length`` or ``--static``.
    """
    if given_m is not None:
        if not (np.isfinite(given_m) and given_m > 0):
            raise InvalidParameterError(f"foot length must be a positive number of metres, got {given_m!r}")
        return Length(float(given_m), "given")
    if trial.subject.foot_length_m is not None:
        src = trial.subject.sources.get("foot_length_m", "recording")
        return Length(float(trial.subject.foot_length_m), f"subject ({src})")
    looked = []
    for tr, kind, distance in ((static, "static trial", "horizontal"), (trial, "walking trial", "3d")):
        if tr is None:
            continue
        heels, toes = marker_pair(tr.markers, "HEE"), marker_pair(tr.markers, "TOE")
        per_side, used = {}, []
        for side, _ in SIDES:
            if heels[side] and toes[side]:
                try:
                    per_side[side] = rocker.foot_length_from_markers(
                        tr.markers.positions[heels[side]], tr.markers.positions[toes[side]], distance=distance)
                except MissingDataError:
                    continue
                used.append(f"{heels[side]}→{toes[side]}")
        if not per_side:
            found = {what: ", ".join(n for n in names.values() if n) or "none" for what, names in
                     (("heel", heels), ("toe", toes))}  # fmt: skip
            looked.append(f"{kind} {tr.source.name} (heel markers: {found['heel']}; toe markers: {found['toe']})")
            continue
        src = (f"{kind} {tr.source.name}: {'horizontal' if distance == 'horizontal' else '3-D'} heel-to-toe marker "
               f"distance, median over frames, {' and '.join(used)}"
               + (", mean of both feet" if len(used) > 1 else ""))
        if any(_is_mt2(toes[s]) for s in per_side):
            src += ("; toe marker is the 2nd-metatarsal-head substitute (MT2), which underestimates the foot length "
                    "by ~3–5 cm and so overestimates ρ — give --foot-length if it was measured")
        return Length(float(np.mean(list(per_side.values()))), src, per_side)
    with_markers = [tr.markers for tr in (static, trial) if tr is not None and tr.markers is not None]
    heads = any(len(toe_markers(m, p)) == 2 for m in with_markers for _, p in SIDES)
    why = (" (the 1st/5th metatarsal-head markers lie about a quarter of the foot length behind the toe tip, so "
           "they do not give it)" if heads else "")  # fmt: skip
    raise MissingDataError(
        f"{trial.source}: foot length unknown and not derivable — no heel and toe markers on a foot in "
        f"{'; '.join(looked) or 'the trial'}{why}. Pass --foot-length M (measured heel-to-toe length), a subjects "
        "table with foot_length_m, or --static PATH (a standing trial with heel and toe markers); or, if the file "
        "names them differently, map them with --alias RHEE=NAME --alias LHEE=NAME --alias RTOE=NAME --alias "
        "LTOE=NAME (Python: aliases=)"
    )


def own_cycle(trial: Trial, belt_speed_m_s: float | None = None,
              window: int | None = None, max_gap_s: float | None = None, com: str = "auto",
              ) -> tuple[AverageCycle | None, GaitEvents, list[str]]:
    """The averaged cycle and events of a trial analysed on its own (no cycle given), detected once with the gait
    layer: :func:`~gaitmodels.gait.averaging.average_cycle` of the trial; without a body mass (the force's 1%
    threshold needs it) of its markers alone, which the roll factor needs no force for; when no cycle can be
    averaged, the events alone. ``com``: the cycle's CoM method. Returns (cycle or None, events, notes)."""
    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.gait.cycles import detect_gait_events, estimate_mass

    notes: list[str] = []
    used = trial
    if trial.plates and trial.subject.mass_kg is None:
        if all(marker_pair(trial.markers, "HEE").values()):
            used = replace(trial, plates=())
            notes.append("body mass unknown: events and averaged cycle from the markers alone (the force's 1% "
                         "body-weight threshold needs the mass; pass --mass to use the force)")
        else:
            est = estimate_mass(trial)
            if est is None:
                raise MissingDataError(f"{trial.source}: body mass unknown (needed for the 1% body-weight touchdown "
                                       "threshold) and not estimable from the force; pass --mass KG")
            sources = dict(trial.subject.sources) | {"mass_kg": "estimated from mean vertical GRF"}
            used = trial.with_subject(replace(trial.subject, mass_kg=est[0], sources=sources))
            notes.append(f"body mass {est[0]:.1f} kg estimated from the force (touchdown threshold only)")
    try:
        cycle = average_cycle(used, belt_speed_m_s=belt_speed_m_s, window=window, max_gap_s=max_gap_s, com=com)
    except GaitModelsError as exc:
        if window is not None:  # a window asked for is that window's cycle, or an error — never the events alone
            raise
        notes.append(f"no averaged cycle ({exc}): heel strikes from the trial's events alone; the leg length only "
                     "from the subject or a static trial")
        return None, detect_gait_events(used, require_cycle=False), notes
    return cycle, cycle.events, notes


def belt_speed(trial: Trial, events: GaitEvents, cycle: AverageCycle | None,
               given_m_s: float | None = None) -> tuple[BeltSpeed | None, list[str]]:
    """Belt speed of a treadmill trial: given, else the averaged cycle's (its treadmill decision and estimate), else
    recorded, else estimated from the events as :func:`~gaitmodels.gait.averaging.average_cycle` does; None
    overground."""
    from gaitmodels.gait.averaging import estimate_belt_speed

    notes: list[str] = []
    treadmill = cycle.treadmill if cycle is not None else trial.treadmill
    if given_m_s is not None:
        if treadmill is False:
            notes.append("the recording looks overground, but a belt speed was given: analysed as treadmill walking")
        return BeltSpeed(float(given_m_s), "given"), notes
    if cycle is not None:
        return cycle.belt_speed if cycle.treadmill else None, notes
    if treadmill is None:
        notes.append("treadmill/overground not stated by the source: analysed as overground (pass --belt-speed "
                     "for a treadmill)")
        return None, notes
    if not treadmill:
        return None, notes
    if trial.belt_speed_m_s is not None:
        return BeltSpeed(float(trial.belt_speed_m_s), "recorded"), notes
    try:
        belt = estimate_belt_speed(trial, events, list(events.cycles))
    except GaitModelsError as exc:
        raise MissingDataError(f"{trial.source}: treadmill belt speed not recorded and not estimable ({exc}); "
                               "pass --belt-speed M_PER_S") from exc
    notes.append(f"belt speed {belt.value_m_s:.3f} m/s estimated from {belt.source} in mid single support")
    notes += [f"⚠ {f}" for f in belt.flags]
    return belt, notes


def step_com_excursions(trial: Trial, steps: rocker.StepAnalysis,
                        cycle: AverageCycle | None = None) -> tuple[np.ndarray, str | None, list[str]]:
    """Per-step CoM vertical excursion [m] (pelvis centroid peak-to-peak between the step's heel strikes), else the
    averaged cycle's CoM height range for every step. Returns (values, method or None, notes)."""
    from gaitmodels.gait.com import pelvis_centroid

    out = np.full(steps.n_steps, np.nan)
    if trial.markers is not None:
        try:
            pc = pelvis_centroid(trial.markers, label=str(trial.source))
        except (MissingDataError, InsufficientDataError) as exc:
            reason = str(exc)
        else:
            t, z = pc.time, pc.position[:, 2]
            for k, (end, dt) in enumerate(zip(steps.strike_time_s, steps.step_time_s)):
                sel = (t >= end - dt) & (t <= end)
                if sel.sum() >= 3 and np.isfinite(z[sel]).all():
                    out[k] = np.ptp(z[sel])
            return out, f"pelvis centroid ({pc.method}: {', '.join(pc.markers_used)}), peak-to-peak per step", []
    else:
        reason = "no markers"
    if cycle is None:
        return out, None, [f"CoM excursion not measured: pelvis-marker CoM unavailable ({reason}) and no averaged "
                           "cycle"]
    out[:] = np.ptp(cycle.com_z.mean)
    return out, f"range of the averaged cycle's CoM height ({cycle.com_method}, {cycle.n_cycles} cycles)", [
        f"pelvis-marker CoM unavailable ({reason})"]


# --- joint angles --------------------------------------------------------------------------------------------------


def _mid(m: Markers, canon: str) -> tuple[np.ndarray | None, str]:
    names = marker_pair(m, canon)
    if all(names.values()):
        mid = 0.5 * (m.positions[names["left"]] + m.positions[names["right"]])
        return mid, f"mid {names['right']}/{names['left']}"
    return None, ""


def cycle_characteristic_points(
    trial: Trial, strikes: HeelStrikes
) -> tuple[list[CycleCharacteristicPoints], dict[str, dict[str, str]], list[str]]:
    """Characteristic points per gait cycle of each foot; returns (cycles, markers used per foot, notes)."""
    m = trial.markers
    if m is None:
        return [], {}, ["joint-angle characteristic points omitted: no markers"]
    asis, a_desc = _mid(m, "ASI")
    psis, p_desc = _mid(m, "PSI")
    if psis is None and (sacr := find_marker(m, "SACR")):
        psis, p_desc = m.positions[sacr], f"{sacr} (sacrum for mid-PSIS)"
    pelvis = asis is not None and psis is not None
    cycles, used, notes = [], {}, []
    for side, p in SIDES:
        legs, missing = leg_markers(m, side)
        if legs is None:
            notes.append(f"{side} joint-angle characteristic points omitted: markers missing ({', '.join(missing)})")
            continue
        pts, desc = legs.centres(m.positions), legs.describe()
        ang = rocker.sagittal_joint_angles(pts["hip"], pts["knee"], pts["ankle"], pts["heel"], pts["toe"],
                                           asis=asis if pelvis else None, psis=psis if pelvis else None)
        desc["pelvis"] = f"{p_desc} → {a_desc}" if pelvis else "level (no pelvis markers)"
        used[side] = desc
        own = np.sort(strikes.times_s[side])
        other = strikes.times_s["right" if side == "left" else "left"]
        for t0, t1 in zip(own[:-1], own[1:]):
            if np.sum((other > t0) & (other < t1)) != 1:
                notes.append(f"{side} cycle {t0:.2f}–{t1:.2f} s skipped: not exactly one strike of the other foot")
                continue
            sel = (m.time >= t0) & (m.time <= t1)
            grid = np.linspace(t0, t1, N_CYCLE_POINTS)
            curves = []
            for c in (ang.hip_deg, ang.knee_deg, ang.ankle_deg):
                ok = sel & np.isfinite(c)
                curves.append(np.interp(grid, m.time[ok], c[ok]) if ok.sum() >= 0.9 * sel.sum() else None)
            if any(c is None for c in curves):
                notes.append(f"{side} cycle {t0:.2f}–{t1:.2f} s skipped: joint markers missing in > 10% of frames")
                continue
            points = rocker.characteristic_points(*curves)
            cycles.append(CycleCharacteristicPoints(side, float(t0), float(t1), points))
    if not cycles and not any("omitted" in n for n in notes):
        notes.append("joint-angle characteristic points omitted: no complete gait cycle (heel strike to heel strike "
                     "of one foot) in the trial")
    return cycles, used, notes


# --- the whole analysis ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordingAnalysis(Plottable):
    """Roll-factor analysis of one recording (module docstring); ``to_dict`` is the ``rollfactor PATH --json``
    document.

    Attributes
    ----------
    steps : per-step measures and styles (:class:`rocker.StepAnalysis`).
    strikes : the heel strikes used.
    foot, leg : foot and leg length with their sources (leg None when unknown: no predictions).
    belt : treadmill belt speed (None overground).
    com_excursion_per_step_m, com_method : measured CoM excursion per step and how.
    predicted, predicted_exact : model predictions for the median ρ (printed (2 − ρ) and exact 1/ρ dynamics).
    cycles, angle_markers : characteristic points per cycle, and the markers used per foot.
    """

    __repr__ = short_repr

    source: str
    steps: rocker.StepAnalysis
    strikes: HeelStrikes
    foot: Length
    leg: Length | None
    belt: BeltSpeed | None
    com_excursion_per_step_m: np.ndarray
    com_method: str | None
    predicted: rocker.RollFactorPrediction | None
    predicted_exact: rocker.RollFactorPrediction | None
    cycles: tuple[CycleCharacteristicPoints, ...]
    angle_markers: dict[str, dict[str, str]]
    notes: tuple[str, ...]

    @property
    def median_roll_factor(self) -> float:
        return self.steps.median_roll_factor

    @property
    def measured(self) -> dict[str, float]:
        """Measured step length (median), cadence, speed and CoM excursion (median) over the steps that are not end
        steps (:func:`rocker.end_steps`)."""
        kept = self.steps.included
        exc = self.com_excursion_per_step_m[kept]
        return {
            "step_length_m": float(np.median(self.steps.step_length_m[kept])),
            "cadence_steps_per_min": self.steps.mean_cadence_steps_per_min,
            "speed_m_s": self.steps.mean_speed_m_s,
            "com_excursion_m": float(np.nanmedian(exc)) if np.isfinite(exc).any() else float("nan"),
        }

    def characteristic_points_deg(self) -> dict[str, Any] | None:
        """Median over cycles of each point, and the per-cycle values; None when no cycle was analysed."""
        if not self.cycles:
            return None
        names = [n for n in rocker.CHARACTERISTIC_POINTS if all(n in c.points.values_deg for c in self.cycles)]
        return {
            "median": {n: float(np.median([c.points.values_deg[n] for c in self.cycles])) for n in names},
            "per_cycle": [c.to_dict() for c in self.cycles],
            "markers": self.angle_markers,
        }

    def to_dataframe(self) -> pd.DataFrame:
        """One row per step (the ``--out`` CSV): times, lengths [m], ρ, style, step-to-foot ratio, CoM excursion."""
        df = self.steps.to_dataframe()
        df["step_to_foot_ratio"] = self.steps.step_length_m / self.foot.value_m
        df["com_excursion_m"] = self.com_excursion_per_step_m
        return df

    def to_dict(self) -> dict[str, Any]:
        def pred(p: rocker.RollFactorPrediction | None) -> dict[str, float] | None:
            if p is None:
                return None
            return {"step_length_m": p.step_length_m, "cadence_steps_per_min": p.cadence_steps_per_min,
                    "cadence_steps_per_s": p.cadence_steps_per_s, "speed_m_s": p.speed_m_s,
                    "com_excursion_m": p.com_excursion_m, "com_excursion_exact_arc_m": p.com_excursion_exact_arc_m,
                    "equivalent_rocker_radius_m": p.equivalent_rocker_radius_m}

        s = self.steps
        rho = s.roll_factor[s.included & np.isfinite(s.roll_factor)]  # the range of the counted steps
        p = self.predicted
        return {
            "source": self.source,
            "roll_factor": {"median": s.median_roll_factor, "per_step": s.roll_factor.tolist(),
                            "min": float(rho.min()) if rho.size else None,
                            "max": float(rho.max()) if rho.size else None},
            "n_steps": s.n_steps,
            "n_skipped": s.n_skipped,
            "end_steps": {"count": int(np.sum(s.end_step)),
                          "strike_time_s": s.strike_time_s[s.end_step].tolist(),
                          "step_length_m": s.step_length_m[s.end_step].tolist(),
                          "speed_m_s": s.speed_m_s[s.end_step].tolist(),
                          "rule": f"a first or last step shorter or slower than {rocker.END_STEP_FRACTION:.0%} of "
                                  "the other steps' median (a closing step, a step at the edge of the capture "
                                  "volume): kept out of the median ρ, the style shares and the measured cadence, "
                                  "speed, step length and CoM excursion"},
            "steps": self.to_dataframe().to_dict(orient="list"),
            "style_shares": s.style_shares(),
            "predicted": pred(p),
            "predicted_exact": pred(self.predicted_exact),
            "measured": self.measured,
            "characteristic_points_deg": self.characteristic_points_deg(),
            "parameters": {
                "foot_length_m": self.foot.value_m, "foot_length_source": self.foot.source,
                "foot_length_per_side_m": self.foot.per_side_m,
                "leg_length_m": None if self.leg is None else self.leg.value_m,
                "leg_length_source": None if self.leg is None else self.leg.source,
                "treadmill": self.belt is not None,
                "belt_speed_m_s": None if self.belt is None else self.belt.value_m_s,
                "belt_speed_source": None if self.belt is None else self.belt.source,
                "double_support_fraction": None if p is None else p.double_support_fraction,
                "heel_strikes": self.strikes.source,
                "com_excursion_method": self.com_method,
            },
            "notes": list(self.notes),
        }


def analyse_recording(
    trial: Trial,
    *,
    cycle: AverageCycle | None = None,
    static: Trial | None = None,
    foot_length_m: float | None = None,
    belt_speed_m_s: float | None = None,
    double_support_fraction: float = rocker.DEFAULT_DOUBLE_SUPPORT_FRACTION,
    window: int | None = None,
    max_gap_s: float | None = None,
    com: str = "auto",
) -> RecordingAnalysis:
    """Step-by-step roll factor, styles, measured vs predicted gait parameters and characteristic points of a trial.

    Parameters
    ----------
    trial : Trial
        The walking recording (leg length, if known, in ``trial.subject``).
    cycle : AverageCycle, optional
        The trial's averaged cycle (:func:`~gaitmodels.gait.averaging.average_cycle`): its events give the heel
        strikes, its treadmill decision and belt speed the belt frame, its heights the leg length, its CoM the
        excursion when no pelvis markers are present — nothing is detected twice. Without it, the trial's own is
        averaged once here (:func:`own_cycle`).
    static : Trial, optional
        A standing trial of the same subject (foot and leg length from its markers).
    foot_length_m : float, optional
        Measured foot length [m]; overrides every marker estimate.
    belt_speed_m_s : float, optional
        Treadmill belt speed [m/s]; else the recorded one, else estimated (treadmill trials only).
    double_support_fraction : float
        ξ of eq. 9 for the predictions.
    window : int, optional
        The steady window of the trial's own averaged cycle (no ``cycle`` given); default the longest.
    max_gap_s : float, optional
        Longest marker gap interpolated in that cycle (:func:`~gaitmodels.gait.averaging.average_cycle`).
    com : {"auto", "pelvis", "grf"}
        CoM method of that cycle.

    Raises
    ------
    MissingDataError
        No heel markers and no force (heel strikes); foot length unknown and not derivable.
    InsufficientDataError
        Fewer than two alternating heel strikes.
    """
    if belt_speed_m_s is not None and not (np.isfinite(belt_speed_m_s) and 0 <= belt_speed_m_s < 5):
        raise InvalidParameterError(f"belt speed must be in m/s (0–5), got {belt_speed_m_s}")
    if cycle is not None and cycle.events is not None:
        events, notes = cycle.events, []
    else:
        cycle, events, notes = own_cycle(trial, belt_speed_m_s, window, max_gap_s, com)
    within = None
    if len(events.passes) > 1:  # the steps of one straight pass: the averaged one, else the longest
        k = cycle.window.pass_index if cycle is not None and cycle.window.pass_index is not None else int(
            np.argmax([p.duration_s for p in events.passes]))
        p = events.passes[k]
        within = (p.start_s, p.end_s)
        notes.append(f"steps of straight pass {k} only ({p.describe()}); the trial has {len(events.passes)} passes: "
                     + "; ".join(q.describe() for q in events.passes))
    strikes = heel_strikes(trial, events, within)
    if strikes is None:
        names = marker_pair(trial.markers, "HEE")
        present = ", ".join(trial.markers.names) if trial.markers is not None else "no markers"
        raise MissingDataError(
            f"{trial.source}: the roll-factor analysis needs heel strikes — heel markers on both feet (RHEE and LHEE "
            f"or an alias; found right {names['right']}, left {names['left']}) or force plates with a centre of "
            f"pressure. Markers present: {present}. Map your heel-marker names with --alias RHEE=NAME --alias "
            "LHEE=NAME (Python: aliases=) or give the forces file (--forces)")
    foot = foot_length(trial, static=static, given_m=foot_length_m)
    notes += strikes.notes
    if not 0.15 <= foot.value_m <= 0.35:
        notes.append(f"foot length {foot.value_m:.3f} m is outside the usual 0.15–0.35 m: check the markers "
                     "or give --foot-length")
    belt, more = belt_speed(trial, events, cycle, belt_speed_m_s)
    notes += more
    try:
        steps = rocker.analyse_steps(strikes.times_s["left"], strikes.heel_x_m["left"], strikes.times_s["right"],
                                     strikes.heel_x_m["right"], foot_length_m=foot.value_m,
                                     belt_speed_m_s=0.0 if belt is None else belt.value_m_s)
    except (InsufficientDataError, InvalidParameterError) as exc:
        raise type(exc)(f"{trial.source}: {exc} (heel strikes from {strikes.source})") from exc
    notes += steps.notes
    excursions, com_method, more = step_com_excursions(trial, steps, cycle)
    notes += more
    leg = leg_length(trial.subject, cycle=cycle, trial=trial, events=events, static=static)
    rho = steps.median_roll_factor
    predicted = predicted_exact = None
    if leg is None:
        notes.append("leg length unknown and not derivable (no HJC, GTR or ASIS + malleolus markers"
                     + ("" if cycle is not None else ", and no averaged cycle to measure them on")
                     + "): no model predictions; pass --leg-length M or --static PATH")
    elif not np.isfinite(rho):
        notes.append("no step longer than the foot: no roll factor, so no model predictions")
    else:
        kw = dict(double_support_fraction=double_support_fraction, invalid="nan")
        predicted = rocker.predict(rho, foot.value_m, leg.value_m, dynamics="printed", **kw)
        predicted_exact = rocker.predict(rho, foot.value_m, leg.value_m, dynamics="exact", **kw)
        if rho >= 2.0:
            notes.append(f"median ρ = {rho:.3f} ≥ 2: the printed (2 − ρ) dynamics give no cadence or speed; see "
                         "predicted_exact")
        for what, model, measured, unit in (
                ("cadence", predicted.cadence_steps_per_min, steps.mean_cadence_steps_per_min, "steps/min"),
                ("speed", predicted.speed_m_s, steps.mean_speed_m_s, "m/s")):
            if np.isfinite(model) and measured > 0 and abs(model / measured - 1) > MODEL_MISMATCH:
                notes.append(f"model {what} {float(model):.3g} {unit} is {100 * abs(model / measured - 1):.0f}% from "
                             f"the measured {measured:.3g} {unit} (more than {100 * MODEL_MISMATCH:.0f}%): the "
                             "pendulum model does not describe this walking well")
    walked = trial if trial.markers is None else replace(  # sagittal angles in the walking frame of each pass
        trial, markers=walking_frame(trial.markers, events.passes))
    cycles, angle_markers, more = cycle_characteristic_points(walked, strikes)
    notes += more
    return RecordingAnalysis(
        source=str(trial.source), steps=steps, strikes=strikes, foot=foot, leg=leg, belt=belt,
        com_excursion_per_step_m=excursions, com_method=com_method, predicted=predicted,
        predicted_exact=predicted_exact, cycles=tuple(cycles), angle_markers=angle_markers, notes=tuple(notes),
    )
