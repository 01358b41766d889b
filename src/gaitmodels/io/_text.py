"""Shared plumbing of the text readers: reading a file, parsing a numeric table fast, building source-frame data.

Readers return :class:`RawMarkers` / :class:`RawPlate`: SI units (m, N, N·m) but still the *source file's* axes;
:mod:`gaitmodels.io.frame` rotates them into the lab frame.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from gaitmodels.errors import DataFormatError, UnitsError
from gaitmodels.io.files import check_columns, check_input_file
from gaitmodels.trial import Subject

#: Length unit name (lower case) → metres per unit.
LENGTH_UNITS: dict[str, float] = {
    "m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
    "cm": 1e-2, "centimeter": 1e-2, "centimeters": 1e-2, "centimetre": 1e-2, "centimetres": 1e-2,
    "mm": 1e-3, "millimeter": 1e-3, "millimeters": 1e-3, "millimetre": 1e-3, "millimetres": 1e-3,
}  # fmt: skip


@dataclass(frozen=True)
class RawMarkers:
    """Marker trajectories in metres, source axes."""

    time: np.ndarray
    positions: dict[str, np.ndarray]
    rate_hz: float
    units: str  # the source's length unit, as read or given


@dataclass(frozen=True)
class RawPlate:
    """One plate/belt in SI units, source axes. ``moment``: (n, 3) N·m (free moment or torque vector) or None."""

    name: str
    time: np.ndarray
    force: np.ndarray
    cop: np.ndarray
    rate_hz: float
    moment: np.ndarray | None = None
    foot: str | None = None


@dataclass(frozen=True)
class RawRecording:
    """What one file contributed: markers and/or plates plus notes and format facts."""

    markers: RawMarkers | None = None
    plates: tuple[RawPlate, ...] = ()
    notes: dict[str, str] = field(default_factory=dict)
    treadmill: bool | None = None  # when the format states it (WBDS walkT/walkO)
    subject: Subject | None = None  # what the file states about the subject (C3D PROCESSING), with its sources


def read_text(path: Path, *, what: str = "recording") -> str:
    """The whole file as text (UTF-8, undecodable bytes replaced); DataFormatError if empty, unreadable, not a
    regular file or over the size limit (:func:`~gaitmodels.io.files.check_input_file`, before reading)."""
    check_input_file(path, what=what)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read the file ({exc.strerror or exc}); check the path") from exc
    if not data.strip():
        raise DataFormatError(f"{path}: the file is empty; re-export the recording")
    if b"\x00" in data:
        raise DataFormatError(f"{path}: contains NUL bytes, so it is not a text recording (binary or corrupt)")
    return data.decode("utf-8", errors="replace").replace("\r\n", "\n").replace("\r", "\n")


def length_scale(unit: str, *, path: Path, field: str) -> float:
    """Metres per ``unit``; UnitsError naming the file, the field and the fix for an unknown unit."""
    scale = LENGTH_UNITS.get(str(unit).strip().lower())
    if scale is None:
        raise UnitsError(
            f"{path}: unknown length unit {unit!r} in {field}; pass --units mm, cm or m (Python: units='mm')"
        )
    return scale


def numeric_table(text: str, *, path: Path, what: str, sep: str = "\t", header: bool = False) -> pd.DataFrame:
    """Parse a delimited numeric table (C parser, float64; ``NaN`` and empty cells → NaN, ``-0`` → -0.0).

    ``sep=" "`` splits on runs of whitespace (space-aligned columns). Trailing all-empty columns (trailing tabs) are
    dropped. A last row shorter than the others means the file was cut off → DataFormatError. A first line wider
    than :attr:`~gaitmodels.io.files.Limits.max_columns` is refused before parsing.
    """
    first = text.lstrip("\n").split("\n", 1)[0]
    check_columns(len(first.split()) if sep == " " else first.count(sep) + 1, path=path,
                  where=f"the first {what} line")
    try:
        df = pd.read_csv(
            io.StringIO(text), sep=r"\s+" if sep == " " else sep, header=0 if header else None, engine="c",
            dtype=np.float64,
            skip_blank_lines=True, skipinitialspace=True,
        )  # fmt: skip
    except pd.errors.EmptyDataError as exc:
        raise DataFormatError(f"{path}: no {what} rows; the file looks truncated") from exc
    except (ValueError, pd.errors.ParserError, OverflowError) as exc:
        msg = str(exc).splitlines()[0][:200]
        raise DataFormatError(f"{path}: cannot parse the {what} as {sep!r}-separated numbers ({msg})") from exc
    if header:
        df.columns = [str(c).strip() for c in df.columns]
        keep = [c for c in df.columns if not (c.startswith("Unnamed:") and df[c].isna().all())]
        df = df[keep]
    else:
        while df.shape[1] and df.iloc[:, -1].isna().all():
            df = df.iloc[:, :-1]
    if df.shape[0] == 0:
        raise DataFormatError(f"{path}: no {what} rows; the file looks truncated")
    last_line = text.rstrip("\n ").rsplit("\n", 1)[-1]
    last = last_line.split() if sep == " " else last_line.split(sep)
    if df.shape[0] > 1 and len(last) < df.shape[1] and not df.iloc[:-1, len(last):].isna().all().all():
        raise DataFormatError(
            f"{path}: the last {what} row has {len(last)} of {df.shape[1]} columns; the file was cut off — "
            "re-export it or delete the incomplete last line"
        )
    return df


def fewer_rows(declared: int, time: np.ndarray, *, path: Path, field: str, rows: str = "rows") -> str:
    """A header that declares ``declared`` rows over a table of fewer: when the time column is complete (finite,
    increasing, no step over 1.5 times the median step) the rows are trusted and the returned note says so; a time
    column with a hole means rows are missing → DataFormatError (the file was cut)."""
    n = time.size
    step = np.diff(time)
    hole = None
    if not np.isfinite(time).all():
        hole = f"its time column has {int(np.sum(~np.isfinite(time)))} empty or non-numeric cell(s)"
    elif n >= 2 and not (step > 0).all():
        hole = "its time column does not increase"
    elif n >= 3 and step.max() > 1.5 * np.median(step):
        i = int(np.argmax(step))
        hole = f"its time column jumps from {time[i]:g} to {time[i + 1]:g} s"
    if hole or n < 2:
        raise DataFormatError(f"{path}: header field {field} says {declared} {rows} but the file holds {n}"
                              f"{' and ' + hole if hole else ''}; the file was cut off — re-export it")
    return (f"header field {field} says {declared} {rows} but the file holds {n}; their time column is complete "
            f"({time[0]:g}–{time[-1]:g} s, no gap), so the {n} {rows} were read")


def time_and_rate(time: np.ndarray, *, path: Path, column: str) -> tuple[np.ndarray, float]:
    """Validate a time vector (finite, strictly increasing) and return it with its mean sample rate [Hz]."""
    time = np.asarray(time, dtype=float)
    if time.size < 2:
        raise DataFormatError(
            f"{path}: only {time.size} sample(s) in {column}; the recording is too short or cut off"
        )
    if not np.all(np.isfinite(time)) or not np.all(np.diff(time) > 0):
        raise DataFormatError(
            f"{path}: column {column} is not a finite, strictly increasing time; check that it is the time column "
            "and that no rows are duplicated or corrupt"
        )
    return time, float((time.size - 1) / (time[-1] - time[0]))


def header_count(text: str | None) -> int | None:
    """A header count field (``NumMarkers``, ``nRows``, ...) as an int when it is plain ASCII digits of a sane length
    (a 10⁴-digit or a superscript "digit" is no count), else None."""
    if text is None or not (text.isascii() and text.isdigit()) or len(text) > 18:
        return None
    return int(text)


def header_fields(keys_line: str, values_line: str) -> dict[str, str]:
    """Two header lines (names, values) → {name: value}, matched by name: fields are separated by any run of
    whitespace (one tab, runs of tabs as Cortex/EVaRT write, spaces), since neither names nor values hold blanks."""
    return dict(zip(keys_line.split(), values_line.split(), strict=False))


def check_delimiter(lines: list[str], *, path: Path, sep: str = "\t", fmt: str) -> None:
    """DataFormatError when header lines of a ``sep``-separated format use another delimiter (e.g. commas)."""
    sample = "\n".join(lines)
    if sep not in sample:
        other = next((d for d, n in ((",", "comma"), (";", "semicolon"), (" ", "space")) if d in sample), None)
        found = f"{other!r}" if other else "no delimiter"
        raise DataFormatError(
            f"{path}: {fmt} files are {'tab' if sep == chr(9) else repr(sep)}-separated but the header uses {found}; "
            f"re-export the file tab-separated (or convert it) before reading"
        )
