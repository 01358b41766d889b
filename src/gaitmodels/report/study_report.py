"""``gaitmodels study report``: tables, figures and one self-contained ``index.html`` from a study database.

Written to ``OUT/``:

* ``tables/`` — CSV + Markdown: ``table2_paired_counts`` (Kelly & Wensing 2024 Table 2), ``table3_eps_com``,
  ``table5_eps_grf``, ``table6_eps_timing`` (Tables 3, 5, 6: mean ± SD per variant and speed over included trials),
  ``comparisons`` (every Wilcoxon/F test, reductions), ``headline`` (All-Trials reductions with stars),
  ``inclusion`` (Fig. 3 data), ``trials`` (status and reason of every task), ``trial_metrics`` (wide metrics);
  where the study has the analyses: ``stiffness_cohort_table`` (Zhao et al. 2023 Table 1 for the study's subjects,
  per speed and over all trials, in the CSV layout ``gaitmodels stiffness --table`` reads), ``style_recognition``
  (Xiang et al. 2023 Table 1, when the manifest labels trials with a walking style) and ``rollfactor_regressions``
  (Xiang Figs. 7–9: characteristic points regressed on ρ, when ≥ 3 trials);
* ``figures/`` — ``fig3_inclusion``, ``fig4_eps_com``, ``fig6_eps_grf``, ``fig8_eps_timing``, ``trial_metrics``,
  ``rollfactor_regressions``: PNG at 300 dpi (the page embeds it) and SVG, PDF too with ``formats``;
* ``index.html`` — everything above in one file: images as base64 ``data:`` URIs, inline CSS, no script and no
  external resource, plus a "Trial details" section with one collapsed ``<details>`` per trial: the definition's
  values, what the reader found in the file (reader notes such as axes, units and renamed C3D labels; subject
  fields and their sources; marker labels; plates; rates; or the load error) and each task's status, reason and
  notes. Every string that comes from input files or the database (trial names, paths, subject fields, reasons,
  marker labels, notes) is escaped with :func:`html.escape`, so markup in a file name or metadata is shown, never
  run.
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from gaitmodels.constants import VERSION
from gaitmodels.report.figures import DEFAULT_FORMATS
from gaitmodels.report.study_figures import (
    INCLUSION_COLOURS,
    plot_inclusion_map,
    plot_metric_by_speed,
    plot_roll_factor_regressions,
    plot_trial_metrics,
)
from gaitmodels.study import statistics as st
from gaitmodels.study.analyses import subject_harmonics
from gaitmodels.study.store import StudyStore

__all__ = ["build_study_report", "markdown_table", "html_table", "trial_details_html"]

_TABLES = (
    ("table3_eps_com", "eps_com", "Table 3: CoM tracking error ε_C (÷ leg length), mean ± SD"),
    ("table3_eps_com_authors", "eps_com_authors",
     "Table 3, the authors' ε_C metric (element starts against the human one element later, L1 per point; "
     "the one to compare with the paper's Table 3), mean ± SD"),
    ("table5_eps_grf", "eps_grf", "Table 5: vertical GRF error ε_G (÷ body weight), mean ± SD"),
    ("table6_eps_timing", "eps_timing_s", "Table 6: gait-event timing error ε_tp [s], mean ± SD"),
)
_FIGS = {"eps_com": "fig4_eps_com", "eps_grf": "fig6_eps_grf", "eps_timing_s": "fig8_eps_timing"}
PAGE_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;max-width:1200px;color:#222;
background:#fff;padding:0 1em}
h1{font-size:1.6em}h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}
table{border-collapse:collapse;font-size:.85em;margin:.6em 0}td,th{border:1px solid #ccc;padding:.25em .5em;
text-align:right}th{background:#f0f0f0}td.t{text-align:left;max-width:40em;overflow-wrap:anywhere}
img{max-width:100%;border:1px solid #ddd}.banner{background:#fff3cd;border:2px solid #d39e00;padding:.6em 1em;
font-weight:bold}.counts span{display:inline-block;margin-right:1.2em;padding:.2em .6em;border-radius:.3em;color:#fff}
.note{color:#555;font-size:.9em}details{margin:.2em 0}summary{cursor:pointer;font-size:.9em}
.warn{background:#fff3cd;border-left:4px solid #d39e00;padding:.4em .8em}
"""


def _text(v: Any) -> str:
    """A cell as text: numbers with four significant digits, small ones without an exponent down to 1e-4 (a p-value
    below that is "< 0.0001"), NaN and None as empty."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, float):
        if v != 0 and abs(v) < 1e-4:
            return "< 0.0001" if v > 0 else "> −0.0001"
        return f"{v:.4f}" if abs(v) < 1 else f"{v:.4g}"
    return str(v)


_MD_SPECIAL = re.compile(r"([\\`*_\[\]<>&|!~#])")


def _md(v: Any) -> str:
    """A cell as Markdown text: every character that could start markup (emphasis, code, links, images, inline
    HTML, entities, table pipes) backslash-escaped, line breaks folded, so a file name shows as written."""
    text = _text(v).replace("\r", " ").replace("\n", " ")
    return _MD_SPECIAL.sub(r"\\\1", text) if isinstance(v, str) or not isinstance(v, (int, float)) else text


def markdown_table(df: pd.DataFrame, *, index: bool = True) -> str:
    """A GitHub-flavoured Markdown table; text cells and headers escaped (:func:`_md`), numbers as they are."""
    d = df.reset_index() if index else df
    esc = [[_md(v) for v in row] for row in d.itertuples(index=False)]
    head = [_md(str(c)) for c in d.columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in esc]
    return "\n".join(lines) + "\n"


def html_table(df: pd.DataFrame, *, index: bool = True, text_columns: tuple[str, ...] = ()) -> str:
    """An HTML table with every header and cell escaped ("None." for an empty frame)."""
    d = df.reset_index() if index else df
    if d.empty or not len(d.columns):
        return '<p class="note">None.</p>'
    out = ["<table><thead><tr>", *(f"<th>{html.escape(str(c))}</th>" for c in d.columns), "</tr></thead><tbody>"]
    text_cols = set(text_columns) | {d.columns[0]}
    for row in d.itertuples(index=False):
        out.append("<tr>")
        for c, v in zip(d.columns, row):
            cls = ' class="t"' if c in text_cols or isinstance(v, str) else ""
            out.append(f"<td{cls}>{html.escape(_text(v))}</td>")
        out.append("</tr>")
    out.append("</tbody></table>")
    return "".join(out)


#: The column of the trials without a speed label beside labelled ones (manifest column ``speed_label`` empty).
NO_SPEED_LABEL = "no speed_label"


def _speed_columns(table: pd.DataFrame) -> pd.DataFrame:
    """A per-speed table without an empty column header: the column of trials with no ``speed_label`` is dropped
    when every trial has none (its "All Trials" column holds the same numbers), else named :data:`NO_SPEED_LABEL`."""
    if "" not in table.columns:
        return table
    if set(table.columns) <= {"", st.ALL_TRIALS}:
        return table.drop(columns=[""])
    return table.rename(columns={"": NO_SPEED_LABEL})


def _section(title: str, note: str, body: str) -> str:
    """An HTML section: heading, an explanatory note (our own text, may hold markup) and its body."""
    return f'<h2>{html.escape(title)}</h2><p class="note">{note}</p>{body}'


def _write_table(df: pd.DataFrame, folder: Path, name: str, *, index: bool = True) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    csv, md = folder / f"{name}.csv", folder / f"{name}.md"
    df.to_csv(csv, index=index)
    md.write_text(markdown_table(df, index=index), encoding="utf-8")
    return [csv, md]


def embedded_png(path: Path, alt: str) -> str:
    """``<img>`` of a PNG file as a base64 ``data:`` URI (the pages are self-contained)."""
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<p><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}"></p>'


def _json_text(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return ", ".join(_text(x) for x in v)
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_text(x)}" for k, x in v.items())
    return _text(v)


def trial_details_html(trials: pd.DataFrame, tasks: pd.DataFrame, info: dict[str, dict[str, Any]],
                       notes: dict[str, list[str]]) -> str:
    """One collapsed ``<details>`` per trial (see the module docstring); every value escaped."""
    parts = []
    for t in trials.itertuples(index=False):
        mine = tasks[tasks["trial_id"] == t.trial_id]
        got = info.get(t.trial_id, {})
        rows: list[tuple[str, Any]] = [(f"definition: {c}", getattr(t, c)) for c in trials.columns
                                       if c != "trial_id" and _text(getattr(t, c)) != ""]
        if "load_error" in got:
            rows.append(("file: load error", got["load_error"]))
        rows += [(f"reader note: {k}", v) for k, v in got.get("notes", {}).items()]
        sources = got.get("subject_sources", {})
        rows += [(f"file subject: {k}", f"{_text(v)}" + (f" ({sources[k]})" if k in sources else ""))
                 for k, v in got.get("subject", {}).items()]
        for key, label in (("markers", "marker labels"), ("marker_rate_hz", "marker rate [Hz]"),
                           ("plates", "force plates"), ("force_rate_hz", "force rate [Hz]"),
                           ("duration_s", "duration [s]"), ("treadmill", "treadmill"), ("files", "files")):
            if got.get(key) not in (None, [], ""):
                rows.append((f"file: {label}", _json_text(got[key])))
        for r in mine.itertuples(index=False):
            rows.append((f"task {r.analysis}", r.status + (f" — {r.reason}" if _text(r.reason) else "")))
            if notes.get(r.key):
                rows.append((f"task {r.analysis} notes", "; ".join(notes[r.key])))
        states = mine["status"].value_counts()
        head = [t.trial_id, f"subject {_text(t.subject_id)}" if _text(t.subject_id) else "", _text(t.speed_label)]
        summary = " · ".join([h for h in head if h] + [", ".join(f"{s} {n}" for s, n in states.items())])
        table = html_table(pd.DataFrame(rows, columns=["field", "value"]), index=False, text_columns=("value",))
        parts.append(f"<details><summary>{html.escape(summary)}</summary>{table}</details>")
    return "".join(parts)


def _protocol_note(inc: pd.DataFrame) -> str:
    if "protocol" not in inc.columns:
        return ""
    used = ", ".join(f"{p} (outlier rule {r})" for p, r in
                     inc[["protocol", "outlier_rule"]].drop_duplicates().itertuples(index=False))
    return f'<p class="note">Fit protocol: {html.escape(used)} (docs/methods.md, "Fit protocols").</p>'


def _bounds_warning(inc: pd.DataFrame) -> str:
    """A visible warning when included fits converged with a bound or limit active (their numbers are the optimum
    of a constrained problem, not of the model alone)."""
    if "at_bounds" not in inc.columns:
        return ""
    kept = inc[inc["inclusion"] == "included"]
    hit = kept[kept["at_bounds"] == 1]
    if hit.empty:
        return ""
    order = [v for v in st.VARIANTS if v in set(kept["variant"])]
    per = hit.groupby("variant").size().reindex(order).fillna(0).astype(int)
    total = kept.groupby("variant").size()
    parts = ", ".join(f"{v} {n} of {total[v]}" for v, n in per.items())
    text = (f'<p class="warn">Converged at bounds: {len(hit)} of {len(kept)} included fits sit on a bound or limit '
            f"({html.escape(parts)}). Which bounds: tables/inclusion.csv (at_bounds, k_floor_fraction, "
            "kdot_bound_fraction, kdot_step_limit_fraction, timing_at_bound) and each task's notes below.</p>")
    if "k_bound_determined" in kept.columns and (kept["k_bound_determined"] == 1).any():
        set_by = kept[kept["k_bound_determined"] == 1].groupby("variant").size().reindex(order).fillna(0).astype(int)
        text += ('<p class="warn">Stiffness set by its bound, not by the data: '
                 + html.escape(", ".join(f"{v} {n} of {total[v]}" for v, n in set_by.items()))
                 + ' included fits (tables/inclusion.csv, stiffness_text: "on its floor/ceiling").</p>')
    return text


def _speeds_m_s(wide: pd.DataFrame) -> dict[str, float]:
    """Speed label → mean walking speed [m/s] of its trials (the cycles analysis), for the figures' x axes."""
    if not len(wide) or "speed_m_s" not in wide.columns:
        return {}
    done = wide[(wide["analysis"] == "cycles") & (wide["status"] == "done")]
    return {str(k): float(v) for k, v in done.groupby("speed_label")["speed_m_s"].mean().items() if pd.notna(v)}


def _contents(body: str) -> tuple[str, str]:
    """Give every ``<h2>`` of ``body`` an anchor; returns (body, the table of contents' items)."""
    items: list[str] = []

    def anchor(m: re.Match[str]) -> str:
        items.append(f'<li><a href="#s{len(items) + 1}">{m.group(1)}</a></li>')
        return f'<a id="s{len(items)}"></a><h2>{m.group(1)}</h2>'

    return re.sub(r"<h2>(.*?)</h2>", anchor, body), "".join(items)


def build_study_report(db: str | Path, out: str | Path, *, title: str | None = None, command: str = "",
                       formats: Sequence[str] = DEFAULT_FORMATS,
                       progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Write the report of the study in ``db`` to ``out`` (see the module docstring); returns a summary dict with
    the status counts and the written paths. The page starts with the gaitmodels version, the date, ``command`` (the
    command line that made it, when given) and a table of contents. ``formats``: the figure formats beside the PNG
    (:func:`~gaitmodels.report.figures.save_figure`); ``progress`` is called with each stage's name (reading the
    study, tables, each figure, the page)."""
    step = progress or (lambda _: None)
    step("reading the study")
    out = Path(out)
    tables, figures = out / "tables", out / "figures"
    written: list[Path] = []
    with StudyStore(db, create=False) as store:
        definition = store.meta("definition") or {}
        counts = store.status_counts()
        wide = store.metrics_frame()
        fits = st.fit_table(store)
        tasks_all, trial_rows = store.tasks_frame(), store.trials_frame()
        info, task_notes = store.trial_info(), store.task_notes()
        stiff = wide[(wide["analysis"] == "stiffness-subject") & (wide["status"] == "done")] if len(wide) else wide
        harmonics = [subject_harmonics(store.trajectories(k)) for k in stiff["key"]] if len(stiff) else []
    synthetic = bool(definition.get("synthetic"))
    sections: list[str] = []
    step("tables")

    trials = wide[["trial_id", "subject_id", "speed_label", "condition", "analysis", "status", "reason", "attempt",
                   "run_s", "path"]] if len(wide) else pd.DataFrame()
    written += _write_table(trials, tables, "trials", index=False)
    if len(wide):
        written += _write_table(wide.drop(columns=["options"], errors="ignore"), tables, "trial_metrics", index=False)

    if len(fits):
        inc = st.inclusion_map(fits)
        cmp = st.compare(inc)
        inc_cols = [c for c in ("trial_id", "subject_id", "speed_label", "variant", "protocol", "status",
                                "fit_status", "inclusion", "outlier_rule", "reason", "eps_com", "eps_com_authors",
                                "eps_grf", "eps_grf_authors", "eps_grf_coverage", "eps_timing_s", "stiffness_text",
                                "at_bounds", "k_bound_determined", "k_floor_fraction", "k_ceiling_fraction",
                                "kdot_bound_fraction", "kdot_beyond_paper_fraction", "kdot_step_limit_fraction",
                                "timing_at_bound", "n_starts", "n_distinct_optima", "guess_gap")
                    if c in inc.columns]
        written += _write_table(inc[inc_cols], tables, "inclusion", index=False)
        written += _write_table(cmp, tables, "comparisons", index=False)
        t2 = _speed_columns(st.paired_counts_table(cmp))
        written += _write_table(t2, tables, "table2_paired_counts")
        head = cmp[cmp["speed_label"] == st.ALL_TRIALS][["comparison", "metric", "n_pairs", "mean_reduction_pct",
                                                         "wilcoxon_p", "wilcoxon_stars", "sd_reduction_pct", "f_p",
                                                         "f_stars"]]
        written += _write_table(head, tables, "headline", index=False)
        counts_inc = inc.groupby(["variant", "inclusion"]).size().unstack(fill_value=0)
        step("figure fig3_inclusion")
        fig3, *more = plot_inclusion_map(inc, figures / "fig3_inclusion.png", synthetic=synthetic, formats=formats)
        written += [fig3, *more]
        sizes = inc[inc["inclusion"].isin(["included", "outlier"])].groupby(["variant", "speed_label"]).size()
        small = (f'<p class="note">Outliers are judged within each (variant, speed) group; the smallest group here '
                 f"has {int(sizes.min())} successful fits, so the leave-one-out SD of step 2 rests on "
                 f"{max(int(sizes.min()) - 1, 0)} values and flags readily (the paper had about 24 per group).</p>"
                 if len(sizes) and sizes.min() < 8 else "")  # fmt: skip
        sections.append("<h2>Inclusion map (Fig. 3)</h2>" + small + _protocol_note(inc) + _bounds_warning(inc)
                        + html_table(counts_inc)
                        + embedded_png(fig3, "inclusion map")
                        + "<h2>Table 2: subject-trial pairs in each comparison</h2>" + html_table(t2)
                        + "<h2>Headline results (All Trials, paired subsets)</h2>"
                        + '<p class="note">Reduction = 100·(1 − variant/base) of the mean '
                          "(Wilcoxon signed-rank p) and of the SD (F-test p); * p &lt; 0.05, ** p &lt; 0.005, "
                          "*** p &lt; 0.0005.</p>"
                        + html_table(head, index=False))
        for name, metric, caption in _TABLES:
            if metric not in inc.columns:
                continue
            t = _speed_columns(st.summary_table(inc, metric))
            written += _write_table(t, tables, name)
            body = _bounds_warning(inc) + html_table(t)
            if not inc.loc[inc["inclusion"] == "included", metric].notna().any():
                body += (f'<p class="warn">No included fit has {html.escape(metric)}: '
                         + ("ε_G needs the measured vertical force of each foot over the cycle, and these trials "
                            "have none (force not split by foot, or no plates); each task's notes say which."
                            if metric.startswith("eps_grf") else "each task's notes below say why.") + "</p>")
            if metric in _FIGS:
                step(f"figure {_FIGS[metric]}")
                fig, *more = plot_metric_by_speed(inc, cmp, metric, figures / f"{_FIGS[metric]}.png",
                                                  synthetic=synthetic, speed_m_s=_speeds_m_s(wide), formats=formats)
                written += [fig, *more]
                body += embedded_png(fig, caption)
            sections.append(f"<h2>{html.escape(caption)}</h2>" + body)
    else:
        sections.append('<h2>Template fits</h2><p class="note">No template-fit tasks in this study.</p>')

    candidates = (("cycles", "cycle_duration_s"), ("cycles", "speed_m_s"), ("rollfactor", "roll_factor"),
                  ("stiffness", "knee_left_median_n_per_m"), ("stiffness-subject", "knee_left_median_n_per_m"))
    other = [(a, m) for a, m in candidates if len(wide) and (wide["analysis"] == a).any() and m in wide.columns]
    if other:
        step("figure trial_metrics")
        fig, *more = plot_trial_metrics(wide, other, figures / "trial_metrics.png", synthetic=synthetic,
                                        formats=formats)
        written += [fig, *more]
        sections.append("<h2>Per-trial analyses</h2>" + embedded_png(fig, "per-trial metrics"))
    kept = [i for i, h in enumerate(harmonics) if h]
    if kept:
        cohort = st.stiffness_cohort_table(stiff.iloc[kept], [harmonics[i] for i in kept])
        written += _write_table(cohort, tables, "stiffness_cohort_table", index=False)
        show = cohort[cohort["speed_label"] == st.ALL_TRIALS].drop(columns=["speed_label"])
        sections.append(_section(
            "Vertical-stiffness model: the cohort's harmonic table (Zhao et al. 2023 Table 1)",
            "Left-leg harmonic coefficients (eq. 7: amplitude per leg length, or per body weight for the VGRF; sine "
            "phase in rad) averaged over each subject's trials and then over the subjects (mean amplitude, "
            "circular-mean phase), beside the paper's Table 1. Per speed in tables/stiffness_cohort_table.csv; "
            "<code>gaitmodels stiffness --table</code> uses such a table in place of Table 1.",
            html_table(show, index=False)))
    rec = st.style_recognition(wide)
    if len(rec):
        written += _write_table(rec, tables, "style_recognition", index=False)
        sections.append(_section(
            "Walking-style recognition (Xiang et al. 2023 Table 1)",
            "Each step of a trial labelled with a walking style (manifest column <code>style</code>) classified by "
            "its roll factor: accuracy = steps of the style recognised as it; error rate = steps of the other "
            "styles taken for it; <code>as_*</code> = the classification of the style's steps.",
            html_table(rec, index=False)))
    reg = st.roll_factor_regressions(wide)
    if len(reg):
        written += _write_table(reg, tables, "rollfactor_regressions", index=False)
        step("figure rollfactor_regressions")
        fig, *more = plot_roll_factor_regressions(wide, reg, figures / "rollfactor_regressions.png",
                                                  synthetic=synthetic, formats=formats)
        written += [fig, *more]
        sections.append(_section(
            "Joint-angle characteristic points vs roll factor (Xiang et al. 2023 Figs. 7–9)",
            "Median point of each trial's cycles regressed on the trial's ρ; slope in degrees per unit ρ.",
            html_table(reg, index=False) + embedded_png(fig, "roll-factor regressions")))
    step("page index.html")
    bad = trials[trials["status"].isin(["failed", "unprocessable"])] if len(trials) else trials
    sections.append("<h2>Tasks that did not succeed</h2>"
                    + (html_table(bad, index=False, text_columns=("reason", "path")) if len(bad) else "<p>None.</p>"))
    sections.append("<h2>All tasks</h2>" + html_table(trials, index=False, text_columns=("reason", "path")))
    trial_rows = trial_rows[trial_rows["trial_id"].isin(set(tasks_all["trial_id"]))]
    sections.append("<h2>Trial details</h2>"
                    '<p class="note">What the definition gave and the reader found for each trial (click to open).'
                    "</p>" + trial_details_html(trial_rows, tasks_all, info, task_notes))

    title = title or ("Study report" + (f": {definition.get('source')}" if definition.get("source") else ""))
    badge = "".join(f'<span style="background:{INCLUSION_COLOURS.get(k, "#666") if k != "done" else "#2e7d32"}">'
                    f"{html.escape(k)} {v}</span>" for k, v in counts.items() if v)
    banner = ('<p class="banner">SYNTHETIC DATA — generated by gaitmodels, not recordings of people.</p>'
              if synthetic else "")
    body, toc = _contents("".join(sections))
    stamp = (f"gaitmodels {html.escape(VERSION)}, {dt.datetime.now(dt.timezone.utc).isoformat(timespec='seconds')}"
             + (f" — <code>{html.escape(command)}</code>" if command else ""))
    page = (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{PAGE_CSS}</style></head><body>"
        f'<h1>{html.escape(title)}</h1><p class="note">{stamp}</p>{banner}'
        f"<nav><ol>{toc}</ol></nav>"
        f'<p class="counts">{badge}</p>'
        f'<p class="note">Data: {html.escape(str(definition.get("source", "")))} '
        f'({html.escape(str(definition.get("kind", "")))}); '
        f'analyses: {html.escape(", ".join(definition.get("analyses", [])))}; database: {html.escape(str(db))}.</p>'
        + body + "</body></html>"
    )
    index = out / "index.html"
    out.mkdir(parents=True, exist_ok=True)
    index.write_text(page, encoding="utf-8")
    written.append(index)
    return {"counts": counts, "index": str(index), "files": [str(p) for p in written], "synthetic": synthetic}
