"""`gaitmodels analyse`: one real recording through the three models, one report (issue 14)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.cli import main

GAIT2354 = ("opensim_gait2354", "subject01_walk1.trc")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("analyse")
    path = shared_data(*GAIT2354)
    code = main(["analyse", str(path), "--mass", "72.6", "--leg-length", "1.067", "--out", str(out), "--json",
                 "--bootstrap", "0"])
    assert code == 0
    return out, json.loads((out / "summary.json").read_text(encoding="utf-8"))


def test_analyse_writes_the_whole_report(report):
    out, doc = report
    assert (out / "index.html").stat().st_size > 50_000
    assert {"cycles", "templates", "stiffness", "roll_factor", "skipped", "made"} <= set(doc)
    assert sorted(doc["templates"]) == ["B-SLIP (C)", "B-SLIP (V)", "VPP (C)", "VPP (V)"]
    assert doc["stiffness"]["universal"]["inputs"]["leg_length_m"] == 1.067
    # gait2354 has no hip or knee markers while walking: the subject's stiffness is skipped and says why
    assert doc["stiffness"]["subject"] is None and "LKNE" in doc["skipped"]["stiffness_subject"]
    assert 1.2 < doc["roll_factor"]["roll_factor"]["median"] < 2.0
    assert doc["made"]["gaitmodels_version"] and doc["made"]["created"].startswith("20")
    figures = {p.name for p in (out / "figures").iterdir()}
    for name in ("overview", "cycle", "templates", "rollfactor_steps", "rollfactor_parameters"):
        assert {f"subject01_walk1_{name}.png", f"subject01_walk1_{name}.svg"} <= figures, name
    assert (out / "export" / "subject01_walk1_vpp_varying_model.mot").is_file()
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "<nav>" in page and "<script" not in page and doc["made"]["gaitmodels_version"] in page


def test_analyse_numbers_are_the_library_numbers(report, capsys):
    # the same fit as `gaitmodels fit` (the one cycle every model gets is the default average)
    _, doc = report
    path = shared_data(*GAIT2354)
    assert main(["fit", str(path), "--mass", "72.6", "--leg-length", "1.067", "--model", "vpp", "--stiffness",
                 "constant", "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["eps_com"] == doc["templates"]["VPP (C)"]["eps_com"] and fit["status"] == doc["templates"][
        "VPP (C)"]["status"]
    assert main(["rollfactor", str(path), "--mass", "72.6", "--leg-length", "1.067", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["roll_factor"]["median"] == doc["roll_factor"]["roll_factor"]["median"]


def test_the_mot_export_round_trips_through_the_reader(report):
    import pandas as pd

    from gaitmodels.io import read_trial

    out, doc = report
    trial = read_trial(out / "export" / "subject01_walk1_bslip_varying_model.trc")
    traj = pd.read_parquet(out / "tables" / "subject01_walk1_templates.parquet")
    fit = traj[traj["variant"] == "B-SLIP (V)"]
    t = trial.markers.time
    # the CoM marker and each leg's force are the fit's, resampled at 500 Hz (to 1e-6)
    com = trial.markers.positions["COM"]
    assert np.allclose(com[:, 2], np.interp(t, fit["time_s"], fit["com_z_m"]), atol=1e-6)
    assert np.allclose(com[:, 0], np.interp(t, fit["time_s"], fit["com_x_m"]), atol=1e-6)
    lead = doc["cycles"]["lead_foot"]
    plate = next(p for p in trial.plates if p.foot == lead)
    assert np.allclose(plate.force[:, 2], np.interp(plate.time, fit["time_s"], fit["grf_A_z_n"].fillna(0)),
                       atol=1e-3 * 9.81)  # the .mot holds 8 significant digits of N
    assert plate.force[:, 2].max() > 0.9 * 72.6 * 9.81


def test_overview_figure_names_its_axes_and_the_trials_events():
    import gaitmodels as gm
    from gaitmodels.models.templates.fit import FitOptions
    from gaitmodels.report.recording import analyse

    trial = gm.read_trial(shared_data("addbio_subject4", "walking4.trc"), mass_kg=62.6, leg_length_m=0.89)
    rep = analyse(trial, fit_options=FitOptions(max_retries=0))
    assert not rep.skipped  # this walk has joint markers, plates and heel/toe markers: all three models run
    fig = rep.plot()
    labels = [a.get_xlabel() + "|" + a.get_ylabel() for a in fig.axes]
    assert any("% gait cycle from" in lab and "[BW]" in lab for lab in labels)
    assert any("knee stiffness [kN/m]" in lab for lab in labels) and any("CoM height [m]" in lab for lab in labels)
    texts = {t.get_text() for a in fig.axes for t in a.texts}
    c = rep.cycle
    assert {f"{c.other_foot} toe-off", f"{c.other_foot} heel strike", f"{c.lead_foot} toe-off"} <= texts
    d = rep.to_dict()
    assert d["stiffness"]["subject"]["pelvis_errors"]["subject"]["e_pp"] == rep.subject.validation["subject"].e_pp
    head = rep.to_dataframe()
    assert (head["section"] == "roll factor").sum() == 2 and len(head) > 30


def test_analyse_report_renders_in_headless_chromium(report, tmp_path):
    from conftest import chromium_screenshot

    out, _ = report
    shot = tmp_path / "shot.png"
    stderr = chromium_screenshot(out / "index.html", shot)
    assert "Uncaught" not in stderr and "CONSOLE" not in stderr
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)[..., :3]
    assert (img.mean(axis=2) < 0.3).mean() > 0.002  # text and figures, not a blank page


def test_bootstrap_interval_covers_the_synthetic_truth(tmp_path):
    # the package's SYNTHETIC recording: a B-SLIP gait with k = 20 kN/m and l0 = 1 m, 16 cycles with noise; the
    # bootstrap as `gaitmodels analyse` runs it by default (20 resamples, seed 0)
    import gaitmodels as gm
    from gaitmodels.models.templates.bootstrap import bootstrap_fits
    from gaitmodels.report.recording import analyse
    from gaitmodels.synthetic import SyntheticWalk, write_synthetic_recording

    walk = SyntheticWalk()
    trc, _ = write_synthetic_recording(tmp_path, walk)
    trial = gm.read_trial(trc, mass_kg=walk.mass_kg, leg_length_m=walk.rest_length_m)
    cycle = gm.average_cycle(trial)
    fits = gm.fit_templates(cycle, models=("bslip",), stiffness=("constant",))
    b = bootstrap_fits(cycle, fits, n_resamples=20, seed=0)["B-SLIP (C)"]
    assert b.n_converged == 20
    lo, hi = b.ci95["k_min_kn_per_m"]
    assert lo <= walk.stiffness_kn_per_m <= hi and hi - lo < 1.0  # covers the truth, and is informative
    lo, hi = b.ci95["rest_length_m"]
    assert lo <= walk.rest_length_m <= hi
    assert bootstrap_fits(cycle, fits, n_resamples=20, seed=0)["B-SLIP (C)"].ci95 == b.ci95  # reproducible
    # in the report: <name>_ci95 beside each value, the counts, and the median rho's interval over the steps
    rep = analyse(trial, bootstrap=2, seed=1)
    d = rep.to_dict()["templates"]["VPP (V)"]
    assert len(d["rest_length_m_ci95"]) == 2 and d["n_resamples"] == 2 and 0 <= d["n_converged"] <= 2
    rho_lo, rho_hi = rep.roll_factor_ci95
    assert rho_lo <= rep.rolling.median_roll_factor <= rho_hi
    knee = rep.to_dict()["stiffness"]["subject"]["knee_stiffness_n_per_m"]["left"]
    assert knee["median"] is not None and len(knee["median_ci95"]) == 2 and "swing_ci95" in knee
    assert rep.to_dict()["stiffness"]["subject"]["bootstrap"] == {"n_resamples": 2, "n_succeeded": 2}
    head = rep.to_dataframe().set_index(["section", "quantity"])
    assert head.loc[("roll factor", "median_roll_factor"), "ci95_low"] == rho_lo
    assert np.isfinite(head.loc[("stiffness subject", "knee_left_median_n_per_m"), ["ci95_low", "ci95_high"]]).all()


def test_stiffness_bootstrap_resamples_the_marker_heights_and_brackets_the_full_average(tmp_path):
    """The Zhao model's intervals: every marker height is re-averaged over the drawn cycles (a draw of every cycle
    is the average, a draw of one cycle that cycle), and the 95% interval of each knee/hip median and of the
    pelvis E_pp brackets the full average's value on the SYNTHETIC recording (16 noisy cycles)."""
    import gaitmodels as gm
    from gaitmodels.gait.averaging import height_key
    from gaitmodels.gait.bootstrap import resample_cycle
    from gaitmodels.models.mass_spring.bootstrap import bootstrap_stiffness
    from gaitmodels.models.mass_spring.recording import pelvis_cycle, recording_stiffness
    from gaitmodels.synthetic import SyntheticWalk, write_synthetic_recording

    walk = SyntheticWalk()
    trc, _ = write_synthetic_recording(tmp_path, walk)
    trial = gm.read_trial(trc, mass_kg=walk.mass_kg, leg_length_m=walk.rest_length_m)
    cycle = pelvis_cycle(trial)
    every = resample_cycle(cycle, np.arange(cycle.n_cycles))
    first = resample_cycle(cycle, np.zeros(cycle.n_cycles, dtype=int))
    for name, h in cycle.heights.items():
        assert np.allclose(every.heights[name].mean, h.mean, rtol=0, atol=1e-6)  # the rows are float32
        assert np.allclose(first.heights[name].mean, cycle.per_cycle[height_key(name)][0], rtol=0, atol=1e-12)
    full = recording_stiffness(trial, cycle=cycle)
    b = bootstrap_stiffness(trial, cycle, n_resamples=20, seed=0)
    assert b.n_succeeded == 20 and b.profiles["knee_left"].shape == (20, full.profile.cycle_fraction.size)
    for joint, sides in full.summary().items():
        for side, s in sides.items():
            lo, hi = b.ci95[f"{joint}_{side}_median_n_per_m"]
            assert lo <= s.median <= hi and hi > lo, (joint, side, s.median, lo, hi)
    lo, hi = b.ci95["pelvis_e_pp"]
    assert lo <= full.validation["subject"].e_pp <= hi
    assert bootstrap_stiffness(trial, cycle, n_resamples=20, seed=0).ci95 == b.ci95  # reproducible


def test_a_resample_of_every_cycle_is_the_average():
    from dataclasses import replace

    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.gait.bootstrap import resample_cycle
    from gaitmodels.io import read_trial

    trial = read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"))
    trial = trial.with_subject(replace(trial.subject, mass_kg=74.8, leg_length_m=0.95))
    c = average_cycle(trial)
    r = resample_cycle(c, np.arange(c.n_cycles))
    assert r.duration_s == pytest.approx(c.duration_s, abs=1e-12) and r.speed_m_s == c.speed_m_s
    assert np.array_equal(r.com_z.mean, c.com_z.mean) and np.array_equal(r.phase_durations_s, c.phase_durations_s)
    assert np.allclose(r.com_fourier_x(c.time), c.com_fourier_x(c.time), atol=1e-12)
    one = resample_cycle(c, np.zeros(c.n_cycles, dtype=int))  # the first cycle n times: that cycle
    assert np.allclose(one.com_z.mean, c.per_cycle["com_z_m"][0]) and one.com_z.sd.max() < 1e-12


def test_every_out_writes_the_json_it_prints(tmp_path, capsys):
    path = str(shared_data("bmc_walk", "walk1.trc"))
    for cmd, extra in (("rollfactor", []), ("cycles", ["--mass", "72.5"]),
                       ("stiffness", ["--mass", "72.5"]), ("fit", ["--mass", "72.5", "--leg-length", "0.955", "--model", "all"])):
        out = tmp_path / cmd
        assert main([cmd, path, *extra, "--out", str(out), "--json"]) == 0, cmd
        printed = json.loads(capsys.readouterr().out)
        saved = json.loads((out / f"walk1_{cmd}_summary.json").read_text(encoding="utf-8"))
        assert saved == printed, cmd
    assert isinstance(printed, dict) and sorted(printed["variants"]) == ["B-SLIP (C)", "B-SLIP (V)", "VPP (C)",
                                                                           "VPP (V)"]


def test_one_leg_length_for_the_three_models():
    # bmc walk1 gives no leg length: every model takes the gait layer's, from the trochanter markers
    import gaitmodels as gm
    from gaitmodels.models.templates.fit import FitOptions

    trial = gm.read_trial(shared_data("bmc_walk", "walk1.trc"), mass_kg=72.5)
    rep = gm.analyse(trial, fit_options=FitOptions(max_retries=0))
    assert not rep.skipped
    lengths = {rep.universal.leg_length_m, rep.subject.signals.leg_length_m, rep.rolling.leg.value_m,
               *(f.leg_length_m for f in rep.fits)}
    assert len(lengths) == 1 and 0.93 < lengths.pop() < 0.98
    assert any("leg length" in n and "greater-trochanter" in n for n in rep.fits[0].notes + rep.fits.target.notes)


#: Every shared recording with forces, with what `analyse` needs that the file does not say.
WITH_FORCES = [("camargo_treadmill/treadmill_01_01_grf.mot", ["--mass", "74.8", "--leg-length", "0.95"]),
               ("bmc_walk/walk1.trc", ["--mass", "72.5"]), ("bmc_walk/walk2.trc", ["--mass", "72.5"]),
               ("addbio_subject4/walking1.trc", ["--mass", "62.6"]),
               ("addbio_subject4/walking4.trc", ["--mass", "62.6"]), ("c3d_gait/Gait.c3d", ["--mass", "70"]),
               ("gatk_vgrf/example_vertical_grf.csv", ["--mass", "70", "--leg-length", "0.9"])]


@pytest.mark.parametrize(("rel", "extra"), WITH_FORCES, ids=[r for r, _ in WITH_FORCES])
def test_analyse_on_every_shared_recording_reports_or_says_why(rel, extra, tmp_path, capsys):
    """Each recording with forces gives the whole report (exit 0: summary.json with every section, a skipped
    model named with its reason) or stops with exit 2 and a message naming the file — never a traceback."""
    path = shared_data(*rel.split("/"))
    code = main(["analyse", str(path), *extra, "--out", str(tmp_path), "--json", "--bootstrap", "0"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    if code == 2:
        assert path.name in captured.err and captured.out == ""
        return
    assert code == 0, captured.err
    doc = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert doc["cycles"]["n_cycles"] >= 1 and (tmp_path / "index.html").stat().st_size > 20_000
    sections = {"templates": doc["templates"], "roll_factor": doc["roll_factor"],
                "stiffness_universal": doc["stiffness"]["universal"], "stiffness_subject": doc["stiffness"]["subject"]}
    for name, value in sections.items():  # there, or skipped with its reason
        assert (value is not None) != (name in doc["skipped"]), name
    assert all(isinstance(v, str) and len(v) > 20 for v in doc["skipped"].values())
