"""Fukuchi et al. 2018 walking data set (WBDS; PeerJ 6:e4640, figshare DOI 10.6084/m9.figshare.5722711).

Trial files are tab separated with one header row:

* ``WBDSxxwalkTyymkr.txt`` — ``Time`` in s (150 Hz), then ``R.ASISX R.ASISY R.ASISZ ...`` in mm;
* ``WBDSxxwalkTyygrf.txt`` — ``Time`` is a SAMPLE INDEX (1, 2, ...) at 300 Hz, so time = (index − 1) / 300 s;
  per plate ``Fx1 Fy1 Fz1 COPx1 COPy1 COPz1 Ty1`` in N, mm and N·mm (``Ty`` = free moment about the vertical Y).

``-0`` tokens and ``NaN`` gaps occur and are kept (NaN). Y is vertical. ``walkT`` = treadmill, ``walkO`` =
overground; ``xx`` is the subject number, ``yy`` the trial (treadmill T01..T08 = 40 % ... 145 % of the preferred
speed); overground passes are ``WBDSxxwalkOnnCmkr.txt`` with the pass ``nn`` and the speed condition ``S``/``C``/``F``
(slow, comfortable, fast).

Subject tables (:func:`read_subjects_table`, :func:`read_subjects_speeds`) come in two layouts:

* the subjects CSV (``../shared/data/wbds_format/wbds_young_subjects.csv``): one row per subject, columns
  ``subject, mass_kg, leg_m, T01..T08`` (treadmill speeds, m/s); subject ``i`` ↔ trial prefix ``WBDS{i:02d}``;
* the data set's own ``WBDSinfo.csv`` / ``WBDSinfo.xlsx``: one row per file, columns ``FileName, Subject, Mass``
  [kg], ``Height`` [cm], ``LegLength`` [m], ``Gender`` and ``GaitSpeed(m/s)`` (the belt speed on the rows of
  ``walkT`` files), ``--`` where a value is not given. These column names and units are those used by published
  scripts that read the file; the file itself is not available offline, so they are checked, not assumed: a
  subject whose rows disagree, or a height or leg length outside the human range, is an error naming the file, the
  subject and the column.

Writers (:func:`write_wbds_markers`, :func:`write_wbds_forces`, :func:`write_subjects_table`) produce the same layout
from lab-frame data (axes ``LAB_TO_OPENSIM``: X forward, Y up, Z right; mm; 150 Hz markers and 300 Hz plates, the
rates the readers assume), so that the readers and :func:`~gaitmodels.io.read_trial` read them back.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pandas as pd

from gaitmodels.errors import DataFormatError, InvalidParameterError, UnitsError
from gaitmodels.io._text import (
    RawMarkers,
    RawPlate,
    RawRecording,
    check_delimiter,
    length_scale,
    numeric_table,
    read_text,
)
from gaitmodels.io.files import check_columns, check_input_file
from gaitmodels.trial import ForcePlate, Markers, Subject

__all__ = [
    "write_wbds_markers",
    "write_wbds_forces",
    "write_subjects_table",
    "MARKER_RATE_HZ",
    "FORCE_RATE_HZ",
    "WBDS_NAME",
    "read_wbds_markers",
    "read_wbds_forces",
    "read_subjects_table",
    "read_subjects_speeds",
]

MARKER_RATE_HZ = 150.0
FORCE_RATE_HZ = 300.0
#: ``WBDS01walkT05mkr`` → subject 01, mode T (treadmill) / O (overground), trial 05, kind mkr/grf.
#: Overground passes carry the speed condition: ``WBDS01walkO03Cmkr`` (S slow, C comfortable, F fast).
WBDS_NAME = re.compile(
    r"(?P<subject>WBDS\d+)walk(?P<mode>[TO])(?P<trial>\d+)(?P<condition>[SCF]?)(?P<kind>mkr|grf)", re.IGNORECASE
)
_GRF = re.compile(r"^(Fx|Fy|Fz|COPx|COPy|COPz|Ty)(\d+)$", re.IGNORECASE)


def _mode_note(path: Path) -> tuple[bool | None, dict[str, str]]:
    m = WBDS_NAME.search(path.name)
    if not m:
        return None, {}
    treadmill = m["mode"].upper() == "T"
    return treadmill, {
        "treadmill": f"{'treadmill (walkT)' if treadmill else 'overground (walkO)'} from the file name"
    }


def _table(path: Path, first: str, what: str) -> pd.DataFrame:
    text = read_text(path)
    head = text.split("\n", 1)[0]
    check_delimiter([head], path=path, fmt="WBDS")
    if head.split("\t")[0].strip() != "Time":
        raise DataFormatError(f"{path}: a WBDS {what} file starts with a 'Time' column header; found {head[:40]!r}")
    df = numeric_table(text, path=path, what=what, header=True)
    if first not in df.columns:
        raise DataFormatError(f"{path}: no {first!r} column; not a WBDS {what} file")
    return df


def read_wbds_markers(path: str | Path, *, units: str | None = None) -> RawRecording:
    """Read ``WBDS..mkr.txt``: markers in m (source axes, Y up), time from the ``Time`` column [s]."""
    path = Path(path)
    df = _table(path, "Time", "marker")
    scale = length_scale(units or "mm", path=path, field="units=" if units else "WBDS markers (mm)")
    names: dict[str, dict[str, str]] = {}
    for col in df.columns[1:]:
        if len(col) < 2 or col[-1].upper() not in "XYZ":
            raise DataFormatError(f"{path}: column {col!r} does not end in X, Y or Z; not a WBDS marker file")
        names.setdefault(col[:-1], {})[col[-1].upper()] = col
    for name, axes in names.items():
        if len(axes) != 3:
            raise DataFormatError(f"{path}: marker {name} lacks one of its X, Y, Z columns")
    time = df["Time"].to_numpy()
    if time.size < 2 or not np.all(np.isfinite(time)) or not np.all(np.diff(time) > 0):
        raise DataFormatError(f"{path}: the Time column is not a strictly increasing time in s (need ≥ 2 rows)")
    positions = {n: df[[a["X"], a["Y"], a["Z"]]].to_numpy() * scale for n, a in names.items()}
    treadmill, notes = _mode_note(path)
    notes["marker_units"] = (
        f"{units or 'mm'} ({'units= argument' if units else 'WBDS convention'}); {MARKER_RATE_HZ:g} Hz"
    )
    raw = RawMarkers(time, positions, MARKER_RATE_HZ, units or "mm")
    return RawRecording(markers=raw, notes=notes, treadmill=treadmill)


def read_wbds_forces(path: str | Path, *, units: str | None = None) -> RawRecording:
    """Read ``WBDS..grf.txt``: plates in N, m, N·m; ``Time`` is a sample index → time = (index − 1) / 300 s."""
    path = Path(path)
    df = _table(path, "Time", "force")
    index = df["Time"].to_numpy()
    if index.size < 2 or not np.all(np.isfinite(index)) or not np.all(np.diff(index) > 0):
        raise DataFormatError(f"{path}: the Time column (a sample index in WBDS grf files) is not increasing")
    time = (index - 1.0) / FORCE_RATE_HZ
    scale = length_scale(units or "mm", path=path, field="units=" if units else "WBDS COP (mm)")
    cols: dict[int, dict[str, str]] = {}
    for col in df.columns[1:]:
        m = _GRF.match(col)
        if not m:
            raise DataFormatError(
                f"{path}: unexpected column {col!r}; WBDS grf columns are Fx1 Fy1 Fz1 COPx1 ... Ty1"
            )
        cols.setdefault(int(m[2]), {})[m[1].lower()] = col
    plates = []
    for k in sorted(cols):
        c = cols[k]
        if not all(q in c for q in ("fx", "fy", "fz")):
            raise DataFormatError(f"{path}: plate {k} lacks one of Fx{k} Fy{k} Fz{k}")
        force = df[[c["fx"], c["fy"], c["fz"]]].to_numpy()
        if all(q in c for q in ("copx", "copy", "copz")):
            cop = df[[c["copx"], c["copy"], c["copz"]]].to_numpy() * scale
        else:
            cop = np.full_like(force, np.nan)
        moment = None
        if "ty" in c:  # free moment about Y (vertical), N·mm → N·m
            moment = np.zeros_like(force)
            moment[:, 1] = df[c["ty"]].to_numpy() * scale
        plates.append(RawPlate(f"plate {k}", time, force, cop, FORCE_RATE_HZ, moment))
    treadmill, notes = _mode_note(path)
    notes["force_units"] = (
        f"N; COP {units or 'mm'}; Ty N·{units or 'mm'}; Time = sample index at {FORCE_RATE_HZ:g} Hz"
    )
    return RawRecording(plates=tuple(plates), notes=notes, treadmill=treadmill)


def _subjects_frame(path: Path) -> pd.DataFrame:
    """The subjects table as one row per subject (``subject`` column), from either layout (module docstring)."""
    if path.suffix.lower() in (".xlsx", ".xls"):
        check_input_file(path, what="subjects table")
        try:
            df = pd.read_excel(path, na_values=["--"])
        except Exception as exc:  # noqa: BLE001 - openpyxl raises many types on a bad file
            msg = (str(exc).splitlines() or [type(exc).__name__])[0][:160]
            raise DataFormatError(
                f"{path}: cannot read the spreadsheet ({msg}); save it as CSV and pass that"
            ) from exc
    else:
        text = read_text(path, what="subjects table")
        body = "\n".join(ln for ln in text.split("\n") if not ln.lstrip().startswith("#"))
        check_columns(body.lstrip("\n").split("\n", 1)[0].count(",") + 1, path=path, where="the header")
        check_delimiter([body.lstrip("\n").split("\n", 1)[0]], path=path, sep=",", fmt="subjects CSV")
        try:
            df = pd.read_csv(io.StringIO(body), engine="c", na_values=["--"])
        except (ValueError, pd.errors.ParserError) as exc:
            msg = str(exc).splitlines()[0][:160]
            raise DataFormatError(f"{path}: cannot parse the subjects table ({msg})") from exc
    df.columns = [str(c).strip() for c in df.columns]
    if {"FileName", "Subject"} <= set(df.columns):
        return _from_wbds_info(df, path)
    if "subject" not in df.columns:
        raise DataFormatError(
            f"{path}: the subjects table needs a 'subject' column (then mass_kg, leg_m, T01..T08), or the WBDSinfo "
            f"columns FileName, Subject, Mass, Height, LegLength, GaitSpeed(m/s); found {list(df.columns)}"
        )
    return df


#: WBDSinfo column → (subjects-table column, its unit, factor to SI, plausible SI range).
_INFO_FIELDS = {"Mass": ("mass_kg", "kg", 1.0, (20.0, 250.0)), "Height": ("height_m", "cm", 0.01, (1.0, 2.3)),
                "LegLength": ("leg_m", "m", 1.0, (0.5, 1.3))}  # fmt: skip
_INFO_SPEED = "GaitSpeed(m/s)"
_INFO_TREADMILL = re.compile(r"^WBDS\d+walkT(?P<trial>\d+)", re.IGNORECASE)


def _from_wbds_info(df: pd.DataFrame, path: Path) -> pd.DataFrame:
    """WBDSinfo rows (one per file) → one row per subject with ``subject, mass_kg, height_m, leg_m, sex, Tnn``."""
    df = df.rename(columns={"Subject": "subject"})
    rows: dict[str, dict[str, object]] = {}
    for i in range(len(df)):
        key = _key(df["subject"].iloc[i])
        row = rows.setdefault(key, {"subject": key})
        values: dict[str, float | None] = {}
        for col, (name, unit, scale, (lo, hi)) in _INFO_FIELDS.items():
            v = _number(df, i, col, path)
            if v is not None and not lo <= v * scale <= hi:
                raise UnitsError(f"{path}: {col} of subject {key} is {v:g}, outside {lo / scale:g}–{hi / scale:g} "
                                 f"{unit}, the unit of this column in WBDSinfo; correct the table")
            values[name] = None if v is None else v * scale
        trial = _INFO_TREADMILL.match(str(df["FileName"].iloc[i]))
        if trial:
            values[f"T{int(trial['trial']):02d}"] = _number(df, i, _INFO_SPEED, path)
        if "Gender" in df.columns and isinstance(df["Gender"].iloc[i], str):
            row.setdefault("sex", df["Gender"].iloc[i])
        for name, v in values.items():
            if v is None:
                continue
            if name in row and not np.isclose(row[name], v, rtol=1e-9):  # type: ignore[arg-type]
                raise DataFormatError(
                    f"{path}: subject {key} has two values of {name} ({row[name]:g} and {v:g}, the second on the "
                    f"row of {df['FileName'].iloc[i]}); make the rows agree or pass a subjects CSV"
                )
            row[name] = v
    return pd.DataFrame(list(rows.values()))


def _key(value: object) -> str:
    text = str(value).strip()
    try:
        f = float(text)
    except ValueError:
        return text
    return f"WBDS{int(f):02d}" if f.is_integer() else text


def _number(df: pd.DataFrame, row: int, col: str, path: Path, *, positive: bool = True) -> float | None:
    if col not in df.columns:
        return None
    raw = df[col].iloc[row]
    try:
        v = float(raw)
    except (TypeError, ValueError) as exc:
        raise DataFormatError(f"{path}: {col} of subject {df['subject'].iloc[row]} is {raw!r}, not a number") from exc
    if not np.isfinite(v):
        return None
    if positive and v <= 0:
        raise DataFormatError(f"{path}: {col} of subject {df['subject'].iloc[row]} is {v:g}; it must be > 0")
    return v


def read_subjects_table(path: str | Path) -> dict[str, Subject]:
    """Subjects table → {``"WBDS01"``: Subject}: a subjects CSV (columns of ``wbds_young_subjects.csv``; ``#`` lines
    are comments) or the data set's ``WBDSinfo.csv``/``.xlsx`` (module docstring).

    Known columns of the subjects CSV: ``subject`` (number i → key ``WBDS{i:02d}``, any other text is the key as
    is), ``mass_kg``, ``leg_m`` (or ``leg_length_m``), optional ``height_m``, ``foot_length_m``, ``sex``.
    """
    path = Path(path)
    df = _subjects_frame(path)
    out: dict[str, Subject] = {}
    src = f"subjects table {path.name}"
    for i in range(len(df)):
        key = _key(df["subject"].iloc[i])
        vals = {
            "mass_kg": _number(df, i, "mass_kg", path),
            "leg_length_m": _number(df, i, "leg_m", path) or _number(df, i, "leg_length_m", path),
            "height_m": _number(df, i, "height_m", path),
            "foot_length_m": _number(df, i, "foot_length_m", path),
        }
        sex = str(df["sex"].iloc[i]).strip().lower() if "sex" in df.columns else ""
        sex = {"m": "male", "f": "female"}.get(sex, sex)
        sources = {k: src for k, v in vals.items() if v is not None}
        out[key] = Subject(**vals, sex=sex if sex in ("male", "female") else None, subject_id=key, sources=sources)
    return out


def read_subjects_speeds(path: str | Path) -> dict[str, dict[str, float]]:
    """Treadmill speeds of the subjects table: {``"WBDS01"``: {``"T01"``: 0.49, ...}} [m/s]."""
    path = Path(path)
    df = _subjects_frame(path)
    speed_cols = [c for c in df.columns if re.fullmatch(r"T\d+", c)]
    return {
        _key(df["subject"].iloc[i]): {c: v for c in speed_cols if (v := _number(df, i, c, path)) is not None}
        for i in range(len(df))
    }


# --- writers (same layout as the real files) ---------------------------------------------------------------------


def _fmt(v: float) -> str:
    return "NaN" if not np.isfinite(v) else f"{v:.6g}"


def _check_rate(path: Path, what: str, rate_hz: float, expected: float) -> None:
    if abs(rate_hz - expected) > 1e-6 * expected:
        raise InvalidParameterError(
            f"{path}: WBDS {what} files are read at {expected:g} Hz, the data are at {rate_hz:g} Hz; resample first "
            f"(e.g. SyntheticWalk(marker_rate_hz={MARKER_RATE_HZ:g}, force_rate_hz={FORCE_RATE_HZ:g}))"
        )


def _write_rows(path: Path, header: list[str], data: np.ndarray, first: list[str]) -> Path:
    lines = ["\t".join(header)]
    lines += [f + "\t" + "\t".join(_fmt(v) for v in row) for f, row in zip(first, data)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def write_wbds_markers(path: str | Path, markers: Markers) -> Path:
    """Write lab-frame markers as ``WBDS..mkr.txt``: ``Time`` [s], then ``<name>X <name>Y <name>Z`` in mm.

    Axes ``p_file = LAB_TO_OPENSIM @ p_lab`` (Y up); NaN is written as ``NaN``. The markers must be at 150 Hz.
    Names are written as given (use the WBDS names, e.g. ``R.ASIS``, for a file that looks like the real set).
    """
    from gaitmodels.io.trc import LAB_TO_OPENSIM

    path = Path(path)
    _check_rate(path, "marker", markers.rate_hz, MARKER_RATE_HZ)
    header, cols = ["Time"], []
    for name in markers.names:
        header += [f"{name}{a}" for a in "XYZ"]
        cols.extend((markers.positions[name] @ LAB_TO_OPENSIM.T * 1000.0).T)
    data = np.column_stack(cols) if cols else np.zeros((len(markers), 0))
    return _write_rows(path, header, data, [f"{t:.6g}" for t in markers.time])


def write_wbds_forces(path: str | Path, plates: tuple[ForcePlate, ...] | list[ForcePlate]) -> Path:
    """Write lab-frame plates as ``WBDS..grf.txt``: ``Time`` = sample index 1, 2, ... (300 Hz), then per plate
    ``Fx Fy Fz`` [N], ``COPx COPy COPz`` [mm] (NaN where unloaded) and ``Ty`` (free moment about Y) [N·mm].

    All plates must share one time vector at 300 Hz starting at t = 0 (the reader maps index → (index − 1)/300 s).
    """
    from gaitmodels.io.trc import LAB_TO_OPENSIM

    path = Path(path)
    plates = list(plates)
    if not plates:
        raise InvalidParameterError(f"{path}: no plates to write")
    time = plates[0].time
    header, cols = ["Time"], []
    for k, pl in enumerate(plates, start=1):
        _check_rate(path, "force", pl.rate_hz, FORCE_RATE_HZ)
        if pl.time.shape != time.shape or not np.allclose(pl.time, time):
            raise InvalidParameterError(f"{path}: plate {pl.name} has another time vector; resample before writing")
        header += [f"{q}{k}" for q in ("Fx", "Fy", "Fz", "COPx", "COPy", "COPz", "Ty")]
        cols.extend((pl.force @ LAB_TO_OPENSIM.T).T)
        cols.extend((pl.cop @ LAB_TO_OPENSIM.T * 1000.0).T)
        cols.append(np.zeros(time.size) if pl.free_moment is None else pl.free_moment * 1000.0)
    index = np.rint((time - time[0]) * FORCE_RATE_HZ).astype(int) + 1
    if not np.allclose((index - 1) / FORCE_RATE_HZ, time - time[0], atol=0.25 / FORCE_RATE_HZ):
        raise InvalidParameterError(f"{path}: the plate samples are not evenly spaced at {FORCE_RATE_HZ:g} Hz")
    return _write_rows(path, header, np.column_stack(cols), [str(i) for i in index])


def write_subjects_table(
    path: str | Path,
    subjects: dict[str, Subject],
    speeds: dict[str, dict[str, float]] | None = None,
    *,
    comment: str | None = None,
) -> Path:
    """Write a subjects CSV in the layout of ``wbds_young_subjects.csv`` (read back by :func:`read_subjects_table`).

    Parameters
    ----------
    subjects : {"WBDS01": Subject, ...}; ``WBDSnn`` keys are written as the number ``nn``, others as they are.
    speeds : {"WBDS01": {"T01": 0.49, ...}} treadmill speeds [m/s] (columns ``T..``, NaN where absent).
    comment : text written as leading ``#`` lines (e.g. that the data are synthetic).

    Columns: ``subject, mass_kg, leg_m`` then ``foot_length_m``/``height_m`` when any subject has them, then the
    speed columns in sorted order.
    """
    path = Path(path)
    speeds = speeds or {}
    optional = [c for c in ("foot_length_m", "height_m") if any(getattr(s, c) is not None for s in subjects.values())]
    speed_cols = sorted({c for v in speeds.values() for c in v})
    rows = []
    for key, s in subjects.items():
        m = re.fullmatch(r"WBDS(\d+)", key, re.IGNORECASE)
        if "," in key or "#" in key:
            raise InvalidParameterError(f"{path}: subject key {key!r} may not contain ',' or '#'")
        row = {"subject": str(int(m[1])) if m else key, "mass_kg": s.mass_kg, "leg_m": s.leg_length_m}
        row |= {c: getattr(s, c) for c in optional}
        row |= {c: speeds.get(key, {}).get(c) for c in speed_cols}
        rows.append(row)
    header = ["subject", "mass_kg", "leg_m", *optional, *speed_cols]
    lines = [f"# {ln}" for ln in (comment or "").splitlines()]
    lines.append(",".join(header))
    for row in rows:
        lines.append(",".join(row["subject"] if c == "subject" else ("" if row[c] is None else f"{row[c]:.6g}")
                              for c in header))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
