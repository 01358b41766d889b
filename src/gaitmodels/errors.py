"""One exception family for gaitmodels.

Every message names the file or trial, what is wrong and what to do about it. The CLI prints the message and exits
non-zero without a traceback for any :class:`GaitModelsError`.
"""

from __future__ import annotations


class GaitModelsError(Exception):
    """Base class of every error gaitmodels raises on purpose."""


class DataFormatError(GaitModelsError):
    """A file cannot be read: unknown format, truncated, wrong delimiter, missing header field, bad number."""


class UnitsError(DataFormatError):
    """Values whose size cannot be right for the stated units or axes (e.g. a pelvis 900 m above the floor)."""


class MissingDataError(GaitModelsError):
    """A required signal, marker or subject field (mass, leg length, ...) is absent."""


class InsufficientDataError(GaitModelsError):
    """The data are readable but too short or too sparse for the analysis (too few cycles, a gap too long)."""


class InvalidParameterError(GaitModelsError, ValueError):
    """A user-supplied number or option is outside its valid range."""


class FitFailedError(GaitModelsError):
    """An optimisation did not produce an acceptable solution."""


class DownloadError(GaitModelsError):
    """A data-set download failed (network, size or checksum mismatch, unsafe archive)."""


class OutputError(GaitModelsError):
    """An output folder, file or the study database cannot be written: a file in the way, a missing or read-only
    folder, no permission, a full disk. The message names the path, the cause and the fix."""


class RunningError(InsufficientDataError):
    """The recording is of running (flight phases between the stances), which no walking model describes; the
    message gives the evidence (:mod:`gaitmodels.gait.gait_type`). ``gait`` holds the
    :class:`~gaitmodels.gait.gait_type.GaitType`."""

    def __init__(self, message: str, gait: object = None) -> None:
        super().__init__(message)
        self.gait = gait
