"""Figures of averaged gait cycles (written to PNG).

Every gaitmodels figure is a :class:`matplotlib.figure.Figure` made with :func:`subplots`, never through pyplot: no
backend is selected or switched (a notebook's inline backend stays as it is) and no global figure state is kept.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gaitmodels.gait.averaging import AverageCycle


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float],
             constrained_layout: bool = True, **kwargs: Any) -> tuple[Figure, Any]:
    """A new :class:`~matplotlib.figure.Figure` and its axes (``Figure.subplots`` arguments), without pyplot."""
    fig = Figure(figsize=figsize, layout="constrained" if constrained_layout else None)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def _phase_lines(ax, avg: AverageCycle) -> None:
    """Vertical lines at the mean gait events (end of DS1, SS1, DS2)."""
    for t in np.cumsum(avg.phase_durations_s)[:-1]:
        ax.axvline(t, color="0.6", lw=0.8, ls="--")


def plot_average_cycle(avg: AverageCycle, path: Path, *, title: str | None = None, synthetic: bool = False) -> Path:
    """CoM (fore-aft detrended, vertical) and per-foot vertical GRF of an averaged cycle, mean ± SD, with events."""
    fig, axes = subplots(3, 1, figsize=(7, 8), sharex=True)
    t = avg.time
    trend = avg.com_fourier_x.a0 + avg.com_fourier_x.slope * t
    for ax, ms, fit, label in (
        (axes[0], avg.com_x, avg.com_fourier_x(t) - trend, "CoM fore-aft − linear trend [m]"),
        (axes[1], avg.com_z, avg.com_fourier_z(t), "CoM height [m]"),
    ):
        mean = ms.mean - (trend if ax is axes[0] else 0.0)
        ax.fill_between(t, mean - ms.sd, mean + ms.sd, color="C0", alpha=0.25, lw=0, label="recording ± SD")
        ax.plot(t, mean, color="C0", lw=1.5, label="recording mean")
        ax.plot(t, fit, color="k", lw=0.8, ls=":", label="Fourier fit")
        ax.set_ylabel(label)
        _phase_lines(ax, avg)
    axes[0].legend(loc="best", fontsize=8)
    for i, (foot, ms) in enumerate(avg.force_z.items()):
        w = avg.subject.weight_n or 1.0
        axes[2].fill_between(t, (ms.mean - ms.sd) / w, (ms.mean + ms.sd) / w, color=f"C{i + 1}", alpha=0.25, lw=0)
        label = f"{foot} foot" + (" (lead)" if foot == avg.lead_foot else "")
        axes[2].plot(t, ms.mean / w, color=f"C{i + 1}", label=label)
    axes[2].set_ylabel("vertical GRF [BW]" if avg.subject.weight_n else "vertical GRF [N]")
    axes[2].set_xlabel("time from heel strike [s]")
    if avg.force_z:
        axes[2].legend(loc="best", fontsize=8)
    _phase_lines(axes[2], avg)
    head = title or f"{avg.source.name}: {avg.n_cycles} cycles averaged"
    fig.suptitle(("SYNTHETIC DATA — " if synthetic else "") + head, fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path
