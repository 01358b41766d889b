"""One recording through the three models, side by side (``gaitmodels analyse``, ``gaitmodels.analyse``).

:func:`analyse` averages the trial's cycle once and gives it to every model: the four template fits (Kelly &
Wensing 2024), the vertical stiffness from the universal equations and from the subject's own signals (Zhao et al.
2023), and the roll factor step by step (Xiang et al. 2023). A model that cannot run on the recording (no joint
markers, no foot length, …) is skipped with its reason; nothing is guessed. :func:`write_report` writes

* ``summary.json`` — every headline number (units in the keys), the notes and the reasons, and how it was made;
* ``tables/`` — the averaged cycle, the fits' trajectories, the stiffness profiles and the steps (CSV + Parquet);
* ``figures/`` — PNG at 300 dpi and SVG, the trial name in every file name;
* ``export/`` — each fitted template's CoM (TRC, one marker ``COM``) and per-leg GRF (OpenSim ``.mot``), a pair
  gaitmodels and OpenSim read back;
* ``index.html`` — one self-contained page (images inline, no script): contents, the three models' views of the same
  cycle, the tables, the notes, the gaitmodels version, the date and the command.
"""

from __future__ import annotations

import datetime as dt
import html
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable, jsonable
from gaitmodels.constants import VERSION
from gaitmodels.errors import GaitModelsError, MissingDataError
from gaitmodels.gait.averaging import AverageCycle, average_cycle
from gaitmodels.gait.bootstrap import bootstrap_median
from gaitmodels.gait.kinematics import leg_length
from gaitmodels.models.mass_spring import StiffnessProfile, universal_stiffness_profile
from gaitmodels.models.mass_spring.bootstrap import StiffnessBootstrap, bootstrap_stiffness
from gaitmodels.models.mass_spring.recording import RecordingStiffness, ShankCom, recording_stiffness
from gaitmodels.models.rocker.recording import RecordingAnalysis, analyse_recording
from gaitmodels.models.templates.bootstrap import FitBootstrap, bootstrap_fits
from gaitmodels.models.templates.fit import FitOptions, TemplateFits, fit_variants, protocol_cycle_options
from gaitmodels.models.templates.target import FitTarget
from gaitmodels.report import rocker_figures, stiffness_figures, template_figures
from gaitmodels.report.figures import (
    average_cycle_figure,
    legend_outside,
    mark_events,
    panels,
    save_figure,
    sd_band,
    sd_label,
    title,
)
from gaitmodels.report.study_report import PAGE_CSS, embedded_png, html_table
from gaitmodels.trial import ForcePlate, Markers, Trial

Progress = Callable[[str], None]
#: The analyses of :func:`analyse`, in the order they run.
STEPS = ("cycle", "templates", "stiffness_universal", "stiffness_subject", "roll_factor", "bootstrap",
         "bootstrap_stiffness")


@dataclass(frozen=True)
class RecordingReport(Plottable):
    """The three models on one recording (:func:`analyse`); ``skipped`` names each analysis that did not run and
    why. ``plot()`` draws the side-by-side overview."""

    __repr__ = short_repr

    trial: Trial = field(repr=False)
    cycle: AverageCycle
    fits: TemplateFits | None
    universal: StiffnessProfile | None
    subject: RecordingStiffness | None
    rolling: RecordingAnalysis | None
    skipped: dict[str, str]
    protocol: str
    bootstrap: dict[str, FitBootstrap] = field(default_factory=dict)
    roll_factor_ci95: tuple[float, float] | None = None
    stiffness_bootstrap: StiffnessBootstrap | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``summary.json`` document: a section per model (None when skipped, with the reason in ``skipped``)."""
        return jsonable({
            "recording": str(self.trial.source), "protocol": self.protocol, "cycles": self.cycle.to_dict(),
            "templates": None if self.fits is None else {
                f.label: f.to_dict() | (self.bootstrap[f.label].to_dict() if f.label in self.bootstrap else {})
                for f in self.fits},
            "stiffness": {"universal": None if self.universal is None else self.universal.to_dict(),
                          "subject": None if self.subject is None else _merged(
                              self.subject.to_dict(), None if self.stiffness_bootstrap is None
                              else self.stiffness_bootstrap.to_dict())},
            "roll_factor": None if self.rolling is None else self.rolling.to_dict()
            | {"median_ci95": None if self.roll_factor_ci95 is None else list(self.roll_factor_ci95)},
            "skipped": dict(self.skipped),
        })  # fmt: skip

    def to_dataframe(self) -> pd.DataFrame:
        """The headline numbers, one row each: section, quantity (unit in the name), value, and the bootstrap's
        95% interval where there is one (``ci95_low``, ``ci95_high``; NaN otherwise)."""
        rows: list[tuple[Any, ...]] = [
            ("cycles", "n_cycles", self.cycle.n_cycles), ("cycles", "cycle_duration_s", self.cycle.duration_s),
            ("cycles", "speed_m_s", self.cycle.speed_m_s), ("cycles", "duty_factor", self.cycle.duty_factor)]
        for f in self.fits or ():
            k_lo, k_hi = f.stiffness_range_kn_per_m()
            ci = self.bootstrap[f.label].ci95 if f.label in self.bootstrap else {}
            rows += [(f.label, "status", f.status), (f.label, "stiffness_text", f.stiffness_text()),
                     (f.label, "n_distinct_optima", f.n_distinct_optima),
                     (f.label, "eps_com", f.eps_com, *ci.get("eps_com", ())),
                     (f.label, "eps_grf", f.eps_grf, *ci.get("eps_grf", ())),
                     (f.label, "eps_timing_s", f.eps_timing_s),
                     (f.label, "rest_length_m", f.rest_length_m, *ci.get("rest_length_m", ())),
                     (f.label, "k_min_kn_per_m", k_lo, *ci.get("k_min_kn_per_m", ())),
                     (f.label, "k_max_kn_per_m", k_hi, *ci.get("k_max_kn_per_m", ()))]
        ci_k = self.stiffness_bootstrap.ci95 if self.stiffness_bootstrap is not None else {}
        for name, prof in (("stiffness universal", self.universal),
                           ("stiffness subject", self.subject.profile if self.subject else None)):
            if prof is None:
                continue
            own = name == "stiffness subject"
            for joint, sides in (self.subject.summary() if own else prof.summary()).items():
                for side, s in sides.items():
                    key = f"{joint}_{side}_median_n_per_m"
                    rows.append((name, key, float(s.median), *(ci_k.get(key, ()) if own else ())))
        if self.subject is not None:
            rows.append(("stiffness subject", "pelvis_e_pp", self.subject.validation["subject"].e_pp,
                         *ci_k.get("pelvis_e_pp", ())))
        if self.rolling is not None:
            rows += [("roll factor", "median_roll_factor", self.rolling.median_roll_factor,
                      *(self.roll_factor_ci95 or ())), ("roll factor", "n_steps", self.rolling.steps.n_steps)]
        rows = [r + (np.nan,) * (5 - len(r)) for r in rows]
        return pd.DataFrame(rows, columns=["section", "quantity", "value", "ci95_low", "ci95_high"])


def _run(name: str, skipped: dict[str, str], progress: Progress | None, job: Callable[[], Any]) -> Any:
    if progress is not None:
        progress(name)
    try:
        return job()
    except GaitModelsError as exc:
        skipped[name] = str(exc)
        return None


def analyse(trial: Trial, *, protocol: str = "gaitmodels", fit_options: FitOptions | None = None,
            bootstrap: int = 0, seed: int = 0, foot_length_m: float | None = None, static: Trial | None = None,
            window: int | None = None, belt_speed_m_s: float | None = None,
            progress: Progress | None = None, max_gap_s: float | None = None, com: str = "auto",
            shank_com: ShankCom = "shank_foot") -> RecordingReport:
    """One recording through the three models, on one averaged cycle (module docstring).

    Parameters
    ----------
    trial : Trial
        With the subject's mass (and leg length, else derived from the markers where the models allow).
    protocol : {"gaitmodels", "kelly2024"}
        The template-fit protocol; under "kelly2024" the fits get the cycle averaged the authors' way (GRF
        smoothing before the events, noted), the other models the default cycle.
    fit_options : FitOptions, optional
        Bounds and solver settings of the fits (its protocol overrides ``protocol``).
    bootstrap, seed : int
        Resamples of the window's cycles for the 95% intervals of the fits' parameters
        (:func:`~gaitmodels.models.templates.bootstrap.bootstrap_fits`) and of the median ρ (over the steps);
        0 = none. ``seed`` makes the draws reproducible.
    window : int, optional
        The steady window to average (default the longest).
    belt_speed_m_s : float, optional
        Treadmill belt speed [m/s] (else recorded, else estimated; every model gets the cycle's).
    foot_length_m, static : optional
        The roll factor's foot length [m] and a standing trial
        (:func:`~gaitmodels.models.rocker.recording.analyse_recording`).
    progress : callable, optional
        Called with each analysis's name as it starts (:data:`STEPS`).
    max_gap_s : float, optional
        Longest marker gap interpolated (:func:`~gaitmodels.gait.averaging.average_cycle`, default 0.1 s).
    com : {"auto", "pelvis", "grf"}
        CoM method of the averaged cycle (the templates' and the roll factor's; the stiffness model always takes
        the pelvis markers').
    shank_com : {"shank_foot", "shank"}
        The stiffness model's shank signal (:func:`~gaitmodels.models.mass_spring.recording.recording_stiffness`).

    Raises
    ------
    GaitModelsError
        When no cycle can be averaged (every model needs it); a model that cannot run is skipped instead.
    """
    options = fit_options or FitOptions(protocol=protocol)
    if progress is not None:
        progress("cycle")
    cycle = average_cycle(trial, window=window, belt_speed_m_s=belt_speed_m_s, max_gap_s=max_gap_s, com=com)
    skipped: dict[str, str] = {}
    fit_cycle = cycle if options.protocol == "gaitmodels" else average_cycle(
        trial, options=protocol_cycle_options(options.protocol), window=window, belt_speed_m_s=belt_speed_m_s,
        max_gap_s=max_gap_s, com=com)
    fits = _run("templates", skipped, progress, lambda: fit_variants(
        FitTarget.from_average_cycle(fit_cycle), options=options,
        progress=None if progress is None else lambda label: progress(f"templates: {label}")))
    s = trial.subject
    leg = leg_length(s, cycle=cycle)  # the subject's, else the one every model takes from the markers
    universal = _run("stiffness_universal", skipped, progress, lambda: universal_stiffness_profile(
        _known(s.mass_kg, "body mass", "--mass"), _known(None if leg is None else leg.value_m, "leg length",
                                                         "--leg-length"),
        1.0 / cycle.duration_s, sex=s.sex or "male"))
    subject = _run("stiffness_subject", skipped, progress, lambda: recording_stiffness(trial, cycle=cycle,
                                                                                        shank_com=shank_com))
    rolling = _run("roll_factor", skipped, progress, lambda: analyse_recording(
        trial, cycle=cycle, foot_length_m=foot_length_m, static=static))
    intervals, rho_ci = {}, None
    if bootstrap and fits is not None:
        intervals = _run("bootstrap", skipped, progress, lambda: bootstrap_fits(
            fit_cycle, fits, n_resamples=bootstrap, seed=seed)) or {}
    stiffness_ci = None
    if bootstrap and subject is not None:
        stiffness_ci = _run("bootstrap_stiffness", skipped, progress, lambda: bootstrap_stiffness(
            trial, cycle, n_resamples=bootstrap, seed=seed, shank_com=shank_com))
    if bootstrap and rolling is not None:
        rho_ci = bootstrap_median(rolling.steps.roll_factor, n_resamples=max(200, bootstrap), seed=seed)
    return RecordingReport(trial, cycle, fits, universal, subject, rolling, skipped, options.protocol, intervals,
                           rho_ci, stiffness_ci)


def _merged(doc: dict[str, Any], extra: dict[str, Any] | None) -> dict[str, Any]:
    """``doc`` with the keys of ``extra`` added at every level (the ``*_ci95`` beside their values)."""
    out = dict(doc)
    for k, v in (extra or {}).items():
        out[k] = _merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _known(value: float | None, what: str, flag: str) -> float:
    if value is None:
        raise MissingDataError(f"the universal equations need the {what}; pass {flag}")
    return float(value)


# --- the overview figure -------------------------------------------------------------------------------------------


def overview_figure(rep: RecordingReport, ax: Any = None) -> Figure:
    """The three models' views of the same cycle (2 × 3 panels, x in % of the gait cycle from the lead foot's heel
    strike for the templates, from the left heel strike for the stiffness): CoM height and vertical GRF of the
    templates against the human; knee and hip stiffness (subject and universal); ρ per step and the predicted gait
    parameters against the measured ones."""
    fig, axes = panels(ax, 2, 3, figsize=(13, 6.5))
    c = rep.cycle
    pct = c.cycle_fraction * 100
    w = c.subject.weight_n or 1.0
    a_com, a_grf, a_knee, a_hip, a_rho, a_par = axes[0], axes[3], axes[1], axes[4], axes[2], axes[5]
    sd_band(a_com, pct, c.com_z.mean, c.com_z.sd, None, color="0.85")
    a_com.plot(pct, c.com_z.mean, color="k", lw=1.3, label=sd_label("human", c.com_z.sd))
    for i, foot in enumerate((c.lead_foot, c.other_foot)):
        if foot in c.force_z:
            a_grf.plot(pct, c.force_z[foot].mean / w, color="k", lw=1.1, ls="-" if i == 0 else "--",
                       label=f"human, {foot}")
    for f in rep.fits or ():
        x = f.time_s / c.duration_s * 100
        line = a_com.plot(x, f.com[:, 1], lw=1.0, label=f.label)[0]
        for k, ls in ((0, "-"), (1, "--")):
            a_grf.plot(x, f.grf_z[:, k] / w, lw=0.9, ls=ls, color=line.get_color())
    a_com.set(ylabel="CoM height [m]", title="Templates (Kelly & Wensing 2024)")
    a_grf.set(ylabel="vertical GRF [BW]", xlabel=f"% gait cycle from {c.lead_foot} heel strike")
    for axis in (a_com, a_grf):
        mark_events(axis, c, label=axis is a_com)
    for axis, joint in ((a_knee, "knee"), (a_hip, "hip")):
        shown = []
        for prof, src, ls in ((rep.subject.profile if rep.subject else None, "subject", "-"),
                              (rep.universal, "universal", ":")):
            if prof is None:
                continue
            x = np.asarray(prof.cycle_fraction) * 100
            for side, colour in (("left", "C4"), ("right", "C5")):  # not the variants' colours (one legend)
                k = np.ma.filled(getattr(prof, f"{joint}_{side}_n_per_m").astype(float), np.nan) / 1000
                axis.plot(x, k, ls=ls, color=colour, lw=1.0, label=f"{side}, {src}")
                shown.append(k)
                kb = rep.stiffness_bootstrap
                if src == "subject" and kb is not None and kb.n_succeeded:
                    lo, hi = kb.band(joint, side)
                    axis.fill_between(np.asarray(kb.cycle_fraction) * 100, lo / 1000, hi / 1000, color=colour,
                                      alpha=0.2, lw=0, label=f"{side}, subject 95% CI")
        if shown and np.isfinite(np.concatenate(shown)).any():  # near a pole k runs off: show the bulk of it
            lo, hi = np.nanpercentile(np.concatenate(shown), [5, 95])
            pad = 0.5 * (hi - lo) + 1.0
            axis.set_ylim(lo - pad, hi + pad)
        axis.set_ylabel(f"{joint} stiffness [kN/m]")
        axis.axhline(0, color="0.7", lw=0.6)
    a_knee.set_title("Vertical stiffness (Zhao et al. 2023)")
    a_hip.set_xlabel("% gait cycle from left heel strike")
    if rep.rolling is not None:
        r = rep.rolling
        k = np.arange(1, r.steps.n_steps + 1)
        a_rho.axhspan(1.0, 2.0, color="C2", alpha=0.12)
        a_rho.plot(k, r.steps.roll_factor, "o-", ms=3, color="C0")
        a_rho.axhline(r.median_roll_factor, color="k", lw=0.7, ls="--")
        a_rho.set(ylabel=r"roll factor $\rho$", xlabel="step", title="Roll factor (Xiang et al. 2023)")
        meas = r.measured
        keys = (("cadence_steps_per_min", "cadence\n[steps/min]", 1.0), ("speed_m_s", "speed\n[cm/s]", 100.0),
                ("com_excursion_m", "CoM exc.\n[mm]", 1000.0))
        xs = np.arange(len(keys))
        for off, colour, (lab, src) in zip((-0.25, 0.0, 0.25), ("0.35", "C6", "C8"), (
                ("measured", None), ("model 2 − ρ", r.predicted), ("model 1/ρ", r.predicted_exact))):
            vals = [scale * (meas[key] if src is None else float(getattr(src, key)) if src is not None else np.nan)
                    for key, _, scale in keys]
            a_par.bar(xs + off, vals, width=0.25, label=lab, color=colour)
        a_par.set_xticks(xs, [k[1] for k in keys], fontsize=7)
        a_par.set_title(rf"at the median $\rho$ = {r.median_roll_factor:.3f}", fontsize=8)
    else:
        for axis in (a_rho, a_par):
            axis.text(0.5, 0.5, "roll factor skipped:\n" + rep.skipped.get("roll_factor", "")[:80], ha="center",
                      va="center", fontsize=7, transform=axis.transAxes, wrap=True)
    # one legend beneath the panels for the three models' entries (no legend covers data)
    legend_outside(fig, (a_com, a_knee, a_par), ncol=5)
    title(fig, f"{rep.trial.name}: three models, one cycle ({c.n_cycles} cycle{'s' if c.n_cycles != 1 else ''} "
               f"averaged, {c.com_method} CoM)")
    return fig


# --- writing -------------------------------------------------------------------------------------------------------


def _table(df: pd.DataFrame, folder: Path, stem: str) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    csv, pq = folder / f"{stem}.csv", folder / f"{stem}.parquet"
    df.to_csv(csv, index=False)
    df.to_parquet(pq, index=False)
    return [csv, pq]


def export_fit(fit: Any, cycle: AverageCycle, folder: Path, stem: str, *, rate_hz: float = 500.0) -> list[Path]:
    """The fitted template's CoM as a TRC (marker ``COM``, lab x forward, z up, the cycle starting at x = 0) and its
    per-leg GRF as an OpenSim ``.mot`` (``r_ground_force_*``/``l_ground_force_*``, the centre of pressure at the
    model's foot while loaded), resampled at ``rate_hz``; ``<stem>.trc`` and ``<stem>.mot`` are a pair
    :func:`gaitmodels.read_trial` reads."""
    from gaitmodels.io.mot import write_mot
    from gaitmodels.io.trc import write_trc

    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, fit.time_s[-1], 1.0 / rate_hz)
    com = np.column_stack([np.interp(t, fit.time_s, fit.com[:, 0]), np.zeros_like(t),
                           np.interp(t, fit.time_s, fit.com[:, 1])])
    trc = write_trc(folder / f"{stem}.trc", Markers(t, {"COM": com}, rate_hz), units="m")
    # each leg's foot per phase (DS1, SS1, DS2, SS2): A stands on p_A; B on p_B1, then from DS2 on p_B2
    p_b1, p_a, p_b2 = fit.feet_m
    foot_x = {0: np.array([p_a, p_a, p_a, np.nan]), 1: np.array([p_b1, np.nan, p_b2, p_b2])}
    phase = fit.phase_index[np.clip(np.searchsorted(fit.time_s, t, side="right") - 1, 0, len(fit.time_s) - 1)]
    plates = []
    for leg, foot in ((0, cycle.lead_foot), (1, cycle.other_foot)):
        fz = np.interp(t, fit.time_s, np.nan_to_num(fit.grf_z[:, leg]))
        fx = np.interp(t, fit.time_s, np.nan_to_num(fit.grf_x[:, leg]))
        force = np.column_stack([fx, np.zeros_like(t), fz])
        cop = np.column_stack([foot_x[leg][phase], np.zeros_like(t), np.zeros_like(t)])
        cop[~np.isfinite(cop[:, 0]) | (fz <= 0)] = np.nan  # unloaded: no centre of pressure
        plates.append(ForcePlate(f"{foot} leg (model)", t, force, cop, rate_hz, foot=foot))
    mot = write_mot(folder / f"{stem}.mot", plates)
    return [trc, mot]


def write_report(rep: RecordingReport, out: str | Path, *, command: str = "",
                 formats: tuple[str, ...] = ("png", "svg"), synthetic: bool = False) -> dict[str, Any]:
    """Write the report of :func:`analyse` to ``out`` (module docstring); returns ``summary.json``'s document with
    the written files under ``outputs``. ``formats``: the figure formats
    (:func:`~gaitmodels.report.figures.save_figure`; PNG always, the page embeds it). ``synthetic`` labels the
    page, every figure title and the summary as the package's own SYNTHETIC data (the demo)."""
    out = Path(out)
    stem = rep.trial.name
    figs, tabs, exp = out / "figures", out / "tables", out / "export"
    written: dict[str, list[Path]] = {"figures": [], "tables": [], "export": []}
    figures = {"overview": overview_figure(rep), "cycle": average_cycle_figure(rep.cycle)}
    written["tables"] += _table(rep.cycle.to_dataframe(), tabs, f"{stem}_cycle")
    written["tables"] += _table(rep.to_dataframe().astype({"value": str}), tabs, f"{stem}_headline")
    if rep.fits is not None:
        figures["templates"] = template_figures.fits_figure(rep.fits)
        written["tables"] += _table(rep.fits.to_dataframe(), tabs, f"{stem}_templates")
        for f in rep.fits:
            written["export"] += export_fit(f, rep.cycle, exp, f"{stem}_{f.model}_{f.stiffness}_model")
    for name, prof in (("universal", rep.universal), ("subject", rep.subject.profile if rep.subject else None)):
        if prof is not None:
            written["tables"] += _table(prof.to_dataframe(), tabs, f"{stem}_stiffness_{name}")
    if rep.subject is not None:
        for kind in ("knee", "hip", "pelvis"):
            figures[f"stiffness_{kind}"] = stiffness_figures.recording_figure(rep.subject, kind=kind)
    if rep.rolling is not None:
        figures["rollfactor_steps"] = rocker_figures.steps_figure(rep.rolling, name=stem)
        figures["rollfactor_parameters"] = rocker_figures.parameters_figure(rep.rolling, name=stem)
        written["tables"] += _table(rep.rolling.to_dataframe(), tabs, f"{stem}_rollfactor_steps")
    for name, fig in figures.items():
        if synthetic:
            fig.suptitle("SYNTHETIC DATA — " + fig.get_suptitle(), fontsize=9)
        written["figures"] += save_figure(fig, figs / f"{stem}_{name}", ("png", *formats))
    made = {"gaitmodels_version": VERSION, "created": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
            "command": command}
    doc = rep.to_dict() | {"synthetic": synthetic, "made": made,
                           "outputs": {k: [str(p) for p in v] for k, v in written.items()}}
    (out / "summary.json").write_text(json.dumps(doc, indent=2, allow_nan=False), encoding="utf-8")
    (out / "index.html").write_text(_page(rep, figs, stem, made, synthetic), encoding="utf-8")
    return doc | {"outputs": doc["outputs"] | {"summary": str(out / "summary.json"),
                                              "index": str(out / "index.html")}}


def _img(folder: Path, stem: str, name: str) -> str:
    return embedded_png(folder / f"{stem}_{name}.png", name)


def _notes(notes: Any) -> str:
    items = "".join(f"<li>{html.escape(str(n))}</li>" for n in notes)
    return f'<ul class="note">{items}</ul>' if items else ""


def _page(rep: RecordingReport, folder: Path, stem: str, made: dict[str, str], synthetic: bool) -> str:
    c = rep.cycle
    skipped = _notes(f"{k}: skipped — {v}" for k, v in rep.skipped.items())
    sections = [("overview", "The three models on one cycle", _img(folder, stem, "overview") + skipped)]
    cyc = pd.DataFrame([("cycles averaged", c.n_cycles), ("cycle duration [s]", f"{c.duration_s:.3f}"),
                        ("speed [m/s]", f"{c.speed_m_s:.3f}"), ("duty factor", f"{c.duty_factor:.3f}"),
                        ("CoM", c.com_method), ("treadmill", c.treadmill)], columns=["quantity", "value"])
    sections.append(("cycle", "The averaged cycle", html_table(cyc, index=False) + _img(folder, stem, "cycle")
                     + _notes(c.notes)))
    if rep.fits is not None:
        def ci(label: str, name: str, fmt: str) -> str:
            b = rep.bootstrap.get(label)
            if b is None or not np.isfinite(b.ci95[name][0]):
                return ""
            return f" [{b.ci95[name][0]:{fmt}}, {b.ci95[name][1]:{fmt}}]"

        rows = [(f.label, f.status, f"{f.eps_com:.4f}" + ci(f.label, "eps_com", ".4f"),
                 ("—" if not np.isfinite(f.eps_grf) else f"{f.eps_grf:.3f}") + ci(f.label, "eps_grf", ".3f"),
                 f"{f.eps_timing_s:.4f}", f.rest_length_text()
                 + ci(f.label, "rest_length_m", ".3f"),
                 f.stiffness_text() + ci(f.label, "k_min_kn_per_m", ".1f") + ci(f.label, "k_max_kn_per_m", ".1f"),
                 _resamples_text(rep.bootstrap[f.label]) if f.label in rep.bootstrap else "—") for f in rep.fits]
        t = pd.DataFrame(rows, columns=["variant", "status", "ε_C [95% CI]", "ε_G [95% CI]", "ε_tp [s]",
                                        "ℓ0 [m] [95% CI]", "k [kN/m] (min [CI], max [CI])",
                                        "resamples converged"])
        sections.append(("templates", "Template fits (Kelly & Wensing 2024)", html_table(t, index=False)
                         + _img(folder, stem, "templates")
                         + _notes(f"{f.label}: {n}" for f in rep.fits for n in (*f.reasons, *f.notes))))
    else:
        sections.append(("templates", "Template fits (Kelly & Wensing 2024)",
                         f'<p class="warn">Skipped: {html.escape(rep.skipped.get("templates", ""))}</p>'))
    body = ""
    kb = rep.stiffness_bootstrap
    for name, prof in (("universal equations", rep.universal),
                       ("subject's own signals", rep.subject.profile if rep.subject else None)):
        if prof is None:
            continue
        own = rep.subject is not None and prof is rep.subject.profile
        rows = []
        for j, sides in (rep.subject.summary() if own else prof.summary()).items():
            for sd, s in sides.items():
                ci = kb.ci95.get(f"{j}_{sd}_median_n_per_m") if own and kb is not None else None
                rows.append((j, sd, f"{s.median / 1000:.1f}" + ("" if ci is None or not np.isfinite(ci[0]) else
                                                                 f" [{ci[0] / 1000:.1f}, {ci[1] / 1000:.1f}]")))
        head = "median [kN/m]" + (" [95% CI]" if own and kb is not None else "")
        body += f"<h3>{html.escape(name)}</h3>" + html_table(pd.DataFrame(rows, columns=["joint", "leg", head]),
                                                             index=False)
        if own and kb is not None:
            body += (f'<p class="note">95% intervals: bootstrap over the cycles, {kb.n_succeeded} of '
                     f"{kb.n_resamples} resamples gave a profile.</p>")
    if rep.subject is not None:
        body += (f'<p>Pelvis check: E_pp {rep.subject.validation["subject"].e_pp:.3f} with the subject\'s '
                 f'coefficients, {rep.subject.validation["universal"].e_pp:.3f} with the universal ones.</p>'
                 + "".join(_img(folder, stem, f"stiffness_{k}") for k in ("knee", "hip", "pelvis"))
                 + _notes(rep.subject.notes))
    for key in ("stiffness_universal", "stiffness_subject"):
        if key in rep.skipped:
            body += f'<p class="warn">{key.replace("_", " ")} skipped: {html.escape(rep.skipped[key])}</p>'
    sections.append(("stiffness", "Vertical stiffness (Zhao et al. 2023)", body))
    if rep.rolling is not None:
        r = rep.rolling
        sections.append(("rollfactor", "Roll factor (Xiang et al. 2023)",
                         f"<p>Median ρ = {r.median_roll_factor:.3f}"
                         + ("" if rep.roll_factor_ci95 is None else
                            f" (95% CI {rep.roll_factor_ci95[0]:.3f}–{rep.roll_factor_ci95[1]:.3f}, bootstrap over "
                            "the steps)") + f" over {r.steps.n_steps} steps "
                         f"(foot length {r.foot.value_m:.3f} m: {html.escape(r.foot.source)}).</p>"
                         + _img(folder, stem, "rollfactor_steps") + _img(folder, stem, "rollfactor_parameters")
                         + _notes(r.notes)))
    else:
        sections.append(("rollfactor", "Roll factor (Xiang et al. 2023)",
                         f'<p class="warn">Skipped: {html.escape(rep.skipped.get("roll_factor", ""))}</p>'))
    toc = "".join(f'<li><a href="#{a}">{html.escape(t)}</a></li>' for a, t, _ in sections)
    head = f"{rep.trial.name}: three models, one recording"
    stamp = (f'gaitmodels {html.escape(made["gaitmodels_version"])}, {html.escape(made["created"])}'
             + (f" — <code>{html.escape(made['command'])}</code>" if made["command"] else ""))
    return ('<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f"<title>{html.escape(head)}</title><style>{PAGE_CSS}</style></head><body>"
            f"<h1>{html.escape(head)}</h1><p class=\"note\">{html.escape(str(rep.trial.source))} · {stamp}</p>"
            + ('<p class="banner">SYNTHETIC DATA — generated by gaitmodels, not a recording of a person.</p>'
               if synthetic else "")
            + f"<nav><ol>{toc}</ol></nav>"
            + "".join(f'<h2 id="{a}">{html.escape(t)}</h2>{b}' for a, t, b in sections) + "</body></html>")


__all__ = ["RecordingReport", "analyse", "export_fit", "overview_figure", "write_report", "STEPS"]


def _resamples_text(b: Any) -> str:
    """"converged/drawn", and how many resamples' best optimum lies in another basin than the full fit's."""
    other = f" ({b.n_other_basin} in another basin: the interval mixes basins)" if b.n_other_basin else ""
    return f"{b.n_converged}/{b.n_resamples}{other}"
