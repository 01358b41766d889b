"""Per-trial analyses a study can run: a registry of ``analysis(trial, options) -> dict``.

An analysis is a function of a loaded :class:`~gaitmodels.trial.Trial` and its resolved options (the registered
defaults updated by the study's overrides). It returns a dict whose plain entries are **scalar metrics** (floats,
stored in the ``metrics`` table) plus optional reserved entries:

* ``"arrays"``: ``{name: ndarray}`` trajectories (stored as one compressed ``.npz`` blob per task);
* ``"solver"``: ``{name: value}`` solver statistics (status, iterations, times; stored as JSON);
* ``"failure"``: a reason string when the analysis ran but did not succeed (a fit that did not converge or failed a
  check); the task is then recorded as *failed* with its metrics and solver status kept.

Raising a data error (:class:`~gaitmodels.errors.DataFormatError`, MissingDataError, InsufficientDataError) records
the task as *unprocessable* with the message; FitFailedError or any other exception as *failed*.

Built-in analyses (defaults documented in each function):

=================  ===========================================================================================
``cycles``         averaged gait cycle (durations, phases, duty factor, speed, CoM range) + CoM/GRF arrays
``stiffness``      Zhao et al. 2023 universal knee/hip stiffness for the subject's mass, leg length and the
                   measured stride frequency (median and Perry-window medians per joint and leg)
``rollfactor``     Xiang et al. 2023 roll factor ρ from the measured step length and the foot length
``fit-bslip-c``    Kelly & Wensing 2024 template fits of the averaged cycle: B-SLIP / VPP with constant (C) or
``fit-bslip-v``    varying (V) leg stiffness; metrics ε_C, ε_G, ε_tp (SPEC_NOTES §3.3 item 11), stiffness range,
``fit-vpp-c``      objective; solver status/iterations/attempts/times; trajectories (CoM, k(t), GRF). Each
``fit-vpp-v``      variant is fitted independently (no warm start), so a result never depends on which other
                   tasks ran in the same worker.
=================  ===========================================================================================

Per-worker caches: the averaged cycle of a trial is computed once per worker process and shared by that trial's
analyses (:func:`average_cycle_cached`); the template solvers are built once per process and configuration by
:mod:`gaitmodels.models.templates.fit` and reused for every later fit.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from gaitmodels.errors import InvalidParameterError, MissingDataError
from gaitmodels.trial import Trial

__all__ = ["Analysis", "REGISTRY", "DEFAULT_ANALYSES", "FIT_VARIANTS", "register_analysis", "get_analysis",
           "resolve_options", "average_cycle_cached"]  # fmt: skip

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


REGISTRY: dict[str, Analysis] = {}


def register_analysis(
    name: str, *, defaults: Mapping[str, Any] | None = None, description: str = "", version: str = "1",
    variant: str | None = None,
) -> Callable[[AnalysisFunc], AnalysisFunc]:
    """Decorator registering ``func(trial, options) -> dict`` as analysis ``name`` (see the module docstring).

    The analysis must be importable in the worker processes (define it in a module, not in ``__main__``).
    """

    def deco(func: AnalysisFunc) -> AnalysisFunc:
        REGISTRY[name] = Analysis(name, func, dict(defaults or {}), description or (func.__doc__ or "").strip(),
                                  version, variant)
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
    return dict(a.defaults) | overrides


# --- shared preparation: the averaged cycle, cached per worker ----------------------------------------------------
CYCLE_DEFAULTS: dict[str, Any] = {"min_cycles": 12, "window_rel_tol": 0.05, "com": "auto", "window": None,
                                  "required_cycles": 1}  # fmt: skip
_CACHE: OrderedDict[tuple[int, str], tuple[Trial, Any]] = OrderedDict()
_CACHE_SIZE = 4
_CACHE_LOCK = threading.Lock()


def average_cycle_cached(trial: Trial, options: Mapping[str, Any]) -> Any:
    """:func:`~gaitmodels.gait.averaging.average_cycle` with the cycle options of ``options``, computed once per
    (trial object, cycle options) in this process; a data error is cached and raised again."""
    import json

    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.gait.cycles import CycleOptions

    cyc = {k: options.get(k, v) for k, v in CYCLE_DEFAULTS.items()}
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
        value = average_cycle(trial, options=CycleOptions(min_cycles=int(cyc["min_cycles"]),
                                                          window_rel_tol=float(cyc["window_rel_tol"])),
                              window=cyc["window"], com=cyc["com"], required_cycles=int(cyc["required_cycles"]))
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


@register_analysis("stiffness", defaults=CYCLE_DEFAULTS | {"sex": None, "n_points": 1000},
                   description="Zhao 2023 universal knee/hip stiffness at the measured stride frequency")
def stiffness_analysis(trial: Trial, options: Mapping[str, Any]) -> dict[str, Any]:
    """Universal-equation stiffness (Zhao et al. 2023, Table 1) for the subject's mass and leg length and the
    measured stride frequency 1/T. ``sex`` None = the subject's, else "male" (the paper's Table 1 subject; the
    choice is stored as the metric ``sex_male``)."""
    from gaitmodels.models.mass_spring import universal_stiffness_profile

    s = trial.subject
    if s.mass_kg is None or s.leg_length_m is None:
        raise MissingDataError(f"{trial.source}: the stiffness model needs the subject's mass and leg length")
    avg = average_cycle_cached(trial, options)
    sex = options["sex"] or s.sex or "male"
    prof = universal_stiffness_profile(s.mass_kg, s.leg_length_m, 1.0 / avg.duration_s, sex=sex,
                                       n_points=int(options["n_points"]))
    out: dict[str, Any] = {"stride_frequency_hz": 1.0 / avg.duration_s, "sex_male": float(sex == "male")}
    for joint, sides in prof.summary().items():
        for side, summ in sides.items():
            for window, value in asdict(summ).items():
                out[f"{joint}_{side}_{window}_n_per_m"] = float(value)
    out["arrays"] = {"cycle_fraction": prof.cycle_fraction,
                     **{f"{j}_{sd}_n_per_m": np.ma.filled(prof.stiffness(j, sd).astype(float), np.nan)
                        for j in ("knee", "hip") for sd in ("left", "right")}}  # fmt: skip
    return out


@register_analysis("rollfactor", defaults=CYCLE_DEFAULTS | {"dynamics": "printed"},
                   description="Xiang 2023 roll factor from the measured step length and the foot length")
def rollfactor_analysis(trial: Trial, options: Mapping[str, Any]) -> dict[str, Any]:
    """ρ = S_l/(S_l − f) (Xiang et al. 2023 eq. 2) with S_l = speed × cycle time / 2 (the mean step length in the
    belt frame) and the subject's foot length; model cadence and speed for that ρ (eqs. 9–10, ``dynamics``
    "printed" (2 − ρ) or "exact" (1/ρ))."""
    from gaitmodels.models import rocker

    s = trial.subject
    if s.foot_length_m is None or s.leg_length_m is None:
        raise MissingDataError(f"{trial.source}: the roll-factor model needs the foot length and leg length "
                               "(subjects table columns foot_length_m, leg_m)")
    avg = average_cycle_cached(trial, options)
    step = avg.speed_m_s * avg.duration_s / 2
    rho = float(rocker.roll_factor(step, s.foot_length_m, invalid="nan"))
    pred = rocker.predict(rho, s.foot_length_m, s.leg_length_m, dynamics=options["dynamics"], invalid="nan")
    return {"step_length_m": step, "roll_factor": rho, "measured_cadence_steps_per_min": 120.0 / avg.duration_s,
            "model_cadence_steps_per_min": float(pred.cadence_steps_per_min), "model_speed_m_s": float(pred.speed_m_s),
            "com_excursion_m": float(pred.com_excursion_m)}


#: analysis name → (model, stiffness, variant label of the paper)
FIT_VARIANTS = {
    "fit-bslip-c": ("bslip", "constant", "B-SLIP (C)"),
    "fit-bslip-v": ("bslip", "varying", "B-SLIP (V)"),
    "fit-vpp-c": ("vpp", "constant", "VPP (C)"),
    "fit-vpp-v": ("vpp", "varying", "VPP (V)"),
}


def _fit_analysis(model: str, stiffness: str) -> AnalysisFunc:
    def run(trial: Trial, options: Mapping[str, Any]) -> dict[str, Any]:
        from gaitmodels.models.templates.fit import FitOptions, FitTarget, fit_template

        avg = average_cycle_cached(trial, options)
        target = FitTarget.from_average_cycle(avg)
        fit_opts = FitOptions(**{k: v for k, v in options.items() if k not in CYCLE_DEFAULTS})
        fit = fit_template(target, model, stiffness, fit_opts)
        k_min, k_max = fit.stiffness_range_kn_per_m()
        arrays = {"time_s": fit.time_s, "phase_index": fit.phase_index, "com_m": fit.com, "human_com_m": fit.human_com,
                  "stiffness_kn_per_m": fit.stiffness_kn_per_m, "grf_z_n": fit.grf_z}  # fmt: skip
        if fit.trunk_angle_rad is not None:
            arrays["trunk_angle_rad"] = fit.trunk_angle_rad
        out: dict[str, Any] = {
            "eps_com": fit.eps_com, "eps_grf": fit.eps_grf, "eps_timing_s": fit.eps_timing_s, "objective": fit.objective,
            "stiffness_min_kn_per_m": k_min, "stiffness_max_kn_per_m": k_max, "rest_length_m": fit.rest_length_m,
            "touchdown_angle_a_deg": float(np.rad2deg(fit.touchdown_angles_rad[0])),
            "resim_max_deviation_m": fit.resim_max_deviation_m,
            "solver": {"status": fit.status, "success": fit.success, "iterations": fit.iterations,
                       "attempts": fit.attempts, "build_time_s": fit.build_time_s, "solve_time_s": fit.solve_time_s,
                       "objective": fit.objective, "reasons": list(fit.reasons), "checks": dict(fit.checks)},
            "arrays": arrays,
        }
        if not fit.success:
            out["failure"] = f"{fit.status}: " + ("; ".join(fit.reasons) or "not successful")
        return out

    run.__doc__ = f"Template fit {model} / {stiffness} stiffness (Kelly & Wensing 2024); options = cycle options + FitOptions."
    return run


def _register_fits() -> None:
    try:
        from gaitmodels.models.templates.fit import FitOptions
    except ImportError:  # the template fit is not available in this installation
        return
    defaults = CYCLE_DEFAULTS | asdict(FitOptions())
    for name, (model, stiffness, label) in FIT_VARIANTS.items():
        register_analysis(name, defaults=defaults, description=f"{label} template fit (Kelly & Wensing 2024)",
                          variant=label)(_fit_analysis(model, stiffness))


_register_fits()

#: Run by default: every built-in analysis.
DEFAULT_ANALYSES: tuple[str, ...] = tuple(REGISTRY)
