"""Figures of the roll-factor analysis (Xiang et al. 2023): ρ step by step with the walking-style bands, and the
measured gait parameters against the model's predictions at the median ρ."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gaitmodels.models.rocker import RollFactorPrediction
from gaitmodels.models.rocker.recording import RecordingAnalysis
from gaitmodels.report.figures import legend_outside, panels, title

#: (attribute, axis label, scale) of the four predicted gait parameters (eqs. 7–11)
PARAMETERS = (("step_length_m", "step length [m]", 1.0), ("cadence_steps_per_min", "cadence [steps/min]", 1.0),
              ("speed_m_s", "speed [m/s]", 1.0), ("com_excursion_m", "CoM excursion [cm]", 100.0))


def steps_figure(a: RecordingAnalysis, ax: Any = None, *, name: str | None = None,
                 synthetic: bool = False) -> Figure:
    """ρ = S_l/(S_l − f) per step, the bands of inverted-pendulum (1 < ρ ≤ 2) and inefficient (ρ > 2) walking, small
    broken steps (S_l ≤ f: no ρ) marked, and the median ρ."""
    fig, (axis,) = panels(ax, 1, figsize=(7, 4))
    s = a.steps
    rho = s.roll_factor
    k = np.arange(1, s.n_steps + 1)
    top = max(2.6, float(np.nanmax(rho)) + 0.2) if np.isfinite(rho).any() else 2.6
    axis.axhspan(1.0, 2.0, color="C2", alpha=0.15,
                 label=r"inverted-pendulum walking ($1 < \rho \leq 2$, $S_l \geq 2f$)")
    axis.axhspan(2.0, top, color="C1", alpha=0.15, label=r"inefficient walking ($\rho > 2$, $f < S_l < 2f$)")
    axis.plot(k, rho, "o-", color="C0", label=r"$\rho$ per step")
    broken = ~np.isfinite(rho)
    if broken.any():
        axis.plot(k[broken], np.full(broken.sum(), 1.02), "x", color="C3", ms=9,
                  label=r"small broken steps ($S_l \leq f$, no $\rho$)")
    if np.isfinite(a.median_roll_factor):
        axis.axhline(a.median_roll_factor, color="k", lw=0.8, ls="--",
                     label=rf"median $\rho$ = {a.median_roll_factor:.3f}")
    axis.set_xlim(0.5, s.n_steps + 0.5)
    axis.set_ylim(1.0, top)
    axis.set_xticks(k)
    axis.set_xlabel("step (in order of heel strike)")
    axis.set_ylabel(r"roll factor $\rho = S_l/(S_l - f)$ [–]")
    legend_outside(fig, [axis], ncol=2)
    title(fig, f"{name or a.source}: roll factor per step (f = {a.foot.value_m:.3f} m)", synthetic=synthetic,
          fontsize=9)
    return fig


def parameters_figure(a: RecordingAnalysis, ax: Any = None, *, name: str | None = None,
                      synthetic: bool = False) -> Figure:
    """Measured step length, cadence, speed and CoM excursion against the model's, with the printed (2 − ρ) and
    the exact (1/ρ) dynamics, at the median ρ (four panels)."""
    fig, axes = panels(ax, 1, 4, figsize=(11, 3.6))
    meas = a.measured
    labels = ("measured", "model 2 − ρ", "model 1/ρ")
    for axis, (key, head, scale) in zip(axes, PARAMETERS):
        vals = [meas[key]] + [np.nan if p is None else float(getattr(p, key)) for p in (a.predicted,
                                                                                         a.predicted_exact)]
        axis.bar(labels, [scale * v for v in vals], color=["0.4", "C0", "C9"])
        axis.set_ylabel(head)
        axis.tick_params(axis="x", labelrotation=30, labelsize=8)
    rho = a.median_roll_factor
    title(fig, f"{name or a.source}: measured vs predicted at the median ρ = "
               f"{rho:.3f}" if np.isfinite(rho) else f"{name or a.source}: no roll factor", synthetic=synthetic)
    return fig


def prediction_figure(p: RollFactorPrediction, ax: Any = None) -> Figure:
    """The predicted gait parameters against ρ (one point for a scalar ρ, a curve for an array)."""
    fig, axes = panels(ax, 1, 4, figsize=(11, 3.2))
    rho = np.atleast_1d(p.roll_factor)
    for axis, (key, head, scale) in zip(axes, PARAMETERS):
        axis.plot(rho, scale * np.atleast_1d(getattr(p, key)), "o-" if rho.size == 1 else "-", color="C0")
        axis.set_xlabel(r"roll factor $\rho$ [–]")
        axis.set_ylabel(head)
    title(fig, f"rocker model (Xiang et al. 2023): f = {p.foot_length_m:.3f} m, L = {p.leg_length_m:.3f} m, "
               f"{p.dynamics} dynamics")
    return fig
