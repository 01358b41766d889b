"""``gaitmodels fit``: fit the B-SLIP / VPP templates (constant or varying stiffness) to a trial's averaged cycle.

Kelly & Wensing 2024: writes trajectories (CSV + Parquet) and figures in the style of the paper's Figs 5 and 7
(human CoM ± SD with the model CoM and gait events; k(t); model vs measured vertical GRF with its SD band).
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import typer
from rich.table import Table
from rich.text import Text

from gaitmodels.cli._common import FormatOpt, advice_for, console, print_json, progress_printer, write_summary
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
    StartOpt,
    SubjectsOpt,
    UnitsOpt,
    VerticalOpt,
    load_trial,
)
from gaitmodels.models.templates.variants import MODEL_NAMES, STIFFNESS_NAMES

ModelChoice = Enum("ModelChoice", {name: name for name in (*MODEL_NAMES, "all")}, type=str)
StiffnessChoice = Enum("StiffnessChoice", {name: name for name in STIFFNESS_NAMES}, type=str)


class ProtocolChoice(str, Enum):
    gaitmodels = "gaitmodels"
    kelly2024 = "kelly2024"


SUMMARY_KEYS = ("model", "stiffness", "protocol", "status", "solver_status", "success", "notes", "iterations",
                "attempts", "solve_time_s", "build_time_s", "objective", "eps_com", "eps_com_authors", "eps_grf",
                "eps_grf_authors", "eps_grf_coverage", "eps_timing_s", "bounds_active", "stiffness_kn_per_m",
                "rest_length_m", "bound_determined", "bound_determined_side", "bound_sensitivity", "n_starts",
                "n_distinct_optima", "guess_gap", "start_objectives", "relaxations")


def ok_cell(fit) -> Text:
    """The table's verdict from ``fit.status``: "yes" only for a converged fit with no active bound, "yes, at
    bounds", "no: failed checks" (converged, a check failed) or "no: solver failed"; ", N optima" when the
    multi-start's starts reached more than one optimum."""
    optima = f", {fit.n_distinct_optima} optima" if fit.n_distinct_optima > 1 else ""
    text, style = {"converged": ("yes", ""), "converged_at_bounds": ("yes, at bounds", "yellow"),
                   "failed_checks": ("no: failed checks", "red"),
                   "solver_failed": ("no: solver failed", "red")}[fit.status]
    return Text(text + optima, style=style)


def _exit_unless_trusted(fits) -> None:
    """Exit 1 when a fit failed its checks or its solver (everything is printed and written first): exit 0 means
    every fit can be used."""
    if not all(fit.success for fit in fits):
        raise typer.Exit(1)


def _cell(value: float, fmt: str) -> str:
    return format(value, fmt) if np.isfinite(value) else "—"


def register(app: typer.Typer) -> None:
    @app.command()
    def fit(
        path: Annotated[Path, typer.Argument(help="Recording (either file of a markers + forces pair).")],
        model: Annotated[ModelChoice, typer.Option("--model", help="Template model (all = the four variants).")]
        = ModelChoice.bslip,
        stiffness: Annotated[StiffnessChoice, typer.Option("--stiffness", help="Leg stiffness variant.")]
        = StiffnessChoice.varying,
        forces: ForcesOpt = None,
        mass: MassOpt = None,
        leg_length: LegOpt = None,
        subjects: SubjectsOpt = None,
        window: Annotated[Optional[int], typer.Option("--window", help="Steady window index (default: longest).")]
        = None,
        com: ComOpt = ComChoice.auto,
        belt_speed: Annotated[Optional[float], typer.Option("--belt-speed", help="Treadmill belt speed in m/s.")]
        = None,
        out: Annotated[Optional[Path], typer.Option("--out", help="Write CSV, Parquet, figures here.")] = None,
        fmt: FormatOpt = None,
        protocol: Annotated[ProtocolChoice, typer.Option(
            "--protocol", help="gaitmodels (corrected choices) or kelly2024 (the authors' formulation, to reproduce "
                               "the paper); see docs/methods.md.")] = ProtocolChoice.gaitmodels,
        multistart: Annotated[bool, typer.Option(
            "--multistart", help="Fit from the protocol's guess, a small design and the twin variant's solution and "
                                 "keep the best optimum (4–9× the solves; docs/methods.md, 'Multi-start').")] = False,
        relax_bound: Annotated[Optional[list[str]], typer.Option(
            "--relax-bound", help="Also re-solve from the optimum with this bound relaxed and report what it costs "
                                  "(repeatable): k_floor, k_ceiling, trailing_k_floor, kdot, kdot_step, timing, "
                                  "total_duration, zdot, zdot_start, xdot, trunk, rest_length, touchdown_angle.")]
        = None,
        per_leg_stiffness: Annotated[bool, typer.Option(
            "--per-leg-stiffness", help="Constant variant: each leg its own constant k (not the paper's one k).")]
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
        """Fit B-SLIP/VPP templates (Kelly & Wensing 2024) to the averaged cycle; print ε_C, ε_G, ε_tp. Exit 1 when a
        fit failed its checks or its solver (status failed_checks / solver_failed), 2 on bad input."""
        from gaitmodels.gait.averaging import average_cycle
        from gaitmodels.models.templates.fit import (
            FitOptions,
            FitTarget,
            fit_template,
            fit_variants,
            protocol_cycle_options,
        )
        from gaitmodels.report.figures import save_figure
        from gaitmodels.report.template_figures import fits_figure

        trial = load_trial(path, forces=forces, mass=mass, leg_length=leg_length, subjects=subjects, alias=alias,
                           vertical_axis=vertical_axis, units=units, forward=forward, mirror=mirror,
                           treadmill=treadmill, start=start,
                           end=end)
        avg = average_cycle(trial, options=protocol_cycle_options(protocol.value), window=window, com=com.value,
                            belt_speed_m_s=belt_speed, max_gap_s=max_gap)
        target = FitTarget.from_average_cycle(avg)
        options = FitOptions(protocol=protocol.value, tie_constant_stiffness=not per_leg_stiffness,
                             relax=tuple(relax_bound or ()), multistart=multistart)
        if model == ModelChoice.all:
            fits = fit_variants(target, options=options, progress=progress_printer(json))
        else:
            fits = [fit_template(target, model.value, stiffness.value, options)]
        rows = [{k: fit.to_dict()[k] for k in SUMMARY_KEYS} | {"reasons": list(fit.reasons),
                                                                "cycle_notes": list(target.notes)} for fit in fits]
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            written = []
            for fit, row in zip(fits, rows):
                stem = out / f"{trial.name}_{fit.model}_{fit.stiffness}"
                df = fit.to_dataframe()
                df.to_csv(f"{stem}.csv", index=False)
                df.to_parquet(f"{stem}.parquet", index=False)
                row["outputs"] = [f"{stem}.csv", f"{stem}.parquet"]
                written += row["outputs"]
            name = "all" if model == ModelChoice.all else f"{model.value}_{stiffness.value}"
            figures = [str(p) for p in save_figure(fits_figure(fits, target), out / f"{trial.name}_fit_{name}", fmt)]
            for row in rows:
                row["figures"] = figures
            written += figures
        doc = ({"recording": str(path), "protocol": protocol.value,
                "variants": {f.label: r for f, r in zip(fits, rows)}} if model == ModelChoice.all else rows[0])
        if out is not None:
            written.append(str(write_summary(out, trial.name, "fit", doc)))
        if json:
            print_json(doc)
            _exit_unless_trusted(fits)
            return
        from rich import box

        table = Table(title=f"{path.name}: template fits (Kelly & Wensing 2024), protocol {protocol.value}",
                      box=box.SIMPLE_HEAD)
        for col in ("variant", "ok", "iter", "solve s", "ε_C", "ε_C authors", "ε_G", "ε_tp s", "k kN/m", "ℓ0 m"):
            table.add_column(col, no_wrap=True)
        for fit in fits:
            table.add_row(fit.label, ok_cell(fit), str(fit.iterations), f"{fit.solve_time_s:.2f}",
                          f"{fit.eps_com:.4f}", f"{fit.eps_com_authors:.4f}", _cell(fit.eps_grf, ".3f"),
                          f"{fit.eps_timing_s:.4f}", fit.stiffness_text(),
                          fit.rest_length_text())
        console.print(table)
        for fit in fits:
            for name, r in fit.relaxations.items():
                change = ", ".join(f"{key} {value:+.4g}" for key, value in r["moved"].items()) or "no parameter moved"
                console.print(f"{fit.label}: with {name} relaxed: objective {fit.objective:.4g} → {r['objective']:.4g}"
                              f", ε_C {fit.eps_com:.4f} → {r['eps_com']:.4f} ({r['status']}); {change}")
        for fit in fits:
            for reason in fit.reasons:
                console.print(Text(f"{fit.label}: {reason}", style="yellow"))
            for note in fit.notes:
                console.print(Text(f"{fit.label}: {note}", style="yellow" if note.startswith("converged at") else ""))
        for note in target.notes:
            console.print(Text(f"note: {advice_for('fit', note)}"))
        if out is not None:
            for w in written:
                console.print(f"wrote {w}")
        _exit_unless_trusted(fits)
