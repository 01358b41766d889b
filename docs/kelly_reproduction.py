"""Reproduction table of docs/methods.md ("Fit protocols"): both shared real recordings, both protocols, the four
variants. Run from the project root with ../shared beside it:

    python docs/kelly_reproduction.py            # prints a Markdown table (about a minute)
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitmodels.gait.averaging import average_cycle
from gaitmodels.io import read_trial
from gaitmodels.models.templates.fit import FitOptions, FitTarget, fit_variants, protocol_cycle_options

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def _trials():
    camargo = read_trial(DATA / "camargo_treadmill" / "treadmill_01_01_grf.mot")
    yield "camargo (1.52 m/s)", camargo.with_subject(replace(camargo.subject, mass_kg=74.8, leg_length_m=0.95))
    static = read_trial(DATA / "opensim_gait2354" / "subject01_static.trc")
    leg = float(np.mean([np.nanmean(static.markers.positions[n][:, 2]) for n in ("R.ASIS", "L.ASIS")]))
    opensim = read_trial(DATA / "opensim_gait2354" / "subject01_walk1.trc")
    yield "opensim (1.13 m/s)", opensim.with_subject(replace(opensim.subject, mass_kg=72.6, leg_length_m=leg))


def main() -> None:
    print("| recording | protocol | variant | status | ε_C | ε_C authors | ε_G | ε_G authors | ε_tp [s] | k [kN/m] "
          "| bounds active | ε_C C→V |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, trial in _trials():
        for protocol in ("gaitmodels", "kelly2024"):
            target = FitTarget.from_average_cycle(average_cycle(trial, options=protocol_cycle_options(protocol)))
            fits = {(f.model, f.stiffness): f for f in fit_variants(target, options=FitOptions(protocol=protocol))}
            for (model, stiffness), f in fits.items():
                a = f.bounds_active
                share = (f"k̇ {100 * a['kdot_bound_fraction']:.0f}%, Δk̇ {100 * a['kdot_step_limit_fraction']:.0f}%"
                         if stiffness == "varying" else "—")
                timing = ",".join(a["timing_at_bound"]) or "—"
                if stiffness == "varying":
                    base = fits[(model, "constant")]
                    red = (f"{100 * (1 - f.eps_com / base.eps_com):.0f}% / "
                           f"{100 * (1 - f.eps_com_authors / base.eps_com_authors):.0f}%")
                else:
                    red = ""
                print(f"| {name} | {protocol} | {f.label} | {f.status} | {f.eps_com:.4f} | {f.eps_com_authors:.4f} | "
                      f"{f.eps_grf:.3f} | {f.eps_grf_authors:.3f} | {f.eps_timing_s:.4f} | {f.stiffness_text()} | "
                      f"{share}; timing {timing} | {red} |")


if __name__ == "__main__":
    main()
