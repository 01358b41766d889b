""":func:`read_trial`: any supported recording (or file pair) → one lab-frame :class:`~gaitmodels.trial.Trial`.

Format dispatch: by extension, confirmed by content (``PathFileType`` → .trc, ``endheader`` → .mot/.sto,
``#Sample`` → .forces, C3D magic byte, WBDS ``Time`` + ``R.ASISX``/``Fx1`` header, numeric CSV). Partner files of a
pair (either may be named; ``forces=`` overrides):

==========================  ==================================================
markers                     forces
==========================  ==================================================
``walk1.trc``               ``walk1.forces`` (BMC/Cortex)
``walking4.trc``            ``walking4_grf.mot`` (OpenSim; also ``.sto``)
``WBDS01walkT05mkr.txt``    ``WBDS01walkT05grf.txt`` (WBDS)
==========================  ==================================================

A lone force file (``.mot``, ``.forces``, WBDS grf, CSV) gives a forces-only Trial; a C3D holds both.
The vertical axis is read from the data (:mod:`gaitmodels.io.frame`: the pelvis above the feet, the plates'
load); the formats' conventions, Y for .trc/.mot/.forces/WBDS and Z for C3D and the CSV's single force column,
serve only where the data show none. Units from the header where the format has them (TRC ``Units``, C3D
``POINT:UNITS``), else the format's convention (WBDS and Cortex mm, OpenSim .mot m).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path

from gaitmodels.errors import DataFormatError, InvalidParameterError, MissingDataError
from gaitmodels.io._text import RawRecording
from gaitmodels.io.c3d import is_c3d, read_c3d
from gaitmodels.io.files import check_input_file
from gaitmodels.io.forces import read_forces
from gaitmodels.io.frame import to_lab
from gaitmodels.io.mot import read_mot
from gaitmodels.io.trc import read_trc
from gaitmodels.io.vgrf_csv import read_vgrf_csv
from gaitmodels.io.wbds import (
    WBDS_NAME,
    read_subjects_speeds,
    read_subjects_table,
    read_wbds_forces,
    read_wbds_markers,
)
from gaitmodels.trial import Subject, Trial

__all__ = ["read_trial", "detect_format", "partner_file", "FORMATS"]

#: format → (reader, kind, default vertical axis)
FORMATS = {
    "trc": (read_trc, "markers", "y"),
    "mot": (read_mot, "forces", "y"),
    "forces": (read_forces, "forces", "y"),
    "c3d": (read_c3d, "both", "z"),
    "wbds_mkr": (read_wbds_markers, "markers", "y"),
    "wbds_grf": (read_wbds_forces, "forces", "y"),
    "csv": (read_vgrf_csv, "forces", "z"),
}
_EXT = {".trc": "trc", ".mot": "mot", ".sto": "mot", ".forces": "forces", ".c3d": "c3d", ".csv": "csv"}


def _head(path: Path, n: int = 4096) -> bytes:
    try:
        with path.open("rb") as fh:
            return fh.read(n)
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot open the file ({exc.strerror or exc}); check the path") from exc


def _sniff(head: bytes) -> str | None:
    if is_c3d(head) and b"\x00" in head[:512]:
        return "c3d"
    text = head.decode("utf-8", errors="replace").lstrip("\ufeff")
    first = text.split("\n", 1)[0]
    low = text.lower()
    if first.startswith("PathFileType"):
        return "trc"
    if re.search(r"^\s*endheader\s*$", low, re.MULTILINE):
        return "mot"
    if "#sample" in low and "[force data]" in low:
        return "forces"
    if first.startswith("Time\t"):
        cols = first.split("\t")
        return "wbds_grf" if len(cols) > 1 and re.fullmatch(r"Fx\d+", cols[1].strip()) else "wbds_mkr"
    if re.match(r"^\s*[-+\d.]", first) and "," in first or re.match(r"^\s*\"?time", first.lower()) and "," in first:
        return "csv"
    return None


_SUPPORTED = ("OpenSim .trc/.mot/.sto, C3D, Cortex .forces, WBDS ..mkr.txt/..grf.txt and a time,vertical-force "
              ".csv")
_FORCE_COLUMN = re.compile(r"(F|COP|M|T)[xyz]?\d*|.*(force|grf|moment|torque|cop).*", re.IGNORECASE)


def _refuse_other_export(path: Path, head: bytes) -> None:
    """A tab-separated table with a ``Time`` column that mixes marker coordinates and force columns (another lab's
    text export) is not the WBDS marker file it resembles: say what it looks like and what is supported."""
    first = head.decode("utf-8", errors="replace").lstrip("\ufeff").split("\n", 1)[0].rstrip("\r")
    cols = [c.strip() for c in first.split("\t")[1:] if c.strip()]
    forces = [c for c in cols if _FORCE_COLUMN.fullmatch(c)]
    markers = sorted({c[:-1] for c in cols if c not in forces and c[-1:].upper() in ("X", "Y", "Z")})
    if not forces or not markers:
        return
    sides = {m[:1].upper() for m in markers if m[:1].upper() in ("R", "L")}
    leg = f" of the {'right' if sides == {'R'} else 'left'} side only" if len(sides) == 1 else ""
    raise DataFormatError(
        f"{path}: this looks like a text export with markers and forces in one table ({len(markers)} marker(s)"
        f"{leg}: {', '.join(markers[:4])}{'…' if len(markers) > 4 else ''}; force columns {', '.join(forces[:4])}"
        f"{'…' if len(forces) > 4 else ''}), which gaitmodels does not read; supported: {_SUPPORTED}. Export the "
        "markers as .trc and the forces as .mot (OpenSim), or as a WBDS mkr/grf pair"
    )


def detect_format(path: str | Path) -> str:
    """Format key of :data:`FORMATS` for ``path`` (extension, then content); DataFormatError when unknown."""
    path = Path(path)
    check_input_file(path)
    head = _head(path)
    if not head.strip():
        raise DataFormatError(f"{path}: the file is empty; re-export the recording")
    m = WBDS_NAME.search(path.name)
    by_ext = ("wbds_" + m["kind"].lower()) if m and path.suffix.lower() == ".txt" else _EXT.get(path.suffix.lower())
    by_content = _sniff(head)
    if by_ext is None:
        if by_content is None:
            raise DataFormatError(f"{path}: unknown format; supported are {_SUPPORTED}")
        if by_content == "wbds_mkr":
            _refuse_other_export(path, head)
        return by_content
    if by_content is not None and by_content != by_ext and by_ext not in ("csv",):
        raise DataFormatError(
            f"{path}: the extension says {by_ext} but the content looks like {by_content}; rename the file"
        )
    if by_ext == "wbds_mkr":
        _refuse_other_export(path, head)
    return by_ext


def partner_file(path: str | Path) -> Path | None:
    """The other file of a markers + forces pair by the formats' naming conventions, or None."""
    path = Path(path)
    m = WBDS_NAME.search(path.name)
    if m:
        kind = m["kind"]
        other = "grf" if kind.lower() == "mkr" else "mkr"
        cand = path.with_name(
            path.name[: m.start("kind")] + (other.upper() if kind.isupper() else other) + path.name[m.end("kind") :]
        )
        return cand if cand.is_file() else None
    suffix = path.suffix.lower()
    if suffix == ".trc":
        for c in (path.with_suffix(".forces"), path.with_name(path.stem + "_grf.mot"),
                  path.with_name(path.stem + "_grf.sto"), path.with_suffix(".mot")):  # fmt: skip
            if c.is_file():
                return c
    elif suffix == ".forces":
        c = path.with_suffix(".trc")
        return c if c.is_file() else None
    elif suffix in (".mot", ".sto"):
        stem = path.stem[:-4] if path.stem.lower().endswith("_grf") else path.stem
        c = path.with_name(stem + ".trc")
        return c if c.is_file() else None
    return None


_FORCE_HINT = re.compile(r"ground_force|force|_v[xyz]\b|\bF[xyz]\d*\b", re.IGNORECASE)


def forces_files_beside(path: str | Path) -> list[Path]:
    """Force files in the folder of a markers file whose names follow no pairing convention: ``.forces`` files
    and ``.mot``/``.sto`` files whose header names force columns (an inverse-kinematics ``.mot`` does not)."""
    path = Path(path)
    found = []
    for c in sorted(path.parent.iterdir()):
        if c == path or not c.is_file() or c.suffix.lower() not in (".forces", ".mot", ".sto"):
            continue
        if c.suffix.lower() == ".forces" or _FORCE_HINT.search(_head(c).decode("latin-1")):
            found.append(c)
    return found


def _subject_from_table(
    table: str | Path | Mapping[str, Subject], name: str
) -> tuple[Subject, dict[str, float], Path | None]:
    if isinstance(table, Mapping):
        subjects, speeds, table_path = dict(table), {}, None
    else:
        table_path = Path(table)
        subjects, speeds = read_subjects_table(table_path), read_subjects_speeds(table_path)
    m = WBDS_NAME.search(name)
    key = m["subject"].upper() if m else None
    if key is None or key not in subjects:
        key = max((k for k in subjects if name.lower().startswith(k.lower())), key=len, default=None)
    if key is None:
        raise MissingDataError(
            f"subjects table {table_path or '(mapping)'} has no row for trial {name!r} (keys: "
            f"{', '.join(list(subjects)[:10])}{' ...' if len(subjects) > 10 else ''}); "
            "add the subject or pass subject="
        )
    return subjects[key], speeds.get(key, {}), table_path


def _merge_subject(base: Subject, given: Subject, source: str = "given to read_trial (subject=)") -> Subject:
    """The known fields of ``given`` override ``base``'s (the caller's over the table's, the table's over the
    file's); sources say so (``source`` where ``given`` names none)."""
    vals, sources = {}, dict(base.sources)
    for f in ("mass_kg", "leg_length_m", "height_m", "sex", "foot_length_m", "subject_id"):
        v = getattr(given, f)
        if v is not None:
            vals[f] = v
            sources[f] = given.sources.get(f, source)
    return replace(base, **vals, sources=sources)


def read_trial(
    path: str | Path,
    *,
    forces: str | Path | None = None,
    vertical_axis: str | None = None,
    units: str | Mapping[str, str] | None = None,
    forward: str | None = None,
    subject: Subject | None = None,
    subjects_table: str | Path | Mapping[str, Subject] | None = None,
    aliases: Mapping[str, Iterable[str]] | None = None,
    mirror: bool | None = None,
    treadmill: bool | None = None,
) -> Trial:
    """Read a walking recording (or a markers + forces pair) into a lab-frame, SI :class:`Trial`.

    Parameters
    ----------
    path : the markers file, the forces file of a pair, a C3D, or a lone force file
    forces : the forces file to pair with ``path`` (overrides the naming convention)
    vertical_axis : ``"x"``, ``"y"``, ``"z"`` with optional sign: the source axis pointing up (default: read from the
        data, else the format's convention)
    units : length unit of the source (``"mm"``, ``"cm"``, ``"m"``), overriding the header; a str applies to the
        markers (or, for a forces-only trial, the COP); a mapping ``{"markers": "mm", "cop": "m"}`` sets both
    forward : source axis of the walking direction, e.g. ``"-z"``; default: detected from the data
    subject : anthropometrics to attach; its known fields override the subjects table
    subjects_table : subjects CSV (see :func:`~gaitmodels.io.wbds.read_subjects_table`) or a mapping key →
        Subject; the row whose key prefixes the trial name (``WBDS01``) is attached, and for WBDS treadmill trials
        the ``Tyy`` column sets ``belt_speed_m_s``
    aliases : extra marker names per canonical name (see :mod:`gaitmodels.markers`); used for the plausibility
        checks and direction detection
    mirror : mirror the lateral axis (True) or not (False); default: when the right-side markers lie left of the
        left-side ones (a left-handed source frame or swapped R/L labels)
    treadmill : walking on a treadmill (True) or overground (False); default: what the format states (WBDS), else
        decided from the data (pelvis progression, moving feet, stances per plate; the note says which)

    Raises
    ------
    DataFormatError, UnitsError, MissingDataError, InvalidParameterError
    """
    path = Path(path)
    if isinstance(units, Mapping):
        bad = set(units) - {"markers", "cop"}
        if bad:
            raise InvalidParameterError(f"units= keys must be 'markers' and/or 'cop', got {sorted(bad)}")
        marker_units, cop_units = units.get("markers"), units.get("cop")
    else:
        marker_units, cop_units = units, None
    fmt = detect_format(path)
    _, kind, default_vertical = FORMATS[fmt]
    notes: dict[str, str] = {"format": fmt}
    marker_path = force_path = None
    if kind == "both":
        marker_path = path
        if forces is not None:
            raise InvalidParameterError(f"{path}: a C3D file holds its own force platforms; do not pass forces=")
    elif kind == "markers":
        marker_path = path
        force_path = Path(forces) if forces is not None else partner_file(path)
        notes["partner"] = (
            f"forces from {force_path.name} ({'forces= argument' if forces is not None else 'naming convention'})"
            if force_path else "no forces file found (by naming convention); markers only"
        )
        if force_path is None:
            beside = forces_files_beside(path)
            if len(beside) == 1:
                force_path = beside[0]
                notes["partner"] = (f"forces from {force_path.name}: the only forces file beside {path.name} (its "
                                    "name follows no pairing convention; pass --forces FILE to choose another)")
            elif beside:
                notes["partner"] = (f"{len(beside)} forces files beside {path.name} "
                                    f"({', '.join(b.name for b in beside[:5])}) and none named after it: markers "
                                    "only; pass --forces FILE")
    else:
        if forces is not None:
            raise InvalidParameterError(
                f"{path} is itself a force file; pass the markers file as path and this one as forces="
            )
        force_path = path
        marker_path = partner_file(path) if fmt != "csv" else None
        if marker_path is not None:
            notes["partner"] = f"markers from {marker_path.name} (naming convention)"

    rec_m = rec_f = None
    if marker_path is not None:
        m_fmt = fmt if marker_path == path else detect_format(marker_path)
        m_reader, m_kind, _ = FORMATS[m_fmt]
        if m_kind not in ("markers", "both"):
            raise DataFormatError(f"{marker_path}: expected a markers file, found format {m_fmt}")
        rec_m = m_reader(marker_path, units=marker_units)
        default_vertical = FORMATS[m_fmt][2]
    if force_path is not None:
        f_fmt = detect_format(force_path)
        f_reader, f_kind, f_vertical = FORMATS[f_fmt]
        if f_kind != "forces":
            raise DataFormatError(f"{force_path}: expected a force file, found format {f_fmt}")
        cop = cop_units if marker_path is not None else (cop_units or marker_units)
        rec_f = f_reader(force_path) if f_fmt == "csv" else f_reader(force_path, units=cop)
        if marker_path is None:
            default_vertical = f_vertical
    for rec in (rec_m, rec_f):
        if rec is not None:
            notes.update(rec.notes)
    raw = RawRecording(
        markers=rec_m.markers if rec_m else None,
        plates=(rec_m.plates if rec_m else ()) + (rec_f.plates if rec_f else ()),
        treadmill=next((r.treadmill for r in (rec_m, rec_f) if r is not None and r.treadmill is not None), None),
    )
    markers, plates, decided, frame_notes = to_lab(
        raw.markers, raw.plates, path=path, vertical_axis=vertical_axis, default_vertical=default_vertical,
        forward=forward, treadmill=raw.treadmill if treadmill is None else treadmill, aliases=aliases, mirror=mirror,
    )  # fmt: skip
    notes.update(frame_notes)
    if treadmill is not None:
        kind = "treadmill" if treadmill else "overground"
        notes["treadmill"] = f"{kind} (given by --treadmill / --overground, Python: treadmill={treadmill})"
    treadmill = decided

    files = [p for p in (marker_path, force_path) if p is not None]
    subj = next((r.subject for r in (rec_m, rec_f) if r is not None and r.subject is not None), Subject())
    belt = None
    if subjects_table is not None:  # the table's values override the file's (C3D PROCESSING)
        table_subj, speeds, table_path = _subject_from_table(subjects_table, path.name)
        subj = _merge_subject(subj, table_subj, f"subjects table {table_path or '(mapping)'}")
        if table_path is not None:
            files.append(table_path)
        m = WBDS_NAME.search(path.name)
        if m and m["mode"].upper() == "T":
            col = f"T{int(m['trial']):02d}"
            belt = speeds.get(col)
            if belt is not None:
                notes["belt_speed"] = f"{belt} m/s from column {col} of {table_path.name if table_path else 'table'}"
    if subject is not None:
        subj = _merge_subject(subj, subject)
    return Trial(
        source=path, markers=markers, plates=plates, subject=subj, treadmill=treadmill,
        belt_speed_m_s=belt, files=tuple(files), notes=notes,
    )  # fmt: skip
