"""Study statistics: headline-percentage formula (SPEC_NOTES §3.2), outlier rule (§3.3 item 12), tests vs scipy."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from gaitmodels.study import statistics as st

# Paper All-Trials rows (SPEC_NOTES §3.2): (mean, SD) per variant and metric.
PAPER = {
    "eps_com": {"B-SLIP (C)": (0.0621, 0.0745), "B-SLIP (V)": (0.0087, 0.0031), "VPP (C)": (0.0462, 0.0617),
                "VPP (V)": (0.0083, 0.0027)},
    "eps_grf": {"B-SLIP (C)": (0.1918, 0.0826), "B-SLIP (V)": (0.1226, 0.0353), "VPP (C)": (0.1790, 0.0841),
                "VPP (V)": (0.1177, 0.0253)},
    "eps_timing_s": {"B-SLIP (C)": (0.0194, 0.0110), "B-SLIP (V)": (0.0182, 0.0114), "VPP (C)": (0.0194, 0.0105),
                     "VPP (V)": (0.0174, 0.0065)},
}
# SPEC_NOTES §3.2 "computed" column: (metric, base, variant, mean reduction %, SD reduction %)
COMPUTED = [
    ("eps_grf", "B-SLIP (C)", "B-SLIP (V)", 36.08, 57.26),
    ("eps_grf", "VPP (C)", "VPP (V)", 34.25, 69.92),
    ("eps_grf", "B-SLIP (C)", "VPP (C)", 6.67, -1.82),
    ("eps_grf", "B-SLIP (V)", "VPP (V)", 4.00, 28.33),
    ("eps_timing_s", "B-SLIP (C)", "B-SLIP (V)", 6.19, -3.64),
    ("eps_timing_s", "VPP (C)", "VPP (V)", 10.31, 38.10),
    ("eps_com", "VPP (C)", "VPP (V)", 82.03, 95.62),
    ("eps_com", "B-SLIP (C)", "B-SLIP (V)", 85.99, 95.84),
    ("eps_com", "B-SLIP (C)", "VPP (C)", 25.60, 17.18),
]


@pytest.mark.parametrize(("metric", "base", "variant", "mean_pct", "sd_pct"), COMPUTED)
def test_headline_percentages_reproduce_spec_notes(metric, base, variant, mean_pct, sd_pct):
    (mb, sb), (mv, sv) = PAPER[metric][base], PAPER[metric][variant]
    assert st.percent_reduction(mb, mv) == pytest.approx(mean_pct, abs=0.006)
    assert st.percent_reduction(sb, sv) == pytest.approx(sd_pct, abs=0.006)


def test_stars_follow_the_text_thresholds():
    assert [st.stars(p) for p in (0.0004, 0.0005, 0.004, 0.005, 0.049, 0.05, np.nan)] == \
        ["***", "**", "**", "*", "*", "", ""]


def _brute_force(x: np.ndarray, k: float = 2.0) -> np.ndarray:
    step1 = x > x.mean() + k * x.std(ddof=1)
    keep = np.flatnonzero(~step1)
    flags = step1.copy()
    for j in keep:
        others = x[[i for i in keep if i != j]]
        flags[j] = x[j] > others.mean() + k * others.std(ddof=1)
    return flags


def test_outlier_rule_two_steps_simultaneous_and_one_sided():
    # step 1 catches the gross outlier 0.30; step 2 (leave-one-out on the rest) catches 0.020 among ~0.010 values;
    # a very LOW value (0.001) is never an outlier (one-sided)
    x = np.array([0.010, 0.011, 0.0105, 0.0095, 0.0102, 0.0098, 0.020, 0.30, 0.001, 0.0101])
    flags = st.flag_outliers(x)
    assert flags.tolist() == _brute_force(x).tolist()
    assert flags[7] and flags[6] and not flags[8]
    assert int(flags.sum()) == 2
    # the literal reading (ε > 2σ) would flag almost everything; the μ + 2σ rule flags nothing in a tight group
    tight = np.array([0.0050, 0.0052, 0.0054, 0.0056, 0.0058, 0.0060])
    assert (tight > 2 * tight.std(ddof=1)).all()
    assert not st.flag_outliers(tight).any()
    # NaN ignored; groups too small for a σ flag nothing
    assert st.flag_outliers(np.array([0.01, np.nan, 0.5])).tolist() == [False, False, False]
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = np.exp(rng.normal(-4, 0.6, 15))
        assert st.flag_outliers(y).tolist() == _brute_force(y).tolist()


def _table() -> pd.DataFrame:
    """Fixed table: 6 subjects × 2 speeds × 4 variants with one failed, one unprocessable trial and one outlier."""
    rng = np.random.default_rng(7)
    rows = []
    scale = {"B-SLIP (C)": 0.03, "B-SLIP (V)": 0.009, "VPP (C)": 0.02, "VPP (V)": 0.008}
    for s in range(1, 13):
        for speed in ("T03", "T05"):
            for v in st.VARIANTS:
                status = "done"
                if (s, speed) == (2, "T03"):
                    status = "unprocessable"
                elif (s, speed, v) == (3, "T05", "B-SLIP (C)"):
                    status = "failed"
                com = scale[v] * (1 + 0.1 * rng.standard_normal()) * (1.2 if speed == "T05" else 1.0)
                if (s, speed, v) == (5, "T03", "VPP (V)"):
                    com = 0.5
                rows.append({"trial_id": f"S{s:02d}{speed}", "subject_id": f"S{s:02d}", "speed_label": speed,
                             "variant": v, "status": status, "eps_com": com if status != "unprocessable" else np.nan,
                             "eps_grf": 5 * com + 0.01 * rng.random(), "eps_timing_s": 0.02 * rng.random()})
    return pd.DataFrame(rows)


def test_inclusion_map_and_paired_tests_match_scipy():
    inc = st.inclusion_map(_table())
    cat = inc.set_index(["trial_id", "variant"])["inclusion"]
    assert (cat.xs("S02T03", level=0) == "unprocessable").all()
    assert cat[("S03T05", "B-SLIP (C)")] == "failed"
    assert cat[("S05T03", "VPP (V)")] == "outlier"
    cmp = st.compare(inc)
    sel = (cmp.comparison == "VPP (C) vs. VPP (V)") & (cmp.metric == "eps_com") & (cmp.speed_label == "T03")
    row = cmp[sel].iloc[0]
    # pairs kept in both variants: 12 trials at T03, minus the unprocessable one and the VPP (V) outlier
    assert row.n_pairs == 10
    pairs = st.paired(inc, "VPP (C)", "VPP (V)", "eps_com")
    p = pairs[pairs.speed_label == "T03"]
    assert "S05T03" not in set(p.trial_id) and "S02T03" not in set(p.trial_id)
    x, y = p["base"].to_numpy(), p["variant"].to_numpy()
    assert row.wilcoxon_p == pytest.approx(stats.wilcoxon(x, y).pvalue, rel=1e-12)
    f = x.var(ddof=1) / y.var(ddof=1)
    assert row.f == pytest.approx(f)
    assert row.f_p == pytest.approx(2 * min(stats.f.cdf(f, 9, 9), stats.f.sf(f, 9, 9)))
    assert row.mean_reduction_pct == pytest.approx(100 * (1 - y.mean() / x.mean()))
    # the F-test is symmetric in its p-value
    assert st.f_test(x, y)[1] == pytest.approx(st.f_test(y, x)[1])
    # All Trials = both speeds pooled; the failed B-SLIP (C) pair drops out of both B-SLIP (C) comparisons
    t2 = st.paired_counts_table(cmp)
    assert t2.loc["VPP (C) vs. VPP (V)", st.ALL_TRIALS] == 22
    kept = inc[(inc.inclusion == "included") & (inc.speed_label == "T05")].groupby("trial_id")["variant"].agg(set)
    both = sum({"B-SLIP (C)", "B-SLIP (V)"} <= v for v in kept)
    assert "S03T05" not in {t for t, v in kept.items() if "B-SLIP (C)" in v}
    assert t2.loc["B-SLIP (C) vs. B-SLIP (V)", "T05"] == both <= 11
    assert (t2[st.ALL_TRIALS] == t2["T03"] + t2["T05"]).all()


def test_summary_table_cells_are_mean_and_sd_of_included_rows():
    inc = st.inclusion_map(_table())
    t = st.summary_table(inc, "eps_com")
    assert list(t.columns) == ["T03", "T05", st.ALL_TRIALS]
    vals = inc[(inc.inclusion == "included") & (inc.variant == "B-SLIP (V)") & (inc.speed_label == "T05")]["eps_com"]
    assert t.loc["B-SLIP (V)", "T05"] == f"{vals.mean():.4g} ± {vals.std(ddof=1):.4g}"


def test_roll_factor_regressions_match_scipy_and_skip_thin_points():
    rng = np.random.default_rng(3)
    rho = np.array([1.42, 1.48, 1.55, 1.61, 1.66, 1.73])
    knee = 120.0 - 40.0 * rho + rng.normal(0, 1.5, rho.size)
    df = pd.DataFrame({"analysis": "rollfactor", "status": "done", "roll_factor": rho,
                       "cp_Hmax_deg": 10.0 + 20.0 * rho,  # exactly linear
                       "cp_Kmax2_deg": knee, "cp_Amin2_deg": [np.nan] * 4 + [5.0, 6.0]})  # only 2 trials
    df = pd.concat([df, df.iloc[:1].assign(status="failed", roll_factor=9.0, cp_Hmax_deg=0.0)])  # not counted
    reg = st.roll_factor_regressions(df).set_index("point")
    assert list(reg.index) == ["Hmax", "Kmax2"]
    assert reg.loc["Hmax", "slope_deg"] == pytest.approx(20.0) and reg.loc["Hmax", "r_squared"] == pytest.approx(1.0)
    ref = stats.linregress(rho, knee)
    assert reg.loc["Kmax2", "slope_deg"] == pytest.approx(ref.slope, rel=1e-12)
    assert reg.loc["Kmax2", "r_squared"] == pytest.approx(ref.rvalue**2, rel=1e-12)
    assert reg.loc["Kmax2", "p_value"] == pytest.approx(ref.pvalue, rel=1e-9) and reg.loc["Kmax2", "n"] == 6
    assert st.roll_factor_regressions(df.iloc[:2]).empty


def test_stiffness_cohort_table_averages_each_subject_first():
    from gaitmodels.models.mass_spring.table1 import TABLE1, HarmonicCoefficients

    def table(k):  # Table 1 with every amplitude × k and every phase + 0.1·k
        return {s: HarmonicCoefficients(c.amplitudes * k, c.phases + 0.1 * k, c.scale) for s, c in TABLE1.items()}

    trials = pd.DataFrame({"subject_id": ["A", "A", "B"], "speed_label": ["T05", "T07", "T05"]})
    out = st.stiffness_cohort_table(trials, [table(1.0), table(3.0), table(4.0)])
    allt = out[out.speed_label == st.ALL_TRIALS].set_index(["signal", "harmonic"])
    t05 = out[out.speed_label == "T05"].set_index(["signal", "harmonic"])
    a = TABLE1["thigh"].amplitudes[0]
    assert allt.loc[("thigh", 1), "amplitude"] == pytest.approx(a * (2.0 + 4.0) / 2)  # A = mean(1, 3), then B
    assert t05.loc[("thigh", 1), "amplitude"] == pytest.approx(a * (1.0 + 4.0) / 2)
    assert allt.loc[("thigh", 1), "phase_rad"] == pytest.approx(TABLE1["thigh"].phases[0] + 0.1 * 3.0)  # circular
    assert allt.loc[("thigh", 1), "paper_amplitude"] == a and (allt.n_subjects == 2).all()
    assert list(out.signal.drop_duplicates()) == list(TABLE1)  # Table 1's order
    assert list(out.speed_label.drop_duplicates()) == ["T05", "T07", st.ALL_TRIALS]


def test_outlier_rules_of_the_two_protocols():
    # 11 tight values and two high ones: x = 1.09 is flagged by every one-sided rule; y = 1.07 only by the authors'
    # sequential leave-one-out (postOptAnalysis2.m), once x is gone — and only when x comes first (order-dependent)
    base = 1.0 + 0.01 * np.arange(-5, 6)
    v = np.r_[1.09, 1.07, base]
    assert np.flatnonzero(st.flag_outliers(v)).tolist() == [0]  # gaitmodels: simultaneous, order-independent
    assert np.flatnonzero(st.flag_outliers(v, rule="authors")).tolist() == [0, 1]
    assert np.flatnonzero(st.flag_outliers(v[::-1], rule="authors")).tolist() == [len(v) - 1]
    low = np.r_[base, 0.5]  # a fit far *better* than its group: only the two-sided postOptAnalysis.m drops it
    assert not st.flag_outliers(low).any() and not st.flag_outliers(low, rule="authors").any()
    assert np.flatnonzero(st.flag_outliers(low, rule="authors-two-sided")).tolist() == [len(low) - 1]
    with pytest.raises(st.InvalidParameterError, match="outlier rule"):
        st.flag_outliers(v, rule="median")


def test_inclusion_map_uses_each_protocols_rule():
    base = 1.0 + 0.01 * np.arange(-5, 6)
    values = np.r_[1.09, 1.07, base]
    rows = [{"trial_id": f"{p}{i}", "subject_id": f"S{i:02d}", "speed_label": "T05", "variant": "B-SLIP (V)",
             "status": "done", "eps_com": x, "protocol": p} for p in ("gaitmodels", "kelly2024")
            for i, x in enumerate(values)]
    inc = st.inclusion_map(pd.DataFrame(rows))
    out = inc[inc["inclusion"] == "outlier"]
    assert sorted(out["trial_id"]) == ["gaitmodels0", "kelly20240", "kelly20241"]
    assert set(inc.loc[inc["protocol"] == "kelly2024", "outlier_rule"]) == {"authors"}
