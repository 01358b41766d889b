"""BMC / Cortex ``.forces`` files (Motion Analysis Cortex export, used by the BMClab data).

Layout: an INI-style header (``[Force Data]``, ``NumberOfForcePlates=7``, ``SampleRate=450.000000``,
``NumberOfSamples=1092``), then ``#Sample FX1 FY1 FZ1 X1 Y1 Z1 MZ1 FX2 ...`` and tab-separated rows. Units: N for
forces, mm for the COP (``X Y Z``), N·mm for the free moment ``MZ`` (taken as the moment about the vertical axis,
sign as in the file). Axes are the lab's (Y vertical in the BMC data). An unloaded plate reads 0 with its COP
parked at the plate centre; :mod:`gaitmodels.io.frame` sets the COP to NaN there. Time = (sample − first sample) /
SampleRate.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from gaitmodels.errors import DataFormatError
from gaitmodels.io._text import RawPlate, RawRecording, check_delimiter, header_count, length_scale
from gaitmodels.io._text import numeric_table, read_text

__all__ = ["read_forces"]

_COL = re.compile(r"^(FX|FY|FZ|X|Y|Z|MZ)(\d+)$", re.IGNORECASE)


def read_forces(path: str | Path, *, units: str | None = None) -> RawRecording:
    """Read a ``.forces`` file: one plate per index in the column names, N / m / N·m, source axes.

    Parameters
    ----------
    units : {"mm", "cm", "m"}, optional
        Length unit of the COP columns (default mm, Cortex's); the free moment is in N·<unit>.
    """
    path = Path(path)
    text = read_text(path)
    lines = text.split("\n")
    start = next((i for i, ln in enumerate(lines[:100]) if ln.lstrip().lower().startswith("#sample")), None)
    if start is None:
        raise DataFormatError(
            f"{path}: no '#Sample FX1 FY1 FZ1 ...' column row; not a Cortex .forces file or the header is damaged"
        )
    header = {}
    for ln in lines[:start]:
        k, eq, v = ln.partition("=")
        if eq:
            header[k.strip().lower()] = v.strip()
    check_delimiter([lines[start]], path=path, fmt=".forces")
    columns = [c.strip() for c in lines[start].split("\t")]
    while columns and not columns[-1]:
        columns.pop()
    try:
        rate = float(header["samplerate"])
    except (KeyError, ValueError) as exc:
        raise DataFormatError(f"{path}: header field SampleRate is missing or not a number") from exc
    if not np.isfinite(rate) or rate <= 0:
        raise DataFormatError(f"{path}: header field SampleRate={header['samplerate']!r} must be positive (Hz)")
    table = numeric_table("\n".join(lines[start + 1 :]), path=path, what="force data")
    data = table.to_numpy()
    if data.shape[1] < len(columns):
        data = np.hstack([data, np.full((data.shape[0], len(columns) - data.shape[1]), np.nan)])
    expected = header.get("numberofsamples")
    if (n_expected := header_count(expected)) is not None and data.shape[0] < n_expected:
        raise DataFormatError(
            f"{path}: header field NumberOfSamples says {expected} but the file holds {data.shape[0]} rows; the file "
            "was cut off"
        )
    sample = data[:, 0]
    if not np.all(np.isfinite(sample)) or not np.all(np.diff(sample) > 0):
        raise DataFormatError(f"{path}: the #Sample column is not a strictly increasing sample number")
    time = (sample - sample[0]) / rate
    index: dict[int, dict[str, int]] = {}
    for j, col in enumerate(columns):
        m = _COL.match(col)
        if m:
            index.setdefault(int(m[2]), {})[m[1].upper()] = j
    scale = length_scale(units or "mm", path=path, field="units=" if units else "COP columns (Cortex: mm)")
    plates = []
    for k in sorted(index):
        c = index[k]
        if not all(q in c for q in ("FX", "FY", "FZ")):
            raise DataFormatError(f"{path}: plate {k} lacks one of FX{k} FY{k} FZ{k}")
        force = data[:, [c["FX"], c["FY"], c["FZ"]]]
        cop = ((data[:, [c["X"], c["Y"], c["Z"]]] * scale) if all(q in c for q in "XYZ")
               else np.full_like(force, np.nan))
        moment = None
        if "MZ" in c:  # free moment about the vertical (Y in the BMC lab) [N·mm → N·m]
            moment = np.zeros_like(force)
            moment[:, 1] = data[:, c["MZ"]] * scale
        plates.append(RawPlate(f"plate {k}", time, force, cop, rate, moment))
    if not plates:
        raise DataFormatError(f"{path}: no FX<k> FY<k> FZ<k> columns in the #Sample row")
    n_plates = header.get("numberofforceplates")
    notes = {"force_units": f"N; COP {units or 'mm'}; MZ N·{units or 'mm'} taken as the free moment about Y"}
    if header_count(n_plates) not in (None, len(plates)):
        notes["forces_header"] = f"NumberOfForcePlates={n_plates} but {len(plates)} plates in the columns"
    return RawRecording(plates=tuple(plates), notes=notes)
