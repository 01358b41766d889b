"""Figures of the Zhao, Cao & Liao 2023 vertical-stiffness results (knee/hip stiffness, pelvis, harmonic fits).

Every function takes a result (:class:`~gaitmodels.models.mass_spring.StiffnessProfile` or
:class:`~gaitmodels.models.mass_spring.recording.RecordingStiffness`) and optional axes and **returns** a
:class:`matplotlib.figure.Figure` made with :func:`gaitmodels.report.figures.subplots` (never pyplot, the backend is
not touched); saving is the caller's. Titles name the source of the curves (universal equations / the subject's own
signals / measured); x is in % of the gait cycle from the left heel strike; the phase shading comes from the
trial's own mean events when a recording gives them (:attr:`RecordingSignals.event_fractions`), else from the
universal equations' convention (Perry boundaries, right heel strike at 50 %).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from gaitmodels.errors import InvalidParameterError
from gaitmodels.models.mass_spring import PERRY_PHASES, StiffnessProfile
from gaitmodels.report.figures import legend_outside, panels

if TYPE_CHECKING:
    from gaitmodels.models.mass_spring.recording import RecordingStiffness

PERRY_EVENTS: Mapping[str, float] = {
    "left_heel_strike": 0.0,
    "right_toe_off": PERRY_PHASES["loading_response"][1],
    "right_heel_strike": 0.5,
    "left_toe_off": PERRY_PHASES["pre_swing"][1],
}
"""Event fractions of the universal equations (Table 1: left heel strike at 0, right half a cycle later)."""


def source_label(profile: StiffnessProfile) -> str:
    """"universal" (Table 1 or a coefficient table) or "subject" (the subject's own signals)."""
    return "subject" if profile.source.startswith("subject") else "universal"


def _spans(ax: Any, spans: list[tuple[float, float, str, float]]) -> None:
    for lo, hi, color, alpha in spans:
        lo, hi = lo % 1.0, hi % 1.0
        for x0, x1 in ([(lo, 1.0), (0.0, hi)] if hi < lo else [(lo, hi)]):  # split where it wraps the cycle end
            ax.axvspan(100 * x0, 100 * x1, color=color, alpha=alpha, lw=0)


def shade_phases(ax: Any, side: str, events: Mapping[str, float]) -> None:
    """Shade both double supports (blue) and the swing of ``side`` (purple) from ``events`` (cycle fractions)."""
    ev = events
    spans = [(ev["left_heel_strike"], ev["right_toe_off"], "tab:blue", 0.15),
             (ev["right_heel_strike"], ev["left_toe_off"], "tab:blue", 0.15)]
    swing = (ev["left_toe_off"], 1.0) if side == "left" else (ev["right_toe_off"], ev["right_heel_strike"])
    spans.append((*swing, "tab:purple", 0.07))
    _spans(ax, spans)


def stiffness_figure(profile: StiffnessProfile, joint: str, ax: Any = None, *,
                     events: Mapping[str, float] | None = None) -> Figure:
    """Zhao Figs 8/9 style: ``joint`` ("knee"/"hip") stiffness of the left and right leg with poles, and the
    per-foot VGRF; 3 panels (``ax``: None or 3 Axes). ``events``: the trial's own event fractions."""
    fig, axes = panels(ax, 3, figsize=(8, 8), sharex=True)
    ev = dict(events or PERRY_EVENTS)
    pct = 100 * profile.cycle_fraction
    for a, side in zip(axes[:2], ("left", "right")):
        shade_phases(a, side, ev)
        k = profile.stiffness(joint, side)
        a.plot(pct, np.ma.filled(k.astype(float), np.nan), color="k", lw=1)
        for pole in profile.pole_locations_cycle_fraction.get(f"{joint}_{side}", []):
            a.axvline(100 * pole, color="tab:red", ls="--", lw=0.8)
        a.axhline(0.0, color="0.5", lw=0.6)
        a.set_yscale("symlog", linthresh=1e3)
        a.set_yticks([-1e5, -1e4, -1e3, 0, 1e3, 1e4, 1e5])  # one label per decade: no overlap near zero
        a.set_ylabel(f"{side} {joint} k [N/m]")
    axes[2].plot(pct, profile.vgrf_left_n, label="left VGRF")
    axes[2].plot(pct, profile.vgrf_right_n, label="right VGRF")
    axes[2].set_ylabel("VGRF [N]")
    axes[2].set_xlabel("gait cycle [%] (left heel strike at 0)")
    origin = "the trial's own events" if events is not None else "Perry, right heel strike at 50 %"
    keys = [Line2D([], [], color="tab:red", ls="--", lw=0.8), Patch(color="tab:blue", alpha=0.15, lw=0),
            Patch(color="tab:purple", alpha=0.07, lw=0)]
    handles, labels = axes[2].get_legend_handles_labels()
    legend_outside(fig, axes, ncol=5, handles=handles + keys,
                   labels=labels + ["pole (k → ±∞)", "double support", "swing of the panel's leg"])
    axes[0].set_title(f"Vertical {joint} stiffness — {source_label(profile)}: {profile.source}\n"
                      f"phases from {origin}", fontsize=9)
    return fig


def pelvis_figure(profile: StiffnessProfile, ax: Any = None, *, duration_s: float = 3.5) -> Figure:
    """Model pelvis against its reference over ``duration_s`` (the paper's 3.5 s; Fig. 10 style)."""
    fig, (a,) = panels(ax, 1, figsize=(8, 3.5))
    t = np.arange(1, int(round(100 * duration_s)) + 1) / 100.0
    label = source_label(profile)
    a.plot(t, profile.pelvis_at(t), label=f"model, {label} ({profile.options.pelvis_method})")
    if profile.reference_pelvis_z_m is not None:
        ref = "Table 1 pelvis" if label == "universal" else "measured pelvis (averaged cycle)"
        a.plot(t, profile.pelvis_at(t, reference=True), label=ref)
    a.set_xlabel("time [s]")
    a.set_ylabel("pelvis vertical displacement [m]")
    a.set_title(f"Pelvis: {label} model vs reference", fontsize=9)
    legend_outside(fig, [a], fontsize=8)
    return fig


def harmonic_fits_figure(res: RecordingStiffness, ax: Any = None) -> Figure:
    """Measured averaged signals against their harmonic fits (eqs. 6–7); 6 panels (``ax``: None or 6 Axes)."""
    fig, axes = panels(ax, 3, 2, figsize=(10, 9), sharex=True)
    s = res.signals.cycle_fraction
    t = s * res.signals.duration_s
    keys = [["pelvis"], ["vgrf_left", "vgrf_right"], ["thigh_left", "thigh_right"], ["knee_left", "knee_right"],
            ["shank_left", "shank_right"], ["ankle_left", "ankle_right"]]  # fmt: skip
    for a, group in zip(axes, keys):
        for key, color in zip(group, ("tab:blue", "tab:orange")):
            y = res.signals.signals[key]
            off = 0.0 if key.startswith("vgrf") else float(np.nanmean(y))
            a.plot(100 * s, y - off, color=color, lw=2, alpha=0.5)
            a.plot(100 * s, res.fits[key](t) - off, color=color, lw=1, ls="--")
        a.set_ylabel("VGRF [N]" if group[0].startswith("vgrf") else "vertical displacement [m]")
        a.set_title(f"{group[0].split('_')[0]}: R² " + ", ".join(
            (f"{k.split('_')[1]} " if "_" in k else "") + f"{res.fit_r2[k]:.3f}" for k in group), fontsize=8)
    for a in axes[-2:]:
        a.set_xlabel("gait cycle [%] (left heel strike at 0)")
    styles = [Line2D([], [], color=c, lw=lw, ls=ls, alpha=al) for c in ("tab:blue", "tab:orange")
              for lw, ls, al in ((2, "-", 0.5), (1, "--", 1.0))]
    legend_outside(fig, axes, ncol=4, handles=styles, labels=["left (and pelvis) measured", "left harmonic fit",
                                                              "right measured", "right harmonic fit"])
    fig.suptitle(f"Measured averaged signals vs {res.fits['pelvis'].n_harmonics}-harmonic fits (eqs. 6–7), "
                 f"{res.source}", fontsize=9)
    return fig


def pelvis_strides_figure(res: RecordingStiffness, ax: Any = None) -> Figure:
    """The measured pelvis over the strides against the universal and the subject model pelvis (E_pp in labels)."""
    fig, (a,) = panels(ax, 1, figsize=(9, 3.8))
    st = res.strides
    if st is not None:
        a.plot(st.time_s, st.measured_z_m, "k.", ms=3, label="measured (pelvis markers)")
        for name in ("universal", "subject"):
            a.plot(st.time_s, st.model_z_m[name], lw=1.2,
                   label=f"model, {name} (E_pp {res.validation[name].e_pp:.3f})")
    a.set_xlabel("time [s]")
    a.set_ylabel("pelvis vertical displacement [m]")
    a.set_title(f"Pelvis over the strides: measured vs universal and subject models (symmetry={res.symmetry})",
                fontsize=9)
    legend_outside(fig, [a], fontsize=8)
    return fig


def profile_figures(profile: StiffnessProfile, events: Mapping[str, float] | None = None) -> dict[str, Figure]:
    """``{"knee_stiffness", "hip_stiffness", "pelvis"}`` figures of one profile."""
    return {"knee_stiffness": stiffness_figure(profile, "knee", events=events),
            "hip_stiffness": stiffness_figure(profile, "hip", events=events),
            "pelvis": pelvis_figure(profile)}  # fmt: skip


def recording_figures(res: RecordingStiffness) -> dict[str, Figure]:
    """The subject's profile figures (trial's own events) plus ``harmonic_fits`` and ``pelvis_strides``."""
    return {**profile_figures(res.profile, res.signals.event_fractions or None),
            "harmonic_fits": harmonic_fits_figure(res), "pelvis_strides": pelvis_strides_figure(res)}  # fmt: skip


PROFILE_KINDS = ("knee", "hip", "pelvis")
RECORDING_KINDS = (*PROFILE_KINDS, "harmonic_fits", "pelvis_strides")


def _check_kind(kind: str, kinds: tuple[str, ...]) -> None:
    if kind not in kinds:
        raise InvalidParameterError(f"kind must be one of {', '.join(kinds)}, got {kind!r}")


def profile_figure(profile: StiffnessProfile, ax: Any = None, *, kind: str = "knee",
                   events: Mapping[str, float] | None = None) -> Figure:
    """One figure of a profile (``StiffnessProfile.plot``): ``kind`` in :data:`PROFILE_KINDS`."""
    _check_kind(kind, PROFILE_KINDS)
    if kind == "pelvis":
        return pelvis_figure(profile, ax)
    return stiffness_figure(profile, kind, ax, events=events)


def recording_figure(res: RecordingStiffness, ax: Any = None, *, kind: str = "knee") -> Figure:
    """One figure of a recording analysis (``RecordingStiffness.plot``): ``kind`` in :data:`RECORDING_KINDS`;
    the stiffness figures are the subject's profile shaded from the trial's own events."""
    _check_kind(kind, RECORDING_KINDS)
    if kind == "harmonic_fits":
        return harmonic_fits_figure(res, ax)
    if kind == "pelvis_strides":
        return pelvis_strides_figure(res, ax)
    return profile_figure(res.profile, ax, kind=kind, events=res.signals.event_fractions or None)


__all__ = ["PERRY_EVENTS", "PROFILE_KINDS", "RECORDING_KINDS", "harmonic_fits_figure", "pelvis_figure",
           "pelvis_strides_figure", "profile_figure", "profile_figures", "recording_figure", "recording_figures",
           "shade_phases", "source_label", "stiffness_figure"]
