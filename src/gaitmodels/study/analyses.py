"""Per-trial analyses a study can run: a registry of ``analysis(trial, options) -> dict``.

An analysis is a function of a loaded :class:`~gaitmodels.trial.Trial` and its resolved options (the registered
defaults updated by the study's overrides, then checked and converted by the analysis's ``normalise`` function when
it has one, so a bad value fails when the study is defined, not in a worker). It returns a dict whose plain entries
are **scalar metrics** (floats, stored in the ``metrics`` table) plus optional reserved entries:

* ``"arrays"``: ``{name: ndarray}`` trajectories (stored as one compressed ``.npz`` blob per task);
* ``"solver"``: ``{name: value}`` solver statistics (status, iterations, times; stored as JSON);
* ``"notes"``: strings saying what the analysis assumed or derived (e.g. where a foot length came from), stored
  with the task and shown in the report;
* ``"failure"``: a reason string when the analysis ran but did not succeed (a fit that did not converge or failed a
  check); the task is then recorded as *failed* with its metrics and solver status kept.

Raising a data error (:class:`~gaitmodels.errors.DataFormatError`, MissingDataError, InsufficientDataError) records
the task as *unprocessable* with the message; FitFailedError or any other exception as *failed*.

Built-in analyses (defaults documented in each function):

====================  ========================================================================================
``cycles``            averaged gait cycle (durations, phases, duty factor, speed, CoM range) + CoM/GRF arrays
``stiffness``         Zhao et al. 2023 universal knee/hip stiffness for the subject's mass, leg length and the
                      measured stride frequency (median and Perry-window medians per joint and leg)
``stiffness-subject`` Zhao et al. 2023 subject-level path (:func:`~gaitmodels.models.mass_spring.recording.
                      recording_stiffness`): the subject's own knee/hip stiffness from its joint markers and
                      per-foot force, pelvis validation E_pp of the universal and subject models, fit R²
``rollfactor``        Xiang et al. 2023 roll factor ρ from the measured step length and the foot length (from
                      the subjects table / manifest, else from the heel and toe markers)
``fit-bslip-c``       Kelly & Wensing 2024 template fits of the averaged cycle: B-SLIP / VPP with constant (C) or
``fit-bslip-v``       varying (V) leg stiffness; metrics ε_C, ε_G, ε_tp (SPEC_NOTES §3.3 item 11), stiffness
``fit-vpp-c``         range, objective; solver status/iterations/attempts/times; trajectories (CoM, k(t), GRF).
``fit-vpp-v``         Each variant is fitted independently (no warm start), so a result never depends on which
                      other tasks ran in the same worker. Options: the cycle options + every
                      :class:`~gaitmodels.models.templates.fit.FitOptions` field (e.g. ``max_iter``).
====================  ========================================================================================

Per-worker caches: the averaged cycle of a trial is computed once per worker process and shared by that trial's
analyses (:func:`average_cycle_cached`); the template solvers are built once per process and configuration by
:mod:`gaitmodels.models.templates.fit` and reused for every later fit.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from gaitmodels._result import jsonable
from gaitmodels.errors import DataFormatError, InsufficientDataError, InvalidParameterError, MissingDataError
from gaitmodels.models.templates.variants import VARIANTS
from gaitmodels.trial import Trial

__all__ = ["Analysis", "REGISTRY", "DEFAULT_ANALYSES", "FIT_VARIANTS", "register_analysis", "get_analysis",
           "resolve_options", "average_cycle_cached", "fit_options", "subject_harmonics"]  # fmt: skip

AnalysisFunc = Callable[[Trial, Mapping[str, Any]], Mapping[str, Any]]


@dataclass(frozen=True)
class Analysis:
    """A registered analysis: name, function, documented option defaults, version (part of the task key; bump it
    when the analysis changes its results) and, for template fits, the variant label of the statistics."""

    name: str
    func: AnalysisFunc
    defaults: Mapping[str, Any]
    description: str
    version: str = "1"
    variant: str | None = None
    normalise: Callable[[dict[str, Any]], dict[str, Any]] | None = None


REGISTRY: dict[str, Analysis] = {}


def register_analysis(
    name: str, *, defaults: Mapping[str, Any] | None = None, description: str = "", version: str = "1",
    variant: str | None = None, normalise: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
) -> Callable[[AnalysisFunc], AnalysisFunc]:
    """Decorator registering ``func(trial, options) -> dict`` as analysis ``name`` (see the module docstring).

    ``normalise(options) -> options`` checks and converts resolved options (raise InvalidParameterError on a bad
    value); its result is what the task key hashes and the analysis receives. The analysis must be importable in
    the worker processes (define it in a module, not in ``__main__``).
    """

    def deco(func: AnalysisFunc) -> AnalysisFunc:
        REGISTRY[name] = Analysis(name, func, dict(defaults or {}), description or (func.__doc__ or "").strip(),
                                  version, variant, normalise)
        return func

    return deco


def get_analysis(name: str) -> Analysis:
    try:
        return REGISTRY[name]
    except KeyError:
        raise InvalidParameterError(f"unknown analysis {name!r}; available: {', '.join(REGISTRY)}") from None


def resolve_options(name: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The analysis defaults updated by ``overrides``; an unknown option is an error (typos must not pass)."""
    a = get_analysis(name)
    overrides = dict(overrides or {})
    unknown = set(overrides) - set(a.defaults)
    if unknown:
        raise InvalidParameterError(
            f"analysis {name!r} has no option(s) {sorted(unknown)}; its options: {', '.join(sorted(a.defaults))}")
    opts = dict(a.defaults) | overrides
    return a.normalise(opts) if a.normalise is not None else opts


# --- shared preparation: the averaged cycle, cached per worker ----------------------------------------------------
CYCLE_DEFAULTS: dict[str, Any] = {"min_cycles": 12, "window_rel_tol": 0.05, "com": "auto", "window": None,
                                  "required_cycles": 1, "event_smoothing_s": None, "max_gap_s": 0.1}  # fmt: skip
"""``event_smoothing_s``: moving-mean window of the vertical GRF before the events [s]; None = 0, or for a template
fit its protocol's value (kelly2024: 20/300 s, the authors' 20 samples at the WBDS force rate). ``max_gap_s``: the
longest marker gap bridged by interpolation [s] (``gaitmodels.gait.averaging.MAX_GAP_S``; the CLI's ``--max-gap``)."""
_CACHE: OrderedDict[tuple[int, str], tuple[Trial, Any]] = OrderedDict()
_CACHE_SIZE = 4
_CACHE_LOCK = threading.Lock()


def average_cycle_cached(trial: Trial, options: Mapping[str, Any]) -> Any:
    """:func:`~gaitmodels.gait.averaging.average_cycle` with the cycle options of ``options``, computed once per
    (trial object, cycle options) in this process; a data error is cached and raised again."""
    import json

    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.gait.cycles import CycleOptions
    from gaitmodels.gait.events import EventOptions

    cyc = {k: options.get(k, v) for k, v in CYCLE_DEFAULTS.items()}
    cyc["event_smoothing_s"] = float(cyc["event_smoothing_s"] or 0.0)
    key = (id(trial), json.dumps(cyc, sort_keys=True))
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None and hit[0] is trial:
            _CACHE.move_to_end(key)
            value = hit[1]
            if isinstance(value, Exception):
                raise value
            return value
    try:
        events = EventOptions(smoothing_window_s=cyc["event_smoothing_s"])
        value = average_cycle(trial, options=CycleOptions(events=events, min_cycles=int(cyc["min_cycles"]),
                                                          window_rel_tol=float(cyc["window_rel_tol"])),
                              window=cyc["window"], com=cyc["com"], required_cycles=int(cyc["required_cycles"]),
                              max_gap_s=float(cyc["max_gap_s"]))
    except Exception as exc:  # noqa: BLE001 - cached and re-raised for the trial's other analyses
        value = exc
    with _CACHE_LOCK:
        _CACHE[key] = (trial, value)
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    if isinstance(value, Exception):
        raise value
    return value


# --- built-ins -------------------------------------------------------------------------------------------------
@register_analysis("cycles", defaults=CYCLE_DEFAULTS, description="averaged gait cycle: durations, phases, speed")
def cycles_analysis(trial: Trial, options: Mapping[str, Any]) -> dict[str, Any]:
    """Averaged gait cycle of the longest steady window (options: ``min_cycles`` 12 (Kelly & Wensing), stride-time
    tolerance ``window_rel_tol`` 0.05, ``com`` "auto", ``window`` None = longest, ``required_cycles`` 1)."""
    avg = average_cycle_cached(trial, options)
    ph = avg.phase_durations_s
    arrays = {"time_s": avg.time, "com_x_m": avg.com_x.mean, "com_z_m": avg.com_z.mean,
              "com_z_sd_m": avg.com_z.sd}  # fmt: skip
    for foot, ms in avg.force_z.items():
        arrays[f"force_z_{foot}_n"] = ms.mean
    return {
        "n_cycles": avg.n_cycles, "cycle_duration_s": avg.duration_s, "cycle_duration_sd_s": avg.duration_sd_s,
        "ds1_s": ph[0], "ss1_s": ph[1], "ds2_s": ph[2], "ss2_s": ph[3], "duty_factor": avg.duty_factor,
        "speed_m_s": avg.speed_m_s, "com_vertical_range_m": float(np.ptp(avg.com_z.mean)),
        "arrays": arrays,
    }


@register_analysis("stiffness", defaults=CYCLE_DEFAULTS | {"sex": None, "n_points": 1000}, version="2",
                   description="Zhao 2023 universal knee/hip stiffness at the measured stride frequency")
def stiffness_analysis(trial: Trial, options: Mapping[str, Any]) -> dict[str, Any]:
    """Universal-equation stiffness (Zhao et al. 2023, Table 1) for the subject's mass and leg length and the
    measured stride frequency 1/T: the numbers of ``gaitmodels analyse`` (``stiffness.universal``). ``sex`` None =
    the subject's, else "male" (the paper's Table 1 subject; the choice is stored as the metric ``sex_male``).

    The leg length is the subject's (manifest ``leg_m``), else derived from the averaged cycle's markers exactly as
    ``analyse`` does (:func:`~gaitmodels.gait.kinematics.leg_length`: hip-joint-centre or trochanter height, else
    ASIS to malleolus), said in a note and the metrics ``leg_length_from_markers`` = 1 and ``leg_length_used_m``.
    """
    from gaitmodels.gait.kinematics import leg_length
    from gaitmodels.models.mass_spring import universal_stiffness_profile

    s = trial.subject
    if s.mass_kg is None:
        raise MissingDataError(f"{trial.source}: the universal stiffness equations need the body mass; add the "
                               "manifest column mass_kg")
    avg = average_cycle_cached(trial, options)
    leg = leg_length(s, cycle=avg)  # the subject's, else the markers' (the rule of `gaitmodels analyse`)
    if leg is None:
        raise MissingDataError(f"{trial.source}: the universal stiffness equations need the leg length, and no HJC, "
                               "GTR or ASIS + malleolus markers give it; add the manifest column leg_m")
    sex = options["sex"] or s.sex or "male"
    prof = universal_stiffness_profile(s.mass_kg, leg.value_m, 1.0 / avg.duration_s, sex=sex,
                                       n_points=int(options["n_points"]))
    derived = s.leg_length_m is None
    out: dict[str, Any] = {"stride_frequency_hz": 1.0 / avg.duration_s, "sex_male": float(sex == "male"),
                           "leg_length_used_m": leg.value_m, "leg_length_from_markers": float(derived)}
    for joint, sides in prof.summary().items():
        for side, summ in sides.items():
            for window, value in asdict(summ).items():
                out[f"{joint}_{side}_{window}_n_per_m"] = float(value)
    out["arrays"] = {"cycle_fraction": prof.cycle_fraction,
                     **{f"{j}_{sd}_n_per_m": np.ma.filled(prof.stiffness(j, sd).astype(float), np.nan)
                        for j in ("knee", "hip") for sd in ("left", "right")}}  # fmt: skip
    out["notes"] = [f"leg length {leg.value_m:.4f} m derived from {leg.source} (no leg_m in the manifest)"
                    ] if derived else []
    return out


SUBJECT_STIFFNESS_DEFAULTS: dict[str, Any] = {"min_cycles": 12, "window_rel_tol": 0.05, "window": None, "sex": None,
                                              "n_harmonics": 6, "shank_com": "shank_foot", "paper_literal": False,
                                              "symmetry": "paper"}


def _normalise_subject_stiffness(options: dict[str, Any]) -> dict[str, Any]:
    from gaitmodels.models.mass_spring import check_symmetry

    check_symmetry(options["symmetry"])
    return options


@register_analysis("stiffness-subject", defaults=SUBJECT_STIFFNESS_DEFAULTS, version="4",
                   normalise=_normalise_subject_stiffness,
                   description="Zhao 2023 subject's own knee/hip stiffness from joint markers + per-foot force, "
                               "pelvis validation")
def subject_stiffness_analysis(trial: Trial, options: Mapping[str, Any]) -> dict[str, Any]:
    """The subject-level path of Zhao et al. 2023 (:func:`~gaitmodels.models.mass_spring.recording.
    recording_stiffness`, eqs. 3–7 and 13 with the SPEC_NOTES §1 corrections applied there): harmonic fits of the
    averaged joint-marker segment heights (pelvis-marker CoM), the subject's own knee/hip stiffness and the pelvis
    of the universal (Table 1) and subject models against the measured pelvis over the strides.

    Metrics: ``{knee,hip}_{left,right}_median_n_per_m`` (the subject's profile, median over the cycle), pelvis
    ``e_pp_{universal,subject,measured_average}`` (E_pp, SPEC_NOTES §1.4 item 4; ``measured_average`` is the floor
    set by stride-to-stride variability), ``min_fit_r2`` (lowest R² of the harmonic fits), ``leg_length_used_m``,
    stride frequency, cycles. Arrays: the profiles and the subject's harmonic coefficients per leg and signal
    (eq. 7; :func:`subject_harmonics` reads them back), from which the study report builds the cohort's Table 1.
    Options: ``min_cycles``/``window_rel_tol``/``window`` (steady window), ``sex``
    (None = the subject's, else de Leva male, noted), ``n_harmonics`` 6, ``shank_com`` "shank_foot",
    ``paper_literal`` False, ``symmetry`` "paper" (or "measured": a stance no plate saw from the same foot one
    stride away, and both legs in the cohort table; issue 15). Metrics also hold the pelvis error budget
    (``budget_<assumption>_delta_e_pp``).
    A trial without the joint/pelvis markers or per-foot force is unprocessable with the message listing them.
    """
    from gaitmodels.gait.cycles import CycleOptions
    from gaitmodels.models.mass_spring.recording import recording_stiffness

    res = recording_stiffness(
        trial, window=options["window"], sex=options["sex"], n_harmonics=int(options["n_harmonics"]),
        shank_com=options["shank_com"], paper_literal=bool(options["paper_literal"]),
        options=CycleOptions(min_cycles=int(options["min_cycles"]), window_rel_tol=float(options["window_rel_tol"])),
        symmetry=options["symmetry"],
    )  # fmt: skip
    out: dict[str, Any] = {f"{joint}_{side}_median_n_per_m": float(summ.median)
                           for joint, sides in res.summary().items() for side, summ in sides.items()}
    out |= {f"e_pp_{name}": float(err.e_pp) for name, err in res.validation.items()}
    out |= {"min_fit_r2": float(min(res.fit_r2.values())), "leg_length_used_m": res.signals.leg_length_m,
            "stride_frequency_hz": 1.0 / res.signals.duration_s, "n_cycles": res.n_cycles}
    prof = res.profile
    out["arrays"] = {"cycle_fraction": prof.cycle_fraction, "pelvis_z_m": prof.pelvis_z_m,
                     **{f"{j}_{sd}_n_per_m": np.ma.filled(prof.stiffness(j, sd).astype(float), np.nan)
                        for j in ("knee", "hip") for sd in ("left", "right")}}  # fmt: skip
    out["arrays"] |= {f"harmonics_{leg}_{sig}_{q}": v for leg, table in res.coefficients.items()
                      for sig, c in table.items() for q, v in (("amplitude", c.amplitudes), ("phase_rad", c.phases))}
    if res.pelvis_error_budget is not None:
        out |= {f"budget_{r.assumption}_delta_e_pp": r.delta_e_pp for r in res.pelvis_error_budget.rows}
    out["arrays"]["symmetry_measured"] = np.array([float(res.symmetry == "measured")])
    out["notes"] = list(res.notes)
    return out


def subject_harmonics(arrays: Mapping[str, np.ndarray], leg: str = "left") -> dict[str, Any]:
    """A ``stiffness-subject`` task's coefficient table of one leg (signal → HarmonicCoefficients, the scales of
    Table 1) from its stored arrays; empty when the task stored none (an older version of the analysis). A task run
    with ``symmetry="measured"`` adds the other leg's own harmonics under ``"<signal>:<other leg>"`` keys (the
    cohort table's ``leg`` column)."""
    from gaitmodels.models.mass_spring.table1 import TABLE1, HarmonicCoefficients

    other = "right" if leg == "left" else "left"
    legs = [(leg, "")] + ([(other, f":{other}")] if float(arrays.get("symmetry_measured", [0.0])[0]) else [])
    return {sig + suffix: HarmonicCoefficients(arrays[f"harmonics_{lg}_{sig}_amplitude"],
                                               arrays[f"harmonics_{lg}_{sig}_phase_rad"], ref.scale)
            for lg, suffix in legs for sig, ref in TABLE1.items()
            if f"harmonics_{lg}_{sig}_amplitude" in arrays}  # fmt: skip


def _normalise_rollfactor(options: dict[str, Any]) -> dict[str, Any]:
    if not isinstance(options["foot_length_from_height"], bool):
        raise InvalidParameterError(f"rollfactor.foot_length_from_height must be true or false, got "
                                    f"{options['foot_length_from_height']!r}")
    return options


@register_analysis("rollfactor", defaults=CYCLE_DEFAULTS | {"dynamics": "printed", "foot_length_from_height": False},
                   version="6", normalise=_normalise_rollfactor,
                   description="Xiang 2023 roll factor from the measured step length and the foot length, "
                               "joint-angle characteristic points")
def rollfactor_analysis(trial: Trial, options: Mapping[str, Any]) -> dict[str, Any]:
    """ρ = S_l/(S_l − f) (Xiang et al. 2023 eq. 2), step by step as ``gaitmodels rollfactor PATH``: ``roll_factor``
    is the median of the per-step ρ of :func:`~gaitmodels.models.rocker.recording.analyse_recording` (the number
    the CLI and ``gaitmodels.roll_factor`` give; ``step_length_m`` the median step), or, without per-step heel
    strikes, the ρ of the mean step (``roll_factor_per_step`` = 0 then); ``roll_factor_mean_step`` is the ρ of
    S_l = speed × cycle time / 2 (the mean step in the belt frame; NaN without an averaged cycle). The steps come
    from the averaged cycle's events; where no cycle can be averaged with the study's cycle options (one stride with
    both double supports, a body mass for the force threshold) the trial is analysed as the CLI does
    (:func:`~gaitmodels.models.rocker.recording.own_cycle`: the markers' cycle, else the events alone), noted.
    ``cadence_steps_per_min`` is the measured cadence of the CLI's JSON (``measured.cadence_steps_per_min``):
    60 × steps / their total time; model cadence and speed for ρ (eqs. 9–10, ``dynamics`` "printed" (2 − ρ) or
    "exact" (1/ρ)); and, where the markers allow, the median joint-angle characteristic points
    ``cp_{Hmax,…,Amin2}_deg`` of the trial's cycles (Xiang Fig. 3), which the study report regresses on ρ over the
    trials (Figs. 7–9), and the number of steps classified as each walking style ``steps_<style>`` (per-step ρ),
    which the report scores against the manifest's ``style`` labels (Table 1).

    f and the leg length come from the subject (manifest ``foot_length_m``, ``leg_m``). Where one is unknown it is
    derived from the markers by :func:`~gaitmodels.models.rocker.recording.analyse_recording` (f: heel-to-toe
    marker distance; leg: hip-marker height, see that module), the source kept in the task notes and the metrics
    ``foot_length_from_markers`` / ``leg_length_from_markers`` = 1 (the values used: ``foot_length_used_m``,
    ``leg_length_used_m``). Without a foot length the task is unprocessable with that module's message, unless
    ``foot_length_from_height`` (default False) allows the anthropometric estimate 0.152 × body height
    (:func:`~gaitmodels.models.rocker.recording.foot_length_from_height`; metric ``foot_length_from_height`` = 1) —
    for data sets such as WBDS, whose marker set has no toe marker and which give the height but no foot length.
    Without a leg length ρ is still measured and the model's predictions are NaN, with a note naming ``leg_m``.
    Characteristic points that cannot be found (no joint markers) are left out with a note.
    """
    from gaitmodels.errors import GaitModelsError
    from gaitmodels.gait.kinematics import leg_length
    from gaitmodels.models import rocker
    from gaitmodels.models.rocker import recording as rocker_recording
    from gaitmodels.models.rocker.recording import analyse_recording

    s = trial.subject
    foot, leg, notes = s.foot_length_m, s.leg_length_m, []
    source = "subject"
    if foot is None:  # a data error makes the task unprocessable
        try:
            length, source = rocker_recording.foot_length(trial), "markers"
        except MissingDataError as exc:
            if not options["foot_length_from_height"]:
                raise MissingDataError(f"{exc}; or name the lab's heel and toe markers in the manifest column "
                                       "aliases (RHEE=NAME; LHEE=NAME; RTOE=NAME; LTOE=NAME); in a study, --option "
                                       "rollfactor.foot_length_from_height=true estimates it from the body height "
                                       "instead") from exc
            if s.height_m is None:
                raise MissingDataError(f"{exc}; foot_length_from_height needs the body height (WBDSinfo Height or "
                                       "the manifest's height_m), and it is unknown") from exc
            length, source = rocker_recording.foot_length_from_height(s.height_m), "height"
        foot = length.value_m
        notes.append(f"foot length {foot:.4f} m {length.source if source == 'height' else 'from ' + length.source}")
    try:
        avg = average_cycle_cached(trial, options)
    except (DataFormatError, MissingDataError, InsufficientDataError):
        if options["window"] is not None:  # a window asked for is that window's cycle, or an error
            raise
        # what `gaitmodels rollfactor PATH` does: the cycle of the markers alone, else the trial's events alone
        avg, _, more = rocker_recording.own_cycle(trial)
        notes += more
    rec = None
    try:  # the step-by-step analysis of the CLI's `rollfactor PATH` (the same numbers whichever way asked)
        rec = analyse_recording(trial, cycle=avg, foot_length_m=foot)
    except GaitModelsError as exc:
        if avg is None:  # neither steps nor a mean step: unprocessable, as on the CLI
            raise
        notes.append(f"no step-by-step analysis ({exc}): roll factor from the averaged cycle's mean step")
    derived = rec.leg if rec is not None else leg_length(s, cycle=avg)
    if leg is None and derived is not None:
        leg = derived.value_m
        notes.append(f"leg length {leg:.4f} m from {derived.source}")
    elif leg is None:  # ρ needs no leg length; the model's predictions do (the CLI omits them the same way)
        notes.append("leg length unknown and not derivable from the markers (no HJC, GTR or ASIS + malleolus "
                     "markers): no model cadence, speed or CoM excursion; add the manifest column leg_m")
    cp = rec.characteristic_points_deg() if rec is not None else None
    if rec is not None and cp is None:
        notes += [n for n in rec.notes if "characteristic points" in n] or ["no joint-angle characteristic points"]
    nan = float("nan")
    mean_step = avg.speed_m_s * avg.duration_s / 2 if avg is not None else nan
    rho_mean = float(rocker.roll_factor(mean_step, foot, invalid="nan")) if avg is not None else nan
    per_step = rec is not None and bool(np.isfinite(rec.median_roll_factor))
    if per_step:
        rho, step = float(rec.median_roll_factor), float(rec.measured["step_length_m"])
    else:
        rho, step = rho_mean, mean_step
    pred = rocker.predict(rho, foot, leg, dynamics=options["dynamics"], invalid="nan") if leg is not None else None
    out = {"step_length_m": step, "roll_factor": rho, "step_length_mean_m": mean_step,
           "roll_factor_mean_step": rho_mean,
           # one cadence: 60 × steps / their time (the CLI's and the API's measured.cadence_steps_per_min)
           "cadence_steps_per_min": float(rec.measured["cadence_steps_per_min"]) if rec is not None else nan,
           "model_cadence_steps_per_min": nan if pred is None else float(pred.cadence_steps_per_min),
           "model_speed_m_s": nan if pred is None else float(pred.speed_m_s),
           "com_excursion_m": nan if pred is None else float(pred.com_excursion_m),
           "foot_length_used_m": foot, "leg_length_used_m": nan if leg is None else leg,
           "foot_length_from_markers": float(source == "markers"),
           "foot_length_from_height": float(source == "height"),
           "leg_length_from_markers": float(s.leg_length_m is None and leg is not None),
           "roll_factor_per_step": float(per_step)}  # fmt: skip
    out |= {f"cp_{name}_deg": v for name, v in (cp["median"] if cp else {}).items()}
    if rec is not None:  # the step-by-step classification (the report scores it against labelled styles)
        out |= {f"steps_{style}": float(np.sum((rec.steps.style == style) & rec.steps.included))
                for style in rocker.STYLES}  # end steps (closing, edge of the volume) not counted
    return out | {"notes": notes}


#: analysis name → (model, stiffness, variant label of the paper)
FIT_VARIANTS = {v.analysis: (v.model, v.stiffness, v.label) for v in VARIANTS}


def _fit_analysis(model: str, stiffness: str) -> AnalysisFunc:
    def run(trial: Trial, options: Mapping[str, Any]) -> dict[str, Any]:
        from gaitmodels.models.templates.fit import FitTarget, fit_template

        t0, cpu0 = time.perf_counter(), time.process_time()
        avg = average_cycle_cached(trial, options)  # computed by the trial's first analysis in this worker
        target = FitTarget.from_average_cycle(avg)
        t_avg = time.perf_counter() - t0
        fit_opts = fit_options(options)
        fit = fit_template(target, model, stiffness, fit_opts)
        t_fit = time.perf_counter()
        active = fit.bounds_active
        k_min, k_max = fit.stiffness_range_kn_per_m()
        arrays = {"time_s": fit.time_s, "phase_index": fit.phase_index, "com_m": fit.com,
                  "human_com_m": fit.human_com, "stiffness_kn_per_m": fit.stiffness_kn_per_m,
                  "grf_z_n": fit.grf_z}  # fmt: skip
        if fit.trunk_angle_rad is not None:
            arrays["trunk_angle_rad"] = fit.trunk_angle_rad
        out: dict[str, Any] = {
            "eps_com": fit.eps_com, "eps_com_authors": fit.eps_com_authors, "eps_grf": fit.eps_grf,
            "eps_grf_authors": fit.eps_grf_authors, "eps_grf_coverage": fit.eps_grf_coverage,
            "eps_timing_s": fit.eps_timing_s, "objective": fit.objective,
            "at_bounds": float(fit.at_bounds),
            **{key: float(active[key]) for key in ("k_floor_fraction", "k_ceiling_fraction", "kdot_bound_fraction",
                                                   "kdot_beyond_paper_fraction", "kdot_step_limit_fraction")},
            "k_bound_determined": float(any(n in fit.bound_determined for n in ("k", "k_min", "k_max"))),
            "n_starts": float(fit.n_starts), "n_distinct_optima": float(fit.n_distinct_optima),
            "guess_gap": fit.guess_gap,
            "timing_at_bound": float(bool(active["timing_at_bound"])),
            "stiffness_min_kn_per_m": k_min, "stiffness_max_kn_per_m": k_max, "rest_length_m": fit.rest_length_m,
            "touchdown_angle_a_deg": float(np.rad2deg(fit.touchdown_angles_rad[0])),
            "resim_max_deviation_m": fit.resim_max_deviation_m,
            "solver": {"status": fit.solver_status, "fit_status": fit.status, "protocol": fit.protocol,
                       "bounds_active": active, "success": fit.success, "iterations": fit.iterations,
                       "attempts": fit.attempts, "build_time_s": fit.build_time_s, "solve_time_s": fit.solve_time_s,
                       "objective": fit.objective, "reasons": list(fit.reasons), "checks": dict(fit.checks),
                       "bound_determined": dict(fit.bound_determined), "stiffness_text": fit.stiffness_text(),
                       "bound_sensitivity": dict(fit.bound_sensitivity),
                       "start_objectives": dict(fit.start_objectives),
                       "relaxations": jsonable(fit.relaxations)},  # with the relax option: each re-solve
            "arrays": arrays,
            "notes": list(fit.notes),
        }
        if not fit.success:
            out["failure"] = f"{fit.status} ({fit.solver_status}): " + ("; ".join(fit.reasons) or "not successful")
        # where the task's time went (bench_study.py splits a study's fit time with it) and the worker's memory
        out["solver"]["timings_s"] = {"average": t_avg, "build": fit.build_time_s, **fit.timings_s,
                                      "output": time.perf_counter() - t_fit, "cpu": time.process_time() - cpu0}
        out["solver"]["worker_peak_rss_mb"] = _peak_rss_mb()
        return out

    run.__doc__ = (f"Template fit {model} / {stiffness} stiffness (Kelly & Wensing 2024); options = cycle options "
                   "+ FitOptions.")
    return run


def _peak_rss_mb() -> float:
    """Peak resident memory of this process [MB] (``ru_maxrss``: kB on Linux, bytes on macOS); NaN elsewhere."""
    try:
        import resource
        import sys
    except ImportError:  # pragma: no cover - Windows
        return float("nan")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024 if sys.platform == "darwin" else 1024)


def fit_options(options: Mapping[str, Any]) -> Any:
    """The :class:`~gaitmodels.models.templates.fit.FitOptions` of a fit task's options (the non-cycle entries).

    Values from a CLI ``--option`` or a JSON document are converted to the field's type: integers for the
    ``int`` fields (``max_iter=3``; a non-integral number is an error), floats, strings, and ``ipopt_options`` from
    a list of ``[name, value]`` pairs or a ``{name: value}`` mapping to the hashable tuple of pairs the solver
    cache needs. Raises InvalidParameterError naming the option on a value that does not convert.
    """
    from dataclasses import fields

    from gaitmodels.models.templates.fit import FitOptions

    kinds = {f.name: type(getattr(FitOptions(), f.name)) for f in fields(FitOptions)}
    vals: dict[str, Any] = {}
    for k, v in options.items():
        if k in CYCLE_DEFAULTS:
            continue
        kind = kinds.get(k)
        try:
            if v is None:  # the protocol's value
                vals[k] = None
            elif kind is bool:
                text = str(v).strip().lower()
                if text not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(f"{v!r} is not true or false")
                vals[k] = text in ("true", "1", "yes")
            elif k == "ipopt_options":
                pairs = v.items() if isinstance(v, Mapping) else v
                vals[k] = tuple((str(name), val) for name, val in pairs)
            elif kind is int:
                if isinstance(v, bool) or float(v) != int(float(v)):
                    raise ValueError(f"{v!r} is not an integer")
                vals[k] = int(float(v))
            elif kind is float:
                vals[k] = float(v)
            elif kind is str:
                vals[k] = str(v)
            elif kind is tuple:  # relax: "k_floor,zdot" or a list of names
                vals[k] = tuple(n.strip() for n in v.split(",") if n.strip()) if isinstance(v, str) else tuple(v)
            else:
                vals[k] = v
        except (TypeError, ValueError) as exc:
            raise InvalidParameterError(f"template-fit option {k}={v!r}: expected {getattr(kind, '__name__', kind)}"
                                        f" ({exc})") from None
    return FitOptions(**vals)


def _normalise_fit(options: dict[str, Any]) -> dict[str, Any]:
    """Check the fit options at definition time and store them converted and resolved (``3.0`` and ``3`` give one
    key; a value left to the protocol is stored as the protocol's value, the event smoothing included)."""
    from gaitmodels.models.templates.fit import PROTOCOL_EVENT_SMOOTHING_S

    fit = fit_options(options)
    cycle = {k: v for k, v in options.items() if k in CYCLE_DEFAULTS}
    if cycle.get("event_smoothing_s") is None:
        cycle["event_smoothing_s"] = PROTOCOL_EVENT_SMOOTHING_S[fit.protocol]
    return cycle | asdict(fit)


def _register_fits() -> None:
    try:
        from gaitmodels.models.templates.fit import FitOptions
    except ImportError:  # the template fit is not available in this installation
        return
    from dataclasses import fields

    defaults = CYCLE_DEFAULTS | {f.name: f.default for f in fields(FitOptions)}  # None: the protocol decides
    for name, (model, stiffness, label) in FIT_VARIANTS.items():
        register_analysis(name, defaults=defaults, description=f"{label} template fit (Kelly & Wensing 2024)",
                          version="5", variant=label, normalise=_normalise_fit)(_fit_analysis(model, stiffness))


_register_fits()

#: Run by default: every built-in analysis.
DEFAULT_ANALYSES: tuple[str, ...] = tuple(REGISTRY)
