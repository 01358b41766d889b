"""``gaitmodels stiffness``: vertical knee/hip stiffness over the gait cycle (Zhao, Cao & Liao 2023).

Two modes in one command:

* universal equations (Table 1) from ``--mass --leg-length --cadence``;
* a recording ``PATH`` (markers with joint and pelvis markers + per-foot force): the subject's own stiffness,
  harmonics and R² of the fits, and the pelvis of the model (universal and subject coefficients) against the measured
  pelvis over the strides (:mod:`gaitmodels.models.mass_spring.recording`). Mass and leg length come from the
  recording's subject unless given; the stride frequency comes from the cycles.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Optional

import pandas as pd
import typer
from rich.text import Text

from gaitmodels.cli._common import FormatOpt, advice_for, console, print_json, write_summary
from gaitmodels.cli.gait import (
    AliasOpt,
    EndOpt,
    ForcesOpt,
    ForwardOpt,
    JsonOpt,
    LegOpt,
    MaxGapOpt,
    MassOpt,
    MirrorOpt,
    TreadmillOpt,
    ShankComChoice,
    ShankComOpt,
    StartOpt,
    SubjectsOpt,
    UnitsOpt,
    VerticalOpt,
    load_trial,
    subject_option,
)
from gaitmodels.errors import DataFormatError, InvalidParameterError, MissingDataError
from gaitmodels.models.mass_spring import (
    StiffnessProfile,
    check_symmetry,
    pelvis_validation,
    stride_frequency_from_cadence,
    universal_stiffness_profile,
)
from gaitmodels.models.mass_spring.table1 import TABLE1, HarmonicCoefficients, table_from_frame

if TYPE_CHECKING:
    from gaitmodels.models.mass_spring.recording import RecordingStiffness


def stiffness_report(profile: StiffnessProfile, initial_contact: tuple[float, float] = (0.0, 0.5)) -> dict[str, Any]:
    """The JSON document of the command (per-leg summaries, poles, pelvis errors, inputs, options, notes).

    ``initial_contact`` = (left, right) heel-strike cycle fractions for the Perry phase windows.
    """
    summ = profile.summary(initial_contact)
    err = pelvis_validation(profile) if profile.reference_pelvis_z_m is not None else None
    return {
        "source": profile.source,
        "inputs": {
            "mass_kg": profile.masses.total_kg,
            "sex": profile.masses.sex,
            "leg_length_m": profile.leg_length_m,
            "stride_frequency_hz": profile.stride_frequency_hz,
            "cadence_steps_per_min": 120.0 * float(profile.stride_frequency_hz),
        },
        "options": profile.options,
        "segment_masses_kg": profile.masses,
        "knee_stiffness_n_per_m": summ["knee"],
        "hip_stiffness_n_per_m": summ["hip"],
        "pole_locations_cycle_fraction": dict(profile.pole_locations_cycle_fraction),
        "pelvis_error_pp": None if err is None else err.e_pp,
        "pelvis_error_rmse_pp": None if err is None else err.rmse_pp,
        "pelvis_error_paper": None if err is None else err.e_paper,
        "pelvis_error_samples": None if err is None else err.n_samples,
        "net_force_mean_n": profile.net_force_mean_n,
        "notes": list(profile.notes),
    }


def recording_report(res: RecordingStiffness) -> dict[str, Any]:
    """The JSON document of the recording mode: the subject's profile report plus fits, harmonics and validation.

    ``pelvis_error_pp``/``_rmse_pp``/``_paper`` map ``"universal"``, ``"subject"`` and ``"measured_average"`` (the
    averaged measured pelvis itself, the floor set by stride-to-stride variability) to the error over the strides.
    """
    from gaitmodels.models.mass_spring.recording import STIFFNESS_MEANING, left_right_asymmetry

    doc = stiffness_report(res.profile, res.initial_contact)
    val = res.validation
    doc |= {
        "source": res.source,
        "inputs": doc["inputs"] | {
            "leg_length_source": next((n for n in res.notes if n.startswith("leg length")), "given / subject"),
            "cycle_duration_s": res.signals.duration_s,
            "cycles_averaged": res.n_cycles,
            "right_initial_contact_cycle_fraction": res.signals.right_initial_contact,
        },
        "markers_used": dict(res.signals.markers_used),
        "pelvis_error_pp": {k: v.e_pp for k, v in val.items()},
        "pelvis_error_rmse_pp": {k: v.rmse_pp for k, v in val.items()},
        "pelvis_error_paper": {k: v.e_paper for k, v in val.items()},
        "pelvis_error_samples": {k: v.n_samples for k, v in val.items()},
        "pelvis_error_paper_excluded_samples": {k: v.n_excluded_paper for k, v in val.items()},
        "fit_r2": dict(res.fit_r2),
        "harmonics": {leg: {sig: {"amplitudes": c.amplitudes, "phases_rad": c.phases, "scale": c.scale}
                            for sig, c in table.items()} for leg, table in res.coefficients.items()},
        "vgrf_mean_bw": dict(res.vgrf_mean_bw),
        "symmetry": res.symmetry,
        "events_cycle_fraction": dict(res.signals.event_fractions),
        "pelvis_error_budget": None if res.pelvis_error_budget is None else res.pelvis_error_budget.to_dict(),
        "left_right_asymmetry": left_right_asymmetry(res),
        "negative_fraction": res.profile.negative_fraction(),
        "stiffness_meaning": STIFFNESS_MEANING,
        "universal": {
            "knee_stiffness_n_per_m": res.universal.summary()["knee"],
            "hip_stiffness_n_per_m": res.universal.summary()["hip"],
            "pole_locations_cycle_fraction": dict(res.universal.pole_locations_cycle_fraction),
        },
        "notes": list(res.notes),
    }
    return doc


def harmonics_dataframe(res: RecordingStiffness) -> pd.DataFrame:
    """One row per (leg, signal, harmonic): amplitude per leg length or body weight, phase [rad], fit R²."""
    rows = []
    for leg, table in res.coefficients.items():
        for sig, c in table.items():
            r2 = res.fit_r2["pelvis" if sig == "pelvis" else f"{sig}_{leg}"]
            rows += [{"leg": leg, "signal": sig, "harmonic": n + 1, "amplitude": a, "phase_rad": ph,
                      "scale": c.scale, "fit_r2": r2} for n, (a, ph) in enumerate(zip(c.amplitudes, c.phases))]
    return pd.DataFrame(rows)


def write_recording_figures(res: RecordingStiffness, out_dir: Path, stem: str,
                            formats: str | None = None) -> list[Path]:
    """Save the measured averaged signals vs their harmonic fits and the pelvis over the strides
    (:mod:`gaitmodels.report.stiffness_figures`) as ``<stem>_<figure>.<format>`` (``formats``: see
    :func:`gaitmodels.report.figures.save_figure`; default PNG at 300 dpi + SVG)."""
    from gaitmodels.report.figures import save_figure
    from gaitmodels.report.stiffness_figures import harmonic_fits_figure, pelvis_strides_figure

    paths = save_figure(harmonic_fits_figure(res), out_dir / f"{stem}_harmonic_fits", formats)
    if res.strides is not None:
        paths += save_figure(pelvis_strides_figure(res), out_dir / f"{stem}_pelvis_strides", formats)
    return paths


def write_figures(
    profile: StiffnessProfile, out_dir: Path, events: Mapping[str, float] | None = None, *, stem: str,
    formats: str | None = None,
) -> list[Path]:
    """Save the Zhao Figs 8–10 style figures (knee, hip with VGRF; pelvis model vs reference) of ``profile`` as
    ``<stem>_<figure>.<format>`` (the trial's name in every file name; ``formats`` as in
    :func:`gaitmodels.report.figures.save_figure`); ``events``: the trial's own event fractions for the phase
    shading (default the universal convention)."""
    from gaitmodels.report.figures import save_figure
    from gaitmodels.report.stiffness_figures import profile_figures

    return [p for name, fig in profile_figures(profile, events).items()
            for p in save_figure(fig, out_dir / f"{stem}_{name}", formats)]


def _print_summaries(report: dict[str, Any]) -> None:
    for joint in ("knee", "hip"):
        for side, summ in report[f"{joint}_stiffness_n_per_m"].items():
            console.print(
                f"{joint:4s} {side:5s} median {summ.median:11.1f}  LR {summ.loading_response:11.1f}  "
                f"MSt {summ.mid_stance:11.1f}  TSt {summ.terminal_stance:11.1f}  swing {summ.swing:11.1f} N/m"
            )
    for key, locs in report["pole_locations_cycle_fraction"].items():
        console.print(f"poles {key}: {', '.join(f'{v:.4f}' for v in locs)}")


def read_table(path: Path) -> Mapping[str, HarmonicCoefficients]:
    """A coefficient table CSV (``signal, harmonic, amplitude, phase_rad, scale``, e.g. a study's cohort table)."""
    from gaitmodels.study.statistics import ALL_TRIALS

    try:
        df = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        msg = str(exc).splitlines()[0][:160]
        raise DataFormatError(f"{path}: cannot read the coefficient table ({msg}); check the path") from exc
    if "speed_label" in df.columns:  # a study's stiffness_cohort_table.csv: its all-trials table
        df = df[df["speed_label"] == ALL_TRIALS]
    if "leg" in df.columns:  # the universal equations take one leg (the other is its half-cycle shift, eq. 9)
        df = df[df["leg"] == "left"]
    return table_from_frame(df, source=str(path))


def _recording(path: Path, *, forces: Path | None, mass: float | None, leg_length: float | None,
               subjects: Path | None, alias: list[str] | None, sex: str | None, window: int | None,
               paper_literal: bool, table: Mapping[str, HarmonicCoefficients], out: Path | None,
               as_json: bool, symmetry: str = "paper", formats: str | None = None, max_gap_s: float | None = None,
               shank_com: str = "shank_foot", **reader: str | bool | None) -> None:  # fmt: skip
    from gaitmodels.models.mass_spring.recording import recording_stiffness

    trial = load_trial(path, forces=forces, mass=mass, leg_length=leg_length, subjects=subjects, alias=alias,
                       **reader)
    res = recording_stiffness(trial, window=window, sex=sex, paper_literal=paper_literal,  # type: ignore[arg-type]
                              table=table, symmetry=symmetry, max_gap_s=max_gap_s,  # type: ignore[arg-type]
                              shank_com=shank_com)  # type: ignore[arg-type]
    report = recording_report(res)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        csv, hcsv = out / f"{trial.name}_stiffness_profile.csv", out / f"{trial.name}_harmonics.csv"
        res.to_dataframe().to_csv(csv, index=False)
        harmonics_dataframe(res).to_csv(hcsv, index=False)
        report["files"] = [csv, hcsv, *write_figures(res.profile, out, res.signals.event_fractions or None,
                                                         stem=trial.name, formats=formats),
                           *write_recording_figures(res, out, trial.name, formats)]  # fmt: skip
        write_summary(out, trial.name, "stiffness", report)  # the object --json prints
    if as_json:
        print_json(report)
        return
    inp = report["inputs"]
    console.print(Text.assemble(
        (path.name, "bold"), f": {res.n_cycles} cycle(s), T {inp['cycle_duration_s']:.3f} s, "
        f"M {inp['mass_kg']:.1f} kg, l {inp['leg_length_m']:.3f} m, {inp['sex']}"))
    _print_summaries(report)
    console.print("fit R²: " + ", ".join(f"{k} {v:.3f}" for k, v in res.fit_r2.items()))
    for name in ("universal", "subject"):
        console.print(
            f"pelvis model ({name}) vs measured over the strides: E_pp {report['pelvis_error_pp'][name]:.3f}, "
            f"RMSE/p-p {report['pelvis_error_rmse_pp'][name]:.3f}, "
            f"eq. 13 literal {report['pelvis_error_paper'][name]:.3f}"
        )
    bud = res.pelvis_error_budget
    if bud is not None:
        console.print(f"pelvis error budget (subject model, symmetry={res.symmetry}): E_pp {bud.baseline_e_pp:.3f}")
        for row in bud.rows:
            console.print(f"  {row.assumption:26s} removed → E_pp {row.e_pp:.3f} (costs {row.delta_e_pp:+.3f}, "
                          f"alone {row.alone_e_pp:.3f}): {row.detail}", highlight=False)
        console.print(f"  floor (measured average vs its strides) {bud.floor_e_pp:.3f}")
    for n in res.notes:
        console.print(f"note: {advice_for('stiffness', n)}", highlight=False)
    for f in report.get("files", []):
        console.print(f"wrote {f}")


def register(app: typer.Typer) -> None:
    @app.command("stiffness")
    def stiffness(
        path: Annotated[
            Optional[Path], typer.Argument(help="Recording with joint + pelvis markers and per-foot force.")
        ] = None,
        forces: ForcesOpt = None,
        mass: MassOpt = None,
        leg_length: LegOpt = None,
        subjects: SubjectsOpt = None,
        cadence: Annotated[
            Optional[float],
            typer.Option("--cadence", help="Cadence in steps/min (40–200), universal mode; ÷120 = f."),
        ] = None,
        sex: Annotated[
            Optional[str], typer.Option("--sex", help="male or female (de Leva; default the subject's, else male).")
        ] = None,
        window: Annotated[
            Optional[int], typer.Option("--window", help="Steady window index (default: longest).")
        ] = None,
        paper_literal: Annotated[
            bool, typer.Option("--paper-literal", help="Printed eqs. 4 and 12 (no VGRF offset, y used as x).")
        ] = False,
        symmetry: Annotated[
            str, typer.Option("--symmetry", help="paper (a stance no plate saw = the other foot half a cycle "
                                                 "later, eq. 11) or measured (the same foot one stride away).")
        ] = "paper",
        table_csv: Annotated[
            Optional[Path],
            typer.Option("--table", help="Coefficient table CSV replacing Table 1 (e.g. a study's "
                                         "stiffness_cohort_table.csv: its All Trials rows)."),
        ] = None,
        out: Annotated[Optional[Path], typer.Option("--out", help="Write profile CSV and figures here.")] = None,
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
        shank_com: ShankComOpt = ShankComChoice.shank_foot,
        as_json: JsonOpt = False,
    ) -> None:
        """Knee and hip vertical stiffness of both legs over the gait cycle (Zhao, Cao & Liao 2023).

        Without PATH: the universal equations from --mass, --leg-length and --cadence. With PATH: the subject's own
        stiffness from the recording, harmonic fits and the pelvis validation over its strides.
        """
        table = read_table(table_csv) if table_csv is not None else TABLE1
        if path is not None:
            if cadence is not None:
                raise InvalidParameterError(
                    "--cadence is for the universal equations; with a recording the stride frequency comes from "
                    "its cycles"
                )
            _recording(path, forces=forces, mass=mass, leg_length=leg_length, subjects=subjects, alias=alias, sex=sex,
                       window=window, paper_literal=paper_literal, table=table, out=out, as_json=as_json,
                       symmetry=symmetry, formats=fmt, vertical_axis=vertical_axis, units=units, forward=forward,
                       mirror=mirror, treadmill=treadmill, max_gap_s=max_gap, shank_com=shank_com.value,
                       start=start, end=end)  # fmt: skip
            return
        if symmetry != "paper":
            check_symmetry(symmetry)
            raise InvalidParameterError("--symmetry measured needs a recording PATH: Table 1 has one leg, the other "
                                        "is its half-cycle shift (eqs. 9 and 11)")
        given = (("--forces", forces), ("--subjects", subjects), ("--window", window), ("--alias", alias),
                 ("--vertical-axis", vertical_axis), ("--units", units), ("--forward", forward),
                 ("--mirror", mirror), ("--treadmill", treadmill),
                 ("--start", start), ("--end", end), ("--max-gap", max_gap),
                 ("--shank-com", None if shank_com == ShankComChoice.shank_foot else shank_com))
        extra = [n for n, v in given if v is not None]
        if extra:
            raise InvalidParameterError(f"{', '.join(extra)} need a recording PATH (universal mode takes none)")
        missing = [name for name, v in (("--mass", mass), ("--leg-length", leg_length), ("--cadence", cadence))
                   if v is None]  # fmt: skip
        if missing:
            raise MissingDataError(
                f"the universal equations need {', '.join(missing)} (kg, m, steps/min), or give a recording PATH"
            )
        mass, leg_length = subject_option("--mass", mass, "mass_kg"), subject_option("--leg-length", leg_length,
                                                                                       "leg_length_m")
        profile = universal_stiffness_profile(
            mass, leg_length, stride_frequency_from_cadence(cadence), sex=sex or "male", paper_literal=paper_literal,
            table=table,
        )
        report = stiffness_report(profile)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            csv = out / "stiffness_profile.csv"
            profile.to_dataframe().to_csv(csv, index=False)
            report["files"] = [csv, *write_figures(profile, out, stem="universal", formats=fmt)]
            write_summary(out, "universal", "stiffness", report)
        if as_json:
            print_json(report)
            return
        console.print(Text.assemble((profile.source, "bold"), f"  pelvis: {profile.options.pelvis_method}"))
        _print_summaries(report)
        if report["pelvis_error_pp"] is not None:
            console.print(
                f"pelvis model vs Table 1 (350 samples): E_pp {report['pelvis_error_pp']:.3f}, "
                f"RMSE/p-p {report['pelvis_error_rmse_pp']:.3f}, eq. 13 literal {report['pelvis_error_paper']:.3f}"
            )
        for f in report.get("files", []):
            console.print(f"wrote {f}")
