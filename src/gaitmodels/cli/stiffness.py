"""``gaitmodels stiffness``: vertical knee/hip stiffness over the gait cycle (Zhao, Cao & Liao 2023).

Universal equations (Table 1) from ``--mass --leg-length --cadence``. The inputs are options, not positionals, so a
recording ``PATH`` argument can be added to the same command later (then mass/leg length may come from the
recording's subject).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from gaitmodels.cli._common import console, print_json
from gaitmodels.errors import MissingDataError
from gaitmodels.models.mass_spring import (
    PERRY_PHASES,
    StiffnessProfile,
    pelvis_validation,
    stride_frequency_from_cadence,
    universal_stiffness_profile,
)


def stiffness_report(profile: StiffnessProfile) -> dict[str, Any]:
    """The JSON document of the command (per-leg summaries, poles, pelvis errors, inputs, options, notes)."""
    summ = profile.summary()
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


def write_figures(profile: StiffnessProfile, out_dir: Path) -> list[Path]:
    """Figures in the style of Zhao et al. Figs 8–10 (knee, hip with VGRF; pelvis model vs reference)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = profile.cycle_fraction
    written = []
    for joint in ("knee", "hip"):
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for ax, side, ic in zip(axes[:2], ("left", "right"), (0.0, 0.5)):
            _shade_phases(ax, ic)
            k = profile.stiffness(joint, side)
            ax.plot(s, np.ma.filled(k.astype(float), np.nan), color="k", lw=1)
            for pole in profile.pole_locations_cycle_fraction.get(f"{joint}_{side}", []):
                ax.axvline(pole, color="tab:red", ls="--", lw=0.8)
            ax.set_yscale("symlog", linthresh=1e3)
            ax.set_ylabel(f"{side} {joint} k [N/m]")
        axes[2].plot(s, profile.vgrf_left_n, label="left")
        axes[2].plot(s, profile.vgrf_right_n, label="right")
        axes[2].set_ylabel("VGRF [N]")
        axes[2].set_xlabel("cycle fraction t/T (left heel strike at 0)")
        axes[2].legend(loc="upper left")
        axes[0].set_title(f"Vertical {joint} stiffness (red dashed: poles; shaded: double support, swing)")
        fig.tight_layout()
        path = out_dir / f"{joint}_stiffness.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    t = np.arange(1, 351) / 100.0
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, profile.pelvis_at(t), label=f"model ({profile.options.pelvis_method})")
    if profile.reference_pelvis_z_m is not None:
        ax.plot(t, profile.pelvis_at(t, reference=True), label="reference (Table 1 / measured)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("pelvis vertical displacement [m]")
    ax.legend()
    fig.tight_layout()
    path = out_dir / "pelvis.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)
    return written


def register(app: typer.Typer) -> None:
    @app.command("stiffness")
    def stiffness(
        mass: Annotated[float | None, typer.Option("--mass", help="Body mass [kg].")] = None,
        leg_length: Annotated[float | None, typer.Option("--leg-length", help="Leg length [m] (0.5–1.3).")] = None,
        cadence: Annotated[
            float | None, typer.Option("--cadence", help="Cadence [steps/min] (40–200); stride frequency = ÷120.")
        ] = None,
        sex: Annotated[str, typer.Option("--sex", help="male or female (de Leva segment masses).")] = "male",
        paper_literal: Annotated[
            bool, typer.Option("--paper-literal", help="Printed eqs. 4 and 12 (no VGRF offset, y used as x).")
        ] = False,
        out: Annotated[Path | None, typer.Option("--out", help="Write profile CSV and PNG figures here.")] = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document.")] = False,
    ) -> None:
        """Knee and hip vertical stiffness of both legs over the gait cycle (Zhao, Cao & Liao 2023)."""
        missing = [name for name, v in (("--mass", mass), ("--leg-length", leg_length), ("--cadence", cadence))
                   if v is None]  # fmt: skip
        if missing:
            raise MissingDataError(f"the universal equations need {', '.join(missing)} (kg, m, steps/min)")
        profile = universal_stiffness_profile(
            mass, leg_length, stride_frequency_from_cadence(cadence), sex=sex, paper_literal=paper_literal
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
        console.print(f"[bold]{profile.source}[/bold]  pelvis: {profile.options.pelvis_method}")
        for joint in ("knee", "hip"):
            for side, summ in report[f"{joint}_stiffness_n_per_m"].items():
                console.print(
                    f"{joint:4s} {side:5s} median {summ.median:11.1f}  LR {summ.loading_response:11.1f}  "
                    f"MSt {summ.mid_stance:11.1f}  TSt {summ.terminal_stance:11.1f}  swing {summ.swing:11.1f} N/m"
                )
        for key, locs in report["pole_locations_cycle_fraction"].items():
            console.print(f"poles {key}: {', '.join(f'{v:.4f}' for v in locs)}")
        if report["pelvis_error_pp"] is not None:
            console.print(
                f"pelvis model vs Table 1 (350 samples): E_pp {report['pelvis_error_pp']:.3f}, "
                f"RMSE/p-p {report['pelvis_error_rmse_pp']:.3f}, eq. 13 literal {report['pelvis_error_paper']:.3f}"
            )
        for f in report.get("files", []):
            console.print(f"wrote {f}")
