"""``gaitmodels rollfactor``: the roll-factor model of Xiang et al. 2023 (see :mod:`gaitmodels.models.rocker`).

Two modes in one command:

* model only: ``gaitmodels rollfactor --step-length M --foot-length M --leg-length M [--json]``;
* a recording: ``gaitmodels rollfactor PATH [--forces F] [--foot-length M] [--leg-length M] [--static PATH]
  [--belt-speed M_S] [--out DIR] [--json]`` — step-by-step ρ, walking styles, measured vs predicted gait parameters
  and joint-angle characteristic points (:mod:`gaitmodels.models.rocker.recording`); ``--out`` writes the per-step
  CSV and two PNG figures (ρ per step with the style bands; predicted vs measured gait parameters).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Optional

import numpy as np
import typer
from rich.text import Text

from gaitmodels.cli._common import FormatOpt, advice_for, console, err_console, print_json, write_summary
from gaitmodels.cli.gait import (
    AliasOpt,
    ComChoice,
    ComOpt,
    EndOpt,
    ForcesOpt,
    ForwardOpt,
    MassOpt,
    MaxGapOpt,
    MirrorOpt,
    TreadmillOpt,
    StartOpt,
    SubjectsOpt,
    UnitsOpt,
    VerticalOpt,
)
from gaitmodels.errors import InvalidParameterError
from gaitmodels.models import rocker

if TYPE_CHECKING:
    from gaitmodels.models.rocker.recording import RecordingAnalysis

# Plausible ranges [m], to catch centimetres passed as metres before the model turns them into nonsense.
_RANGES_M = {"--step-length": (0.0, 3.0), "--foot-length": (0.05, 0.5), "--leg-length": (0.2, 1.6)}


def _check_lengths(values: dict[str, float | None]) -> dict[str, float]:
    missing = [k for k, v in values.items() if v is None]
    if missing:
        raise InvalidParameterError(
            f"the model-only mode needs {', '.join(missing)} (in metres), e.g. "
            "gaitmodels rollfactor --step-length 0.70 --foot-length 0.25 --leg-length 0.90"
        )
    for name, value in values.items():
        lo, hi = _RANGES_M[name]
        if not lo < value < hi:
            raise InvalidParameterError(f"{name} {value} m is outside the plausible range ({lo}, {hi}) m; "
                                        "give lengths in metres (e.g. 0.25, not 25)")
    return values  # type: ignore[return-value]


def model_report(
    step_length_m: float,
    foot_length_m: float,
    leg_length_m: float,
    *,
    double_support_fraction: float = rocker.DEFAULT_DOUBLE_SUPPORT_FRACTION,
    dynamics: rocker.Dynamics = "printed",
) -> dict[str, Any]:
    """The JSON document of the model-only mode: ρ, style and the model's predictions for one step length.

    Raises InvalidParameterError for S_l ≤ f. For ρ ≥ 2 with the printed dynamics (inefficient walking) cadence and
    speed are None and ``notes`` says why.
    """
    rho = rocker.roll_factor(step_length_m, foot_length_m)
    pred = rocker.predict(rho, foot_length_m, leg_length_m, double_support_fraction=double_support_fraction,
                          dynamics=dynamics, invalid="nan")
    notes = []
    if dynamics == "printed" and rho >= 2.0:
        notes.append(f"ρ = {rho:.4f} ≥ 2 (S_l ≤ 2f): the printed (2 − ρ) dynamics of eq. 8 "
                     "give no cadence or speed; use --dynamics exact (1/ρ) for a prediction")
    return {
        "roll_factor": rho,
        "step_to_foot_ratio": step_length_m / foot_length_m,
        "style": str(rocker.classify_steps(step_length_m, foot_length_m)),
        "predicted": {
            "step_length_m": pred.step_length_m,
            "cadence_steps_per_min": pred.cadence_steps_per_min,
            "cadence_steps_per_s": pred.cadence_steps_per_s,
            "speed_m_s": pred.speed_m_s,
            "speed_km_h": 3.6 * pred.speed_m_s,
            "com_excursion_m": pred.com_excursion_m,
            "com_excursion_exact_arc_m": pred.com_excursion_exact_arc_m,
        },
        "equivalent_rocker_radius_m": pred.equivalent_rocker_radius_m,
        "parameters": {
            "step_length_m": step_length_m,
            "foot_length_m": foot_length_m,
            "leg_length_m": leg_length_m,
            "double_support_fraction": pred.double_support_fraction,
            "dynamics": dynamics,
        },
        "notes": notes,
    }


def _print_report(rep: dict[str, Any]) -> None:
    p, par = rep["predicted"], rep["parameters"]
    console.print(Text.assemble(
        ("Roll factor", "bold"), f" ρ = {rep['roll_factor']:.4f}  (S_l/f = {rep['step_to_foot_ratio']:.3f}, "
        f"style: {rep['style'].replace('_', ' ')}; "
        f"equivalent rocker radius {rep['equivalent_rocker_radius_m']:.3f} m)\n"
        f"Model (Xiang et al. 2023, {par['dynamics']} dynamics, ξ = {par['double_support_fraction']:g} per "
        f"double support, f = {par['foot_length_m']:g} m, L = {par['leg_length_m']:g} m):\n"
        f"  step length      {p['step_length_m']:.4f} m\n"
        f"  cadence          {_fmt(p['cadence_steps_per_min'], '.2f')} steps/min\n"
        f"  speed            {_fmt(p['speed_m_s'], '.4f')} m/s ({_fmt(p['speed_km_h'], '.3f')} km/h)\n"
        f"  CoM excursion    {100 * p['com_excursion_m']:.3f} cm (eq. 12), "
        f"{_fmt(100 * p['com_excursion_exact_arc_m'], '.3f')} cm (exact arc)"), highlight=False)
    for note in rep["notes"]:
        err_console.print(Text.assemble(("note:", "yellow"), f" {advice_for('rollfactor', note)}"), highlight=False)


def _fmt(v: float | None, spec: str) -> str:
    return "—" if v is None or np.isnan(v) else format(v, spec)  # None/NaN → dash


def _print_recording(a: RecordingAnalysis, outputs: list[Path]) -> None:
    from rich.table import Table

    d = a.to_dict()
    par, rho = d["parameters"], d["roll_factor"]
    steps = Table(title=f"{Path(a.source).name}: steps (heel strikes from {par['heel_strikes']})")
    for col in ("strike (s)", "foot", "S_l (m)", "S_l/f", "ρ", "style", "step time (s)", "CoM exc. (cm)", "counted"):
        steps.add_column(col)
    st = d["steps"]
    for k in range(a.steps.n_steps):
        steps.add_row(f"{st['strike_time_s'][k]:.3f}", st["leading_foot"][k], f"{st['step_length_m'][k]:.3f}",
                      f"{st['step_to_foot_ratio'][k]:.2f}", _fmt(st["roll_factor"][k], ".3f"),
                      st["style"][k].replace("_", " "), f"{st['step_time_s'][k]:.3f}",
                      _fmt(100 * st["com_excursion_m"][k], ".2f"), "no: end step" if st["end_step"][k] else "yes")
    console.print(steps)
    shares = ", ".join(f"{k.replace('_', ' ')} {100 * v:.0f}%" for k, v in d["style_shares"].items())
    n_end = d["end_steps"]["count"]
    console.print(
        f"ρ median {_fmt(rho['median'], '.3f')} (range {_fmt(rho['min'], '.3f')}–{_fmt(rho['max'], '.3f')}); "
        f"styles: {shares}"
        + (f" ({n_end} end step(s) not counted in the median, shares, cadence and speed)" if n_end else "")
        + f"\nfoot length {par['foot_length_m']:.3f} m ({par['foot_length_source']})\n"
        f"leg length {_fmt(par['leg_length_m'], '.3f')} m ({par['leg_length_source'] or 'unknown'})"
        + (f"\nbelt speed {par['belt_speed_m_s']:.3f} m/s ({par['belt_speed_source']})" if par["treadmill"] else ""),
        highlight=False,
    )
    cmp = Table(title="measured vs model at the median ρ")
    for col in ("", "measured", "model (2 − ρ, printed)", "model (1/ρ, exact)"):
        cmp.add_column(col)
    pred, exact = d["predicted"] or {}, d["predicted_exact"] or {}
    for key, label, scale, spec in (("step_length_m", "step length (m)", 1, ".3f"),
                                    ("cadence_steps_per_min", "cadence (steps/min)", 1, ".1f"),
                                    ("speed_m_s", "speed (m/s)", 1, ".3f"),
                                    ("com_excursion_m", "CoM excursion (cm)", 100, ".2f")):
        vals = [d["measured"].get(key), pred.get(key), exact.get(key)]
        cmp.add_row(label, *(_fmt(None if v is None else scale * v, spec) for v in vals))
    console.print(cmp)
    cp = d["characteristic_points_deg"]
    if cp:
        console.print("characteristic points (deg), median of " f"{len(cp['per_cycle'])} cycle(s): "
                      + ", ".join(f"{k} {v:.1f}" for k, v in cp["median"].items()), highlight=False)
    for o in outputs:
        console.print(f"wrote {o}", highlight=False)
    for note in d["notes"]:
        err_console.print(Text.assemble(("note:", "yellow"), f" {advice_for('rollfactor', note)}"), highlight=False)


def write_recording_outputs(a: RecordingAnalysis, out: Path, stem: str, *, synthetic: bool = False,
                            formats: str | None = None) -> list[Path]:
    """Write ``<stem>_rollfactor_steps.csv`` and the two figures (``<stem>_rollfactor_steps``/``_parameters`` in
    ``formats``, :func:`gaitmodels.report.figures.save_figure`: default PNG at 300 dpi + SVG) into ``out``."""
    from gaitmodels.report.figures import save_figure
    from gaitmodels.report.rocker_figures import parameters_figure, steps_figure

    out.mkdir(parents=True, exist_ok=True)
    csv = out / f"{stem}_rollfactor_steps.csv"
    a.to_dataframe().to_csv(csv, index=False)
    return [csv, *save_figure(steps_figure(a, name=stem, synthetic=synthetic), out / f"{stem}_rollfactor_steps",
                              formats),
            *save_figure(parameters_figure(a, name=stem, synthetic=synthetic), out / f"{stem}_rollfactor_parameters",
                         formats)]


def recording_command(
    path: Path,
    *,
    forces: Path | None = None,
    mass: float | None = None,
    subjects: Path | None = None,
    alias: list[str] | None = None,
    foot_length: float | None = None,
    leg_length: float | None = None,
    static: Path | None = None,
    belt_speed: float | None = None,
    double_support_fraction: float = rocker.DEFAULT_DOUBLE_SUPPORT_FRACTION,
    out: Path | None = None,
    window: int | None = None,
    start: float | None = None,
    end: float | None = None,
    formats: str | None = None,
    max_gap_s: float | None = None,
    com: str = "auto",
    **reader: str | bool | None,
) -> tuple[RecordingAnalysis, dict[str, Any], list[Path]]:
    """Recording mode: read the trial (and static trial), analyse, optionally write outputs; returns the analysis,
    its JSON document and the files written."""
    from gaitmodels.cli.gait import load_trial
    from gaitmodels.models.rocker.recording import analyse_recording

    if foot_length is not None:
        lo, hi = _RANGES_M["--foot-length"]
        if not lo < foot_length < hi:
            raise InvalidParameterError(f"--foot-length {foot_length} m is outside the plausible range ({lo}, {hi}) "
                                        "m; give it in metres (e.g. 0.25, not 25)")
    trial = load_trial(path, forces=forces, mass=mass, leg_length=leg_length, subjects=subjects, alias=alias,
                       start=start, end=end, **reader)
    static_trial = load_trial(static, alias=alias, **reader) if static is not None else None
    a = analyse_recording(trial, static=static_trial, foot_length_m=foot_length, belt_speed_m_s=belt_speed,
                          double_support_fraction=double_support_fraction, window=window,
                          max_gap_s=max_gap_s, com=com)
    doc = a.to_dict()
    outputs = write_recording_outputs(a, out, trial.name, formats=formats) if out is not None else []
    if outputs:
        doc["outputs"] = [str(o) for o in outputs]
        outputs.append(write_summary(out, trial.name, "rollfactor", doc))
    return a, doc, outputs


def rollfactor_command(
    path: Annotated[
        Optional[Path], typer.Argument(help="Recording (.trc/.c3d/... with heel markers, or forces); omit for the "
                                            "model-only mode.")
    ] = None,
    step_length: Annotated[float | None, typer.Option("--step-length", help="Step length S_l (one step), m.")] = None,
    foot_length: Annotated[float | None, typer.Option("--foot-length", help="Foot length f, m.")] = None,
    leg_length: Annotated[float | None, typer.Option("--leg-length", help="Leg length L, m.")] = None,
    double_support_fraction: Annotated[
        float,
        typer.Option("--double-support-fraction",
                     help="ξ: gait-cycle fraction of ONE double-support phase (two per cycle)."),
    ] = rocker.DEFAULT_DOUBLE_SUPPORT_FRACTION,
    dynamics: Annotated[
        str, typer.Option("--dynamics", help="'printed' (2 − ρ, the paper's eq. 8) or 'exact' (1/ρ).")
    ] = "printed",
    forces: ForcesOpt = None,
    mass: MassOpt = None,
    subjects: SubjectsOpt = None,
    static: Annotated[
        Optional[Path], typer.Option("--static", help="Standing trial of the subject (foot and leg length).")
    ] = None,
    belt_speed: Annotated[
        Optional[float], typer.Option("--belt-speed", help="Treadmill belt speed in m/s (else recorded/estimated).")
    ] = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="Write the steps CSV and the figures here.")] = None,
    fmt: FormatOpt = None,
    window: Annotated[Optional[int], typer.Option(
        "--window", help="Steady window index of the averaged cycle (default: longest).")] = None,
    vertical_axis: VerticalOpt = None,
    units: UnitsOpt = None,
    forward: ForwardOpt = None,
    mirror: MirrorOpt = None,
    treadmill: TreadmillOpt = None,
    start: StartOpt = None,
    end: EndOpt = None,
    alias: AliasOpt = None,
    max_gap: MaxGapOpt = None,
    com: ComOpt = ComChoice.auto,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document.")] = False,
) -> None:
    """Roll factor ρ = S_l/(S_l − f), walking style and the model's cadence, speed and CoM excursion — for given
    lengths, or step by step from a recording (PATH)."""
    if dynamics not in ("printed", "exact"):
        raise InvalidParameterError(f"--dynamics must be 'printed' or 'exact', got {dynamics!r}")
    if path is not None:
        if step_length is not None:
            raise InvalidParameterError("--step-length is for the model-only mode; with a recording PATH the step "
                                        "lengths are measured")
        if dynamics != "printed":
            raise InvalidParameterError("--dynamics is for the model-only mode; a recording reports both the "
                                        "printed (predicted) and the exact (predicted_exact) dynamics")
        a, doc, outputs = recording_command(
            path, forces=forces, mass=mass, subjects=subjects, alias=alias, foot_length=foot_length,
            leg_length=leg_length, static=static, belt_speed=belt_speed,
            double_support_fraction=double_support_fraction, out=out, window=window, vertical_axis=vertical_axis,
            units=units, forward=forward, mirror=mirror, treadmill=treadmill, start=start, end=end, formats=fmt,
            max_gap_s=max_gap,
            com=com.value)
        if as_json:
            print_json(doc)
        else:
            _print_recording(a, outputs)
        return
    given = {"--forces": forces, "--mass": mass, "--subjects": subjects, "--static": static, "--window": window,
             "--belt-speed": belt_speed, "--out": out, "--alias": alias, "--vertical-axis": vertical_axis,
             "--units": units, "--forward": forward, "--mirror": mirror, "--treadmill": treadmill, "--start": start, "--end": end,
             "--format": fmt, "--max-gap": max_gap,
             "--com": None if com == ComChoice.auto else com}
    extra = [k for k, v in given.items() if v is not None]
    if extra:
        raise InvalidParameterError(f"{', '.join(extra)} need(s) a recording PATH; the model-only mode takes "
                                    "--step-length, --foot-length and --leg-length")
    lengths = _check_lengths({"--step-length": step_length, "--foot-length": foot_length, "--leg-length": leg_length})
    rep = model_report(lengths["--step-length"], lengths["--foot-length"], lengths["--leg-length"],
                       double_support_fraction=double_support_fraction, dynamics=dynamics)  # type: ignore[arg-type]
    if as_json:
        print_json(rep)
    else:
        _print_report(rep)


def register(app: typer.Typer) -> None:
    """Add the ``rollfactor`` command to the main app."""
    app.command("rollfactor")(rollfactor_command)
