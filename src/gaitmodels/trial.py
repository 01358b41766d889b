"""The one data container every reader returns: :class:`Trial`.

Conventions (SI inside, lab frame x forward = walking direction, y lateral = z × x (to the left), z up):

* marker positions in metres, ``(n, 3)`` arrays, NaN where a marker is missing;
* forces in newtons and the centre of pressure (COP) in metres, in the same lab frame; the COP is NaN where a plate
  is unloaded; the free moment about the vertical axis in N·m;
* every time-varying signal carries its own time vector in seconds (never a sample index).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Literal

import numpy as np

from gaitmodels._repr import short_repr

Side = Literal["left", "right"]
Sex = Literal["male", "female"]


def _frozen_array(a: np.ndarray | None) -> np.ndarray | None:
    if a is None:
        return None
    a = np.asarray(a, dtype=float)
    a.setflags(write=False)
    return a


#: Plausible human values of the :class:`Subject` fields (SI): (low, high, unit). Outside them the value is almost
#: certainly in another unit (mm, cm, g) and is refused.
HUMAN_RANGES: dict[str, tuple[float, float, str]] = {
    "mass_kg": (5.0, 400.0, "kg"), "leg_length_m": (0.3, 1.5, "m"), "height_m": (0.5, 2.6, "m"),
    "foot_length_m": (0.08, 0.4, "m"),
}


@dataclass(frozen=True)
class Subject:
    """Anthropometrics, whichever are known (``None`` = unknown; never guessed silently).

    Attributes
    ----------
    mass_kg, leg_length_m, height_m, foot_length_m : float or None
        Body mass [kg], leg length [m] (greater trochanter or ASIS to floor), body height [m], foot length [m].
    sex : {"male", "female"} or None
    subject_id : str or None
    sources : Mapping[str, str]
        Where each known value came from, e.g. ``{"mass_kg": "subjects CSV WBDSinfo.csv"}`` or
        ``{"mass_kg": "estimated from mean vertical GRF"}``.
    """

    mass_kg: float | None = None
    leg_length_m: float | None = None
    height_m: float | None = None
    sex: Sex | None = None
    foot_length_m: float | None = None
    subject_id: str | None = None
    sources: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from gaitmodels.errors import InvalidParameterError, UnitsError

        for name, (lo, hi, unit) in HUMAN_RANGES.items():
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise InvalidParameterError(f"Subject {name} must be a number of {unit}, got {value!r}")
            if not (np.isfinite(value) and value > 0):
                raise InvalidParameterError(f"Subject {name} must be a positive number of {unit}, got {value!r}")
            if not lo <= value <= hi:
                raise UnitsError(f"Subject {name} = {value:g} {unit} is outside the human range {lo:g}–{hi:g} "
                                 f"{unit}; give it in {unit}")
            object.__setattr__(self, name, float(value))
        if self.sex is not None and self.sex not in ("male", "female"):
            raise InvalidParameterError(f"Subject sex must be 'male', 'female' or None, got {self.sex!r}")
        object.__setattr__(self, "sources", MappingProxyType(dict(self.sources)))

    @property
    def weight_n(self) -> float | None:
        """Body weight m·g [N], or None when the mass is unknown."""
        from gaitmodels.constants import G

        return None if self.mass_kg is None else self.mass_kg * G


@dataclass(frozen=True)
class Markers:
    """Marker trajectories on one time base.

    Attributes
    ----------
    time : (n,) array, s
    positions : Mapping[str, (n, 3) array], m, lab frame; names as in the source file.
    rate_hz : float
    """

    __repr__ = short_repr

    time: np.ndarray
    positions: Mapping[str, np.ndarray]
    rate_hz: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _frozen_array(self.time))
        object.__setattr__(
            self, "positions", MappingProxyType({k: _frozen_array(v) for k, v in self.positions.items()})
        )

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.positions)

    def __len__(self) -> int:
        return int(self.time.shape[0])


@dataclass(frozen=True)
class ForcePlate:
    """One force plate or treadmill belt.

    Attributes
    ----------
    name : str
        Label in the source (``"plate 1"``, ``"ground_force_2"``, ...).
    time : (n,) array, s
    force : (n, 3) array, N, lab frame: force of the ground on the body (vertical component positive in stance).
    cop : (n, 3) array, m, NaN where unloaded or not given.
    free_moment : (n,) array, N·m about the vertical axis, or None when the source gives none.
    rate_hz : float
    foot : {"left", "right"} or None
        Set when the source states which foot the signal belongs to (per-foot files); None for a plate that any foot
        may step on (assignment then happens in :mod:`gaitmodels.gait.events`).
    """

    __repr__ = short_repr

    name: str
    time: np.ndarray
    force: np.ndarray
    cop: np.ndarray
    rate_hz: float
    free_moment: np.ndarray | None = None
    foot: Side | None = None

    def __post_init__(self) -> None:
        for attr in ("time", "force", "cop", "free_moment"):
            object.__setattr__(self, attr, _frozen_array(getattr(self, attr)))

    @property
    def vertical(self) -> np.ndarray:
        """Vertical force [N], shape (n,)."""
        return self.force[:, 2]


@dataclass(frozen=True)
class Trial:
    """One walking recording: markers and/or force plates, sample rates, subject, provenance.

    Attributes
    ----------
    source : Path
        The file the user named (markers file for a pair).
    markers : Markers or None
    plates : tuple of ForcePlate (possibly empty)
    subject : Subject
    treadmill : bool or None
        True for treadmill walking, False overground, None unknown.
    belt_speed_m_s : float or None
        Treadmill belt speed when the source states it (estimates live in gait-level results, not here).
    files : tuple of Path
        Every file that contributed (markers file, forces file, subjects table, ...).
    notes : Mapping[str, str]
        Reader decisions a user should see: axes and units of the source, detected walking direction, substitutions.
    """

    __repr__ = short_repr

    source: Path
    markers: Markers | None = None
    plates: tuple[ForcePlate, ...] = ()
    subject: Subject = field(default_factory=Subject)
    treadmill: bool | None = None
    belt_speed_m_s: float | None = None
    files: tuple[Path, ...] = ()
    notes: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "source", Path(self.source))
        object.__setattr__(self, "plates", tuple(self.plates))
        object.__setattr__(self, "files", tuple(Path(f) for f in (self.files or (self.source,))))
        object.__setattr__(self, "notes", MappingProxyType(dict(self.notes)))

    @property
    def name(self) -> str:
        return self.source.stem

    @property
    def duration_s(self) -> float:
        """Longest time span covered by any signal [s]."""
        spans = [p.time[-1] - p.time[0] for p in self.plates if len(p.time)]
        if self.markers is not None and len(self.markers):
            spans.append(self.markers.time[-1] - self.markers.time[0])
        return float(max(spans, default=0.0))

    def cropped(self, start_s: float | None = None, end_s: float | None = None) -> Trial:
        """The part of the trial within [start_s, end_s] (seconds of the file's own time; either may be None).

        Times are kept as in the file, so events and windows can be compared with it; the crop is a note.

        Raises
        ------
        InvalidParameterError
            A bound that is not a finite number, an empty interval, or one that holds no samples.
        """
        from dataclasses import replace

        from gaitmodels.errors import InvalidParameterError

        lo = -np.inf if start_s is None else float(start_s)
        hi = np.inf if end_s is None else float(end_s)
        if (start_s is not None and not np.isfinite(lo)) or (end_s is not None and not np.isfinite(hi)) or lo >= hi:
            raise InvalidParameterError(f"{self.source}: crop --start {start_s} --end {end_s} s is not an interval "
                                        "of finite times with start < end")
        markers = None
        if self.markers is not None:
            keep = (self.markers.time >= lo) & (self.markers.time <= hi)
            markers = Markers(self.markers.time[keep], {n: p[keep] for n, p in self.markers.positions.items()},
                              self.markers.rate_hz)
        plates = []
        for plate in self.plates:
            keep = (plate.time >= lo) & (plate.time <= hi)
            plates.append(replace(plate, time=plate.time[keep], force=plate.force[keep], cop=plate.cop[keep],
                                  free_moment=None if plate.free_moment is None else plate.free_moment[keep]))
        counts = [len(markers)] if markers is not None else []
        counts += [len(p.time) for p in plates]
        if not counts or max(counts) < 2:
            raise InvalidParameterError(f"{self.source}: the crop {start_s}–{end_s} s holds no samples (the trial "
                                        f"spans {self.duration_s:.2f} s); check --start/--end")
        note = f"cropped to {'start' if start_s is None else f'{lo:g} s'} – {'end' if end_s is None else f'{hi:g} s'}"
        return replace(self, markers=markers, plates=tuple(plates), notes=dict(self.notes) | {"crop": note})

    def with_subject(self, subject: Subject) -> Trial:
        """A copy with another :class:`Subject` (e.g. mass from ``--mass`` or a subjects table)."""
        from dataclasses import replace

        return replace(self, subject=subject)
