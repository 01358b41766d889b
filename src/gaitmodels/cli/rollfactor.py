"""``gaitmodels rollfactor``: the roll-factor model of Xiang et al. 2023 (see :mod:`gaitmodels.models.rocker`).

Model-only mode: ``gaitmodels rollfactor --step-length M --foot-length M --leg-length M``. The length options are
optional at the Typer level so that a positional recording PATH (which derives step and foot length itself) can be
added to this same command later; the model-only mode checks that all three are given.
"""

from __future__ import annotations

from typing import Annotated, Any

import typer

from gaitmodels.cli._common import console, err_console, print_json
from gaitmodels.errors import InvalidParameterError
from gaitmodels.models import rocker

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

    def fmt(v: float, spec: str) -> str:
        return "—" if v != v else format(v, spec)  # NaN → dash

    console.print(
        f"[bold]Roll factor[/bold] ρ = {rep['roll_factor']:.4f}  (S_l/f = {rep['step_to_foot_ratio']:.3f}, "
        f"style: {rep['style'].replace('_', ' ')}; "
        f"equivalent rocker radius {rep['equivalent_rocker_radius_m']:.3f} m)\n"
        f"Model (Xiang et al. 2023, {par['dynamics']} dynamics, ξ = {par['double_support_fraction']:g} per "
        f"double support, f = {par['foot_length_m']:g} m, L = {par['leg_length_m']:g} m):\n"
        f"  step length      {p['step_length_m']:.4f} m\n"
        f"  cadence          {fmt(p['cadence_steps_per_min'], '.2f')} steps/min\n"
        f"  speed            {fmt(p['speed_m_s'], '.4f')} m/s ({fmt(p['speed_km_h'], '.3f')} km/h)\n"
        f"  CoM excursion    {100 * p['com_excursion_m']:.3f} cm (eq. 12), "
        f"{fmt(100 * p['com_excursion_exact_arc_m'], '.3f')} cm (exact arc)",
        highlight=False,
    )
    for note in rep["notes"]:
        err_console.print(f"[yellow]note:[/yellow] {note}", highlight=False)


def rollfactor_command(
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
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document.")] = False,
) -> None:
    """Roll factor ρ = S_l/(S_l − f), walking style and the model's cadence, speed and CoM excursion."""
    if dynamics not in ("printed", "exact"):
        raise InvalidParameterError(f"--dynamics must be 'printed' or 'exact', got {dynamics!r}")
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
