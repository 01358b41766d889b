"""Figure helpers (new figures, panels, titles, legends, saving) and the averaged-cycle figure.

Every gaitmodels figure is a :class:`matplotlib.figure.Figure` made with :func:`subplots`, never through pyplot: no
backend is selected or switched (a notebook's inline backend stays as it is) and no global figure state is kept.
Every command writes its figures with :func:`save_figure`: PNG at :data:`RASTER_DPI` (300 dpi) and SVG by default,
any of :data:`FIGURE_FORMATS` with ``--format``; legends sit outside the data (:func:`legend_outside`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import rc_context
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.legend import Legend

from gaitmodels.errors import InvalidParameterError
from gaitmodels.gait.averaging import AverageCycle


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float],
             constrained_layout: bool = True, **kwargs: Any) -> tuple[Figure, Any]:
    """A new :class:`~matplotlib.figure.Figure` and its axes (``Figure.subplots`` arguments), without pyplot."""
    fig = Figure(figsize=figsize, layout="constrained" if constrained_layout else None)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def cycle_events_pct(cycle: AverageCycle) -> list[tuple[float, str]]:
    """The trial's own mean events inside the cycle [% of the cycle from the lead foot's heel strike], named by
    foot: the other foot's toe-off (end of DS1) and heel strike (end of SS1), the lead foot's toe-off (end of DS2)."""
    t = np.cumsum(cycle.phase_durations_s)[:3] / cycle.duration_s * 100
    a, b = cycle.lead_foot, cycle.other_foot
    return [(t[0], f"{b} toe-off"), (t[1], f"{b} heel strike"), (t[2], f"{a} toe-off")]


def mark_events(ax: Any, cycle: AverageCycle, *, label: bool) -> None:
    """Dotted vertical lines at :func:`cycle_events_pct`, named at the top of ``ax`` when ``label``."""
    for x, name in cycle_events_pct(cycle):
        ax.axvline(x, color="0.55", lw=0.7, ls=":")
        if label:
            ax.text(x, 1.0, name, rotation=90, va="top", ha="right", fontsize=6, color="0.35",
                    transform=ax.get_xaxis_transform())


def sd_label(label: str, sd: np.ndarray) -> str:
    """``"<label> ± SD"``, or ``"<label> (one cycle: no SD)"`` when the SD is undefined (NaN) everywhere."""
    return f"{label} ± SD" if np.isfinite(sd).any() else f"{label} (one cycle: no SD)"


def sd_band(axis: Any, x: np.ndarray, mean: np.ndarray, sd: np.ndarray, label: str | None, **style: Any) -> None:
    """Shade mean ± SD where the SD is defined, labelled :func:`sd_label` (no label: None)."""
    axis.fill_between(x, mean - sd, mean + sd, where=np.isfinite(sd), lw=0,
                      label=None if label is None else sd_label(label, sd), **style)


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


#: The figure formats of ``--format`` (PNG raster, SVG and PDF vector) and the default set.
FIGURE_FORMATS = ("png", "svg", "pdf")
DEFAULT_FORMATS = ("png", "svg")
#: Resolution of the PNG figures (and of any raster image inside the SVG/PDF ones), dots per inch.
RASTER_DPI = 300
_METADATA = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}  # no time stamp: the same figure, the same bytes


def figure_formats(value: str | Sequence[str] | None, *, option: str = "--format") -> tuple[str, ...]:
    """The figure formats named by ``value`` ("png,svg,pdf" or a sequence; None: :data:`DEFAULT_FORMATS`), in
    order, each once; an unknown or empty one is an :class:`InvalidParameterError` naming ``option`` and the formats
    it accepts."""
    if value is None:
        return DEFAULT_FORMATS
    items = value.split(",") if isinstance(value, str) else list(value)
    names = [str(v).strip().lower().lstrip(".") for v in items if str(v).strip()]
    bad = [n for n in names if n not in FIGURE_FORMATS]
    if bad or not names:
        raise InvalidParameterError(
            f"{option} {value if isinstance(value, str) else ','.join(map(str, value))!r}: "
            + (f"unknown figure format {', '.join(map(repr, bad))}" if bad else "no figure format")
            + f"; give a comma-separated list of {', '.join(FIGURE_FORMATS)} (e.g. {option} png,svg,pdf)")
    return tuple(dict.fromkeys(names))


def save_figure(fig: Figure, stem: str | Path,
                formats: str | Sequence[str] | None = DEFAULT_FORMATS) -> list[Path]:
    """Write ``fig`` as ``<stem>.<format>`` for each of ``formats`` (:func:`figure_formats`), creating the folder:
    PNG at :data:`RASTER_DPI`, SVG and PDF as vectors (without a time stamp). ``stem`` is the path without the
    suffix (a dot in it is kept: "walk1.v2" → "walk1.v2.png"). Returns the written paths in the order of
    ``formats``."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in figure_formats(formats):
        path = stem.parent / f"{stem.name}.{fmt}"
        with rc_context({"svg.hashsalt": "gaitmodels"}):  # SVG ids from a fixed salt, not random (restored after)
            fig.savefig(path, format=fmt, dpi=RASTER_DPI, metadata=_METADATA.get(fmt))
        paths.append(path)
    return paths


def legend_outside(fig: Figure, axes: Iterable[Any], *, loc: str = "lower center", ncol: int | None = None,
                   fontsize: float = 7, handles: Sequence[Any] | None = None,
                   labels: Sequence[str] | None = None) -> Legend | None:
    """One legend for ``axes`` outside every panel, so it covers no data: on a constrained-layout figure (every
    figure of :func:`subplots`) a figure legend at ``"outside <loc>"`` (the layout makes room for it); on a caller's
    own figure without that layout, right of the first axes. The entries are ``handles``/``labels`` or those of
    ``axes``, each label once. Returns the legend (None when there is no entry)."""
    axes = list(axes)
    if handles is None:
        found: dict[str, Any] = {}
        for a in axes:
            for h, lab in zip(*a.get_legend_handles_labels()):
                found.setdefault(lab, h)
        handles, labels = list(found.values()), list(found)
    if not handles:
        return None
    if isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine):
        return fig.legend(handles, labels, loc=f"outside {loc}", ncol=ncol or min(len(handles), 3),
                          fontsize=fontsize, frameon=False)
    return axes[0].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                          fontsize=fontsize, frameon=False)


def average_cycle_figure(avg: AverageCycle, ax: Any = None, *, title_text: str | None = None,
                         synthetic: bool = False) -> Figure:
    """CoM (fore-aft detrended, vertical) and per-foot vertical GRF of an averaged cycle, mean ± SD, over % of the
    gait cycle with the trial's own events named (three panels; one legend below them)."""
    fig, axes = panels(ax, 3, figsize=(7, 8), sharex=True)
    t = avg.time
    pct = 100 * avg.cycle_fraction
    trend = avg.com_fourier_x.a0 + avg.com_fourier_x.slope * t
    for axis, ms, fit, label, off in (
        (axes[0], avg.com_x, avg.com_fourier_x(t) - trend, "CoM fore-aft − linear trend [m]", trend),
        (axes[1], avg.com_z, avg.com_fourier_z(t), "CoM height [m]", 0.0),
    ):
        mean = ms.mean - off
        sd_band(axis, pct, mean, ms.sd, "recording", color="C0", alpha=0.25)
        axis.plot(pct, mean, color="C0", lw=1.5, label="recording mean")
        axis.plot(pct, fit, color="k", lw=0.8, ls=":", label="Fourier fit")
        axis.set_ylabel(label)
    w = avg.subject.weight_n or 1.0
    for i, (foot, ms) in enumerate(avg.force_z.items()):
        sd_band(axes[2], pct, ms.mean / w, ms.sd / w, None, color=f"C{i + 1}", alpha=0.25)
        label = f"{foot} foot" + (" (lead)" if foot == avg.lead_foot else "")
        axes[2].plot(pct, ms.mean / w, color=f"C{i + 1}", label=label)
    axes[2].set_ylabel("vertical GRF [BW]" if avg.subject.weight_n else "vertical GRF [N]")
    axes[2].set_xlabel(f"% gait cycle from {avg.lead_foot} heel strike")
    axes[2].set_xlim(0.0, 100.0)
    for axis in axes:
        mark_events(axis, avg, label=axis is axes[0])
    legend_outside(fig, axes, ncol=5)
    title(fig, title_text or f"{avg.source.name}: {avg.n_cycles} cycles averaged ({avg.com_method} CoM)",
          synthetic=synthetic)
    return fig
