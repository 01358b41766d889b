"""Figures of template fits (Kelly & Wensing 2024 Figs. 5 and 7): the human CoM ± SD with each model's CoM and the
gait events, k(t) per leg, and model vs measured vertical GRF with its SD band."""

from __future__ import annotations

from pathlib import PurePath
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gaitmodels.constants import G
from gaitmodels.models.templates.fit import TemplateFit, TemplateFits
from gaitmodels.models.templates.target import FitTarget
from gaitmodels.report.figures import panels, sd_band, title


def fits_figure(fits: TemplateFits | list[TemplateFit] | TemplateFit, target: FitTarget | None = None,
                ax: Any = None, *, synthetic: bool = False) -> Figure:
    """Four panels over % of the gait cycle (the events marked): CoM fore-aft − the human linear trend, CoM height,
    leg stiffness, vertical GRF [BW]; the lead leg (heel strike at 0%) solid, the trailing leg dashed.

    Parameters
    ----------
    fits : the fits to draw (a :class:`TemplateFits` brings its target).
    target : the human cycle (mean ± SD bands); without it, each fit's own human CoM is drawn.
    ax : None, or a sequence of four Axes.
    synthetic : label the figure as SYNTHETIC data (the package's own demo).
    """
    if isinstance(fits, TemplateFit):
        fits = [fits]
    if isinstance(fits, TemplateFits):
        target = target or fits.target
    fig, axes = panels(ax, 4, figsize=(7, 10), sharex=True)
    period = target.cycle_time_s if target is not None else float(np.sum(fits[0].human_phase_durations_s))

    def pct(t: np.ndarray) -> np.ndarray:  # x: % of the gait cycle from the lead leg's heel strike
        return np.asarray(t) / period * 100
    weight = target.weight_n if target is not None else fits[0].mass_kg * G

    def trend(t: np.ndarray) -> np.ndarray | float:
        return target.com_fourier_x.a0 + target.com_fourier_x.slope * t if target is not None else 0.0

    if target is not None and target.com_time_s is not None:
        t = target.com_time_s
        for axis, k, off in ((axes[0], 0, trend(t)), (axes[1], 1, 0.0)):
            mean, sd = target.com_mean_m[:, k] - off, target.com_sd_m[:, k]
            sd_band(axis, pct(t), mean, sd, "human", color="0.85")
            axis.plot(pct(t), mean, color="k", lw=1.2, label="human")
    elif fits:
        f0 = fits[0]
        detrend = np.polyval(np.polyfit(f0.time_s, f0.human_com[:, 0], 1), f0.time_s)
        axes[0].plot(pct(f0.time_s), f0.human_com[:, 0] - detrend, color="k", lw=1.2, label="human")
        axes[1].plot(pct(f0.time_s), f0.human_com[:, 1], color="k", lw=1.2)
    if target is not None and target.force_z_n is not None:
        tf = target.force_time_s
        for k in range(2):
            m, sd = target.force_z_n[:, k] / weight, target.force_z_sd_n[:, k] / weight
            sd_band(axes[3], pct(tf), m, sd, None, color="0.85")
            axes[3].plot(pct(tf), m, color="k", lw=1.0, ls="-" if k == 0 else "--")
    for fit in fits:
        off = trend(fit.time_s) if target is not None else np.polyval(
            np.polyfit(fit.time_s, fit.human_com[:, 0], 1), fit.time_s)
        x = pct(fit.time_s)
        line = axes[0].plot(x, fit.com[:, 0] - off, lw=1.2, label=fit.label)[0]
        axes[1].plot(x, fit.com[:, 1], lw=1.2, color=line.get_color())
        for k, ls in ((0, "-"), (1, "--")):
            axes[2].plot(x, fit.stiffness_kn_per_m[:, k], ls=ls, color=line.get_color())
            axes[3].plot(x, fit.grf_z[:, k] / weight, ls=ls, color=line.get_color())
    durations = target.phase_durations_s if target is not None else fits[0].human_phase_durations_s
    events = np.cumsum(durations)[:-1]
    for axis in axes:
        for t_event in events:
            axis.axvline(pct(t_event), color="0.6", lw=0.8, ls=":")
    for t_event, name in zip(events, ("trailing toe-off", "trailing heel strike", "lead toe-off")):
        axes[0].text(pct(t_event), 1.0, name, rotation=90, va="top", ha="right", fontsize=6, color="0.35",
                     transform=axes[0].get_xaxis_transform())
    axes[0].set_ylabel("CoM fore-aft − trend [m]")
    axes[1].set_ylabel("CoM height [m]")
    axes[2].set_ylabel("leg stiffness [kN/m]\n(lead solid, trailing dashed)")
    axes[3].set_ylabel("vertical GRF [BW]\n(lead solid, trailing dashed)")
    axes[3].set_xlabel("% gait cycle from the lead leg's heel strike")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 6), fontsize=7, frameon=False)
    name = PurePath(target.label).stem if target is not None and target.label else "template fits"
    title(fig, f"{name}: template fits (Kelly & Wensing 2024)", synthetic=synthetic, fontsize=9)
    return fig
