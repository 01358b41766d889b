"""C3D files through ezc3d: markers (``POINT``) and force platforms (ezc3d ``extract_forceplat_data``).

Markers are in the file's ``POINT:UNITS`` (converted to m) and lab axes (Z is usually vertical); samples with a
negative residual (ezc3d gives NaN) or exactly (0, 0, 0) are missing → NaN, never zero. Duplicate labels (e.g.
``RKNE`` twice in c3d.org's ``Gait.c3d``, the second being the medial knee)
are renamed to their ``POINT:DESCRIPTIONS``
entry when that is unique, else ``<label>_2``; the rename is noted. Force platforms: force [N], centre of pressure
and the moment ``Tz`` (free moment vector) as ezc3d computes them in the lab frame, in the file's units.

ezc3d can hang, crash or allocate without bound on corrupt files, so it runs in a child process with a memory
cap (``RLIMIT_AS``: what the child has at start plus ``GAITMODELS_C3D_MEMORY_MB``, default 1024) and a wall-clock
limit (``GAITMODELS_C3D_TIMEOUT_S``, default 5 s + 0.5 s per MB of the file); a crash, a hang or the cap becomes a DataFormatError. The
header and the parameter-section chain are validated in Python first (:func:`_validate`); anything inconsistent is
a :class:`~gaitmodels.errors.DataFormatError`.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np

from gaitmodels.errors import DataFormatError
from gaitmodels.io._text import RawMarkers, RawPlate, RawRecording, length_scale
from gaitmodels.io.files import check_input_file, limits
from gaitmodels.trial import HUMAN_RANGES, Subject

__all__ = ["read_c3d", "is_c3d", "MODEL_OUTPUT_PARAMETERS", "PROCESSING_FIELDS"]

#: POINT parameters that list the labels of points holding model outputs (joint angles, forces, moments, powers,
#: scalars as Vicon Nexus and Workstation store them), which are no marker positions.
MODEL_OUTPUT_PARAMETERS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
#: A label named like a model output (``LKneeAngles``, ``RHipMoment``, ``RHipPower``, ``RGroundReactionForce``,
#: ``RNormalisedGRF``), for files whose POINT group does not list them.
_MODEL_OUTPUT_NAME = re.compile(r".+(angles?|forces?|moments?|powers?|grf)", re.IGNORECASE)
#: An unlabelled point (Vicon writes ``*6``, ``*7``; others ``Unlabeled12``).
_UNLABELLED = re.compile(r"\*\d+|unlabell?ed[ _]?\d*", re.IGNORECASE)
#: PROCESSING parameter → (Subject field, metres or kg per unit): Vicon's subject parameters, mass in kg, lengths in
#: mm. ``LegLength`` or the mean of ``LLegLength`` and ``RLegLength``.
PROCESSING_FIELDS = {"Bodymass": ("mass_kg", 1.0), "Height": ("height_m", 1e-3), "LegLength": ("leg_length_m", 1e-3),
                     "LLegLength": ("leg_length_m", 1e-3), "RLegLength": ("leg_length_m", 1e-3)}

_MOMENT_UNITS = {"nmm": 1e-3, "n.mm": 1e-3, "n·mm": 1e-3, "nm": 1.0, "n.m": 1.0, "n·m": 1.0}


def is_c3d(head: bytes) -> bool:
    """True when the first bytes look like a C3D header (byte 2 = 0x50)."""
    return len(head) >= 2 and head[1] == 0x50 and head[0] >= 2


def _validate(path: Path, data: bytes) -> None:
    """Check the header and parameter section so that ezc3d never sees a structurally broken file."""

    def bad(what: str) -> DataFormatError:
        return DataFormatError(f"{path}: not a valid C3D file ({what}); the file is corrupt or truncated")

    size = len(data)
    if size < 512 or not is_c3d(data):
        raise bad("no C3D header: byte 2 must be 0x50")
    ps = (data[0] - 1) * 512
    if ps + 512 > size:
        raise bad("parameter section beyond the end of the file")
    n_blocks, proc = data[ps + 2], data[ps + 3]
    if proc not in (84, 85, 86) or n_blocks == 0:
        raise bad(f"processor type {proc} / {n_blocks} parameter blocks")
    end = "<" if proc in (84, 85) else ">"
    if ps + 512 * n_blocks > size:
        raise bad("parameter blocks beyond the end of the file")
    words = struct.unpack(end + "256h", data[:512])
    n_points, n_analog, first, last, data_block = words[1], words[2], words[3], words[4], words[8]
    float_data = (data[13] & 0x80) if proc == 85 else struct.unpack(end + "f", data[12:16])[0] < 0
    if n_points < 0 or n_analog < 0 or data_block < 1 or (data_block - 1) * 512 > size:
        raise bad("negative counts or data start outside the file")
    n_frames = (last & 0xFFFF) - (first & 0xFFFF) + 1
    frame_bytes = (4 * n_points + n_analog) * (4 if float_data else 2)
    if n_frames > 0 and (data_block - 1) * 512 + n_frames * frame_bytes > size:
        raise bad(f"header promises {n_frames} frames of {frame_bytes} bytes, more than the file holds")
    # walk the parameter chain: name length, group id, name, offset to next, then (parameters) type/dims/data
    groups: dict[int, str] = {}
    scalars: dict[tuple[int, str], float] = {}
    pos, stop, seen = ps + 4, ps + 512 * n_blocks, 0
    while pos + 2 <= stop:
        n_chars = abs(struct.unpack("b", data[pos : pos + 1])[0])
        if n_chars == 0:
            break
        group_id = struct.unpack("b", data[pos + 1 : pos + 2])[0]
        name_end = pos + 2 + n_chars
        if name_end + 2 > stop:
            raise bad("parameter record beyond the parameter section")
        name = data[pos + 2 : name_end].decode("ascii", "replace").upper()
        offset = struct.unpack(end + "h", data[name_end : name_end + 2])[0]
        nxt = name_end + offset
        if group_id < 0:
            groups[-group_id] = name
        elif group_id > 0:  # a parameter: type, ndims, dims, data
            q = name_end + 2
            if q + 2 > stop:
                raise bad("parameter header cut off")
            kind, ndim = struct.unpack("b", data[q : q + 1])[0], data[q + 1]
            if kind not in (-1, 1, 2, 4) or q + 2 + ndim > stop:
                raise bad(f"parameter of unknown type {kind}")
            n = int(np.prod(list(data[q + 2 : q + 2 + ndim]), dtype=np.int64)) if ndim else 1
            start = q + 2 + ndim
            if start + n * abs(kind) > stop or (offset != 0 and start + n * abs(kind) > nxt):
                raise bad("parameter data overruns its record")
            if n >= 1 and kind == 2:
                scalars[(group_id, name)] = struct.unpack(end + "H", data[start : start + 2])[0]
            elif n >= 1 and kind == 4 and proc != 85:
                scalars[(group_id, name)] = struct.unpack(end + "f", data[start : start + 4])[0]
        if offset == 0:
            break
        if offset < 0 or nxt <= pos or nxt > stop:
            raise bad("broken parameter chain")
        pos, seen = nxt, seen + 1
        if seen > 100_000:
            raise bad("endless parameter chain")
    # the parameters that size the data section (ezc3d trusts them over the header)
    par = {(groups.get(g, "?"), n): v for (g, n), v in scalars.items()}
    values = [v for v in par.values()]
    if not all(np.isfinite(v) for v in values):
        raise bad("non-finite parameter value")
    frames = max(n_frames, int(par.get(("POINT", "FRAMES"), 0)))
    points = max(n_points, int(par.get(("POINT", "USED"), 0)))
    ratio = par.get(("ANALOG", "RATE"), 0.0) / max(par.get(("POINT", "RATE"), 0.0), 1e-9)
    analog = max(n_analog, int(par.get(("ANALOG", "USED"), 0) * min(max(ratio, 0.0), 1e6)))
    need = (data_block - 1) * 512 + frames * (4 * points + analog) * (4 if float_data else 2)
    if frames > 0 and need > size:
        raise bad(f"the parameters promise {frames} frames of {points} points and {analog} analog values, more "
                  "than the file holds")


def _cap_memory(extra_bytes: int) -> None:  # pragma: no cover - runs in the child process
    """Limit this process's address space to what it has now plus ``extra_bytes`` (``RLIMIT_AS``; Linux)."""
    try:
        import resource

        with open("/proc/self/statm", encoding="ascii") as fh:
            now = int(fh.read().split()[0]) * resource.getpagesize()
        resource.setrlimit(resource.RLIMIT_AS, (now + extra_bytes, now + extra_bytes))
    except (ImportError, OSError, ValueError):  # no /proc or no RLIMIT_AS: the wall-clock limit still holds
        pass


def _out_of_memory(exc: BaseException) -> bool:
    """Python's MemoryError or C++'s std::bad_alloc as ezc3d's binding passes it on."""
    return isinstance(exc, MemoryError) or "bad_alloc" in str(exc)


def _ezc3d_child(path: str, conn, memory_bytes: int) -> None:  # pragma: no cover - runs in the child process
    """Read with ezc3d under a memory cap and send plain arrays and strings back (ezc3d objects do not pickle)."""
    try:
        _cap_memory(memory_bytes)
        import ezc3d

        note = ""
        try:
            c = ezc3d.c3d(path, extract_forceplat_data=True)
        except Exception as exc:  # noqa: BLE001 - the C++ binding raises many types
            if _out_of_memory(exc):
                raise
            c = ezc3d.c3d(path)
            note = f"force platforms could not be extracted ({exc}); markers only"
        parameters = {group: {k: {"value": v["value"]} for k, v in c["parameters"][group].items()
                              if isinstance(v, dict) and "value" in v}
                      for group in ("POINT", "PROCESSING") if group in c["parameters"]}
        platforms = [
            {"force": np.asarray(fp["force"]), "center_of_pressure": np.asarray(fp["center_of_pressure"]),
             "Tz": np.asarray(fp["Tz"]), "unit_position": str(fp.get("unit_position", "mm")),
             "unit_moment": str(fp.get("unit_moment", "Nmm")), "unit_force": str(fp.get("unit_force", "N"))}
            for fp in c["data"].get("platform", [])
        ]
        conn.send(("ok", {
            "parameters": parameters, "note": note, "platforms": platforms,
            "point_rate": float(c["header"]["points"]["frame_rate"]),
            "analog_rate": float(c["header"]["analogs"]["frame_rate"]),
            "points": np.asarray(c["data"]["points"]),
            "residuals": np.asarray(c["data"]["meta_points"]["residuals"]),
        }))
    except Exception as exc:  # noqa: BLE001
        conn.send(("memory", "") if _out_of_memory(exc) else ("error", str(exc)))
    finally:
        conn.close()


def _read_isolated(path: Path) -> dict:
    """Run ezc3d in a child process with a memory cap and a wall-clock limit (:func:`~gaitmodels.io.files.limits`:
    ``GAITMODELS_C3D_MEMORY_MB``, ``GAITMODELS_C3D_TIMEOUT_S``): on some corrupt files it allocates without bound,
    segfaults or hangs, which must not take the caller (or a whole study) down with it. Each becomes a
    :class:`DataFormatError` within the limits."""
    import multiprocessing as mp
    import sys

    lim = limits()
    memory_mb = lim.c3d_memory_bytes / 2**20
    timeout_s = lim.c3d_timeout_s or 5.0 + 0.5 * path.stat().st_size / 2**20
    raise_it = ("if the file is right (a long or high-rate recording), raise GAITMODELS_C3D_MEMORY_MB "
                f"(now {memory_mb:.0f} MB)")
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    receiver, sender = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_ezc3d_child, args=(str(path), sender, lim.c3d_memory_bytes), daemon=True)
    proc.start()
    sender.close()
    try:
        if not receiver.poll(timeout_s):
            raise DataFormatError(f"{path}: ezc3d did not finish reading within {timeout_s:.3g} s; the C3D file is "
                                  "probably corrupt — re-export it (if it is right and very large, raise "
                                  "GAITMODELS_C3D_TIMEOUT_S)")
        try:
            status, payload = receiver.recv()
        except EOFError:
            proc.join(5)
            raise DataFormatError(f"{path}: ezc3d crashed reading this C3D file (exit code {proc.exitcode}); the "
                                  f"file is corrupt — re-export it; {raise_it}") from None
    finally:
        receiver.close()
        if proc.is_alive():
            proc.kill()
        proc.join(5)
    if status == "memory":
        raise DataFormatError(f"{path}: reading this C3D file needed more than {memory_mb:.0f} MB, so its header or "
                              f"parameters are corrupt — re-export it; {raise_it}")
    if status != "ok":
        raise DataFormatError(f"{path}: ezc3d cannot read this C3D file ({payload}); it is corrupt")
    return payload


def _value(params: dict, group: str, name: str, default=None):
    try:
        return params[group][name]["value"]
    except (KeyError, TypeError):
        return default


def _labels(params: dict, n: int) -> tuple[list[str], list[str]]:
    labels = [str(s).strip() for s in _value(params, "POINT", "LABELS", [])]
    k = 2
    while len(labels) < n and _value(params, "POINT", f"LABELS{k}") is not None:
        labels += [str(s).strip() for s in _value(params, "POINT", f"LABELS{k}")]
        k += 1
    labels = (labels + [f"point_{i + 1}" for i in range(len(labels), n)])[:n]
    desc = [str(s).strip() for s in _value(params, "POINT", "DESCRIPTIONS", [])][:n]
    desc += [""] * (n - len(desc))
    return labels, desc


def _physical(labels: list[str], params: dict) -> tuple[np.ndarray, str | None]:
    """Which points are labelled markers (True), not model outputs (listed in a POINT parameter of
    :data:`MODEL_OUTPUT_PARAMETERS` or named like one) or unlabelled points (``*6``); and the note that counts
    what was left out (None when nothing was)."""
    listed = {str(lab).strip(): group.lower() for group in MODEL_OUTPUT_PARAMETERS
              for lab in _value(params, "POINT", group, None) or []}
    outputs: dict[str, list[str]] = {}
    unlabelled = []
    keep = np.ones(len(labels), dtype=bool)
    for i, lab in enumerate(labels):
        if _UNLABELLED.fullmatch(lab):
            unlabelled.append(lab)
        elif lab in listed or _MODEL_OUTPUT_NAME.fullmatch(lab):
            outputs.setdefault(listed.get(lab, "named like a model output"), []).append(lab)
        else:
            continue
        keep[i] = False
    if keep.all():
        return keep, None

    def some(names: list[str]) -> str:
        return ", ".join(names[:5]) + (f", … ({len(names)})" if len(names) > 5 else "")

    left = []
    if outputs:
        n = sum(len(v) for v in outputs.values())
        left.append(f"{n} model output(s) ({'; '.join(f'{g}: {some(v)}' for g, v in outputs.items())})")
    if unlabelled:
        left.append(f"{len(unlabelled)} unlabelled point(s) ({some(unlabelled)})")
    return keep, (f"{int(keep.sum())} labelled marker(s) read; left out {' and '.join(left)}: the POINT block "
                  "holds them beside the markers, and they are no marker positions")


def _processing_subject(params: dict, path: Path) -> tuple[Subject | None, str | None]:
    """Subject defaults from the C3D ``PROCESSING`` parameters (:data:`PROCESSING_FIELDS`, Vicon's units), each
    with its source (``LegLength``, else the mean of ``LLegLength`` and ``RLegLength``); values unset (0) or
    outside the human range are not used, which the note says."""
    found = {k.lower(): k for k in params.get("PROCESSING", {})}
    given: dict[str, dict[str, float]] = {}  # field → {parameter: value in kg or m}
    ignored = []
    for name, (field, scale) in PROCESSING_FIELDS.items():
        key = found.get(name.lower())
        raw = np.ravel(np.asarray(_value(params, "PROCESSING", key, []) if key else [], dtype=object))
        try:
            value = float(raw[0]) * scale
        except (IndexError, TypeError, ValueError):
            continue
        lo, hi, _ = HUMAN_RANGES[field]
        if np.isfinite(value) and lo <= value <= hi:
            given.setdefault(field, {})[key] = value
        else:
            ignored.append(f"{key}={raw[0]}")
    legs = given.get("leg_length_m", {})
    if found.get("leglength") in legs:  # the one leg length wins over the sides'
        given["leg_length_m"] = {found["leglength"]: legs[found["leglength"]]}
    note = f"PROCESSING {', '.join(ignored)}: unset or outside the human range, not used" if ignored else None
    if not given:
        return None, note
    sources = {f: f"C3D PROCESSING:{'/'.join(v)}{' (mean)' if len(v) > 1 else ''} of {path.name}"
               for f, v in given.items()}
    return Subject(**{f: float(np.mean(list(v.values()))) for f, v in given.items()}, sources=sources), note


def _unique(labels: list[str], desc: list[str]) -> tuple[list[str], list[str]]:
    out, renamed = [], []
    for i, lab in enumerate(labels):
        name = lab or f"point_{i + 1}"
        if name in out:
            d = desc[i]
            new = (d if d and d not in out and desc.count(d) == 1 and d not in labels
                   else f"{name}_{out.count(name) + 1}")
            while new in out:
                new += "_"
            renamed.append(f"{name} → {new}")
            name = new
        out.append(name)
    return out, renamed


def read_c3d(path: str | Path, *, units: str | None = None) -> RawRecording:
    """Read a C3D file: markers (m) and force platforms (N, m, N·m), in the file's lab axes.

    Parameters
    ----------
    units : {"mm", "cm", "m"}, optional
        Overrides ``POINT:UNITS`` for the markers.
    """
    path = Path(path)
    check_input_file(path, what="C3D")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read the file ({exc.strerror or exc})") from exc
    if not raw:
        raise DataFormatError(f"{path}: the file is empty; re-export the recording")
    _validate(path, raw)
    c = _read_isolated(path)
    notes: dict[str, str] = {}
    if c["note"]:
        notes["c3d_platforms"] = c["note"]
    params = c["parameters"]
    points = np.asarray(c["points"], dtype=float)
    n_points, n_frames = (points.shape[1], points.shape[2]) if points.ndim == 3 else (0, 0)
    markers = None
    if n_points and n_frames >= 2:
        rate = c["point_rate"]
        if not np.isfinite(rate) or rate <= 0:
            raise DataFormatError(f"{path}: header POINT rate {rate} Hz is not a positive rate; the file is "
                                  "corrupt — re-export it")
        unit_field = str((_value(params, "POINT", "UNITS", ["mm"]) or ["mm"])[0]).strip()
        unit = units or unit_field
        scale = length_scale(unit, path=path, field="POINT:UNITS" if units is None else "units=")
        notes["marker_units"] = f"{unit} (from {'units= argument' if units else 'POINT:UNITS'})"
        labels, desc = _labels(params, n_points)
        keep, left_out = _physical(labels, params)
        if left_out:
            notes["c3d_points"] = left_out
        labels, renamed = _unique([lab for lab, k in zip(labels, keep) if k], [d for d, k in zip(desc, keep) if k])
        if renamed:
            notes["c3d_labels"] = "duplicate labels renamed: " + ", ".join(renamed)
        xyz = points[:3, keep].transpose(1, 2, 0) * scale  # (points, frames, 3)
        residual = np.asarray(c["residuals"], dtype=float)[0, keep]
        missing = (residual < 0) | np.all(xyz == 0, axis=2)
        xyz[missing] = np.nan
        time = np.arange(n_frames) / rate
        if labels:
            markers = RawMarkers(time, {lab: xyz[i] for i, lab in enumerate(labels)}, rate, unit)
    plates, empty = [], []
    for k, fp in enumerate(c["platforms"], start=1):
        force = np.asarray(fp["force"], dtype=float).T
        if force.shape[0] < 2:
            empty.append(str(k))
            continue
        rate = c["analog_rate"]
        if not np.isfinite(rate) or rate <= 0:
            raise DataFormatError(f"{path}: header ANALOG rate {rate} Hz of force platform {k} is not a positive "
                                  "rate; the file is corrupt — re-export it")
        pscale = length_scale(str(fp.get("unit_position", "mm")), path=path, field=f"platform {k} position unit")
        mscale = _MOMENT_UNITS.get(str(fp.get("unit_moment", "Nmm")).strip().lower(), 1e-3)
        fscale = 1e3 if str(fp.get("unit_force", "N")).strip().lower() == "kn" else 1.0
        cop = np.asarray(fp["center_of_pressure"], dtype=float).T * pscale
        moment = np.asarray(fp["Tz"], dtype=float).T * mscale
        time = np.arange(force.shape[0]) / rate
        plates.append(RawPlate(f"plate {k}", time, force * fscale, cop, rate, moment))
    if empty:
        notes["c3d_empty_platforms"] = (f"force platform(s) {', '.join(empty)} declared in FORCE_PLATFORM but "
                                        f"holding no analog samples (ANALOG rate {c['analog_rate']:g} Hz): left out")
    if plates:
        notes["force_units"] = "force, COP and Tz from ezc3d extract_forceplat_data, converted from the file's units"
    if markers is None and not plates:
        raise DataFormatError(f"{path}: the C3D file holds neither marker frames nor force platforms")
    subject, ignored = _processing_subject(params, path)
    if ignored:
        notes["c3d_processing"] = ignored
    return RawRecording(markers=markers, plates=tuple(plates), notes=notes, subject=subject)
