"""``gaitmodels analyse PATH --mass KG --out DIR``: one recording through the three models, one report
(:mod:`gaitmodels.report.recording`)."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.text import Text

from gaitmodels.cli._common import FormatOpt, advice_for, console, err_console, print_json, progress_printer
from gaitmodels.cli.fit import ProtocolChoice
from gaitmodels.cli.gait import (
    AliasOpt,
    ComChoice,
    ComOpt,
    EndOpt,
    ForcesOpt,
    ForwardOpt,
    JsonOpt,
    LegOpt,
    MassOpt,
    MaxGapOpt,
    MirrorOpt,
    TreadmillOpt,
    SexOpt,
    ShankComChoice,
    ShankComOpt,
    StartOpt,
    SubjectsOpt,
    UnitsOpt,
    VerticalOpt,
    load_trial,
)


DEFAULT_BOOTSTRAP = 20
"""Resamples of ``analyse`` (and the demo, which is ``analyse`` on the synthetic recording) unless told."""


def register(app: typer.Typer) -> None:
    @app.command()
    def analyse(
        path: Annotated[Path, typer.Argument(help="Recording (either file of a markers + forces pair).")],
        out: Annotated[Path, typer.Option("--out", help="Folder for index.html, summary.json, tables, figures, "
                                                        "exports.")],
        forces: ForcesOpt = None,
        mass: MassOpt = None,
        leg_length: LegOpt = None,
        subjects: SubjectsOpt = None,
        sex: SexOpt = None,
        com: ComOpt = ComChoice.auto,
        shank_com: ShankComOpt = ShankComChoice.shank_foot,
        protocol: Annotated[ProtocolChoice, typer.Option(
            "--protocol", help="Template-fit protocol: gaitmodels or kelly2024 (docs/methods.md).")]
        = ProtocolChoice.gaitmodels,
        bootstrap: Annotated[int, typer.Option(
            "--bootstrap", help="Resamples of the cycles for 95% intervals (0 = none).", min=0,
            max=2000)] = DEFAULT_BOOTSTRAP,
        seed: Annotated[int, typer.Option("--seed", help="Seed of the bootstrap draws.")] = 0,
        window: Annotated[Optional[int], typer.Option(
            "--window", help="Steady window index (default: longest).")] = None,
        belt_speed: Annotated[Optional[float], typer.Option(
            "--belt-speed", help="Treadmill belt speed in m/s (else recorded/estimated).")] = None,
        foot_length: Annotated[Optional[float], typer.Option(
            "--foot-length", help="Foot length f for the roll factor, m (else from heel and toe markers).")] = None,
        static: Annotated[Optional[Path], typer.Option(
            "--static", help="A standing trial of the subject (foot and leg length from its markers).")] = None,
        fmt: FormatOpt = None,
        pdf: Annotated[bool, typer.Option("--pdf", help="Also write every figure as PDF (= --format png,svg,pdf).")]
        = False,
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
        """One recording through the three models: cycles, the four template fits, both stiffness analyses, the
        roll factor; writes OUT/index.html, summary.json, tables, figures (PNG 300 dpi + SVG) and .mot exports."""
        from gaitmodels.report.figures import figure_formats
        from gaitmodels.report.recording import analyse as run, write_report

        trial = load_trial(path, forces=forces, mass=mass, leg_length=leg_length, subjects=subjects, alias=alias,
                           vertical_axis=vertical_axis, units=units, forward=forward, mirror=mirror,
                           treadmill=treadmill, start=start, end=end, sex=None if sex is None else sex.value)

        progress = progress_printer(json)
        static_trial = load_trial(static, alias=alias, vertical_axis=vertical_axis, units=units, forward=forward,
                                  mirror=mirror) if static is not None else None
        rep = run(trial, protocol=protocol.value, bootstrap=bootstrap, seed=seed, foot_length_m=foot_length,
                  static=static_trial, window=window, belt_speed_m_s=belt_speed, progress=progress,
                  max_gap_s=max_gap, com=com.value, shank_com=shank_com.value)
        if progress is not None:
            progress("report")
        command = "gaitmodels " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else ""
        doc = write_report(rep, out, command=command, formats=figure_formats(fmt) + (("pdf",) if pdf else ()))
        if json:
            print_json(doc)
            return
        c = rep.cycle
        console.print(f"{trial.name}: {c.n_cycles} cycles, {c.duration_s:.3f} s, {c.speed_m_s:.2f} m/s "
                      f"({c.com_method} CoM)", highlight=False)
        for f in rep.fits or ():
            b = rep.bootstrap.get(f.label)
            ci = (f"  ℓ0 95% CI {b.ci95['rest_length_m'][0]:.3f}–{b.ci95['rest_length_m'][1]:.3f} m "
                  f"({b.n_converged}/{b.n_resamples} resamples"
                  + (f", {b.n_other_basin} in another basin" if b.n_other_basin else "") + ")"
                  if b is not None and b.n_converged else "")
            console.print(f"  {f.label:11s} {f.status:20s} ε_C {f.eps_com:.4f}  ε_tp {f.eps_timing_s:.4f} s  "
                          f"k {f.stiffness_text()} kN/m  {f.parameter_text('rest_length')}{ci}", highlight=False)
        if rep.subject is not None:
            console.print(f"  stiffness: pelvis E_pp {rep.subject.validation['subject'].e_pp:.3f} (subject), "
                          f"{rep.subject.validation['universal'].e_pp:.3f} (universal)", highlight=False)
        if rep.rolling is not None:
            console.print(f"  roll factor: median ρ {rep.rolling.median_roll_factor:.3f} over "
                          f"{rep.rolling.steps.n_steps} steps", highlight=False)
        for name, why in rep.skipped.items():
            err_console.print(Text.assemble(("skipped:", "yellow"), f" {name} — {advice_for('analyse', why)}"),
                              highlight=False)
        console.print(f"wrote {doc['outputs']['index']} and {doc['outputs']['summary']}", highlight=False)
