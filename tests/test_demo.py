"""The README's main job: `gaitmodels demo` on its own SYNTHETIC recording, end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaitmodels.cli import main
from gaitmodels.synthetic import SyntheticWalk, synthetic_trial


def test_synthetic_trial_is_physical_and_labelled():
    trial, rec = synthetic_trial(SyntheticWalk(n_cycles=4, com_noise_m=0.0, force_noise_n=0.0))
    assert "SYNTHETIC" in trial.notes["synthetic"] and trial.subject.subject_id == "SYNTHETIC"
    # pelvis-marker centroid is the template CoM
    m = trial.markers.positions
    centroid = (m["RASI"] + m["LASI"] + m["RPSI"] + m["LPSI"]) / 4
    assert np.abs(centroid[:, [0, 2]] - rec.com).max() < 1e-12
    # momentum balance: mean total vertical force over whole cycles = m g
    fz = sum(p.vertical for p in trial.plates)
    t = trial.plates[0].time
    whole = t < 4 * rec.gait.cycle_time_s
    assert np.mean(fz[whole]) == pytest.approx(80.0 * 9.81, rel=2e-3)
    # stance feet move with the belt; heels rest on the floor in stance
    heel = m["RHEE"]
    assert heel[:, 2].min() == pytest.approx(0.03, abs=1e-9)


def test_demo_writes_a_labelled_report_and_recovers_the_truth(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path / "rep"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["synthetic"] is True and "SYNTHETIC" in summary["label"]
    rec = summary["recording"]  # `gaitmodels analyse` on the synthetic recording
    assert rec["synthetic"] is True and not rec["skipped"]
    for rel in ("summary.json", "REPORT.md", "data/SYNTHETIC_walk.trc", "data/SYNTHETIC_walk_grf.mot",
                "data/SYNTHETIC_README.txt", "recording/index.html", "recording/summary.json",
                "recording/tables/SYNTHETIC_walk_cycle.csv", "recording/tables/SYNTHETIC_walk_cycle.parquet",
                "recording/figures/SYNTHETIC_walk_overview.png", "recording/figures/SYNTHETIC_walk_cycle.svg",
                "recording/tables/SYNTHETIC_walk_stiffness_universal.csv"):
        assert (tmp_path / "rep" / rel).stat().st_size > 0, rel
    assert "SYNTHETIC DATA" in (tmp_path / "rep" / "REPORT.md").read_text()
    assert "SYNTHETIC DATA" in (tmp_path / "rep" / "recording" / "index.html").read_text(encoding="utf-8")
    c = rec["cycles"]
    # read back from the written files: the gait's own timing and the belt speed from the foot markers
    from gaitmodels.synthetic import synthetic_trial as make

    _, truth_rec = make()
    truth = truth_rec.gait.durations
    assert c["cycle_duration_s"] == pytest.approx(truth_rec.gait.cycle_time_s, abs=2e-3)
    # the 1% BW threshold crosses ~1 ms after the template's touchdown
    assert c["phase_durations_s"] == pytest.approx([truth.ds1_s, truth.ss1_s, truth.ds2_s, truth.ss2_s], abs=3e-3)
    assert c["belt_speed_source"] == "foot markers"
    assert c["speed_m_s"] == pytest.approx(1.1, rel=1e-3)
    roll = rec["roll_factor"]
    assert roll["style_shares"]["inverted_pendulum"] == 1.0
    # ρ = S/(S − f) with S = half the stride and f the heel–toe marker distance of the synthetic feet (0.22 m)
    half_stride = c["speed_m_s"] * c["cycle_duration_s"] / 2
    assert roll["roll_factor"]["median"] == pytest.approx(half_stride / (half_stride - 0.22), rel=2e-3)
    assert roll["measured"]["cadence_steps_per_min"] == pytest.approx(120 / c["cycle_duration_s"], rel=2e-3)
    stiff = rec["stiffness"]
    assert stiff["universal"]["inputs"]["stride_frequency_hz"] == pytest.approx(1 / c["cycle_duration_s"])
    # the subject's own harmonic fits reproduce its averaged signals
    assert min(stiff["subject"]["fit_r2"].values()) > 0.95
    # the constant-stiffness B-SLIP fit recovers the generating parameters through files, events and averaging
    fits = rec["templates"]
    assert len(fits) == 4 and all(f["success"] for f in fits.values())
    bc = fits["B-SLIP (C)"]
    assert bc["rest_length_m"] == pytest.approx(1.0, rel=0.01)
    assert bc["stiffness_kn_per_m"]["min"] == pytest.approx(20.0, rel=0.05)
    # with the intervals `gaitmodels analyse` gives by default (20 resamples): k's covers the truth
    lo, hi = bc["k_min_kn_per_m_ci95"]
    assert lo <= 20.0 <= hi and bc["n_converged"] == bc["n_resamples"] == 20
    assert stiff["subject"]["bootstrap"] == {"n_resamples": 20, "n_succeeded": 20}
    # the whole-study part: every task done, a self-contained labelled report
    study = summary["study"]
    assert study["synthetic"] is True
    from gaitmodels.study.store import StudyStore

    counts = StudyStore(study["db"]).status_counts()
    total = sum(counts.values())
    assert total >= 9 * 7 and total % 9 == 0  # 9 trials × every registered analysis
    assert counts["done"] == total
    html = (tmp_path / "rep" / "study" / "study-report" / "index.html").read_text()
    assert "SYNTHETIC DATA" in html and "<script src" not in html
