"""Zhao et al. 2023 model from real recordings: segment CoMs, harmonic fits, pelvis validation, cohort table, CLI."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.cli import main
from gaitmodels.cli.gait import load_trial
from gaitmodels.errors import MissingDataError
from gaitmodels.gait.cycles import estimate_mass
from gaitmodels.models.mass_spring import DE_LEVA_1996, universal_stiffness_profile
from gaitmodels.models.mass_spring.recording import recording_cohort_table, recording_stiffness
from gaitmodels.trial import Markers

ADDBIO_MASS_KG = 62.6  # data README: addbio_subject4 62.6 kg, 1.68 m body height (not leg length)


@pytest.fixture(scope="module")
def addbio_trial():
    return load_trial(shared_data("addbio_subject4", "walking4.trc"), mass=ADDBIO_MASS_KG)


@pytest.fixture(scope="module")
def addbio(addbio_trial):
    return recording_stiffness(addbio_trial)


@pytest.fixture(scope="module")
def bmc_mass():
    """bmc_walk states no mass: the mean vertical GRF / g over walk1's cycle wholly on the plates (72.5 kg)."""
    est = estimate_mass(load_trial(shared_data("bmc_walk", "walk1.trc"), mass=70.0))
    assert est is not None and est[0] == pytest.approx(72.47, abs=0.01)
    return est[0]


@pytest.fixture(scope="module")
def bmc(bmc_mass):
    return recording_stiffness(load_trial(shared_data("bmc_walk", "walk1.trc"), mass=bmc_mass))


SIGNALS = ["pelvis"] + [f"{s}_{leg}" for s in ("thigh", "knee", "shank", "ankle", "vgrf") for leg in ("left", "right")
                       ]


# --- addbio_subject4 walking4: HJC, lateral knee/ankle, heel/toe; one cycle, left force partly off the plates ------


def test_addbio_harmonic_fits_reproduce_averaged_signals(addbio):
    assert set(addbio.fit_r2) == set(SIGNALS)
    assert min(addbio.fit_r2.values()) >= 0.95
    # measured values: every fit of the 6-harmonic series is above 0.99 on this trial
    assert addbio.fit_r2["pelvis"] == pytest.approx(0.994, abs=2e-3)
    assert addbio.fit_r2["vgrf_left"] == pytest.approx(0.997, abs=2e-3)


def test_addbio_pelvis_errors_universal_and_subject(addbio):
    v = addbio.validation
    assert v["universal"].n_samples == v["subject"].n_samples == 112  # one 1.12 s stride at 100 Hz
    assert v["universal"].e_pp == pytest.approx(0.454, abs=5e-3)
    assert v["subject"].e_pp == pytest.approx(0.223, abs=5e-3)
    assert v["subject"].e_pp < v["universal"].e_pp  # the subject's own coefficients predict their pelvis better
    assert v["universal"].e_paper == pytest.approx(1.283, abs=1e-2)
    assert v["subject"].e_paper == pytest.approx(-0.501, abs=1e-2)
    # one stride: the averaged measured pelvis is that stride, so the stride mapping (rotation to the left heel
    # strike, per-cycle time normalisation) must return it almost exactly
    assert v["measured_average"].e_pp < 0.005


def test_addbio_segment_centres_of_mass_and_inputs(addbio, addbio_trial):
    rs = addbio.signals
    used = rs.markers_used
    assert (used["hip_right"], used["knee_lateral_right"], used["ankle_lateral_right"]) == (
        "R_HJC", "r_knee", "r_ankle")  # fmt: skip
    assert (used["heel_left"], used["toe_left"]) == ("L_calc", "L_toe")
    assert "knee_medial_right" not in used  # no medial markers in this set: lateral only, noted
    assert any("RKNM absent" in n for n in addbio.notes)
    # thigh CoM = HJC + 0.4095 (knee - HJC) (de Leva male) on the averaged heights, rotated to the left heel strike
    from gaitmodels.gait.averaging import average_cycle

    avg = average_cycle(addbio_trial, com="pelvis")
    n = avg.time.size - 1
    k = int(round(rs.left_shift * n))
    hip, knee = avg.heights["R_HJC"].mean[:n], avg.heights["r_knee"].mean[:n]
    c = DE_LEVA_1996["male"]["thigh"][1]
    np.testing.assert_allclose(rs.signals["thigh_right"], np.roll(hip + c * (knee - hip), -k), atol=1e-12)
    # lead foot is the right one: the left heel strike is about half a cycle in
    assert rs.left_shift == pytest.approx(0.501, abs=0.01)
    assert rs.right_initial_contact == pytest.approx(0.499, abs=0.01)
    # leg length from the HJC height at mid single support: 0.885 m = 0.527 × the 1.68 m body height
    assert rs.leg_length_m == pytest.approx(0.885, abs=5e-3)
    assert any(n.startswith("leg length 0.885 m derived") for n in addbio.notes)
    # left-foot force off the plates for 12 % of the cycle: filled by the half-cycle symmetry, and said so
    assert any("vgrf_left: 124/1000 samples filled" in n for n in addbio.notes)
    assert np.isnan(rs.signals["vgrf_left"]).sum() == 124
    assert np.isfinite(addbio.profile.vgrf_left_n).all()
    assert addbio.vgrf_mean_bw["left"] == pytest.approx(0.5, abs=0.05)


def test_addbio_coefficients_rebuild_the_fits(addbio):
    """Eq. 8 with the subject's coefficients (per leg length, atan2 phases) returns the fitted series; the right
    leg's phases are referred to its own heel strike."""
    rs = addbio.signals
    s, T, ic = rs.cycle_fraction, rs.duration_s, rs.right_initial_contact
    for leg, origin in (("left", 0.0), ("right", ic)):
        c = addbio.table(leg)["shank"]
        assert c.scale == "leg_length"
        fs = addbio.fits[f"shank_{leg}"]
        rebuilt = rs.leg_length_m * c.unit_series()((s - origin) % 1.0)
        np.testing.assert_allclose(rebuilt, fs(s * T) - fs.a0, atol=1e-12)
    vg = addbio.table("left")["vgrf"]
    assert vg.scale == "body_weight"
    fs = addbio.fits["vgrf_left"]
    np.testing.assert_allclose(ADDBIO_MASS_KG * 9.81 * vg.unit_series()(s), fs(s * T) - fs.a0, atol=1e-9)


def test_subject_table_drives_the_universal_equations(addbio):
    """A one-subject table as ``table=``: the universal left thigh/shank equal the subject's fitted signals."""
    rs = addbio.signals
    f = 1.0 / rs.duration_s
    uni = universal_stiffness_profile(rs.mass_kg, rs.leg_length_m, f, n_points=rs.cycle_fraction.size,
                                      table=addbio.table("left"))  # fmt: skip
    t = rs.cycle_fraction * rs.duration_s
    for seg in ("thigh", "shank"):
        fs = addbio.fits[f"{seg}_left"]
        np.testing.assert_allclose(getattr(uni, f"{seg}_left_z_m"), fs(t) - fs.a0, atol=1e-12)


# --- bmc_walk walk1: GTR substitute, lateral + medial knee/ankle, MT2 for the toe, 2 strides on the plates ----------


def test_bmc_walk_substitutes_fits_and_validation(bmc):
    used = bmc.signals.markers_used
    assert used["hip_left"] == "L.GTR" and used["knee_medial_left"] == "L.Knee.Medial"
    assert used["ankle_medial_right"] == "R.Ankle.Medial" and used["toe_right"] == "R.MT2"
    assert any("greater trochanter L.GTR stands for the hip joint centre" in n for n in bmc.notes)
    assert any("2nd metatarsal head" in n for n in bmc.notes)
    assert min(bmc.fit_r2.values()) >= 0.95
    v = bmc.validation
    assert v["universal"].n_samples == 328  # two strides at 150 Hz
    assert v["universal"].e_pp == pytest.approx(0.405, abs=5e-3)
    assert v["subject"].e_pp == pytest.approx(0.049, abs=5e-3)  # 0.440 with plate 4's truncated stance
    assert v["measured_average"].e_pp < 0.05  # two strides: their average differs from each by stride variability
    assert bmc.signals.leg_length_m == pytest.approx(0.955, abs=5e-3)  # GTR height at mid single support


def test_cohort_table_is_the_mean_of_the_subjects(addbio, bmc, bmc_mass):
    walk2 = recording_stiffness(load_trial(shared_data("bmc_walk", "walk2.trc"), mass=bmc_mass))
    results = [addbio, bmc, walk2]
    table = recording_cohort_table(results)
    assert set(table) == {"pelvis", "thigh", "knee", "shank", "ankle", "vgrf"}
    for sig, c in table.items():
        amps = np.array([r.table("left")[sig].amplitudes for r in results])
        phases = np.array([r.table("left")[sig].phases for r in results])
        np.testing.assert_allclose(c.amplitudes, amps.mean(axis=0), rtol=1e-12)
        np.testing.assert_allclose(c.phases, np.angle(np.exp(1j * phases).mean(axis=0)), atol=1e-12)
    prof = universal_stiffness_profile(65.0, 0.9, 0.9, table=table)
    assert np.isfinite(prof.pelvis_z_m).all() and prof.pole_locations_cycle_fraction["knee_left"].size > 0


# --- bad input ---------------------------------------------------------------------------------------------------


def test_opensim_cluster_markers_are_not_joint_markers():
    trial = load_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"), mass=72.6)
    with pytest.raises(MissingDataError, match=r"RHJC \(or RGTR\), RKNE, RANK") as exc:
        recording_stiffness(trial)
    assert "R.Thigh.Upper" in str(exc.value)  # lists what is present
    assert "shank_com" not in str(exc.value)  # the foot markers are there: no hint about them


def test_missing_marker_or_force_is_named(addbio_trial):
    m = addbio_trial.markers
    no_knee = replace(addbio_trial, markers=Markers(m.time, {k: v for k, v in m.positions.items() if k != "r_knee"},
                                                    m.rate_hz))  # fmt: skip
    with pytest.raises(MissingDataError, match="missing: RKNE"):
        recording_stiffness(no_knee)
    no_toe = replace(addbio_trial, markers=Markers(m.time, {k: v for k, v in m.positions.items() if k != "L_toe"},
                                                   m.rate_hz))  # fmt: skip
    with pytest.raises(MissingDataError, match="LTOE.*shank_com='shank'"):
        recording_stiffness(no_toe)
    shank_only = recording_stiffness(addbio_trial, shank_com="shank")  # shank CoM without the foot
    assert "toe_left" not in shank_only.signals.markers_used and min(shank_only.fit_r2.values()) >= 0.95
    with pytest.raises(MissingDataError, match="per-foot vertical GRF"):
        recording_stiffness(replace(addbio_trial, plates=()))


def test_metatarsal_heads_stand_for_a_missing_toe_marker(addbio_trial, addbio):
    # the WBDS marker set has R.MT1/R.MT5 and no toe marker: their midpoint is the foot's distal point. Heads placed
    # 3 cm either side of the real toe marker give exactly the toe's height, so exactly the same stiffness.
    m = addbio_trial.markers
    pos = {k: v for k, v in m.positions.items() if k not in ("r_toe", "L_toe", "r_5meta", "L_5meta")}
    for side, toe in (("R", "r_toe"), ("L", "L_toe")):
        pos[f"{side}.MT1"], pos[f"{side}.MT5"] = m.positions[toe] + [0, 0.03, 0], m.positions[toe] - [0, 0.03, 0]
    heads = recording_stiffness(replace(addbio_trial, markers=Markers(m.time, pos, m.rate_hz)))
    used = heads.signals.markers_used
    assert (used["toe_right"], used["toe_mt5_right"]) == ("R.MT1", "R.MT5")
    assert any("midpoint of the metatarsal heads L.MT1 and L.MT5" in n for n in heads.notes)
    np.testing.assert_allclose(heads.signals.signals["shank_left"], addbio.signals.signals["shank_left"], atol=1e-12)
    for side in ("left", "right"):
        np.testing.assert_allclose(heads.profile.stiffness("knee", side).filled(np.nan),
                                   addbio.profile.stiffness("knee", side).filled(np.nan), rtol=1e-9, atol=1e-6)
    one_head = {k: v for k, v in pos.items() if k != "L.MT5"}
    with pytest.raises(MissingDataError, match=r"LTOE \(or LMT1\+LMT5\)"):
        recording_stiffness(replace(addbio_trial, markers=Markers(m.time, one_head, m.rate_hz)))


# --- CLI ---------------------------------------------------------------------------------------------------------


def test_cli_recording_json_and_out(tmp_path, capsys):
    path = shared_data("addbio_subject4", "walking4.trc")
    code = main(["stiffness", str(path), "--mass", str(ADDBIO_MASS_KG), "--json", "--out", str(tmp_path)])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    for joint in ("knee", "hip"):
        assert set(doc[f"{joint}_stiffness_n_per_m"]) == {"left", "right"}
        assert set(doc[f"{joint}_stiffness_n_per_m"]["right"]) == {
            "median", "loading_response", "mid_stance", "terminal_stance", "swing"}  # fmt: skip
    assert set(doc["pole_locations_cycle_fraction"]) == {"knee_left", "knee_right", "hip_left", "hip_right"}
    assert doc["pelvis_error_pp"]["universal"] == pytest.approx(0.454, abs=5e-3)
    assert doc["pelvis_error_pp"]["subject"] == pytest.approx(0.223, abs=5e-3)
    assert set(doc["pelvis_error_paper"]) == {"universal", "subject", "measured_average"}
    assert set(doc["fit_r2"]) == set(SIGNALS) and min(doc["fit_r2"].values()) >= 0.95
    assert len(doc["harmonics"]["left"]["vgrf"]["amplitudes"]) == 6
    assert any("filled from the other foot" in n for n in doc["notes"])
    names = {p.name for p in tmp_path.iterdir()}
    assert {"walking4_stiffness_profile.csv", "walking4_harmonics.csv", "walking4_knee_stiffness.png",
            "walking4_hip_stiffness.png", "walking4_harmonic_fits.png", "walking4_pelvis_strides.png"} <= names
    import pandas as pd

    h = pd.read_csv(tmp_path / "walking4_harmonics.csv")
    assert len(h) == 2 * 6 * 6  # legs × signals × harmonics


def test_cli_recording_errors(capsys):
    path = shared_data("addbio_subject4", "walking4.trc")
    assert main(["stiffness", str(path), "--mass", "62.6", "--cadence", "108"]) == 2
    assert "--cadence is for the universal equations" in capsys.readouterr().err
    assert main(["stiffness", str(path)]) == 2
    assert "--mass" in capsys.readouterr().err
    assert main(["stiffness", str(path), "--mass", "62.6", "--sex", "other"]) == 2
    assert "sex must be" in capsys.readouterr().err
    assert main(["stiffness", "--mass", "70", "--leg-length", "0.9", "--cadence", "108", "--window", "1"]) == 2
    assert "need a recording PATH" in capsys.readouterr().err


# --- issue 15: pelvis error budget, symmetry="measured", what the numbers mean, results and figures ----------------


@pytest.fixture(scope="module")
def addbio_measured(addbio_trial):
    return recording_stiffness(addbio_trial, symmetry="measured")


BUDGET_ROWS = ["harmonic_truncation", "half_cycle_fill", "left_right_symmetry", "body_weight_vs_mean_vgrf",
               "segment_mass_model"]


@pytest.mark.parametrize("name", ["addbio", "bmc", "addbio_measured"])
def test_pelvis_error_budget_rows_add_up_to_the_observed_error(name, request):
    from gaitmodels.models.mass_spring.recording import BUDGET_TOLERANCE

    res = request.getfixturevalue(name)
    bud = res.pelvis_error_budget
    assert [r.assumption for r in bud.rows] == BUDGET_ROWS
    # the two ends are the independently computed validations: the subject model and the measured average
    assert bud.baseline_e_pp == pytest.approx(res.validation["subject"].e_pp, abs=1e-12)
    assert bud.floor_e_pp == pytest.approx(res.validation["measured_average"].e_pp, abs=1e-12)
    assert sum(r.delta_e_pp for r in bud.rows) + bud.floor_e_pp == pytest.approx(bud.baseline_e_pp,
                                                                                 abs=BUDGET_TOLERANCE)
    assert bud.rows[-1].e_pp == bud.floor_e_pp and bud.rows[-1].alone_e_pp == bud.floor_e_pp
    # six harmonics are not what limits the pelvis: 50 change E_pp by less than 0.005
    assert abs(bud.rows[0].delta_e_pp) < 5e-3
    assert bud.to_dataframe().shape == (5, 6)


def test_budget_finds_why_the_subject_pelvis_oscillates_once_per_stride(addbio, bmc):
    # addbio: the left stance no plate saw, filled from the right foot T/2 earlier (eq. 11), costs 0.157 of the
    # 0.223: the double supports differ (0.147 vs 0.115 of the cycle), so the donor's longer unloading adds impulse
    row = {r.assumption: r for r in addbio.pelvis_error_budget.rows}
    assert addbio.pelvis_error_budget.largest.assumption == "half_cycle_fill"
    assert row["half_cycle_fill"].delta_e_pp == pytest.approx(0.157, abs=5e-3)
    assert row["half_cycle_fill"].alone_e_pp == pytest.approx(0.065, abs=5e-3)
    from gaitmodels.models.mass_spring.recording import left_right_asymmetry

    asym = left_right_asymmetry(addbio)
    assert asym["double_support_cycle_fraction"]["after_left_heel_strike"] == pytest.approx(0.147, abs=2e-3)
    assert asym["double_support_cycle_fraction"]["after_right_heel_strike"] == pytest.approx(0.115, abs=2e-3)
    # bmc walk1: the right forefoot runs past plate 4's edge in the last stance (tests/test_other_labs_plausibility.py);
    # with that truncated force left out (filled from the right foot's other stride) the two steps' VGRF agree
    # (1.064 vs 1.052 BW mean; 0.995 with it) and ΣF's first harmonic is 2.6 N against the 3.9 N the measured pelvis
    # and segments need (31.5 N with it): no once-per-stride pelvis oscillation is left to warn about
    b = {r.assumption: r for r in bmc.pelvis_error_budget.rows}
    assert bmc.pelvis_error_budget.largest.assumption == "segment_mass_model"
    assert ", 1.052 body weights" in b["body_weight_vs_mean_vgrf"].detail
    assert "2.6 N against 3.9 N" in b["segment_mass_model"].detail
    bmc_asym = left_right_asymmetry(bmc)
    assert abs(bmc_asym["step_mean_vgrf_bw"]["left_step"] - bmc_asym["step_mean_vgrf_bw"]["right_step"]) < 0.02
    assert "would give E_pp 0.071" in b["left_right_symmetry"].detail
    assert not any(n.startswith("WARNING: the subject's own signals predict the pelvis worse") for n in bmc.notes)
    assert any("plate 4" in n and "partly left the plate" in n for n in bmc.notes)


def test_measured_symmetry_meets_the_target_on_addbio_and_leaves_paper_unchanged(addbio, addbio_measured, bmc):
    assert addbio.symmetry == "paper" and addbio.validation["subject"].e_pp == pytest.approx(0.223, abs=5e-3)
    assert addbio_measured.validation["subject"].e_pp == pytest.approx(0.065, abs=5e-3)
    assert addbio_measured.validation["subject"].e_pp <= 0.10
    assert addbio_measured.validation["universal"].e_pp == addbio.validation["universal"].e_pp
    assert any("124/1000 samples of a stance no plate saw taken from the same foot one stride away" in n
               for n in addbio_measured.notes)
    assert not any("oscillates once per stride" in n for n in addbio_measured.notes)
    # the fill is the left foot's own force one stride later: it ends at the left toe-off of the trial's events
    s = addbio_measured.signals.cycle_fraction
    vl = addbio_measured.profile.vgrf_left_n
    lto = addbio_measured.signals.event_fractions["left_toe_off"]
    assert vl[(s > lto + 0.01) & (s < 0.95)].max() < 20.0  # swing: no force
    assert vl[(s > 0.52) & (s < lto - 0.03)].min() > 100.0  # the filled pre-swing carries load
    assert np.mean(vl) / (ADDBIO_MASS_KG * 9.81) == pytest.approx(0.488, abs=5e-3)
    assert addbio.vgrf_mean_bw["left"] == pytest.approx(0.502, abs=5e-3)  # paper's fill: the donor's longer unload


def test_measured_symmetry_array_level_refuses_what_it_would_have_to_guess():
    from gaitmodels.errors import InvalidParameterError
    from gaitmodels.models.mass_spring import subject_stiffness_profile, universal_stiffness_profile

    uni = universal_stiffness_profile(70.0, 0.9, 0.9, n_points=200)
    vl = uni.vgrf_left_n.copy()
    vl[10:20] = np.nan
    kw = {"thigh_left_z_m": uni.thigh_left_z_m, "shank_left_z_m": uni.shank_left_z_m, "mass_kg": 70.0,
          "cycle_period_s": 1 / 0.9, "thigh_right_z_m": uni.thigh_right_z_m, "shank_right_z_m": uni.shank_right_z_m,
          "vgrf_right_n": uni.vgrf_right_n}
    with pytest.raises(MissingDataError, match=r"vgrf_left: 10/200 samples NaN.*symmetry='paper'"):
        subject_stiffness_profile(vgrf_left_n=vl, symmetry="measured", **kw)
    ok = subject_stiffness_profile(vgrf_left_n=uni.vgrf_left_n, symmetry="measured", **kw)
    assert ok.options.symmetry == "measured"
    np.testing.assert_allclose(ok.pelvis_z_m, uni.pelvis_z_m, atol=1e-9)  # same physics when nothing is missing
    with pytest.raises(InvalidParameterError, match="symmetry must be 'paper'"):
        subject_stiffness_profile(vgrf_left_n=vl, symmetry="mirror", **kw)


def test_results_to_dict_dataframe_and_figures(addbio_measured):
    from matplotlib.figure import Figure

    from gaitmodels.report.stiffness_figures import recording_figures, stiffness_figure

    doc = addbio_measured.to_dict()
    text = json.dumps(doc, allow_nan=True)  # plain JSON types only
    assert json.loads(text)["pelvis_error_budget"]["largest"] == "segment_mass_model"
    assert doc["symmetry"] == "measured" and "k < 0" in doc["stiffness_meaning"]
    assert set(doc["negative_fraction"]) == {"knee_left", "knee_right", "hip_left", "hip_right"}
    json.dumps(addbio_measured.profile.to_dict(), allow_nan=True)
    df = addbio_measured.to_dataframe()
    assert {"gait_cycle_pct", "knee_left_n_per_m", "universal_knee_left_n_per_m", "vgrf_left_n",
            "universal_pelvis_z_m"} <= set(df.columns)
    assert df["gait_cycle_pct"].iloc[-1] == pytest.approx(99.9)
    figs = recording_figures(addbio_measured)
    assert set(figs) == {"knee_stiffness", "hip_stiffness", "pelvis", "harmonic_fits", "pelvis_strides"}
    assert all(isinstance(f, Figure) for f in figs.values())
    knee = figs["knee_stiffness"].axes
    assert "subject" in knee[0].get_title() and "trial's own events" in knee[0].get_title()
    assert "%" in knee[2].get_xlabel()
    # the shading starts at the trial's own right toe-off (14.7 %), not Perry's 12 %
    spans = [p.get_x() + p.get_width() for p in knee[0].patches]
    assert any(abs(x - 100 * addbio_measured.signals.event_fractions["right_toe_off"]) < 1e-6 for x in spans)
    uni = stiffness_figure(addbio_measured.universal, "hip")
    assert "universal" in uni.axes[0].get_title()


def test_cli_symmetry_measured_json_budget(capsys):
    path = shared_data("addbio_subject4", "walking4.trc")
    assert main(["stiffness", str(path), "--mass", str(ADDBIO_MASS_KG), "--symmetry", "measured", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["symmetry"] == "measured"
    assert doc["pelvis_error_pp"]["subject"] == pytest.approx(0.065, abs=5e-3)
    bud = doc["pelvis_error_budget"]
    assert [r["assumption"] for r in bud["rows"]] == BUDGET_ROWS
    assert bud["sum_of_rows_plus_floor"] == pytest.approx(bud["baseline_e_pp"], abs=bud["tolerance"])
    lft, rgt = (doc["hip_stiffness_n_per_m"][side]["median"] for side in ("left", "right"))
    assert doc["left_right_asymmetry"]["hip_median_n_per_m"]["symmetry_index"] == pytest.approx(
        2 * (lft - rgt) / (abs(lft) + abs(rgt)))
    assert main(["stiffness", str(path), "--mass", "62.6", "--symmetry", "mirror"]) == 2
    assert "symmetry must be 'paper'" in capsys.readouterr().err
    assert main(["stiffness", "--mass", "70", "--leg-length", "0.9", "--cadence", "108", "--symmetry",
                 "measured"]) == 2
    assert "needs a recording PATH" in capsys.readouterr().err


def test_stiffness_results_follow_the_result_protocol(addbio_measured):
    from matplotlib.figure import Figure

    from gaitmodels._result import Result
    from gaitmodels.errors import InvalidParameterError

    for res in (addbio_measured, addbio_measured.profile, addbio_measured.universal):
        assert isinstance(res, Result)
        assert len(repr(res)) < 1000
        json.dumps(res.to_dict(), allow_nan=False)  # strict JSON: NaN became None
    fig = addbio_measured.plot(kind="hip")
    assert isinstance(fig, Figure) and "hip" in fig.axes[0].get_title() and "subject" in fig.axes[0].get_title()
    assert "pelvis" in addbio_measured.universal.plot(kind="pelvis").axes[0].get_title().lower()
    strides = addbio_measured.plot(kind="pelvis_strides").axes[0]
    assert len(strides.lines) == 3  # measured, universal, subject
    with pytest.raises(InvalidParameterError, match="kind must be one of"):
        addbio_measured.profile.plot(kind="harmonic_fits")


def test_study_option_symmetry_measured_and_two_leg_cohort_table(addbio_trial, addbio_measured):
    import pandas as pd

    from gaitmodels.errors import InvalidParameterError
    from gaitmodels.study import statistics as st
    from gaitmodels.study.analyses import resolve_options, subject_harmonics, subject_stiffness_analysis

    with pytest.raises(InvalidParameterError, match="symmetry must be 'paper'"):
        resolve_options("stiffness-subject", {"symmetry": "mirror"})
    out = subject_stiffness_analysis(addbio_trial, resolve_options("stiffness-subject", {"symmetry": "measured"}))
    assert out["e_pp_subject"] == pytest.approx(addbio_measured.validation["subject"].e_pp, rel=1e-12)
    assert out["budget_half_cycle_fill_delta_e_pp"] == 0.0  # measured: nothing left to remove there
    table = subject_harmonics(out["arrays"])
    assert {"thigh", "thigh:right"} <= set(table)
    np.testing.assert_allclose(table["vgrf:right"].amplitudes, addbio_measured.table("right")["vgrf"].amplitudes)
    trials = pd.DataFrame({"subject_id": ["A"], "speed_label": ["T05"]})
    cohort = st.stiffness_cohort_table(trials, [table])
    right = cohort[(cohort.leg == "right") & (cohort.speed_label == st.ALL_TRIALS)].set_index(["signal", "harmonic"])
    np.testing.assert_allclose(right.loc["shank"].amplitude, addbio_measured.table("right")["shank"].amplitudes)
    # a paper-mode task stores the left leg only: its cohort table has no right rows
    paper = {k: v for k, v in table.items() if ":" not in k}
    assert set(st.stiffness_cohort_table(trials, [paper]).leg) == {"left"}
