"""``gaitmodels inspect`` and ``gaitmodels cycles``: what a recording holds, and its averaged gait cycle."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import typer
from rich.table import Table
from rich.text import Text

from gaitmodels.cli._common import FormatOpt, advice_for, console, plus_minus, print_json, write_summary
from gaitmodels.errors import InvalidParameterError
from gaitmodels.trial import HUMAN_RANGES, Subject, Trial


class ComChoice(str, Enum):
    auto = "auto"
    pelvis = "pelvis"
    grf = "grf"


class SexChoice(str, Enum):
    male = "male"
    female = "female"


class ShankComChoice(str, Enum):
    shank_foot = "shank_foot"
    shank = "shank"


# Options shared by every command that reads a recording.
ForcesOpt = Annotated[
    Optional[Path], typer.Option("--forces", help="Forces file of a pair (default: found by name).")
]
MassOpt = Annotated[Optional[float], typer.Option("--mass", help="Body mass in kg (overrides the file/table).")]
LegOpt = Annotated[Optional[float], typer.Option("--leg-length", help="Leg length in m (overrides the file/table).")]
SubjectsOpt = Annotated[
    Optional[Path],
    typer.Option("--subjects", help="Subjects table: CSV (subject, mass_kg, leg_m, T01..) or WBDSinfo.csv/.xlsx."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout instead of tables.")]
VerticalOpt = Annotated[
    Optional[str], typer.Option("--vertical-axis", help="Source axis pointing up, e.g. y or -z (default: read from "
                                                        "the walking, else the format's).")
]
UnitsOpt = Annotated[
    Optional[str], typer.Option("--units", help="Marker length unit mm/cm/m when the header lacks or misstates it.")
]
AliasOpt = Annotated[
    Optional[list[str]],
    typer.Option("--alias", help="CANONICAL=YOUR_NAME: your marker stands for a canonical one (e.g. "
                                 "RASI=Hip_R_Front); repeatable."),
]
ForwardOpt = Annotated[
    Optional[str],
    typer.Option("--forward", help="Source axis of the walking direction, e.g. -z (default: detected)."),
]
MirrorOpt = Annotated[
    Optional[bool],
    typer.Option("--mirror/--no-mirror", help="Mirror the lateral axis (a left-handed source frame or swapped R/L "
                                              "labels), or not (default: when the right-side markers lie left of "
                                              "the left-side ones)."),
]
TreadmillOpt = Annotated[
    Optional[bool],
    typer.Option("--treadmill/--overground", help="Treadmill or overground walking (default: what the format "
                                                  "states, else decided from the data: pelvis progression, moving "
                                                  "feet, stances per plate)."),
]
StartOpt = Annotated[
    Optional[float], typer.Option("--start", help="Use the recording from this time on (s, the file's time).")
]
EndOpt = Annotated[Optional[float], typer.Option("--end", help="Use the recording up to this time (s).")]
ComOpt = Annotated[ComChoice, typer.Option(
    "--com", help="CoM of the averaged cycle: pelvis markers, double-integrated GRF, or auto (pelvis when there are "
                  "markers).")]
SexOpt = Annotated[Optional[SexChoice], typer.Option(
    "--sex", help="male or female: the de Leva segment fractions of the stiffness model (default the subject's, "
                  "else male).")]
ShankComOpt = Annotated[ShankComChoice, typer.Option(
    "--shank-com", help="Shank signal of the stiffness model: CoM of shank + foot (default, needs heel and toe "
                        "markers) or of the shank alone.")]
MaxGapOpt = Annotated[
    Optional[float], typer.Option("--max-gap", help="Longest marker gap (s) interpolated by a cubic spline (default "
                                                    "0.1); a longer gap leaves out the cycles it falls in.", min=0.0)
]


def load_trial(
    path: Path,
    *,
    forces: Path | None = None,
    mass: float | None = None,
    leg_length: float | None = None,
    subjects: Path | None = None,
    vertical_axis: str | None = None,
    units: str | None = None,
    forward: str | None = None,
    mirror: bool | None = None,
    treadmill: bool | None = None,
    alias: Sequence[str] | None = None,
    start: float | None = None,
    end: float | None = None,
    sex: str | None = None,
) -> Trial:
    """Read a recording, crop it to ``--start``/``--end``, rename the markers given by ``--alias`` to their canonical
    names and apply subject values given on the command line (``--mass``, ``--leg-length``, ``--sex``; each recorded
    as its source)."""
    from gaitmodels.io import read_trial
    from gaitmodels.markers import parse_alias, with_canonical_names

    mapping = dict(parse_alias(a) for a in alias or ())
    trial = read_trial(path, forces=forces, subjects_table=subjects, vertical_axis=vertical_axis, units=units,
                       forward=forward, mirror=mirror, treadmill=treadmill,
                       aliases={c: [n] for c, n in mapping.items()})
    trial = with_canonical_names(trial, mapping)
    if start is not None or end is not None:
        trial = trial.cropped(start, end)
    lengths = (("--mass", mass, "mass_kg"), ("--leg-length", leg_length, "leg_length_m"))
    given: dict[str, float | str] = {field: subject_option(option, value, field)
                                     for option, value, field in lengths if value is not None}
    if sex is not None:
        given["sex"] = sex
    if given:
        sources = dict(trial.subject.sources) | {k: "command line" for k in given}
        trial = trial.with_subject(replace(trial.subject, **given, sources=sources))
    return trial


def subject_option(option: str, value: float, field: str) -> float:
    """A subject value given as a CLI option, checked against the human range of :data:`HUMAN_RANGES` (the
    message names the option, its unit and the range)."""
    lo, hi, unit = HUMAN_RANGES[field]
    what = {"mass_kg": "body mass", "leg_length_m": "leg length"}.get(field, field)
    if not (np.isfinite(value) and lo <= value <= hi):
        raise InvalidParameterError(f"{option} must be a {what} in {unit} within the human range {lo:g}–{hi:g} "
                                    f"{unit}, got {value:g}")
    return float(value)


def _subject_dict(s: Subject) -> dict:
    return {k: v for k, v in vars(s).items() if k != "sources"} | {"sources": dict(s.sources)}


def inspect_trial(trial: Trial) -> dict:
    """Everything found in a trial, as a JSON-ready dict (events are attempted, their failure reported)."""
    from gaitmodels.errors import GaitModelsError, RunningError
    from gaitmodels.gait.cycles import detect_gait_events

    out: dict = {
        "source": str(trial.source),
        "files": [str(f) for f in trial.files],
        "duration_s": trial.duration_s,
        "treadmill": trial.treadmill,
        "belt_speed_m_s": trial.belt_speed_m_s,
        "subject": _subject_dict(trial.subject),
        "markers": None,
        "plates": [],
        "notes": dict(trial.notes),
    }
    if trial.markers is not None:
        m = trial.markers
        out["markers"] = {"rate_hz": m.rate_hz, "frames": len(m), "names": list(m.names),
                          "missing_fraction": {n: float(np.isnan(p[:, 0]).mean()) for n, p in m.positions.items()}}
    for p in trial.plates:
        out["plates"].append({"name": p.name, "rate_hz": p.rate_hz, "samples": len(p.time), "foot": p.foot,
                              "max_vertical_n": float(np.nanmax(p.vertical))})
    if trial.subject.mass_kg is None:
        from gaitmodels.gait.cycles import estimate_mass

        try:
            est = estimate_mass(trial)
        except RunningError:  # said below, as the events' error and the gait type
            est = None
        out["mass_estimate_kg"] = None if est is None else {"value": est[0], "whole_cycles_on_plates": est[1]}
    out["gait"] = None
    try:
        ev = detect_gait_events(trial)
        out["gait"] = None if ev.gait is None else ev.gait.to_dict()
        out["events"] = {
            "lead_foot": ev.lead_foot,
            "footfalls": {f: len(ev.foot_footfalls(f)) for f in ("right", "left")},
            "cycles": len(ev.cycles),
            "windows": [w.to_dict() for w in ev.windows],
            "passes": [p.to_dict() for p in ev.passes],
            "notes": list(ev.notes),
        }
    except GaitModelsError as exc:
        out["events"] = {"error": str(exc)}
        if isinstance(exc, RunningError) and exc.gait is not None:
            out["gait"] = exc.gait.to_dict()
    return out


def register(app: typer.Typer) -> None:
    @app.command()
    def inspect(
        path: Annotated[Path, typer.Argument(help="Recording (.trc/.mot/.c3d/.forces/.csv/WBDS .txt).")],
        forces: ForcesOpt = None,
        mass: MassOpt = None,
        leg_length: LegOpt = None,
        subjects: SubjectsOpt = None,
        vertical_axis: VerticalOpt = None,
        units: UnitsOpt = None,
        forward: ForwardOpt = None,
        mirror: MirrorOpt = None,
        treadmill: TreadmillOpt = None,
        start: StartOpt = None,
        end: EndOpt = None,
        alias: AliasOpt = None,
        json: JsonOpt = False,
    ) -> None:
        """Print what was found in a recording: markers, plates, rates, duration, detected cycles, subject."""
        info = inspect_trial(load_trial(path, forces=forces, mass=mass, leg_length=leg_length, subjects=subjects,
                                        vertical_axis=vertical_axis, units=units, forward=forward, mirror=mirror,
                                        treadmill=treadmill,
                                        alias=alias, start=start, end=end))
        if json:
            print_json(info)
            return
        t = Table(title=f"{path.name}", show_header=False)
        t.add_row("files", Text("\n".join(info["files"])))
        t.add_row("duration", f"{info['duration_s']:.2f} s")
        t.add_row("treadmill", str(info["treadmill"]))
        t.add_row("subject", Text(", ".join(f"{k}={v}" for k, v in info["subject"].items() if v not in (None, {}))))
        if info["markers"]:
            m = info["markers"]
            t.add_row("markers", Text(f"{len(m['names'])} at {m['rate_hz']:g} Hz, {m['frames']} frames: "
                                      + " ".join(m["names"])))
        for p in info["plates"]:
            t.add_row(Text(p["name"]), f"{p['rate_hz']:g} Hz, {p['samples']} samples, "
                      f"max Fz {p['max_vertical_n']:.0f} N" + (f", {p['foot']} foot" if p["foot"] else ""))
        est = info.get("mass_estimate_kg")
        if est:
            t.add_row("mass estimate", f"{est['value']:.1f} kg (mean vertical GRF / g over "
                      f"{est['whole_cycles_on_plates']} whole cycle(s) on the plates; pass --mass to use it)")
        gait = info["gait"]
        if gait:
            t.add_row("gait", Text(f"{gait['kind']}: {gait['evidence']}",
                                   style="bold red" if gait["kind"] == "running" else ""))
        ev = info["events"]
        if "error" in ev:
            t.add_row("events", Text(advice_for("inspect", ev["error"]), style="yellow"))
        else:
            t.add_row("events", f"{ev['cycles']} cycles (lead foot {ev['lead_foot']}), footfalls {ev['footfalls']}")
            for i, p in enumerate(ev["passes"]):
                t.add_row(f"pass {i}", f"{p['start_s']:.1f}–{p['end_s']:.1f} s, heading {p['heading_deg']:.0f}°, "
                          f"{p['speed_m_s']:.2f} m/s (from the {p['velocity_from']})")
            for i, w in enumerate(ev["windows"]):
                t.add_row(f"window {i}", f"{w['start_s']:.1f}–{w['end_s']:.1f} s, {w['cycles']} cycles, "
                          f"stride {w['mean_stride_time_s']:.3f} s {plus_minus(w['sd_stride_time_s'], 's')}"
                          + ("" if w["pass"] is None else f", pass {w['pass']}"))
        for k, v in info["notes"].items():
            t.add_row(Text(k), Text(advice_for("inspect", v)))
        console.print(t)

    @app.command()
    def cycles(
        path: Annotated[Path, typer.Argument(help="Recording (either file of a markers + forces pair).")],
        forces: ForcesOpt = None,
        mass: MassOpt = None,
        leg_length: LegOpt = None,
        subjects: SubjectsOpt = None,
        window: Annotated[
            Optional[int], typer.Option("--window", help="Steady window index (default: the longest; overground, "
                                                 "each window lies in one straight pass, see --json → windows).")
        ] = None,
        com: ComOpt = ComChoice.auto,
        belt_speed: Annotated[
            Optional[float], typer.Option("--belt-speed", help="Treadmill belt speed in m/s.")
        ] = None,
        min_cycles: Annotated[int, typer.Option("--min-cycles", help="Fewest cycles of a steady window.")] = 12,
        require: Annotated[int, typer.Option("--require", help="Fewest cycles the average must hold.")] = 1,
        out: Annotated[Optional[Path], typer.Option("--out", help="Write CSV, Parquet, figures here.")] = None,
        fmt: FormatOpt = None,
        vertical_axis: VerticalOpt = None,
        units: UnitsOpt = None,
        forward: ForwardOpt = None,
        mirror: MirrorOpt = None,
        treadmill: TreadmillOpt = None,
        start: StartOpt = None,
        end: EndOpt = None,
        alias: AliasOpt = None,
        max_gap: MaxGapOpt = None,
        json: JsonOpt = False,
    ) -> None:
        """Average the gait cycles of one steady-state window; write CSV + Parquet + the figure (PNG 300 dpi + SVG,
        --format); print a summary."""
        from gaitmodels.gait.averaging import average_cycle
        from gaitmodels.gait.cycles import CycleOptions, detect_gait_events

        trial = load_trial(path, forces=forces, mass=mass, leg_length=leg_length, subjects=subjects,
                           vertical_axis=vertical_axis, units=units, forward=forward, mirror=mirror,
                           treadmill=treadmill, alias=alias,
                           start=start, end=end)
        opt = CycleOptions(min_cycles=min_cycles)
        ev = detect_gait_events(trial, opt)
        avg = average_cycle(trial, options=opt, events=ev, window=window, com=com.value, belt_speed_m_s=belt_speed,
                           required_cycles=require, max_gap_s=max_gap)
        summary = avg.to_dict() | {"windows": [w.to_dict() for w in ev.windows],
                                   "passes": [p.to_dict() for p in ev.passes]}
        if out is not None:
            from gaitmodels.report.figures import average_cycle_figure, save_figure

            out.mkdir(parents=True, exist_ok=True)
            df = avg.to_dataframe()
            stem = trial.name
            df.to_csv(out / f"{stem}_cycle.csv", index=False)
            df.to_parquet(out / f"{stem}_cycle.parquet", index=False)
            figures = save_figure(average_cycle_figure(avg), out / f"{stem}_cycle", fmt)
            summary["outputs"] = [str(out / f"{stem}_cycle.{e}") for e in ("csv", "parquet")]
            summary["outputs"] += [str(p) for p in figures]
            write_summary(out, stem, "cycles", summary)  # the object --json prints
        if json:
            print_json(summary)
            return
        t = Table(title=f"{path.name}: averaged cycle", show_header=False)
        t.add_row("cycles averaged", f"{avg.n_cycles} (window {avg.window_index} of {len(ev.windows)}"
                  + (f", pass {avg.window.pass_index} of {len(ev.passes)}" if ev.passes else "") + ")")
        t.add_row("cycle duration", f"{avg.duration_s:.3f} s {plus_minus(avg.duration_sd_s, 's')}")
        t.add_row("phases DS1/SS1/DS2/SS2", " / ".join(f"{d:.3f}" for d in avg.phase_durations_s) + " s")
        t.add_row("duty factor", f"{avg.duty_factor:.3f}")
        t.add_row("speed",
                  f"{avg.speed_m_s:.3f} m/s" + (f" (belt, {avg.belt_speed.source})" if avg.belt_speed else ""))
        t.add_row("CoM vertical range", f"{summary['com_vertical_range_m'] * 100:.2f} cm ({avg.com_method})")
        for n in avg.notes:
            t.add_row("note", Text(advice_for("cycles", n)))
        for o in summary.get("outputs", []):
            t.add_row("wrote", o)
        console.print(t)
