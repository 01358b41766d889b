"""Figure helpers (new figures, panels, titles, saving) and the averaged-cycle figure.

Every gaitmodels figure is a :class:`matplotlib.figure.Figure` made with :func:`subplots`, never through pyplot: no
backend is selected or switched (a notebook's inline backend stays as it is) and no global figure state is kept.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gaitmodels.errors import InvalidParameterError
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


def panels(ax: Any, nrows: int, ncols: int = 1, *, figsize: tuple[float, float],
           **kwargs: Any) -> tuple[Figure, np.ndarray]:
    """The Figure and its ``nrows × ncols`` axes (flat) to draw on: new ones when ``ax`` is None, else the given
    Axes (one, or a sequence of that many) and their Figure (``subplots`` keyword arguments apply to new ones)."""
    n = nrows * ncols
    if ax is None:
        fig, axes = subplots(nrows, ncols, figsize=figsize, **kwargs)
        return fig, np.atleast_1d(axes).ravel()
    axes = np.atleast_1d(np.asarray(ax, dtype=object)).ravel()
    if len(axes) != n:
        raise InvalidParameterError(f"this figure has {n} panel(s): pass ax=None or a sequence of {n} Axes, "
                                    f"got {len(axes)}")
    return axes[0].figure, axes


def title(fig: Figure, text: str, *, synthetic: bool = False, fontsize: float = 10) -> None:
    """The figure's title, prefixed "SYNTHETIC DATA — " for the package's own synthetic recordings."""
    fig.suptitle(("SYNTHETIC DATA — " if synthetic else "") + text, fontsize=fontsize)


def save(fig: Figure, path: str | Path, *, dpi: int = 120) -> Path:
    """Write ``fig`` (PNG, or the format of the suffix), creating the folder; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def average_cycle_figure(avg: AverageCycle, ax: Any = None, *, title_text: str | None = None,
                         synthetic: bool = False) -> Figure:
    """CoM (fore-aft detrended, vertical) and per-foot vertical GRF of an averaged cycle, mean ± SD, with events
    (three panels)."""
    fig, axes = panels(ax, 3, figsize=(7, 8), sharex=True)
    t = avg.time
    trend = avg.com_fourier_x.a0 + avg.com_fourier_x.slope * t
    for axis, ms, fit, label, off in (
        (axes[0], avg.com_x, avg.com_fourier_x(t) - trend, "CoM fore-aft − linear trend [m]", trend),
        (axes[1], avg.com_z, avg.com_fourier_z(t), "CoM height [m]", 0.0),
    ):
        mean = ms.mean - off
        axis.fill_between(t, mean - ms.sd, mean + ms.sd, color="C0", alpha=0.25, lw=0, label="recording ± SD")
        axis.plot(t, mean, color="C0", lw=1.5, label="recording mean")
        axis.plot(t, fit, color="k", lw=0.8, ls=":", label="Fourier fit")
        axis.set_ylabel(label)
        _phase_lines(axis, avg)
    axes[0].legend(loc="best", fontsize=8)
    w = avg.subject.weight_n or 1.0
    for i, (foot, ms) in enumerate(avg.force_z.items()):
        axes[2].fill_between(t, (ms.mean - ms.sd) / w, (ms.mean + ms.sd) / w, color=f"C{i + 1}", alpha=0.25, lw=0)
        label = f"{foot} foot" + (" (lead)" if foot == avg.lead_foot else "")
        axes[2].plot(t, ms.mean / w, color=f"C{i + 1}", label=label)
    axes[2].set_ylabel("vertical GRF [BW]" if avg.subject.weight_n else "vertical GRF [N]")
    axes[2].set_xlabel("time from heel strike [s]")
    if avg.force_z:
        axes[2].legend(loc="best", fontsize=8)
    _phase_lines(axes[2], avg)
    title(fig, title_text or f"{avg.source.name}: {avg.n_cycles} cycles averaged", synthetic=synthetic)
    return fig
