"""Figures of a study (without pyplot: :func:`gaitmodels.report.figures.subplots`) in the style of Kelly & Wensing
2024 Figs. 3, 4, 6 and 8. Each ``plot_*`` function writes its figure with
:func:`gaitmodels.report.figures.save_figure` (PNG at 300 dpi, which the report page embeds, plus SVG by default;
``formats`` adds PDF) and returns the written paths, the PNG first.

- :func:`plot_inclusion_map` (Fig. 3): subjects × speeds per variant, coloured included (green), outlier (yellow),
  failed optimisation (red), unprocessable (black).
- :func:`plot_metric_by_speed` (Figs. 4, 6, 8): mean ± SD of a metric per speed; top row compares model types
  (B-SLIP vs VPP, for C and for V), bottom row stiffness types (C vs V, for B-SLIP and for VPP); stars from the
  paired Wilcoxon test (* < 0.05, ** < 0.005, *** < 0.0005).
- :func:`plot_trial_metrics`: any per-trial metrics (e.g. of the cycles or roll-factor analyses) against speed.
- :func:`plot_roll_factor_regressions` (Xiang et al. 2023 Figs. 7–9): each joint-angle characteristic point against
  ρ over the trials, with its regression line and R².
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from gaitmodels.models.templates.variants import VARIANTS as VARIANTS_DEFINED
from gaitmodels.report.figures import DEFAULT_FORMATS, legend_outside, save_figure, subplots
from gaitmodels.study.statistics import ALL_TRIALS, COMPARISONS, INCLUSION, VARIANTS

#: The metrics' axis labels (mathtext symbols, units or normalisation).
AXIS_LABELS = {"eps_com": r"$\varepsilon_C$ (÷ leg length)", "eps_com_authors": r"$\varepsilon_C$ (authors' form)",
               "eps_grf": r"$\varepsilon_G$ (÷ body weight)", "eps_timing_s": r"$\varepsilon_{tp}$ [s]"}
INCLUSION_COLOURS = {"unprocessable": "black", "failed": "tab:red", "outlier": "gold", "included": "tab:green",
                     "pending": "0.85"}  # fmt: skip


def _panels() -> list[tuple[tuple[str, str], str]]:
    """The comparisons of Figs. 4/6/8, model types first (top row), then stiffness types, each with its title."""
    by_label = {v.label: v for v in VARIANTS_DEFINED}
    model_type, stiffness_type = [], []
    for a, b in COMPARISONS:
        va, vb = by_label[a], by_label[b]
        if va.body == vb.body:
            stiffness_type.append(((a, b), f"{va.body.label}: stiffness type"))
        else:
            model_type.append(((a, b), f"{va.law.name} stiffness: model type"))
    return model_type + stiffness_type


def _save(fig: Figure, path: Path, title: str, synthetic: bool, formats: Sequence[str]) -> list[Path]:
    """Title ``fig`` and write it as ``path`` (its suffix replaced) in PNG and ``formats``; the PNG first."""
    fig.suptitle(("SYNTHETIC DATA — " if synthetic else "") + title, fontsize=10)
    return save_figure(fig, Path(path).with_suffix(""), ("png", *formats))


#: Unit of a per-trial metric from the end of its name (``cycle_duration_s`` → "[s]").
_UNITS = (("_n_per_m", "[N/m]"), ("_m_s", "[m/s]"), ("_deg", "[deg]"), ("_m", "[m]"), ("_s", "[s]"))


def _metric_label(metric: str) -> str:
    if metric == "roll_factor":
        return r"roll factor $\rho$ [–]"
    unit = next((u for end, u in _UNITS if metric.endswith(end)), "[–]")
    return f"{metric} {unit}"


def _speeds(labels: pd.Series) -> list[str]:
    return sorted({str(s) for s in labels.dropna()}, key=lambda s: (len(s), s))


def plot_inclusion_map(df: pd.DataFrame, path: Path, *, synthetic: bool = False,
                       formats: Sequence[str] = DEFAULT_FORMATS) -> list[Path]:
    """Fig. 3 from a table with ``subject_id``, ``speed_label``, ``variant``, ``inclusion``."""
    cats = [*INCLUSION, "pending"]
    cmap = ListedColormap([INCLUSION_COLOURS[c] for c in cats])
    subjects = sorted(df["subject_id"].astype(str).unique())
    speeds = _speeds(df["speed_label"])
    fig, axes = subplots(1, len(VARIANTS), figsize=(3 + 1.6 * len(VARIANTS), 1.5 + 0.25 * len(subjects)),
                         sharey=True)
    for ax, v in zip(np.atleast_1d(axes), VARIANTS):
        grid = np.full((len(subjects), len(speeds)), np.nan)
        for _, r in df[df["variant"] == v].iterrows():
            i, j = subjects.index(str(r["subject_id"])), speeds.index(str(r["speed_label"]))
            grid[i, j] = cats.index(r["inclusion"])
        ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=-0.5, vmax=len(cats) - 0.5, aspect="auto")
        ax.set_title(v, fontsize=9)
        ax.set_xticks(range(len(speeds)), speeds, fontsize=7, rotation=90)
        ax.set_yticks(range(len(subjects)), subjects, fontsize=7)
    handles = [Rectangle((0, 0), 1, 1, color=INCLUSION_COLOURS[c]) for c in INCLUSION]
    fig.legend(handles, INCLUSION, loc="outside lower center", ncol=4, fontsize=8)
    return _save(fig, path, "Subject-trial inclusion map", synthetic, formats)


def plot_metric_by_speed(df: pd.DataFrame, comparison: pd.DataFrame, metric: str, path: Path, *,
                         synthetic: bool = False, speed_m_s: Mapping[str, float] | None = None,
                         formats: Sequence[str] = DEFAULT_FORMATS) -> list[Path]:
    """Figs. 4/6/8 (:func:`metric_by_speed_figure`) written as ``path`` in PNG and ``formats``."""
    fig = metric_by_speed_figure(df, comparison, metric, speed_m_s=speed_m_s)
    return _save(fig, path, f"{AXIS_LABELS.get(metric, metric)} by trial speed (mean ± SD)", synthetic, formats)


def metric_by_speed_figure(df: pd.DataFrame, comparison: pd.DataFrame, metric: str, *,
                           speed_m_s: Mapping[str, float] | None = None) -> Figure:
    """Figs. 4/6/8: per-variant mean ± SD of ``metric`` (included trials) by speed, with Wilcoxon stars; the x axis
    in m/s (``speed_m_s``: speed label → mean walking speed of its trials) with the label beneath; each panel's
    legend (its two variants) right of it, outside the data."""
    inc = df[df["inclusion"] == "included"]
    speeds = _speeds(df["speed_label"])
    xs = np.arange(len(speeds))
    panels = _panels()
    rows = -(-len(panels) // 2)
    fig, axes = subplots(rows, 2, figsize=(10, 3.5 * rows), sharex=True, squeeze=False)
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    for ax, ((a, b), title) in zip(axes.ravel(), panels):
        for off, v, colour in ((-0.1, a, "tab:blue"), (0.1, b, "tab:orange")):
            g = inc[inc["variant"] == v].groupby("speed_label")[metric]
            m = g.mean().reindex(speeds).to_numpy()
            s = g.std(ddof=1).reindex(speeds).to_numpy()
            ax.errorbar(xs + off, m, yerr=s, fmt="o-", color=colour, capsize=3, ms=4, label=v)
        c = comparison[(comparison["metric"] == metric) & (comparison["comparison"] == f"{a} vs. {b}")]
        top = ax.get_ylim()[1]
        for i, sp in enumerate(speeds):
            st = c.loc[c["speed_label"] == sp, "wilcoxon_stars"]
            if len(st) and st.iloc[0]:
                ax.text(i, top, st.iloc[0], ha="center", va="top", fontsize=10)
        allrow = c[c["speed_label"] == ALL_TRIALS]
        note = f"all trials: n = {int(allrow['n_pairs'].iloc[0])} pairs {allrow['wilcoxon_stars'].iloc[0]}" \
            if len(allrow) else ""
        ax.set_title(f"{title}   {note}", fontsize=9)
        ax.set_ylabel(AXIS_LABELS.get(metric, metric))
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5), borderaxespad=0.0, frameon=False)
    for ax in axes[-1]:
        known = speed_m_s or {}
        ax.set_xticks(xs, [f"{known[sp]:.2f}\n({sp})" if sp in known else sp for sp in speeds])
        ax.set_xlabel("mean walking speed [m/s] (speed label)" if known else "trial speed (label)")
    return fig


def plot_trial_metrics(df: pd.DataFrame, metrics: Sequence[tuple[str, str]], path: Path, *,
                       synthetic: bool = False, formats: Sequence[str] = DEFAULT_FORMATS) -> list[Path]:
    """Per-trial ``(analysis, metric)`` values against the speed label, one panel each, one marker per subject."""
    speeds = _speeds(df["speed_label"])
    fig, axes = subplots(1, len(metrics), figsize=(4 * len(metrics), 3.5), squeeze=False)
    for ax, (analysis, metric) in zip(axes[0], metrics):
        rows = df[(df["analysis"] == analysis) & (df["status"] == "done")]
        if metric in rows.columns:
            for subj, g in rows.groupby("subject_id"):
                ax.plot([speeds.index(str(s)) for s in g["speed_label"]], g[metric], "o-", ms=4, label=str(subj))
        ax.set_xticks(range(len(speeds)), speeds)
        ax.set_title(analysis, fontsize=9)
        ax.set_xlabel("trial speed (label)")
        ax.set_ylabel(_metric_label(metric))
    legend_outside(fig, axes[0], ncol=8)
    return _save(fig, path, "Per-trial results", synthetic, formats)


def plot_roll_factor_regressions(df: pd.DataFrame, regressions: pd.DataFrame, path: Path, *,
                                 synthetic: bool = False, formats: Sequence[str] = DEFAULT_FORMATS) -> list[Path]:
    """One panel per regressed point: the trials' ``cp_<point>_deg`` against ``roll_factor`` and the fitted line."""
    rows = df[(df["analysis"] == "rollfactor") & (df["status"] == "done")]
    n = len(regressions)
    cols = min(n, 3)
    fig, axes = subplots(-(-n // cols), cols, figsize=(3.6 * cols, 2.9 * -(-n // cols)), squeeze=False)
    for ax, (_, r) in zip(axes.flat, regressions.iterrows()):
        x, y = rows["roll_factor"].to_numpy(float), rows[f"cp_{r['point']}_deg"].to_numpy(float)
        ax.plot(x, y, "o", ms=4)
        xs = np.linspace(np.nanmin(x), np.nanmax(x), 2)
        ax.plot(xs, r["slope_deg"] * xs + r["intercept_deg"], "-", color="tab:red")
        ax.set_title(f"{r['point']}: R² = {r['r_squared']:.2f} (n = {int(r['n'])})", fontsize=9)
        ax.set_xlabel(r"roll factor $\rho$ [–]")
        ax.set_ylabel("angle [deg]")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    return _save(fig, path, "Joint-angle characteristic points vs roll factor", synthetic, formats)
