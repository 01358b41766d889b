"""What a study is: the trials (a WBDS-layout folder or a manifest CSV), the analyses, their options, the tasks.

One task = one (trial, analysis). Its key is the sha256 of everything that determines its result (decision, DESIGN
"Studies at scale"): the bytes of the trial file and of its partner file (forces of a markers + forces pair), the
subject values used (mass, leg length, foot length, belt speed), the analysis name and version, and the resolved
options as JSON with sorted keys, plus the trial id (so one file listed twice stays two tasks). Editing a file, a
subject value or an option gives a new key, so the task runs again; moving the data folder does not.

Data sources:

* **WBDS folder** (:func:`discover_wbds`): trial files ``WBDSxxwalkTyymkr.txt`` (+ ``..grf.txt``), or ``..grf.txt``
  alone, and overground passes ``WBDSxxwalkOnnCmkr.txt``; the subjects table given, or found by name in the folder
  (``*subjects*.csv``, ``WBDSinfo.csv``/``.xlsx``) or else ``WBDSinfo`` one folder up (where
  ``gaitmodels data fetch`` puts it). The speed label is the treadmill trial ``Tyy`` (belt speed from its column
  of the table) or the overground condition ``OS``/``OC``/``OF`` (all passes of one condition form one group).
* **Manifest CSV** (:func:`read_manifest`): one row per trial; ``#`` lines are comments; columns ``trial`` (path,
  relative to the manifest's folder; required), ``forces`` (partner file), ``subject``, ``mass_kg``, ``leg_m`` (or
  ``leg_length_m``), ``foot_length_m``, ``height_m``, ``speed_label``, ``speed_m_s`` (belt speed; or
  ``belt_speed_m_s``), ``condition``, ``style`` (the walking style the subject was asked to walk in —
  ``small_broken_steps``, ``inefficient`` or ``inverted_pendulum`` — against which the report scores the
  roll-factor classification, Xiang et al. 2023 Table 1) and ``aliases`` (the lab's own marker names,
  ``RASI=Hip_R_Front; LASI=Hip_L_Front``, as ``--alias`` on the command line), ``sex`` (``male``/``female``, the
  Zhao models' segment fractions; as ``--sex``) and the reader's frame overrides ``vertical_axis`` (``z``, ``-y``),
  ``units`` (``mm``, ``cm``, ``m``), ``forward`` (``-z``), ``mirror`` and ``treadmill`` (``true``/``false``), as
  the command line's ``--vertical-axis``, ``--units``, ``--forward``, ``--mirror``/``--no-mirror`` and
  ``--treadmill``/``--overground``. Empty cells are unknown
  (or: detected from the data). A task's reason names the column that fixes it (:mod:`gaitmodels.study.advice`).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from gaitmodels.errors import DataFormatError, InvalidParameterError, MissingDataError
from gaitmodels.io.files import check_columns, check_input_file

__all__ = ["TrialSpec", "Task", "StudyDefinition", "discover_wbds", "read_manifest", "load_definition", "file_digest"]


@dataclass(frozen=True)
class TrialSpec:
    """One trial of a study and the subject values to use with it.

    Attributes
    ----------
    trial_id : unique name in the study (file stem without ``mkr``/``grf`` for WBDS, the manifest's file stem).
    path : the file passed to :func:`~gaitmodels.io.read_trial`; forces : its partner file, or None.
    subject_id, mass_kg, leg_length_m, foot_length_m, height_m : subject values (None = unknown).
    speed_label : the speed group of the statistics (e.g. ``"T05"``); speed_m_s : treadmill belt speed or None.
    condition : free label (e.g. ``"treadmill"``).
    style : the labelled walking style of the trial (Xiang et al. 2023), ``""`` when not labelled; not part of the
        task key (it does not change any result, only how the report scores them).
    aliases : ``(canonical, source name)`` pairs: markers renamed to canonical names when the trial is read (part
        of the task key).
    sex : ``"male"``, ``"female"`` or None (the subject's; part of the task key when given).
    reader : ``(name, value)`` frame overrides of :func:`~gaitmodels.io.read_trial` (``vertical_axis``, ``units``,
        ``forward``, ``mirror``, ``treadmill``), as text; part of the task key when given.
    problem : why the trial cannot be processed, found while defining the study (e.g. no subject row); its tasks
        are recorded as unprocessable with this reason.
    """

    trial_id: str
    path: Path
    forces: Path | None = None
    subject_id: str = ""
    mass_kg: float | None = None
    leg_length_m: float | None = None
    foot_length_m: float | None = None
    speed_label: str = ""
    speed_m_s: float | None = None
    condition: str = ""
    problem: str | None = None
    style: str = ""
    aliases: tuple[tuple[str, str], ...] = ()
    height_m: float | None = None
    sex: str | None = None
    reader: tuple[tuple[str, str], ...] = ()

    def subject_values(self) -> dict[str, float | str | None]:
        """The values that enter the task key (they change the result)."""
        return {"mass_kg": self.mass_kg, "leg_length_m": self.leg_length_m, "foot_length_m": self.foot_length_m,
                "speed_m_s": self.speed_m_s} | ({"height_m": self.height_m} if self.height_m is not None else {}) | (
                    {"sex": self.sex} if self.sex is not None else {})

    def to_row(self) -> dict[str, Any]:
        d = asdict(self)
        d["path"], d["forces"] = str(self.path), None if self.forces is None else str(self.forces)
        return d


@dataclass(frozen=True)
class Task:
    """One (trial, analysis) with its resolved options and content key."""

    key: str
    trial: TrialSpec
    analysis: str
    options: Mapping[str, Any]

    @property
    def options_json(self) -> str:
        return canonical_json(self.options)


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and no whitespace (the form hashed into task keys)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def file_digest(path: Path | None) -> str:
    """sha256 of a file's bytes; ``"none"`` for no file and ``"missing:<name>"`` for one that cannot be read."""
    if path is None:
        return "none"
    h = hashlib.sha256()
    try:
        with Path(path).open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return f"missing:{Path(path).name}"
    return h.hexdigest()


@dataclass(frozen=True)
class StudyDefinition:
    """Trials × analyses with options (see :func:`load_definition`).

    Attributes
    ----------
    trials : tuple of TrialSpec
    analyses : analysis names of :mod:`gaitmodels.study.analyses`, in run order
    options : per-analysis overrides ``{"cycles": {"min_cycles": 10}}``; a ``"*"`` entry applies to every analysis
        that has the option
    source : the folder or manifest the trials came from; kind : ``"wbds"`` or ``"manifest"``
    synthetic : True when the data set says it is synthetic (a ``SYNTHETIC_README.txt`` beside the trials)
    """

    trials: tuple[TrialSpec, ...]
    analyses: tuple[str, ...]
    options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    source: str = ""
    kind: str = "manifest"
    synthetic: bool = False

    def __post_init__(self) -> None:
        ids = [t.trial_id for t in self.trials]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            files = "; ".join(f"{i!r}: " + ", ".join(str(t.path) for t in self.trials if t.trial_id == i)
                              for i in dup[:5])
            raise InvalidParameterError(
                f"{self.source}: trial ids must be unique in a study; repeated: {files}. Add a trial_id column to "
                "the manifest with one id per row (the id defaults to the file name without its extension)")
        from gaitmodels.study.analyses import get_analysis

        for name in self.analyses:
            get_analysis(name)
        unknown = set(self.options) - set(self.analyses) - {"*"}
        if unknown:
            raise InvalidParameterError(f"options given for analyses not in the study: {sorted(unknown)}")

    def tasks(self) -> list[Task]:
        """Every task, trial-major (the trial's analyses in :attr:`analyses` order)."""
        from gaitmodels.study.analyses import get_analysis, resolve_options

        digests: dict[Path | None, str] = {}
        out = []
        for t in self.trials:
            for p in (t.path, t.forces):
                if p not in digests:
                    digests[p] = file_digest(p)
            for name in self.analyses:
                overrides = {k: v for k, v in self.options.get("*", {}).items()
                             if k in get_analysis(name).defaults} | dict(self.options.get(name, {}))
                opts = resolve_options(name, overrides)
                payload = canonical_json({
                    "trial_id": t.trial_id, "trial": digests[t.path], "partner": digests[t.forces],
                    "subject": t.subject_values(),
                    "analysis": name, "version": get_analysis(name).version, "options": opts,
                } | ({"aliases": [list(a) for a in t.aliases]} if t.aliases else {})
                  | ({"reader": [list(r) for r in t.reader]} if t.reader else {}))
                key = hashlib.sha256(payload.encode()).hexdigest()
                out.append(Task(key, t, name, opts))
        return out

    def describe(self) -> dict[str, Any]:
        """JSON-ready description (stored in the results database)."""
        return {"source": self.source, "kind": self.kind, "synthetic": self.synthetic,
                "analyses": list(self.analyses),
                "options": {k: dict(v) for k, v in self.options.items()}, "n_trials": len(self.trials)}


# --- WBDS folder -----------------------------------------------------------------------------------------------
def _wbds_file(p: Path) -> re.Match[str] | None:
    """The WBDS name parts of a trial file ``WBDS..walk..mkr.txt`` / ``..grf.txt`` (None for any other file)."""
    from gaitmodels.io.wbds import WBDS_NAME

    return WBDS_NAME.fullmatch(p.stem) if p.suffix.lower() == ".txt" and p.is_file() else None


def _find_subjects_table(directory: Path) -> Path:
    def tables(folder: Path, patterns: tuple[str, ...]) -> list[Path]:
        found = sorted({p for pat in patterns for p in folder.glob(pat) if p.is_file()})
        csv_stems = {p.stem for p in found if p.suffix.lower() == ".csv"}
        return [p for p in found if p.suffix.lower() == ".csv" or p.stem not in csv_stems]  # CSV over its .xlsx

    cands = tables(directory, ("*subjects*.csv", "WBDSinfo*.csv", "WBDSinfo*.xlsx")) or tables(
        directory.parent, ("WBDSinfo*.csv", "WBDSinfo*.xlsx"))
    if len(cands) == 1:
        return cands[0]
    if not cands:
        raise MissingDataError(
            f"{directory}: no subjects table found (looked for *subjects*.csv and WBDSinfo.csv/.xlsx here and "
            "WBDSinfo one folder up); pass --subjects FILE (columns subject, mass_kg, leg_m, T01..T08)")
    raise InvalidParameterError(f"{directory}: several subjects tables ({', '.join(c.name for c in cands)}); "
                                "pass --subjects FILE to choose one")


def discover_wbds(directory: str | Path, *, subjects_table: str | Path | None = None) -> list[TrialSpec]:
    """Trials of a WBDS-layout folder with their subject values from the subjects table (see module docstring)."""
    from gaitmodels.io.wbds import read_subjects_speeds, read_subjects_table

    directory = Path(directory)
    if not directory.is_dir():
        raise DataFormatError(f"{directory}: not a folder; give a WBDS-layout folder or a manifest CSV")
    files: dict[str, dict[str, Path]] = {}
    names: dict[str, re.Match[str]] = {}
    for p in sorted(directory.iterdir()):
        if m := _wbds_file(p):
            stem = p.stem[: m.start("kind")]
            files.setdefault(stem, {})[m["kind"].lower()] = p
            names[stem] = m
    if not files:
        raise MissingDataError(f"{directory}: no WBDS trial files (WBDSxxwalkTyymkr.txt / ..grf.txt) found")
    table = Path(subjects_table) if subjects_table is not None else _find_subjects_table(directory)
    subjects, speeds = read_subjects_table(table), read_subjects_speeds(table)
    out = []
    for stem, kinds in files.items():
        m = names[stem]
        treadmill = m["mode"].upper() == "T"
        key = m["subject"].upper()
        label = (f"T{int(m['trial']):02d}" if treadmill
                 else f"O{m['condition'].upper()}" if m["condition"] else f"O{int(m['trial']):02d}")
        path = kinds.get("mkr") or kinds["grf"]
        forces = kinds.get("grf") if "mkr" in kinds else None
        s = subjects.get(key)
        problem = None if s is not None else f"subject {key} has no row in the subjects table {table.name}"
        out.append(TrialSpec(
            trial_id=stem, path=path, forces=forces, subject_id=key,
            mass_kg=s.mass_kg if s else None, leg_length_m=s.leg_length_m if s else None,
            foot_length_m=s.foot_length_m if s else None, height_m=s.height_m if s else None, speed_label=label,
            speed_m_s=speeds.get(key, {}).get(label) if treadmill else None,
            condition="treadmill" if treadmill else "overground", problem=problem,
        ))  # fmt: skip
    return out


# --- manifest --------------------------------------------------------------------------------------------------
_READER_COLUMNS = ("vertical_axis", "units", "forward", "mirror", "treadmill")
_MANIFEST_COLUMNS = {"trial", "forces", "subject", "mass_kg", "leg_m", "leg_length_m", "foot_length_m", "height_m",
                     "speed_label", "speed_m_s", "belt_speed_m_s", "condition", "trial_id", "style",
                     "aliases", "sex", *_READER_COLUMNS}  # fmt: skip
_READER_VALUES = {"vertical_axis": re.compile(r"[+-]?[xyz]"), "forward": re.compile(r"[+-]?[xyz]"),
                  "units": re.compile(r"mm|cm|m"), "mirror": re.compile(r"true|false"),
                  "treadmill": re.compile(r"true|false")}


def _cell(row: pd.Series, *names: str) -> str | None:
    for n in names:
        if n in row.index:
            v = row[n]
            if v is not None and not (isinstance(v, float) and math.isnan(v)) and str(v).strip() != "":
                return str(v).strip()
    return None


def _positive(row: pd.Series, path: Path, line: int, *names: str) -> float | None:
    text = _cell(row, *names)
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError as exc:
        raise DataFormatError(f"{path}, row {line}: {names[0]} is {text!r}, not a number") from exc
    if not (math.isfinite(v) and v > 0):
        raise DataFormatError(f"{path}, row {line}: {names[0]} is {v:g}; it must be a positive number")
    return v


def _style(row: pd.Series, path: Path, line: int) -> str:
    from gaitmodels.models.rocker import STYLES

    style = _cell(row, "style") or ""
    if style and style not in STYLES:
        raise DataFormatError(f"{path}, row {line}: style is {style!r}; it must be one of {', '.join(STYLES)} "
                              "(or empty)")
    return style


def _sex(row: pd.Series, path: Path, line: int) -> str | None:
    sex = _cell(row, "sex")
    if sex is not None and sex.lower() not in ("male", "female"):
        raise DataFormatError(f"{path}, row {line}: sex is {sex!r}; it must be male or female (or empty)")
    return None if sex is None else sex.lower()


def _reader(row: pd.Series, path: Path, line: int) -> tuple[tuple[str, str], ...]:
    out = []
    for name in _READER_COLUMNS:
        value = _cell(row, name)
        if value is None:
            continue
        if not _READER_VALUES[name].fullmatch(value.lower()):
            raise DataFormatError(f"{path}, row {line}: {name} is {value!r}; it must match "
                                  f"{_READER_VALUES[name].pattern} (or be empty: detected from the data)")
        out.append((name, value.lower()))
    return tuple(out)


def _aliases(row: pd.Series, path: Path, line: int) -> tuple[tuple[str, str], ...]:
    from gaitmodels.markers import parse_alias

    try:
        return tuple(parse_alias(a) for a in (_cell(row, "aliases") or "").split(";") if a.strip())
    except InvalidParameterError as exc:
        raise DataFormatError(f"{path}, row {line}, aliases: {exc} (separate several with ';')") from exc


def read_manifest(path: str | Path) -> list[TrialSpec]:
    """Trials listed in a manifest CSV (columns in the module docstring)."""
    path = Path(path)
    check_input_file(path, what="manifest")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        line = exc.object[: exc.start].count(b"\n") + 1
        raise DataFormatError(f"{path}, line {line}: not UTF-8 text (byte {exc.object[exc.start]:#04x}); save the "
                              "manifest as UTF-8") from None
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read the manifest ({exc.strerror or exc})") from exc
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise DataFormatError(f"{path}, line {line}: a NUL byte; a manifest is plain CSV text — re-save it")
    body = "\n".join(ln for ln in text.splitlines() if not ln.lstrip().startswith("#"))
    check_columns(body.lstrip("\n").split("\n", 1)[0].count(",") + 1, path=path, where="the manifest header")
    rows = list(csv.reader(io.StringIO(body)))
    for n, fields in enumerate(rows[1:], start=2):  # more fields than the header (shorter rows: empty cells)
        if rows and any(f.strip() for f in fields[len(rows[0]):]):
            raise DataFormatError(f"{path}, row {n}: {len(fields)} fields under a header of {len(rows[0])} "
                                  f"({', '.join(rows[0])}); quote a value that holds a comma, or fix the row")
    try:
        with warnings.catch_warnings():  # extra fields were checked to be empty above: pandas may drop them
            warnings.simplefilter("ignore", pd.errors.ParserWarning)
            df = pd.read_csv(io.StringIO(body), dtype=str, keep_default_na=False, index_col=False)
    except (ValueError, pd.errors.ParserError) as exc:
        raise DataFormatError(f"{path}: cannot parse the manifest CSV ({str(exc).splitlines()[0][:160]})") from exc
    df.columns = [str(c).strip() for c in df.columns]
    if "trial" not in df.columns:
        raise DataFormatError(f"{path}: a manifest needs a 'trial' column (file path); found {list(df.columns)}")
    unknown = set(df.columns) - _MANIFEST_COLUMNS
    if unknown:
        raise DataFormatError(f"{path}: unknown manifest column(s) {sorted(unknown)}; "
                              f"known: {sorted(_MANIFEST_COLUMNS)}")
    base = path.parent
    out = []
    for i, row in df.iterrows():
        line = int(i) + 2
        trial = _cell(row, "trial")
        if trial is None:
            raise DataFormatError(f"{path}, row {line}: the trial cell is empty")
        p = Path(trial) if Path(trial).is_absolute() else base / trial
        forces = _cell(row, "forces")
        fp = None if forces is None else (Path(forces) if Path(forces).is_absolute() else base / forces)
        out.append(TrialSpec(
            trial_id=_cell(row, "trial_id") or Path(trial).stem, path=p, forces=fp,
            subject_id=_cell(row, "subject") or "", mass_kg=_positive(row, path, line, "mass_kg"),
            leg_length_m=_positive(row, path, line, "leg_m", "leg_length_m"),
            foot_length_m=_positive(row, path, line, "foot_length_m"), speed_label=_cell(row, "speed_label") or "",
            height_m=_positive(row, path, line, "height_m"),
            speed_m_s=_positive(row, path, line, "speed_m_s", "belt_speed_m_s"),
            condition=_cell(row, "condition") or "", style=_style(row, path, line),
            aliases=_aliases(row, path, line), sex=_sex(row, path, line), reader=_reader(row, path, line),
        ))  # fmt: skip
    if not out:
        raise MissingDataError(f"{path}: the manifest lists no trials")
    return out


def load_definition(
    data: str | Path,
    *,
    analyses: Sequence[str] | None = None,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    subjects_table: str | Path | None = None,
) -> StudyDefinition:
    """A study over ``data`` (WBDS folder or manifest ``.csv``); ``analyses`` default to
    :data:`~gaitmodels.study.analyses.DEFAULT_ANALYSES`."""
    from gaitmodels.study.analyses import DEFAULT_ANALYSES

    data = Path(data)
    if data.is_dir():
        trials, kind, folder = discover_wbds(data, subjects_table=subjects_table), "wbds", data
    elif data.suffix.lower() == ".csv":
        if subjects_table is not None:
            raise InvalidParameterError("--subjects applies to a WBDS folder; a manifest carries the subject values")
        trials, kind, folder = read_manifest(data), "manifest", data.parent
    else:
        raise DataFormatError(f"{data}: give a WBDS-layout folder or a manifest .csv (no such folder or CSV)")
    from gaitmodels.synthetic import SYNTHETIC_LABEL

    return StudyDefinition(
        trials=tuple(trials), analyses=tuple(analyses or DEFAULT_ANALYSES), options=dict(options or {}),
        source=str(data), kind=kind, synthetic=(folder / f"{SYNTHETIC_LABEL}_README.txt").is_file(),
    )
