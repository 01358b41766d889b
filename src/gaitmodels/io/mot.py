"""OpenSim ``.mot`` / ``.sto`` ground-reaction files: reader and writer.

Header lines (``nRows=``, ``nColumns=``, ``version=``, ...) up to ``endheader``, then (after any blank lines, as
older exporters write) one tab-separated row of column names and the data; cells may be padded with spaces
(right-aligned columns), and a file whose rows are separated by spaces only is read as whitespace-separated (both
said in the notes). Columns are found by NAME and grouped into plates by prefix:

* force ``<p>_vx <p>_vy <p>_vz``, centre of pressure ``<p>_px <p>_py <p>_pz``, e.g. ``ground_force_1_vx`` or
  ``ground_force_vx`` and ``1_ground_force_vx`` (one plate per prefix);
* torque ``<p>_mx/_my/_mz`` or ``<q>_torque_x`` with ``<q>_force`` the plate prefix (``ground_torque_x`` pairs with
  ``ground_force``, ``1_ground_torque_x`` with ``1_ground_force``).

Units: N, m (COP) and N·m (OpenSim convention; ``units=`` overrides the COP unit). Y is vertical in OpenSim files.
A prefix with an ``r``/``l`` part (``r_ground_force``, ``ground_force_r``) or containing ``right``/``left`` marks a
per-foot signal; its torque is ``<q>_torque_r_x`` for ``<q>_force_r``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from gaitmodels.errors import DataFormatError
from gaitmodels.io._text import (
    RawPlate,
    RawRecording,
    check_delimiter,
    fewer_rows,
    header_count,
    length_scale,
    numeric_table,
    read_text,
    time_and_rate,
)
from gaitmodels.io.files import check_columns
from gaitmodels.io.trc import LAB_TO_OPENSIM
from gaitmodels.trial import ForcePlate

__all__ = ["read_mot", "write_mot"]

_FORCE = re.compile(r"^(?P<p>.+)_(?P<q>[vpm])(?P<a>[xyz])$", re.IGNORECASE)
_TORQUE = re.compile(r"^(?P<pre>.*?)_?torque(?P<suf>_(?:\d+|[rl]|right|left))?_(?P<a>[xyz])$", re.IGNORECASE)
_AXES = {"x": 0, "y": 1, "z": 2}


def _group(columns: list[str]) -> dict[str, dict[str, dict[int, int]]]:
    """Column names → {plate prefix: {"v"/"p"/"m": {axis: column index}}}."""
    groups: dict[str, dict[str, dict[int, int]]] = {}
    for j, col in enumerate(columns):
        t = _TORQUE.match(col)
        if t:
            prefix = f"{t['pre']}_force{t['suf'] or ''}" if t["pre"] else f"force{t['suf'] or ''}"
            groups.setdefault(prefix.lstrip("_"), {}).setdefault("m", {})[_AXES[t["a"].lower()]] = j
            continue
        m = _FORCE.match(col)
        if m:
            groups.setdefault(m["p"], {}).setdefault(m["q"].lower(), {})[_AXES[m["a"].lower()]] = j
    return {p: g for p, g in groups.items() if len(g.get("v", {})) == 3}


def _foot(prefix: str) -> str | None:
    """The foot of a plate prefix: an ``r``/``l`` part (``r_ground_force``, ``ground_force_r``), or ``right``/``left``
    in it; None for a plate (``ground_force_1``, ``1_ground_force``)."""
    low = prefix.lower()
    parts = low.split("_")
    if "r" in parts or "right" in low:
        return "right"
    if "l" in parts or "left" in low:
        return "left"
    return None


def read_mot(path: str | Path, *, units: str | None = None) -> RawRecording:
    """Read a ``.mot``/``.sto`` force file: plates in N, m, N·m, source (file) axes.

    Parameters
    ----------
    units : {"m", "mm", "cm"}, optional
        Length unit of the COP columns (default m, the OpenSim convention).

    Raises
    ------
    DataFormatError
        No ``endheader``, no ``time`` or force columns, rows missing (fewer than ``nRows`` with a hole in the time
        column, or a last row cut short), comma-separated, bad numbers.
    """
    path = Path(path)
    text = read_text(path)
    lines = text.split("\n")
    end = next((i for i, ln in enumerate(lines[:200]) if ln.strip().lower() == "endheader"), None)
    if end is None or end + 1 >= len(lines):
        raise DataFormatError(
            f"{path}: no 'endheader' line (or nothing after it); OpenSim .mot/.sto files need a header ending in "
            "'endheader', then a row of column names"
        )
    header = {}
    for ln in lines[:end]:
        if "=" in ln:
            k, _, v = ln.partition("=")
            header[k.strip().lower()] = v.strip().strip("\t").strip()
    names_at = next((i for i in range(end + 1, len(lines)) if lines[i].strip()), None)
    if names_at is None:
        raise DataFormatError(f"{path}: nothing but blank lines after 'endheader'; the row of column names and the "
                              "data are missing")
    names_line = lines[names_at]
    layout = [f"{names_at - end - 1} blank line(s) after endheader skipped"] if names_at > end + 1 else []
    sep = "\t"
    if "\t" not in names_line and len(names_line.split()) >= 2 and not re.search(r"[,;]", names_line):
        sep = " "
        layout.append("columns separated by spaces, not tabs: read as whitespace-separated")
    elif any(c != c.strip() for c in names_line.rstrip("\t").split("\t")):
        layout.append("cells padded with spaces (aligned columns): padding ignored")
    check_delimiter([names_line], path=path, sep=sep, fmt=".mot")
    check_columns(len(names_line.split()) if sep == " " else names_line.count("\t") + 1, path=path,
                  where="the column-name row")
    columns = names_line.split() if sep == " " else [c.strip() for c in names_line.split("\t")]
    while columns and not columns[-1]:
        columns.pop()
    lower = [c.lower() for c in columns]
    if "time" not in lower:
        raise DataFormatError(f"{path}: no 'time' column in the column-name row after endheader")
    groups = _group(columns)
    if not groups:
        raise DataFormatError(
            f"{path}: no ground-force columns (<name>_vx, <name>_vy, <name>_vz); this .mot holds no forces "
            f"(columns: {', '.join(columns[:8])}{' ...' if len(columns) > 8 else ''})"
        )
    table = numeric_table("\n".join(lines[names_at + 1 :]), path=path, what="force data", sep=sep)
    data = table.to_numpy()
    if data.shape[1] < len(columns):
        data = np.hstack([data, np.full((data.shape[0], len(columns) - data.shape[1]), np.nan)])
    n_rows = header.get("nrows")
    rows_note = None
    if (n_expected := header_count(n_rows)) is not None and data.shape[0] < n_expected:
        rows_note = fewer_rows(n_expected, data[:, lower.index("time")], path=path, field="nRows")
    time, rate = time_and_rate(data[:, lower.index("time")], path=path, column="time")
    scale = length_scale(units or "m", path=path, field="units=" if units else "COP columns (OpenSim: m)")
    n = time.size
    plates = []
    for prefix, g in groups.items():
        force = data[:, [g["v"][a] for a in range(3)]]
        p = g.get("p", {})
        cop = data[:, [p[a] for a in range(3)]] * scale if len(p) == 3 else np.full((n, 3), np.nan)
        mom = g.get("m", {})
        moment = np.column_stack([data[:, mom[a]] if a in mom else np.zeros(n) for a in range(3)]) if mom else None
        plates.append(RawPlate(prefix, time, force, cop, rate, moment, _foot(prefix)))
    notes = {
        **({"mot_layout": "; ".join(layout)} if layout else {}),
        **({"mot_rows": rows_note} if rows_note else {}),
        "force_units": f"N; COP {units or 'm'} ({'units= argument' if units else 'OpenSim convention'}); torque N·m",
        "plates": ", ".join(f"{p.name} ({'with COP' if len(groups[p.name].get('p', {})) == 3 else 'no COP'})"
                            for p in plates),
    }  # fmt: skip
    return RawRecording(plates=tuple(plates), notes=notes)


def write_mot(path: str | Path, plates: tuple[ForcePlate, ...] | list[ForcePlate]) -> Path:
    """Write lab-frame plates as an OpenSim ``.mot`` (Y up, N, m, N·m) with ``ground_force_<i>_*`` columns
    (``r_ground_force_*`` / ``l_ground_force_*`` for a plate that belongs to one foot).

    Axes: ``v_file = LAB_TO_OPENSIM @ v_lab`` (X forward, Y up, Z right). The free moment is written as the
    vertical torque ``ground_force_<i>_my``; unloaded COP (NaN) is written as 0, as OpenSim exporters do. All plates
    must share one time vector.
    """
    path = Path(path)
    plates = list(plates)
    if not plates:
        raise DataFormatError(f"{path}: no plates to write")
    time = plates[0].time
    cols, names = [time], ["time"]
    for i, pl in enumerate(plates, start=1):
        if pl.time.shape != time.shape or not np.allclose(pl.time, time):
            raise DataFormatError(f"{path}: plate {pl.name} has another time vector; resample before writing")
        moment = np.zeros((time.size, 3))
        if pl.free_moment is not None:
            moment[:, 2] = pl.free_moment
        prefix = {"right": "r_ground_force", "left": "l_ground_force"}.get(pl.foot or "", f"ground_force_{i}")
        for q, arr in (("v", pl.force), ("p", np.nan_to_num(pl.cop)), ("m", moment)):
            cols.extend((arr @ LAB_TO_OPENSIM.T).T)
            names.extend(f"{prefix}_{q}{a}" for a in "xyz")
    data = np.column_stack(cols)
    head = f"{path.name}\nversion=1\nnRows={data.shape[0]}\nnColumns={data.shape[1]}\ninDegrees=no\nendheader\n"
    body = "\n".join("\t".join(f"{v:.8g}" for v in row) for row in data)
    path.write_text(head + "\t".join(names) + "\n" + body + "\n", encoding="utf-8")
    return path
