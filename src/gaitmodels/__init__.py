"""gaitmodels: template-model insight from real walking recordings.

The pipeline, one recording through the three models (SI units throughout; :mod:`gaitmodels.api`)::

    import gaitmodels as gm
    trial = gm.read_trial("subject01_walk1.trc", mass_kg=72.6, leg_length_m=1.067)   # readers → Trial
    events = gm.detect_gait_events(trial)                    # footfalls, cycles, steady windows
    cycle = gm.average_cycle(trial, events=events)           # mean ± SD cycle, Fourier fits
    fits = gm.fit_templates(cycle)                           # Kelly & Wensing 2024: B-SLIP / VPP, C / V
    knee_hip = gm.vertical_stiffness(cycle)                  # Zhao et al. 2023, the subject's own signals
    profile = gm.universal_stiffness(mass_kg=72.6, leg_length_m=1.067, cadence_steps_per_min=98)
    rolling = gm.roll_factor(cycle)                          # Xiang et al. 2023, step by step
    pendulum = gm.rocker_model(step_length_m=0.7, foot_length_m=0.25, leg_length_m=0.9)
    report = gm.analyse(trial)                               # all three on one cycle; report.plot(), .to_dict()

Every result has ``to_dict()``, ``to_dataframe()`` and ``plot(ax=None)``.

Functions: read_trial, detect_gait_events, average_cycle, fit_templates, universal_stiffness, vertical_stiffness,
roll_factor, rocker_model, analyse (each with numpydoc and an example: ``help(gm.fit_templates)``). Data: Trial,
Subject, Markers, ForcePlate; options: FitOptions. Layers (docs/ARCHITECTURE.md): :mod:`gaitmodels.io` →
:mod:`gaitmodels.gait` → :mod:`gaitmodels.models` → :mod:`gaitmodels.study` → :mod:`gaitmodels.report` →
:mod:`gaitmodels.cli`.
"""

from typing import Any

from gaitmodels.constants import VERSION, G
from gaitmodels.errors import (
    DataFormatError,
    FitFailedError,
    GaitModelsError,
    InsufficientDataError,
    InvalidParameterError,
    MissingDataError,
    UnitsError,
)
from gaitmodels.trial import ForcePlate, Markers, Subject, Trial

__version__ = VERSION

#: The public functions, loaded on first use (``import gaitmodels`` stays light: no CasADi until a fit is asked for).
_API = ("read_trial", "detect_gait_events", "average_cycle", "fit_templates", "universal_stiffness",
        "vertical_stiffness", "roll_factor", "rocker_model", "analyse")

__all__ = [
    *_API,
    "FitOptions",
    "G",
    "DataFormatError",
    "FitFailedError",
    "ForcePlate",
    "GaitModelsError",
    "InsufficientDataError",
    "InvalidParameterError",
    "Markers",
    "MissingDataError",
    "Subject",
    "Trial",
    "UnitsError",
    "__version__",
]


def __getattr__(name: str) -> Any:
    if name in _API:
        from gaitmodels import api

        return getattr(api, name)
    if name == "FitOptions":
        from gaitmodels.models.templates.fit import FitOptions

        return FitOptions
    raise AttributeError(f"module 'gaitmodels' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
