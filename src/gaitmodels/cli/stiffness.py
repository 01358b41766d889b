"""``gaitmodels stiffness``: vertical knee/hip stiffness over the gait cycle (Zhao, Cao & Liao 2023).

Two modes in one command:

* universal equations (Table 1) from ``--mass --leg-length --cadence``;
* a recording ``PATH`` (markers with joint and pelvis markers + per-foot force): the subject's own stiffness,
  harmonics and R² of the fits, and the pelvis of the model (universal and subject coefficients) against the measured
  pelvis over the strides (:mod:`gaitmodels.models.mass_spring_recording`). Mass and leg length come from the
  recording's subject unless given; the stride frequency comes from the cycles.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Optional

import numpy as np
import pandas as pd
import typer
from rich.text import Text

from gaitmodels.cli._common import console, print_json
from gaitmodels.cli.gait import (
    AliasOpt,
    EndOpt,
    ForcesOpt,
    ForwardOpt,
    JsonOpt,
    LegOpt,
    MassOpt,
    StartOpt,
    SubjectsOpt,
    UnitsOpt,
    VerticalOpt,
    load_trial,
)
from gaitmodels.errors import DataFormatError, InvalidParameterError, MissingDataError
from gaitmodels.models.mass_spring import (
    PERRY_PHASES,
    StiffnessProfile,
    pelvis_validation,
    stride_frequency_from_cadence,
    universal_stiffness_profile,
)
from gaitmodels.models.zhao_table1 import TABLE1, HarmonicCoefficients, table_from_frame

if TYPE_CHECKING:
    from gaitmodels.models.mass_spring_recording import RecordingStiffness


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


def _shade_phases(ax: Any, initial_contact: float) -> None:
    """Shade double support (initial contact + loading response, pre-swing) and mark swing, Perry boundaries."""
    spans = [
        (PERRY_PHASES["initial_contact"][0], PERRY_PHASES["loading_response"][1], "tab:blue", 0.15),
        (*PERRY_PHASES["pre_swing"], "tab:blue", 0.15),
        (PERRY_PHASES["initial_swing"][0], 1.0, "tab:purple", 0.07),
    ]
    for lo, hi, color, alpha in spans:
        a, b = (lo + initial_contact) % 1.0, (hi + initial_contact) % 1.0
        for x0, x1 in ([(a, 1.0), (0.0, b)] if b <= a else [(a, b)]):  # split where it wraps the cycle end
            ax.axvspan(x0, x1, color=color, alpha=alpha, lw=0)


def recording_report(res: RecordingStiffness) -> dict[str, Any]:
    """The JSON document of the recording mode: the subject's profile report plus fits, harmonics and validation.

    ``pelvis_error_pp``/``_rmse_pp``/``_paper`` map ``"universal"``, ``"subject"`` and ``"measured_average"`` (the
    averaged measured pelvis itself, the floor set by stride-to-stride variability) to the error over the strides.
    """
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


def write_recording_figures(res: RecordingStiffness, out_dir: Path) -> list[Path]:
    """Measured averaged signals vs their harmonic fits, and the pelvis over the strides (measured vs models)."""
    from gaitmodels.report.figures import subplots

    s = res.signals.cycle_fraction
    t = s * res.signals.duration_s
    fig, axes = subplots(3, 2, figsize=(10, 9), sharex=True)
    panels = [["pelvis"], ["vgrf_left", "vgrf_right"], ["thigh_left", "thigh_right"], ["knee_left", "knee_right"],
              ["shank_left", "shank_right"], ["ankle_left", "ankle_right"]]  # fmt: skip
    for ax, keys in zip(axes.ravel(), panels):
        for key, color in zip(keys, ("tab:blue", "tab:orange")):
            y = res.signals.signals[key]
            off = 0.0 if key.startswith("vgrf") else float(np.nanmean(y))
            ax.plot(s, y - off, color=color, lw=2, alpha=0.5, label=f"{key} measured")
            ax.plot(s, res.fits[key](t) - off, color=color, lw=1, ls="--", label=f"fit R²={res.fit_r2[key]:.3f}")
        ax.set_ylabel("VGRF [N]" if keys[0].startswith("vgrf") else "vertical displacement [m]")
        ax.legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("cycle fraction t/T (left heel strike at 0)")
    fig.suptitle(f"Averaged signals vs {res.fits['pelvis'].n_harmonics}-harmonic fits (eqs. 6–7)")
    paths = [out_dir / "harmonic_fits.png"]
    fig.savefig(paths[0], dpi=120)
    if res.strides is not None:
        st = res.strides
        fig, ax = subplots(figsize=(9, 3.8))
        ax.plot(st.time_s, st.measured_z_m, "k.", ms=3, label="measured (pelvis markers)")
        for name in ("universal", "subject"):
            label = f"model, {name} (E_pp {res.validation[name].e_pp:.3f})"
            ax.plot(st.time_s, st.model_z_m[name], lw=1.2, label=label)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pelvis vertical displacement [m]")
        ax.legend(fontsize=8)
        paths.append(out_dir / "pelvis_strides.png")
        fig.savefig(paths[-1], dpi=120)
    return paths


def write_figures(
    profile: StiffnessProfile, out_dir: Path, initial_contact: tuple[float, float] = (0.0, 0.5)
) -> list[Path]:
    """Figures in the style of Zhao et al. Figs 8–10 (knee, hip with VGRF; pelvis model vs reference).

    ``initial_contact`` = (left, right) heel-strike cycle fractions for the phase shading.
    """
    from gaitmodels.report.figures import subplots

    s = profile.cycle_fraction
    written = []
    for joint in ("knee", "hip"):
        fig, axes = subplots(3, 1, figsize=(8, 8), sharex=True)
        for ax, side, ic in zip(axes[:2], ("left", "right"), initial_contact):
            _shade_phases(ax, ic)
            k = profile.stiffness(joint, side)
            ax.plot(s, np.ma.filled(k.astype(float), np.nan), color="k", lw=1)
            for pole in profile.pole_locations_cycle_fraction.get(f"{joint}_{side}", []):
                ax.axvline(pole, color="tab:red", ls="--", lw=0.8)
            ax.set_yscale("symlog", linthresh=1e3)
            ax.set_yticks([-1e5, -1e4, -1e3, 0, 1e3, 1e4, 1e5])  # one label per decade: no overlap near zero
            ax.set_ylabel(f"{side} {joint} k [N/m]")
        axes[2].plot(s, profile.vgrf_left_n, label="left")
        axes[2].plot(s, profile.vgrf_right_n, label="right")
        axes[2].set_ylabel("VGRF [N]")
        axes[2].set_xlabel("cycle fraction t/T (left heel strike at 0)")
        axes[2].legend(loc="upper left")
        axes[0].set_title(f"Vertical {joint} stiffness (red dashed: poles; shaded: double support, swing)")
        path = out_dir / f"{joint}_stiffness.png"
        fig.savefig(path, dpi=120)
        written.append(path)
    t = np.arange(1, 351) / 100.0
    fig, ax = subplots(figsize=(8, 3.5))
    ax.plot(t, profile.pelvis_at(t), label=f"model ({profile.options.pelvis_method})")
    if profile.reference_pelvis_z_m is not None:
        ax.plot(t, profile.pelvis_at(t, reference=True), label="reference (Table 1 / measured)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("pelvis vertical displacement [m]")
    ax.legend()
    path = out_dir / "pelvis.png"
    fig.savefig(path, dpi=120)
    written.append(path)
    return written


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
    return table_from_frame(df, source=str(path))


def _recording(path: Path, *, forces: Path | None, mass: float | None, leg_length: float | None,
               subjects: Path | None, alias: list[str] | None, sex: str | None, window: int | None,
               paper_literal: bool, table: Mapping[str, HarmonicCoefficients], out: Path | None,
               as_json: bool, **reader: str | None) -> None:  # fmt: skip
    from gaitmodels.models.mass_spring_recording import recording_stiffness

    trial = load_trial(path, forces=forces, mass=mass, leg_length=leg_length, subjects=subjects, alias=alias,
                       **reader)
    res = recording_stiffness(trial, window=window, sex=sex, paper_literal=paper_literal,  # type: ignore[arg-type]
                              table=table)
    report = recording_report(res)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        csv, hcsv = out / f"{trial.name}_stiffness_profile.csv", out / f"{trial.name}_harmonics.csv"
        res.profile.to_dataframe().to_csv(csv, index=False)
        harmonics_dataframe(res).to_csv(hcsv, index=False)
        report["files"] = [csv, hcsv, *write_figures(res.profile, out, res.initial_contact),
                           *write_recording_figures(res, out)]  # fmt: skip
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
    for n in res.notes:
        console.print(f"note: {n}", highlight=False)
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
        table_csv: Annotated[
            Optional[Path],
            typer.Option("--table", help="Coefficient table CSV replacing Table 1 (e.g. a study's "
                                         "stiffness_cohort_table.csv: its All Trials rows)."),
        ] = None,
        out: Annotated[Optional[Path], typer.Option("--out", help="Write profile CSV and PNG figures here.")] = None,
        vertical_axis: VerticalOpt = None,
        units: UnitsOpt = None,
        forward: ForwardOpt = None,
        start: StartOpt = None,
        end: EndOpt = None,
        alias: AliasOpt = None,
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
                       vertical_axis=vertical_axis, units=units, forward=forward, start=start, end=end)  # fmt: skip
            return
        given = (("--forces", forces), ("--subjects", subjects), ("--window", window), ("--alias", alias),
                 ("--vertical-axis", vertical_axis), ("--units", units), ("--forward", forward),
                 ("--start", start), ("--end", end))
        extra = [n for n, v in given if v is not None]
        if extra:
            raise InvalidParameterError(f"{', '.join(extra)} need a recording PATH (universal mode takes none)")
        missing = [name for name, v in (("--mass", mass), ("--leg-length", leg_length), ("--cadence", cadence))
                   if v is None]  # fmt: skip
        if missing:
            raise MissingDataError(
                f"the universal equations need {', '.join(missing)} (kg, m, steps/min), or give a recording PATH"
            )
        profile = universal_stiffness_profile(
            mass, leg_length, stride_frequency_from_cadence(cadence), sex=sex or "male", paper_literal=paper_literal,
            table=table,
        )
        report = stiffness_report(profile)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            csv = out / "stiffness_profile.csv"
            profile.to_dataframe().to_csv(csv, index=False)
            report["files"] = [csv, *write_figures(profile, out)]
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
