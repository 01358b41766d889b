"""gaitmodels: template-model insight from real walking recordings.

Data flow: :mod:`gaitmodels.io` (readers → :class:`~gaitmodels.trial.Trial`) → :mod:`gaitmodels.gait` (events,
cycles, averaged cycle, Fourier fits) → :mod:`gaitmodels.models` → metrics → study/report → :mod:`gaitmodels.cli`.
"""

from gaitmodels.constants import G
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

__version__ = "0.1.0"

__all__ = [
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
