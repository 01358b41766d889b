"""OpenSim / Motion Analysis ``.trc`` marker files: reader and writer.

Layout (tab separated)::

    PathFileType  4  (X/Y/Z)  name.trc
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate ...     <- field names
    60.00     60.00       151        41          mm     60.00 ...            <- values (read by NAME)
    Frame#  Time  R.ASIS  <tab><tab>  L.ASIS ...                              <- marker names (every 3rd column)
            X1    Y1  Z1  X2 ...
    <blank line, optional>
    1  0.000  617.2  1055.3  170.8 ...

Trailing tabs, CRLF line ends and the blank line are tolerated; empty cells are missing markers (NaN). Units come
from the ``Units`` field (mm, cm or m) unless ``units=`` is given. Y up is the OpenSim convention (the vertical is
decided from the data, :mod:`gaitmodels.io.frame`). Fewer rows than ``NumFrames`` are read when the Time column is
complete (a note says so); a hole in it, or a last row cut short, is a truncated file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitmodels.errors import DataFormatError
from gaitmodels.io._text import (
    RawMarkers,
    RawRecording,
    check_delimiter,
    fewer_rows,
    header_count,
    header_fields,
    length_scale,
    numeric_table,
    read_text,
    time_and_rate,
)
from gaitmodels.io.files import check_columns
from gaitmodels.trial import Markers

__all__ = ["read_trc", "write_trc", "LAB_TO_OPENSIM"]

#: Rows = OpenSim axes (X forward, Y up, Z right) in lab coordinates (x forward, y left, z up): ``p_os = M @ p_lab``.
LAB_TO_OPENSIM = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _field(fields: dict[str, str], name: str) -> str | None:
    low = {k.lower(): v for k, v in fields.items()}
    value = low.get(name.lower())
    return value if value not in (None, "") else None


def read_trc(path: str | Path, *, units: str | None = None) -> RawRecording:
    """Read a ``.trc`` file: marker positions in metres, source (file) axes.

    Parameters
    ----------
    path : path of the file
    units : {"mm", "cm", "m"}, optional
        Overrides the header's ``Units`` field.

    Raises
    ------
    DataFormatError
        Not a TRC header, comma-separated, missing ``DataRate``/``Units``, rows missing (fewer than ``NumFrames``
        with a hole in the Time column, or a last row cut short), bad numbers. Fewer rows than ``NumFrames`` with a
        complete Time column are read, and a note says so.
    UnitsError
        Unknown length unit.
    """
    path = Path(path)
    text = read_text(path)
    lines = text.split("\n")
    if len(lines) < 5 or not lines[0].lstrip("\ufeff").startswith("PathFileType"):
        raise DataFormatError(
            f"{path}: not an OpenSim .trc file (the first line must start with 'PathFileType' and five header lines "
            "must follow); check the file type or re-export it"
        )
    check_delimiter(lines[1:4], path=path, fmt=".trc")
    fields = header_fields(lines[1], lines[2])
    notes: dict[str, str] = {}
    unit_field = _field(fields, "Units")
    if units is None and unit_field is None:
        raise DataFormatError(f"{path}: header field Units is missing; pass --units mm (or m, cm; Python: "
                              "read_trial(..., units='mm'))")
    unit = units or unit_field
    scale = length_scale(unit, path=path, field="the Units header field" if units is None else "units=")
    notes["marker_units"] = f"{unit} (from {'units= argument' if units else 'header field Units'})"
    if units and unit_field and units.lower() != unit_field.lower():
        notes["marker_units"] += f"; the header said {unit_field}"

    check_columns(lines[3].count("\t") + 1, path=path, where="the marker-name line")
    name_tokens = lines[3].split("\t")
    if len(name_tokens) < 3 or name_tokens[0].strip().lower() not in ("frame#", "frame"):
        raise DataFormatError(f"{path}: line 4 must be 'Frame#<tab>Time<tab>marker names...'; the header is damaged")
    names = [t.strip() for t in name_tokens[2:] if t.strip()]
    if not names:
        raise DataFormatError(f"{path}: no marker names in the header (line 4)")
    if len(set(names)) != len(names):  # keep every column: later duplicates get a _2, _3 suffix
        seen: dict[str, int] = {}
        unique = []
        for n in names:
            seen[n] = seen.get(n, 0) + 1
            unique.append(n if seen[n] == 1 else f"{n}_{seen[n]}")
        notes["trc_names"] = "duplicate marker names renamed: " + ", ".join(
            f"{n} → {u}" for n, u in zip(names, unique, strict=True) if n != u
        )
        names = unique

    table = numeric_table("\n".join(lines[5:]), path=path, what="marker data")
    data = table.to_numpy()
    need = 2 + 3 * len(names)
    if data.shape[1] < need:  # trailing markers empty in every frame (their columns were all blank)
        data = np.hstack([data, np.full((data.shape[0], need - data.shape[1]), np.nan)])
    n_frames = _field(fields, "NumFrames")
    if n_frames is not None:
        try:
            expected = int(float(n_frames))
        except (ValueError, OverflowError) as exc:
            raise DataFormatError(f"{path}: header field NumFrames={n_frames!r} is not a whole number of frames; "
                                  "correct the header or re-export the file") from exc
        if data.shape[0] < expected:
            notes["trc_frames"] = fewer_rows(expected, data[:, 1], path=path, field="NumFrames", rows="frames")
    n_markers = _field(fields, "NumMarkers")
    if header_count(n_markers) not in (None, len(names)):
        notes["trc_header"] = f"NumMarkers={n_markers} but {len(names)} names in the header; used the names"
    time, rate_from_time = time_and_rate(data[:, 1], path=path, column="Time")
    rate_field = _field(fields, "DataRate")
    rate = rate_from_time
    if rate_field is not None:
        try:
            rate = float(rate_field)
        except ValueError as exc:
            raise DataFormatError(f"{path}: header field DataRate={rate_field!r} is not a number") from exc
        if not np.isfinite(rate) or rate <= 0:
            raise DataFormatError(f"{path}: header field DataRate={rate_field!r} must be a positive rate in Hz")
        if abs(rate - rate_from_time) > 0.01 * rate:
            notes["trc_rate"] = f"DataRate={rate:g} Hz but the Time column implies {rate_from_time:.4g} Hz"
    positions = {n: data[:, 2 + 3 * i : 5 + 3 * i] * scale for i, n in enumerate(names)}
    return RawRecording(markers=RawMarkers(time, positions, rate, unit), notes=notes)


def write_trc(path: str | Path, markers: Markers, *, units: str = "mm") -> Path:
    """Write lab-frame markers as an OpenSim ``.trc`` (Y up): ``p_file = LAB_TO_OPENSIM @ p_lab / scale``.

    The lab frame (x forward, y left, z up) maps to OpenSim X forward, Y up, Z right (= −y). Missing samples
    (NaN) are written as empty cells. :func:`read_trc` / :func:`gaitmodels.io.read_trial` read the file back.
    """
    path = Path(path)
    scale = length_scale(units, path=path, field="units=")
    names = list(markers.names)
    n = len(markers)
    cols = [np.arange(1, n + 1, dtype=float), markers.time]
    for name in names:
        p = (markers.positions[name] @ LAB_TO_OPENSIM.T) / scale
        cols.extend(p.T)
    data = np.column_stack(cols)
    head = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{markers.rate_hz:.6g}\t{markers.rate_hz:.6g}\t{n}\t{len(names)}\t{units}\t{markers.rate_hz:.6g}\t1\t{n}",
        "Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names),
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, len(names) + 1)),
        "",
    ]
    body = []
    for row in data:
        cells = [str(int(row[0])), f"{row[1]:.6f}"] + ["" if not np.isfinite(v) else f"{v:.6f}" for v in row[2:]]
        body.append("\t".join(cells))
    path.write_text("\n".join(head + body) + "\n", encoding="utf-8")
    return path
