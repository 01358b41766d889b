"""The statistics of Kelly & Wensing 2024 (§2.6, Results) on a table of per-trial fit metrics.

Input: a DataFrame with one row per (trial, variant) and columns ``trial_id``, ``subject_id``, ``speed_label``,
``variant`` (``"B-SLIP (C)"`` …), ``status`` (``done``/``failed``/``unprocessable``) and the metrics ``eps_com``,
``eps_grf``, ``eps_timing_s`` (:func:`fit_table` builds it from a study database).

- **Outlier rules** (:data:`OUTLIER_RULES`), within each (variant, speed) group of successful fits, σ with n − 1;
  a σ needs ≥ 2 values, smaller groups flag nothing:

  - ``"gaitmodels"`` (the gaitmodels protocol; SPEC_NOTES §3.3 item 12, the recommended reading of "ε_C exceeded
    twice the SD"): step 1 drop ε_C > μ + 2σ; step 2, "remove and compare", drop a remaining trial j when
    ε_C,j > μ₋ⱼ + 2σ₋ⱼ of the other step-1 survivors, all step-2 flags applied simultaneously (order-independent).
  - ``"authors"`` (the kelly2024 protocol; the authors' ``postOptAnalysis2.m``, the script that covers all 24
    subjects and runs the paper's signed-rank tests): step 1 drop ε_C ≥ μ + 2σ; step 2 one pass over the trials in
    subject order, dropping trial i when ε_C,i ≥ μ₋ᵢ + 2σ₋ᵢ of the trials still kept (sequential: earlier drops
    change later thresholds, as in the script).
  - ``"authors-two-sided"``: the older ``postOptAnalysis.m`` (subjects 1–14): one pass, drop ε_C ≥ μ + 2σ or
    ε_C ≤ μ − 2σ.
- **Inclusion map** (Fig. 3): unprocessable / failed (optimisation) / outlier / included.
- **Tests** (per speed and over all trials) for the four comparisons B-SLIP C vs V, VPP C vs V, B-SLIP vs VPP for C
  and for V, on pairs (same trial) included in both variants: paired two-sided Wilcoxon signed-rank
  (``scipy.stats.wilcoxon``, its default exact/normal choice) and the two-sample two-sided F-test of variances
  (F = s²_base / s²_variant, p = 2·min(F_cdf, F_sf) with (n − 1, n − 1) degrees of freedom, as MATLAB
  ``vartest2``).
- **Stars**: * p < 0.05, ** p < 0.005, *** p < 0.0005 (the text; the Fig. 4 caption's 0.01/0.001 is not used).
- **Roll factor** (Xiang et al. 2023 §3.4, Figs. 7–9): each joint-angle characteristic point of the roll-factor
  analysis regressed on ρ over the trials (:func:`roll_factor_regressions`); the step-by-step style classification
  scored against the trials' labelled styles as in its Table 1 (:func:`style_recognition`).
- **Vertical stiffness** (Zhao et al. 2023, the step that produced Table 1): the subjects' harmonic coefficients
  averaged into the cohort's table (:func:`stiffness_cohort_table`).
- **Headline percentages**: ``100·(1 − mean_variant/mean_base)`` and the same with SDs (SPEC_NOTES §3.2).
  Decision: the study's tables compute them on the paired subsets (the rows of the comparison); SPEC_NOTES shows
  the paper's own text mostly used the per-variant rows (two CoM values match the paired reading better).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import stats

from gaitmodels.errors import InvalidParameterError
from gaitmodels.models.templates import variants as template_variants

__all__ = ["METRICS", "VARIANTS", "COMPARISONS", "ALL_TRIALS", "INCLUSION", "percent_reduction", "stars",
           "flag_outliers", "inclusion_map", "paired", "wilcoxon_p", "f_test", "compare", "summary_table",
           "paired_counts_table", "fit_table", "roll_factor_regressions", "stiffness_cohort_table",
           "style_recognition"]  # fmt: skip

METRICS = {"eps_com": "ε_C", "eps_grf": "ε_G", "eps_timing_s": "ε_tp [s]"}
#: The outlier rule each fit protocol uses (module docstring).
OUTLIER_RULES = {"gaitmodels": "gaitmodels", "kelly2024": "authors"}
VARIANTS = tuple(v.label for v in template_variants.VARIANTS)
#: (base, variant) of the paper's four comparisons, in the order of its Table 2.
COMPARISONS = template_variants.comparisons()
ALL_TRIALS = "All Trials"
INCLUSION = ("unprocessable", "failed", "outlier", "included")


def percent_reduction(base: float | np.ndarray, variant: float | np.ndarray) -> float | np.ndarray:
    """100·(1 − variant/base): the reduction from ``base`` to ``variant`` in percent (SPEC_NOTES §3.2)."""
    return 100.0 * (1.0 - np.asarray(variant, float) / np.asarray(base, float))


def stars(p: float) -> str:
    """``"***"`` p < 0.0005, ``"**"`` < 0.005, ``"*"`` < 0.05, else ``""`` (NaN → ``""``)."""
    if not np.isfinite(p):
        return ""
    return "***" if p < 0.0005 else "**" if p < 0.005 else "*" if p < 0.05 else ""


def flag_outliers(values: pd.Series | np.ndarray, *, k: float = 2.0, rule: str = "gaitmodels") -> np.ndarray:
    """Outlier flags of one (variant, speed) group of successful ε_C values (``rule``: module docstring).

    Returns a boolean array, True = outlier. NaN values are never flagged and never counted. For ``"authors"`` the
    values must come in the script's order (by subject).
    """
    x = np.asarray(values, float)
    ok = np.isfinite(x)
    out = np.zeros(x.shape, bool)
    v = x[ok]
    if rule in ("authors", "authors-two-sided"):
        out[np.flatnonzero(ok)] = _authors_outliers(v, k, two_sided=rule == "authors-two-sided")
        return out
    if rule != "gaitmodels":
        raise InvalidParameterError(f"unknown outlier rule {rule!r}; use gaitmodels, authors or authors-two-sided")
    if v.size >= 2:
        step1 = v > v.mean() + k * v.std(ddof=1)
    else:
        step1 = np.zeros(v.size, bool)
    keep = v[~step1]
    step2 = np.zeros(keep.size, bool)
    if keep.size >= 3:  # leave-one-out σ needs two others
        n = keep.size
        s, s2 = keep.sum(), (keep**2).sum()
        mu = (s - keep) / (n - 1)
        var = ((s2 - keep**2) - (n - 1) * mu**2) / (n - 2)
        step2 = keep > mu + k * np.sqrt(np.clip(var, 0.0, None))
    flags = step1.copy()
    flags[np.flatnonzero(~step1)] = step2
    out[np.flatnonzero(ok)] = flags
    return out


def _authors_outliers(v: np.ndarray, k: float, *, two_sided: bool) -> np.ndarray:
    if v.size < 2:
        return np.zeros(v.size, bool)
    mu, sd = v.mean(), v.std(ddof=1)
    flags = (v >= mu + k * sd) | ((v <= mu - k * sd) if two_sided else False)
    if two_sided:
        return flags
    for i in range(v.size):  # postOptAnalysis2.m: one sequential leave-one-out pass over the survivors
        others = np.flatnonzero(~flags)
        others = others[others != i]
        if not flags[i] and others.size >= 2 and v[i] >= v[others].mean() + k * v[others].std(ddof=1):
            flags[i] = True
    return flags


def inclusion_map(df: pd.DataFrame, *, metric: str = "eps_com", k: float = 2.0,
                  rule: str | None = None) -> pd.DataFrame:
    """``df`` with a column ``inclusion`` ∈ {unprocessable, failed, outlier, included} (Fig. 3); tasks of an
    unfinished study (pending/running) are ``"pending"``.

    Outliers are flagged on ``metric`` within each (variant, speed_label) among the ``done`` rows, by ``rule``
    (default: the rule of each row's ``protocol`` column, :data:`OUTLIER_RULES`, else ``"gaitmodels"``), in subject
    order; the rule used is in the column ``outlier_rule``.
    """
    _require(df, ("variant", "speed_label", "status", metric))
    out = df.copy()
    if rule is None:
        protocols = out["protocol"] if "protocol" in out.columns else pd.Series("gaitmodels", index=out.index)
        out["outlier_rule"] = protocols.map(OUTLIER_RULES).fillna("gaitmodels")
    else:
        out["outlier_rule"] = rule
    status = out["status"].to_numpy()
    inc = np.select([status == "unprocessable", status == "failed", status == "done"],
                    ["unprocessable", "failed", "included"], "pending").astype(object)
    done = out[(out["status"] == "done").to_numpy()]
    order = [c for c in ("subject_id", "trial_id") if c in done.columns]
    done = done.sort_values(order, kind="stable") if order else done
    for _, group in done.groupby(["variant", "speed_label", "outlier_rule"]):
        pos = out.index.get_indexer(group.index)
        flags = flag_outliers(group[metric].to_numpy(), k=k, rule=str(group["outlier_rule"].iloc[0]))
        inc[pos[flags]] = "outlier"
    out["inclusion"] = inc
    return out


def _require(df: pd.DataFrame, cols: Sequence[str]) -> None:
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise InvalidParameterError(f"the metrics table lacks column(s) {missing}; has {list(df.columns)}")


def paired(df: pd.DataFrame, base: str, variant: str, metric: str) -> pd.DataFrame:
    """Rows ``trial_id, speed_label, base, variant`` of trials included in both variants (``inclusion`` column)."""
    inc = df[df["inclusion"] == "included"]
    a = inc.loc[inc["variant"] == base, ["trial_id", "speed_label", metric]].rename(columns={metric: "base"})
    b = inc.loc[inc["variant"] == variant, ["trial_id", metric]].rename(columns={metric: "variant"})
    return a.merge(b, on="trial_id", how="inner").dropna()[["trial_id", "speed_label", "base", "variant"]]


def wilcoxon_p(x: np.ndarray, y: np.ndarray) -> float:
    """Two-sided paired Wilcoxon signed-rank p (scipy); NaN with fewer than 2 pairs or all differences zero."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 2 or np.all(x == y):
        return float("nan")
    return float(stats.wilcoxon(x, y, alternative="two-sided").pvalue)


def f_test(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Two-sample two-sided F-test of equal variances: (F = s²_x/s²_y, p); NaN with < 2 values or zero variance."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 2 or y.size < 2:
        return float("nan"), float("nan")
    vx, vy = x.var(ddof=1), y.var(ddof=1)
    if vy == 0 or vx == 0:
        return float("nan"), float("nan")
    f = vx / vy
    dist = stats.f(x.size - 1, y.size - 1)
    return float(f), float(min(1.0, 2.0 * min(dist.cdf(f), dist.sf(f))))


def compare(df: pd.DataFrame, *, metrics: Sequence[str] = tuple(METRICS),
            comparisons: Sequence[tuple[str, str]] = COMPARISONS) -> pd.DataFrame:
    """Per comparison, metric and speed (plus :data:`ALL_TRIALS`): paired counts, means and SDs, reductions [%],
    Wilcoxon p, F and its p, and stars. ``df`` must carry the ``inclusion`` column (:func:`inclusion_map`)."""
    _require(df, ("trial_id", "variant", "speed_label", "inclusion"))
    rows = []
    speeds = _speed_order(df["speed_label"])
    for base, variant in comparisons:
        for metric in metrics:
            if metric not in df.columns:
                continue
            pairs = paired(df, base, variant, metric)
            for speed in [*speeds, ALL_TRIALS]:
                p = pairs if speed == ALL_TRIALS else pairs[pairs["speed_label"] == speed]
                x, y = p["base"].to_numpy(), p["variant"].to_numpy()
                n = len(p)
                mb, mv = (x.mean(), y.mean()) if n else (np.nan, np.nan)
                sb, sv = (x.std(ddof=1), y.std(ddof=1)) if n > 1 else (np.nan, np.nan)
                pw = wilcoxon_p(x, y)
                f, pf = f_test(x, y)
                with np.errstate(divide="ignore", invalid="ignore"):
                    rows.append({
                        "comparison": f"{base} vs. {variant}", "base": base, "variant": variant, "metric": metric,
                        "speed_label": speed, "n_pairs": n, "mean_base": mb, "sd_base": sb, "mean_variant": mv,
                        "sd_variant": sv, "mean_reduction_pct": float(percent_reduction(mb, mv)),
                        "sd_reduction_pct": float(percent_reduction(sb, sv)), "wilcoxon_p": pw,
                        "wilcoxon_stars": stars(pw), "f": f, "f_p": pf, "f_stars": stars(pf),
                    })  # fmt: skip
    return pd.DataFrame(rows)


def _speed_order(labels: pd.Series) -> list[str]:
    return sorted({str(s) for s in labels.dropna()}, key=lambda s: (len(s), s))


def summary_table(df: pd.DataFrame, metric: str, *, variants: Sequence[str] = VARIANTS,
                  digits: int = 4) -> pd.DataFrame:
    """Tables 3, 5, 6: rows = variants, columns = speeds + All Trials, cells ``"mean ± SD"`` (``digits``
    significant digits) over each variant's included trials; empty where a variant has no included trial."""
    inc = df[df["inclusion"] == "included"]
    speeds = _speed_order(df["speed_label"])
    table = {}
    for v in variants:
        rows = inc[inc["variant"] == v]
        cells = {}
        for s in [*speeds, ALL_TRIALS]:
            x = (rows if s == ALL_TRIALS else rows[rows["speed_label"] == s])[metric].dropna().to_numpy()
            cells[s] = "" if x.size == 0 else (f"{x.mean():.{digits}g} ± {x.std(ddof=1):.{digits}g}" if x.size > 1
                                               else f"{x.mean():.{digits}g}")
        table[v] = cells
    out = pd.DataFrame(table).T
    out.index.name = "variant"
    return out


def paired_counts_table(comparison: pd.DataFrame, metric: str = "eps_com") -> pd.DataFrame:
    """Table 2: rows = comparisons, columns = speeds + All Trials, cells = number of pairs included in both."""
    c = comparison[comparison["metric"] == metric]
    out = c.pivot(index="comparison", columns="speed_label", values="n_pairs")
    order = [f"{b} vs. {v}" for b, v in COMPARISONS if f"{b} vs. {v}" in out.index]
    cols = [s for s in c["speed_label"].drop_duplicates() if s in out.columns]
    out = out.loc[order, cols].astype(int)
    out.columns.name = None
    return out


def fit_table(store: object) -> pd.DataFrame:
    """The input of this module from a :class:`~gaitmodels.study.store.StudyStore`: one row per template-fit task."""
    from gaitmodels.study.analyses import FIT_VARIANTS

    df = store.metrics_frame()  # type: ignore[attr-defined]
    df = df[df["analysis"].isin(list(FIT_VARIANTS))].copy()
    df["variant"] = df["analysis"].map({k: v[2] for k, v in FIT_VARIANTS.items()})
    if "options" in df.columns:  # the fit protocol of each task (stored resolved in its options)
        df["protocol"] = [_options_protocol(o) for o in df["options"]]
    solver = store.solver_frame()  # type: ignore[attr-defined]
    for col in ("fit_status", "stiffness_text"):  # the fit's own verdict and its k as the reader must see it
        values = dict(zip(solver["key"], solver[col])) if col in solver.columns else {}
        df[col] = [values.get(k) for k in df["key"]]
    for m in METRICS:
        if m not in df.columns:
            df[m] = np.nan
    return df.reset_index(drop=True)


def _options_protocol(options: object) -> str:
    import json

    try:
        value = json.loads(options) if isinstance(options, str) else dict(options)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "gaitmodels"
    return str(value.get("protocol") or "gaitmodels")


def roll_factor_regressions(df: pd.DataFrame) -> pd.DataFrame:
    """Xiang Figs. 7–9 over a study: every ``cp_<point>_deg`` column of the done ``rollfactor`` rows of ``df``
    regressed on ``roll_factor`` (:func:`~gaitmodels.models.rocker.regress_on_roll_factor`); one row per point with
    ``slope_deg`` (per unit ρ), ``intercept_deg``, ``r_squared``, ``p_value``, ``n``. Points with fewer than three
    trials of distinct ρ are left out; empty when none qualifies."""
    from gaitmodels.errors import InsufficientDataError
    from gaitmodels.models.rocker import CHARACTERISTIC_POINTS, regress_on_roll_factor

    rows = df[(df["analysis"] == "rollfactor") & (df["status"] == "done")] if len(df) else df
    out = []
    for point in CHARACTERISTIC_POINTS:
        col = f"cp_{point}_deg"
        if col not in rows.columns or "roll_factor" not in rows.columns:
            continue
        try:
            r = regress_on_roll_factor(rows["roll_factor"].to_numpy(float), rows[col].to_numpy(float))
        except InsufficientDataError:
            continue
        out.append({"point": point, "slope_deg": r.slope, "intercept_deg": r.intercept, "r_squared": r.r_squared,
                    "p_value": r.p_value, "n": r.n})
    return pd.DataFrame(out, columns=["point", "slope_deg", "intercept_deg", "r_squared", "p_value", "n"])


def style_recognition(df: pd.DataFrame) -> pd.DataFrame:
    """Xiang Table 1 over a study: every step of a done ``rollfactor`` row whose trial has a labelled ``style`` is a
    step truly of that style, classified by its ``steps_<style>`` counts; per style ``n_steps`` (truly of it),
    ``accuracy`` and ``error_rate`` (:func:`~gaitmodels.models.rocker.recognition_accuracy`) and the predicted
    counts ``as_<style>`` (the confusion-matrix row). Empty when no trial is labelled."""
    from gaitmodels.models.rocker import STYLES, recognition_accuracy

    counts = [f"steps_{s}" for s in STYLES]
    if not len(df) or "style" not in df.columns or not set(counts) <= set(df.columns):
        return pd.DataFrame()
    rows = df[(df["analysis"] == "rollfactor") & (df["status"] == "done") & df["style"].isin(STYLES)]
    rows = rows[rows[counts].notna().all(axis=1)]
    if rows.empty:
        return pd.DataFrame()
    true, pred = [], []
    for _, r in rows.iterrows():
        for s in STYLES:
            n = int(r[f"steps_{s}"])
            true += [r["style"]] * n
            pred += [s] * n
    res = recognition_accuracy(true, pred)
    out = pd.DataFrame({"style": list(STYLES), "n_steps": [res.n_true[s] for s in STYLES],
                        "accuracy": [res.accuracy[s] for s in STYLES],
                        "error_rate": [res.error_rate[s] for s in STYLES]})
    for j, s in enumerate(STYLES):
        out[f"as_{s}"] = res.confusion[:, j]
    return out


_COHORT_COLUMNS = ["speed_label", "n_subjects", "leg", "signal", "harmonic", "amplitude", "phase_rad", "scale",
                   "paper_amplitude", "paper_phase_rad"]


def stiffness_cohort_table(trials: pd.DataFrame, tables: Sequence[Mapping[str, object]]) -> pd.DataFrame:
    """Zhao Table 1 for a study's population: ``tables[i]`` is the coefficient table (one leg) of the trial in row
    ``i`` of ``trials`` (columns ``subject_id``, ``speed_label``). Per speed label and over all trials, each
    subject's trials are averaged first (so every subject counts once), then the subjects
    (:func:`~gaitmodels.models.mass_spring.cohort_table`: mean amplitude, circular-mean phase). Rows: ``speed_label``,
    ``n_subjects``, ``leg`` ("left"; also "right" when every table holds ``"<signal>:right"`` entries, the
    ``symmetry="measured"`` tasks), then :func:`~gaitmodels.models.mass_spring.table1.table_to_frame`'s columns and the
    paper's Table 1 values ``paper_amplitude``, ``paper_phase_rad`` (NaN beyond its harmonics)."""
    from gaitmodels.models.mass_spring import cohort_table
    from gaitmodels.models.mass_spring.table1 import TABLE1, table_to_frame

    if len(trials) != len(tables):
        raise InvalidParameterError(f"{len(trials)} trials but {len(tables)} coefficient tables")
    if not len(trials):
        return pd.DataFrame(columns=_COHORT_COLUMNS)
    paper = table_to_frame(TABLE1).rename(columns={"amplitude": "paper_amplitude", "phase_rad": "paper_phase_rad"})
    labels, subjects = trials["speed_label"].astype(str).to_numpy(), trials["subject_id"].astype(str).to_numpy()
    groups = [(sp, np.flatnonzero(labels == sp)) for sp in _speed_order(trials["speed_label"])]
    frames = []
    for label, positions in [*groups, (ALL_TRIALS, np.arange(len(trials)))]:
        by_subject: dict[str, list] = {}
        for i in positions:
            by_subject.setdefault(subjects[i], []).append(tables[i])
        cohort = cohort_table([cohort_table(t) for t in by_subject.values()])
        for leg, suffix in (("left", ""), ("right", ":right")):  # ":right": symmetry="measured" tasks (each leg)
            in_order = {k: cohort[k + suffix] for k in TABLE1 if k + suffix in cohort}  # Table 1's order
            if in_order:
                f = table_to_frame(in_order).merge(paper, on=["signal", "harmonic", "scale"], how="left")
                frames.append(f.assign(speed_label=label, n_subjects=len(by_subject), leg=leg))
    return pd.concat(frames, ignore_index=True)[_COHORT_COLUMNS]
