"""The public Python API: one recording through the three models in a few calls (re-exported by :mod:`gaitmodels`).

>>> import gaitmodels as gm
>>> trial = gm.read_trial("subject01_walk1.trc", mass_kg=72.6, leg_length_m=1.067)  # doctest: +SKIP
>>> cycle = gm.average_cycle(trial)                                                   # doctest: +SKIP
>>> fits = gm.fit_templates(cycle)                      # Kelly & Wensing 2024         # doctest: +SKIP
>>> knee_hip = gm.vertical_stiffness(cycle)             # Zhao et al. 2023             # doctest: +SKIP
>>> rolling = gm.roll_factor(cycle)                     # Xiang et al. 2023            # doctest: +SKIP

Every function here is a thin, documented entry to the layer that does the work (:mod:`gaitmodels.io`,
:mod:`gaitmodels.gait`, :mod:`gaitmodels.models`); the command-line tool calls the same functions, so a number is
the same whichever way it is asked for.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from gaitmodels.errors import InvalidParameterError, MissingDataError
from gaitmodels.gait.averaging import AverageCycle
from gaitmodels.gait.cycles import CycleOptions, GaitEvents
from gaitmodels.models.templates.fit import FitOptions, TemplateFits, protocol_cycle_options
from gaitmodels.trial import Sex, Trial

__all__ = ["read_trial", "detect_gait_events", "average_cycle", "fit_templates", "universal_stiffness",
           "vertical_stiffness", "roll_factor", "rocker_model", "analyse"]  # fmt: skip


def read_trial(
    path: str | Path,
    *,
    mass_kg: float | None = None,
    leg_length_m: float | None = None,
    height_m: float | None = None,
    sex: Sex | None = None,
    foot_length_m: float | None = None,
    forces: str | Path | None = None,
    aliases: Mapping[str, Iterable[str]] | None = None,
    subjects_table: str | Path | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    **reader_options: Any,
) -> Trial:
    """Read a walking recording into a lab-frame, SI :class:`~gaitmodels.trial.Trial`.

    Parameters
    ----------
    path : str or Path
        The markers file, the forces file of a pair, a C3D, or a lone force file (WBDS, TRC/MOT, C3D, BMC
        ``.forces``, vertical-GRF CSV); a partner file is found by the naming convention.
    mass_kg, leg_length_m, height_m, sex, foot_length_m : optional
        The subject's values (kg, m); they override the file and the subjects table, and are checked against
        human ranges.
    forces : str or Path, optional
        The forces file to pair with ``path``.
    aliases : mapping, optional
        The lab's own marker names per canonical name, e.g. ``{"RASI": ["Hip_R_Front"]}``.
    subjects_table : str or Path, optional
        A subjects CSV (or the WBDS ``WBDSinfo``); the row whose key prefixes the trial name is attached.
    start_s, end_s : float, optional
        Keep only this part of the recording (the file's own time, s): a standing start, a turn.
    **reader_options
        ``vertical_axis``, ``units``, ``forward``, ``mirror`` of :func:`gaitmodels.io.read_trial`.

    Returns
    -------
    Trial

    Examples
    --------
    >>> trial = gm.read_trial("WBDS01walkT05mkr.txt", subjects_table="WBDSinfo.csv")  # doctest: +SKIP
    """
    from gaitmodels.io import read_trial as _read

    trial = _read(path, forces=forces, aliases=aliases, subjects_table=subjects_table, **reader_options)
    if start_s is not None or end_s is not None:
        trial = trial.cropped(start_s, end_s)
    given = {"mass_kg": mass_kg, "leg_length_m": leg_length_m, "height_m": height_m, "sex": sex,
             "foot_length_m": foot_length_m}
    given = {k: v for k, v in given.items() if v is not None}
    if not given:
        return trial
    sources = dict(trial.subject.sources) | {k: "given" for k in given}
    return trial.with_subject(replace(trial.subject, **given, sources=sources))


def _cycle_options(protocol: str, options: CycleOptions | None) -> CycleOptions:
    cycle = protocol_cycle_options(protocol)  # checks the protocol even when options are given
    return cycle if options is None else options


def detect_gait_events(trial: Trial, *, protocol: str = "gaitmodels",
                       options: CycleOptions | None = None) -> GaitEvents:
    """Footfalls (force or kinematic), per-foot force, gait cycles and steady-state windows of a trial.

    Parameters
    ----------
    trial : Trial
    protocol : {"gaitmodels", "kelly2024"}
        kelly2024 smooths the vertical force before the 1% body-weight events as the authors' code does.
    options : CycleOptions, optional
        Full control of the event and window options (overrides ``protocol``).

    Examples
    --------
    >>> events = gm.detect_gait_events(trial)  # doctest: +SKIP
    >>> [w.n_cycles for w in events.windows]   # doctest: +SKIP
    """
    from gaitmodels.gait.cycles import detect_gait_events as _detect

    return _detect(trial, _cycle_options(protocol, options))


def average_cycle(trial: Trial, *, protocol: str = "gaitmodels", options: CycleOptions | None = None,
                  events: GaitEvents | None = None, **kwargs: Any) -> AverageCycle:
    """The averaged gait cycle of one steady window (mean ± SD of CoM and per-foot GRF, Fourier fits).

    Parameters
    ----------
    trial : Trial
    protocol : {"gaitmodels", "kelly2024"}
        As :func:`detect_gait_events`; use the protocol of the template fit that will read the cycle.
    options : CycleOptions, optional
    events : GaitEvents, optional
        Events already detected (else detected here).
    **kwargs
        ``window``, ``com`` ("auto", "pelvis", "grf"), ``belt_speed_m_s``, ``required_cycles`` … of
        :func:`gaitmodels.gait.averaging.average_cycle`.

    Examples
    --------
    >>> cycle = gm.average_cycle(trial)          # doctest: +SKIP
    >>> cycle.duration_s, cycle.phase_durations_s  # doctest: +SKIP
    """
    from gaitmodels.gait.averaging import average_cycle as _average

    return _average(trial, options=_cycle_options(protocol, options), events=events, **kwargs)


def fit_templates(
    cycle: AverageCycle,
    *,
    models: Sequence[str] = ("bslip", "vpp"),
    stiffness: Sequence[str] = ("constant", "varying"),
    options: FitOptions | None = None,
    protocol: str | None = None,
) -> TemplateFits:
    """Fit the Kelly & Wensing 2024 templates (B-SLIP, VPP; constant, varying stiffness) to an averaged cycle.

    Parameters
    ----------
    cycle : AverageCycle
        With the subject's mass and leg length known.
    models, stiffness : sequences of {"bslip", "vpp"} and {"constant", "varying"}
    options : FitOptions, optional
        Protocol, bounds and solver settings (docs/methods.md, "Fit protocols").
    protocol : {"gaitmodels", "kelly2024"}, optional
        Shorthand for ``FitOptions(protocol=...)``; average the cycle with the same protocol.

    Returns
    -------
    TemplateFits
        A sequence of :class:`~gaitmodels.models.templates.fit.TemplateFit`, one per (model, stiffness), also
        indexed by label (``fits["VPP (V)"]``). Each is the best optimum of its multi-start (the protocol's guess, a
        small design and the twin variant's solution: ``n_starts``, ``n_distinct_optima``, ``guess_gap``), the same
        numbers as a fit of that variant alone; ``status`` is "converged", "converged_at_bounds"
        (``bounds_active``, ``bound_determined``), "failed_checks" or "solver_failed".

    Examples
    --------
    >>> for fit in gm.fit_templates(cycle):                              # doctest: +SKIP
    ...     print(fit.label, fit.status, round(fit.eps_com, 4), fit.stiffness_range_kn_per_m())
    """
    from gaitmodels.models.templates.fit import FitTarget, fit_variants

    if options is None:
        options = FitOptions(protocol=protocol or "gaitmodels")
    elif protocol is not None and protocol != options.protocol:
        raise InvalidParameterError(f"protocol={protocol!r} contradicts options.protocol={options.protocol!r}")
    return fit_variants(FitTarget.from_average_cycle(cycle), tuple(models), tuple(stiffness), options)


def universal_stiffness(*, mass_kg: float, leg_length_m: float, cadence_steps_per_min: float, sex: Sex = "male",
                        **kwargs: Any) -> Any:
    """Knee and hip vertical stiffness over the gait cycle from the Zhao et al. 2023 universal equations.

    Parameters
    ----------
    mass_kg, leg_length_m : float
        Body mass [kg] and leg length [m].
    cadence_steps_per_min : float
        Steps per minute (stride frequency = cadence / 120).
    sex : {"male", "female"}
        Segment masses (de Leva 1996).
    **kwargs
        ``paper_literal``, ``table`` (a cohort's coefficients), ``n_points`` … of
        :func:`gaitmodels.models.mass_spring.universal_stiffness_profile`.

    Returns
    -------
    StiffnessProfile

    Examples
    --------
    >>> profile = gm.universal_stiffness(mass_kg=70, leg_length_m=0.9, cadence_steps_per_min=108)
    >>> round(float(profile.summary("knee", "left").median))  # doctest: +SKIP
    """
    from gaitmodels.models.mass_spring import stride_frequency_from_cadence, universal_stiffness_profile

    return universal_stiffness_profile(mass_kg, leg_length_m, stride_frequency_from_cadence(cadence_steps_per_min),
                                       sex=sex, **kwargs)


def vertical_stiffness(cycle: AverageCycle, **kwargs: Any) -> Any:
    """The subject's own knee and hip vertical stiffness (Zhao et al. 2023) from an averaged cycle.

    Uses the cycle's events and window; the cycle must come from a trial with joint and pelvis markers and per-foot
    force. A cycle averaged with another CoM than the pelvis markers is re-averaged with them (the model's pelvis
    is the marker pelvis), on the same events and window.

    Parameters
    ----------
    cycle : AverageCycle
    **kwargs
        ``n_harmonics``, ``shank_com``, ``paper_literal``, ``sex``, ``leg_length_m`` … of
        :func:`gaitmodels.models.mass_spring.recording.recording_stiffness`.

    Returns
    -------
    RecordingStiffness
        Subject and universal profiles, harmonic fits, the pelvis validation.

    Examples
    --------
    >>> result = gm.vertical_stiffness(cycle)          # doctest: +SKIP
    >>> result.validation["subject"].e_pp              # doctest: +SKIP
    """
    from gaitmodels.models.mass_spring.recording import recording_stiffness

    return recording_stiffness(_trial_of(cycle), cycle=cycle, **kwargs)


def roll_factor(cycle: AverageCycle, **kwargs: Any) -> Any:
    """Step-by-step roll factor, walking styles and the model's gait parameters (Xiang et al. 2023).

    Parameters
    ----------
    cycle : AverageCycle
        Its events give the heel strikes (every step of the trial), its treadmill decision and belt speed the belt
        frame, its hip-marker heights the leg length when the subject's is unknown.
    **kwargs
        ``foot_length_m``, ``static`` (a standing trial), ``double_support_fraction`` of
        :func:`gaitmodels.models.rocker.recording.analyse_recording`.

    Returns
    -------
    RecordingAnalysis

    Examples
    --------
    >>> rolling = gm.roll_factor(cycle, foot_length_m=0.26)  # doctest: +SKIP
    >>> rolling.median_roll_factor                           # doctest: +SKIP
    """
    from gaitmodels.models.rocker.recording import analyse_recording

    return analyse_recording(_trial_of(cycle), cycle=cycle, **kwargs)


def rocker_model(*, foot_length_m: float, leg_length_m: float, step_length_m: float | None = None,
                 roll_factor: float | None = None, **kwargs: Any) -> Any:
    """The arced-foot inverted pendulum of Xiang et al. 2023 for given lengths: ρ and the gait it predicts.

    Parameters
    ----------
    foot_length_m, leg_length_m : float
        Foot length f and leg length L [m].
    step_length_m : float, optional
        One step S_l [m]; ρ = S_l/(S_l − f) (eq. 2). Give this or ``roll_factor``.
    roll_factor : float, optional
        ρ directly.
    **kwargs
        ``double_support_fraction``, ``dynamics`` ("printed" or "exact") of :func:`gaitmodels.models.rocker.predict`.

    Returns
    -------
    RollFactorPrediction
        Step length, cadence, speed and CoM excursion predicted for ρ.

    Examples
    --------
    >>> pred = gm.rocker_model(step_length_m=0.7, foot_length_m=0.25, leg_length_m=0.9)
    >>> round(float(pred.roll_factor), 4)
    1.5556
    """
    from gaitmodels.models import rocker

    if (step_length_m is None) == (roll_factor is None):
        raise InvalidParameterError("give exactly one of step_length_m and roll_factor")
    rho = rocker.roll_factor(step_length_m, foot_length_m) if roll_factor is None else roll_factor
    return rocker.predict(rho, foot_length_m, leg_length_m, **kwargs)


def analyse(trial: Trial, *, protocol: str = "gaitmodels", bootstrap: int = 0, seed: int = 0,
            **kwargs: Any) -> Any:
    """One recording through the three models on one averaged cycle, side by side (``gaitmodels analyse``).

    Parameters
    ----------
    trial : Trial
        With the subject's mass (the leg length is the subject's, else from the markers).
    protocol : {"gaitmodels", "kelly2024"}
        The template-fit protocol.
    bootstrap, seed : int
        Resamples of the cycles for 95% intervals of the fits' parameters and of the median ρ (0 = none).
    **kwargs
        ``fit_options``, ``foot_length_m``, ``static``, ``progress`` of :func:`gaitmodels.report.recording.analyse`.

    Returns
    -------
    RecordingReport
        ``cycle``, ``fits``, ``universal``, ``subject``, ``rolling`` (None where a model could not run, with the
        reason in ``skipped``); ``plot()`` draws the three side by side;
        :func:`gaitmodels.report.recording.write_report` writes the HTML page, ``summary.json``, tables, figures and
        exports.

    Examples
    --------
    >>> report = gm.analyse(trial, bootstrap=20)   # doctest: +SKIP
    >>> report.skipped, report.to_dict()["templates"]["VPP (V)"]["rest_length_m_ci95"]  # doctest: +SKIP
    """
    from gaitmodels.report.recording import analyse as _analyse

    return _analyse(trial, protocol=protocol, bootstrap=bootstrap, seed=seed, **kwargs)


def _trial_of(cycle: AverageCycle) -> Trial:
    if cycle.trial is None:
        raise MissingDataError(f"{cycle.source}: this averaged cycle carries no trial (it was not made by "
                               "gaitmodels.average_cycle); average the recording with gm.average_cycle(trial)")
    return cycle.trial
