"""Zhao, Cao & Liao 2023 multi-mass-spring model: golden values of SPEC_NOTES §1.2–1.4 and the issue-4 checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError, MissingDataError
from gaitmodels.gait.fourier import FourierSeries
from gaitmodels.models.mass_spring import (
    cohort_coefficients,
    cohort_table,
    contralateral,
    cycle_grid,
    harmonic_coefficients,
    knee_stiffness,
    paper_eq4_literal,
    pelvis_errors,
    pelvis_validation,
    segment_masses,
    stride_frequency_from_cadence,
    subject_stiffness_profile,
    universal_displacement,
    universal_stiffness_profile,
    universal_vgrf,
)
from gaitmodels.models.mass_spring.table1 import TABLE1

L, F, M = 0.9, 0.9, 70.0
IDX = [0, 100, 250, 400, 500, 600, 750, 900]  # t/T = 0, .1, .25, .4, .5, .6, .75, .9 on the 1000-point grid


@pytest.fixture(scope="module")
def zup():
    return universal_stiffness_profile(M, L, F)


# --- segment masses (SPEC_NOTES §1.2) ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("sex", "hat", "thigh", "shank"), [("male", 42.196, 9.912, 3.990), ("female", 40.768, 10.346, 4.270)]
)
def test_segment_masses_70kg(sex, hat, thigh, shank):
    m = segment_masses(M, sex)
    assert (m.hat_kg, m.thigh_kg, m.shank_kg) == pytest.approx((hat, thigh, shank), abs=5e-4)
    assert m.hat_kg + 2 * m.thigh_kg + 2 * m.shank_kg == pytest.approx(M, rel=1e-15)
    assert m.hat_kg / M == pytest.approx({"male": 0.6028, "female": 0.5824}[sex], abs=1e-12)


def test_segment_masses_broadcast():
    m = segment_masses(np.array([50.0, 70.0, 90.0]))
    np.testing.assert_allclose(m.hat_kg + 2 * m.thigh_kg + 2 * m.shank_kg, [50, 70, 90], rtol=1e-15)


# --- universal equations (SPEC_NOTES §1.1, §1.3) -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("signal", "lo", "hi"),
    [
        ("pelvis", -0.02247, 0.01713),
        ("thigh", -0.02517, 0.02887),
        ("knee", -0.03175, 0.03636),
        ("shank", -0.01975, 0.05642),
        ("ankle", -0.04405, 0.12299),
    ],
)
def test_signal_ranges(signal, lo, hi):
    y = universal_displacement(signal, L, F, cycle_grid(20000))
    assert y.min() == pytest.approx(lo, abs=1e-5)
    assert y.max() == pytest.approx(hi, abs=1e-5)
    assert abs(y.mean()) < 1e-15


def test_peak_accelerations():
    s = cycle_grid(20000)
    peaks = [np.abs(universal_displacement(k, L, F, s, deriv=2)).max() for k in ("shank", "thigh", "pelvis")]
    assert peaks == pytest.approx([9.62, 4.18, 2.27], abs=0.005)


def test_contralateral_is_half_cycle_shift_and_printed_eq9_is_ipsilateral():
    s = cycle_grid(400)
    for k in ("thigh", "shank", "vgrf"):
        left = TABLE1[k].unit_series()
        np.testing.assert_allclose(contralateral(left)(s), left(s - 0.5), atol=1e-15)
    # printed eq. 9: odd harmonics + (i−1)π (an even multiple of π) → the same limb
    amp, ph = TABLE1["thigh"].amplitudes, TABLE1["thigh"].phases
    n = np.arange(1, amp.size + 1)
    printed = FourierSeries.from_amplitudes_phases(amp, ph + np.where(n % 2 == 1, (n - 1) * np.pi, 0.0), 1.0)
    np.testing.assert_allclose(printed(s), TABLE1["thigh"].unit_series()(s), atol=1e-15)


def test_vgrf_offset_and_options():
    s = cycle_grid(20000)
    bw = M * G
    printed = universal_vgrf(M, s, offset_bw=0.0) / bw
    assert abs(printed.mean()) < 1e-12 and printed.min() == pytest.approx(-0.5725, abs=1e-4)
    f = universal_vgrf(M, s) / bw
    assert f.max() == pytest.approx(1.0743, abs=1e-4) and s[np.argmax(f)] == pytest.approx(0.704, abs=1e-3)
    total = f + universal_vgrf(M, s, side="right") / bw
    assert total.mean() == pytest.approx(1.0, abs=1e-12)  # momentum balance with A0 = 0.5 per foot
    assert (total.min(), total.max()) == pytest.approx((0.7467, 1.1868), abs=1e-4)
    assert (universal_vgrf(M, s, negative="clip") / bw).mean() == pytest.approx(0.5069, abs=1e-4)
    masked = universal_vgrf(M, s, negative="stance_mask") / bw
    assert masked.mean() == pytest.approx(0.4800, abs=1e-4)
    on = s[masked > 0]
    assert (on[on > 0.5].min() == pytest.approx(0.5675, abs=2e-4)
            and on[on < 0.5].max() == pytest.approx(0.1693, abs=2e-4))
    # vgrf_phase_offset advances the VGRF: F_used(t/T) = F_table(t/T + offset)
    np.testing.assert_allclose(universal_vgrf(M, s, phase_offset=0.25), np.roll(universal_vgrf(M, s), -5000))


# --- knee stiffness tables (SPEC_NOTES §1.3) -----------------------------------------------------------------------

KNEE_P = [-6041.8, 1540.4, -9566.6, -65362.8, -31233.5, -11392.0, 344340.2, 83087.7]
KNEE_A = [-12472.1, -5168.3, -1087.5, 16599.5, -2789.5, 8190.4, 757453.4, 170754.6]
KNEE_Z = [12804.6, 6437.1, 2088.3, -18183.4, 2603.8, -7869.6, -782149.6, -157072.5]


def test_knee_paper_literal_p_and_a():
    p = universal_stiffness_profile(M, L, F, paper_literal=True)
    np.testing.assert_allclose(p.knee_left_n_per_m.data[IDX], KNEE_P, atol=0.06)
    a = universal_stiffness_profile(M, L, F, paper_literal=True, vgrf_offset_bw=0.5)
    np.testing.assert_allclose(a.knee_left_n_per_m.data[IDX], KNEE_A, atol=0.06)
    assert a.knee_right_n_per_m.data[0] == pytest.approx(-2789.5, abs=0.06)  # k_rk(0) = k_lk(T/2)


def test_knee_zup_and_right_limb_shift(zup):
    np.testing.assert_allclose(zup.knee_left_n_per_m.data[IDX], KNEE_Z, atol=0.06)
    for j in ("knee", "hip"):
        np.testing.assert_allclose(zup.stiffness(j, "right").data, np.roll(zup.stiffness(j, "left").data, 500))
    np.testing.assert_allclose(zup.thigh_right_z_m, np.roll(zup.thigh_left_z_m, 500), atol=1e-15)


def test_knee_stiffness_function_is_eq3_in_model_coordinates(zup):
    s = zup.cycle_fraction
    acc = universal_displacement("shank", L, F, s, deriv=2)
    k = knee_stiffness(zup.masses.shank_kg, -zup.thigh_left_z_m, -zup.shank_left_z_m, -acc, zup.vgrf_left_n)
    np.testing.assert_allclose(k[IDX], KNEE_Z, atol=0.06)


def test_hip_table_zup_newton(zup):
    hip_l = [-19723.4, -14890.6, -5252.9, -5264.8]
    hip_r = [445503.3, -4046.0, -801674.0, -238632.6]
    np.testing.assert_allclose(zup.hip_left_n_per_m.data[IDX[:4]], hip_l, atol=0.06)
    np.testing.assert_allclose(zup.hip_right_n_per_m.data[IDX[:4]], hip_r, atol=0.06)
    np.testing.assert_allclose(zup.pelvis_z_m[IDX[:4]], [0.003238, 0.016591, -0.003282, -0.012810], atol=1e-6)


def test_paper_sign_newton_variant():
    a = universal_stiffness_profile(M, L, F, paper_literal=True, vgrf_offset_bw=0.5, pelvis_method="newton")
    np.testing.assert_allclose(a.hip_left_n_per_m.data[IDX[:4]], [21603.8, -6126.2, 5905.8, -53.6], atol=0.06)
    assert np.ptp(a.pelvis_z_m) == pytest.approx(0.05381, abs=1e-5)


# --- poles -----------------------------------------------------------------------------------------------------


def test_pole_locations_and_masks(zup):
    np.testing.assert_allclose(zup.pole_locations_cycle_fraction["knee_left"], [0.1603, 0.9115], atol=1e-4)
    np.testing.assert_allclose(zup.pole_locations_cycle_fraction["knee_right"], [0.4115, 0.6603], atol=1e-4)
    k = zup.knee_left_n_per_m
    for pole in (0.1603, 0.9115):  # both samples bracketing each pole are masked
        i = int(pole * 1000)
        assert k.mask[i] and k.mask[i + 1]
    assert not k.mask[IDX[:6]].any()
    # paper-literal form has the same denominators (up to sign) → same poles whatever F is
    p = universal_stiffness_profile(M, L, F, paper_literal=True)
    np.testing.assert_allclose(p.pole_locations_cycle_fraction["knee_left"], [0.1603, 0.9115], atol=1e-4)
    # near the pole the unmasked magnitude grows without bound
    assert np.abs(k.data[~k.mask]).max() > 1e5


# --- pelvis: Newton harmonics, consistency, printed eq. 4 ---------------------------------------------------------


def test_newton_pelvis_harmonics(zup):
    h = harmonic_coefficients(zup.pelvis_z_m, L, n_harmonics=6)
    amp, ph = h.amplitudes * L, h.phases
    assert amp[[0, 2, 4]] == pytest.approx([0, 0, 0], abs=1e-12)  # odd harmonics cancel between the legs
    assert amp[[1, 3, 5]] == pytest.approx([0.01524, 0.00089, 0.00085], abs=5e-6)
    assert ph[[1, 3, 5]] == pytest.approx([0.268, -0.025, -1.992], abs=1e-3)
    assert np.ptp(zup.pelvis_z_m) == pytest.approx(0.0322, abs=1e-4)
    assert abs(zup.net_force_mean_n) < 1e-9


def test_newton_pelvis_satisfies_whole_body_law(zup):
    """m z̈ = ΣF − Mg − m_t Σz̈_t − m_s Σz̈_s (z-up), checked with a spectral second derivative of the result."""
    m = zup.masses
    zdd_p = harmonic_coefficients(zup.pelvis_z_m, 1.0, n_harmonics=8).unit_series()(zup.cycle_fraction, 2) * F**2
    s = zup.cycle_fraction
    acc = {k: universal_displacement(k.split("_")[0], L, F, s, side=k.split("_")[1], deriv=2)
           for k in ("thigh_left", "thigh_right", "shank_left", "shank_right")}  # fmt: skip
    rhs = (zup.vgrf_left_n + zup.vgrf_right_n - m.total_kg * G - m.thigh_kg * (acc["thigh_left"] + acc["thigh_right"])
           - m.shank_kg * (acc["shank_left"] + acc["shank_right"]))  # fmt: skip
    np.testing.assert_allclose(m.hat_kg * zdd_p, rhs, atol=1e-8)


def test_printed_eq4_returns_a_thigh_displacement(zup):
    s = zup.cycle_fraction
    x = {k: getattr(zup, f"{k}_z_m") for k in ("thigh_left", "thigh_right", "shank_left", "shank_right")}
    acc = {k: universal_displacement(k.split("_")[0], L, F, s, side=k.split("_")[1], deriv=2) for k in x}
    args = (
        zup.masses.thigh_kg, (x["thigh_left"], x["thigh_right"]), (x["shank_left"], x["shank_right"]),
        (acc["thigh_left"], acc["thigh_right"]),
    )  # fmt: skip
    lit = universal_stiffness_profile(M, L, F, paper_literal=True)  # y used as x, A0 = 0
    knees = (lit.knee_left_n_per_m.data, lit.knee_right_n_per_m.data)
    ok = np.isfinite(knees[0]) & np.isfinite(knees[1])
    rp, rm = paper_eq4_literal(*args, knees, printed_typo=False)
    roots = np.sort(np.stack([rp, rm]), axis=0)[:, ok]
    thighs = np.sort(np.stack([x["thigh_left"], x["thigh_right"]]), axis=0)[:, ok]
    np.testing.assert_allclose(roots, thighs, atol=1e-9)  # typo fixed: exactly x_lt and x_rt
    rp, rm = paper_eq4_literal(*args, knees, printed_typo=True)  # as printed: near them (t/T = 0)
    assert (rp[0], rm[0]) == pytest.approx((-0.023982, 0.002249), abs=1e-6)
    assert (x["thigh_left"][0], x["thigh_right"][0]) == pytest.approx((-0.024699, 0.002967), abs=1e-6)


def test_paper_literal_hip_statistics():
    p = universal_stiffness_profile(M, L, F, paper_literal=True, n_points=2000)
    assert p.options.pelvis_method == "paper_eq4_literal" and p.options.vgrf_offset_bw == 0.0
    k = np.abs(p.hip_left_n_per_m.data)
    k = np.sort(k[np.isfinite(k)])
    assert np.median(k) == pytest.approx(3.35e4, rel=5e-3)
    assert k[int(0.9 * k.size)] == pytest.approx(5.78e5, rel=5e-3)
    # complex roots at t/T ≈ 0.7–0.9 are NaN and masked, not hidden
    for i in (1400, 1600, 1800):
        assert np.isnan(p.hip_left_n_per_m.data[i]) and p.hip_left_n_per_m.mask[i]


# --- validation metrics (SPEC_NOTES §1.4.4) -----------------------------------------------------------------------


def test_pelvis_errors_golden(zup):
    e = pelvis_validation(zup)
    assert e.n_samples == 350 and e.n_excluded_paper == 0
    assert (e.e_pp, e.rmse_pp, e.e_paper) == pytest.approx((0.207, 0.240, 0.655), abs=5e-4)


def test_pelvis_error_properties():
    t = np.linspace(0, 3.5, 351)[1:]
    x = 0.02 * np.sin(2 * np.pi * 0.9 * t) + 0.001
    assert pelvis_errors(x, 0.9 * x).e_paper == pytest.approx(0.1)
    e = pelvis_errors(x, x + 0.001)
    assert e.e_pp == pytest.approx(0.001 / np.ptp(x)) and e.rmse_pp == pytest.approx(e.e_pp)
    guarded = pelvis_errors(np.array([0.01, 1e-6, -0.01]), np.zeros(3))
    assert guarded.n_excluded_paper == 1 and guarded.e_paper == pytest.approx(1.0)


# --- summaries, dataframe, batch ---------------------------------------------------------------------------------


def test_summary_uses_perry_windows_and_symmetry(zup):
    summ = zup.summary()
    s = zup.cycle_fraction
    k = zup.knee_left_n_per_m
    sel = (s >= 0.12) & (s < 0.31) & ~k.mask
    assert summ["knee"]["left"].mid_stance == pytest.approx(np.median(k.data[sel]))
    for j in ("knee", "hip"):  # right leg's phases start half a cycle later → identical summaries
        for name in ("median", "loading_response", "mid_stance", "terminal_stance", "swing"):
            assert getattr(summ[j]["right"], name) == pytest.approx(getattr(summ[j]["left"], name))


def test_dataframe(zup):
    df = zup.to_dataframe()
    assert len(df) == 1000 and df["time_s"].iloc[-1] == pytest.approx(0.999 / F)
    assert df["knee_left_n_per_m"].isna().sum() == df["knee_left_masked"].sum() > 0


def test_batch_broadcasting_matches_single():
    masses = np.array([60.0, 70.0, 85.0])
    legs = np.array([0.8, 0.9, 1.0])
    freqs = np.array([0.8, 0.9, 1.0])
    batch = universal_stiffness_profile(masses, legs, freqs, n_points=200)
    assert batch.knee_left_n_per_m.shape == (3, 200)
    for i in range(3):
        one = universal_stiffness_profile(masses[i], legs[i], freqs[i], n_points=200)
        np.testing.assert_allclose(batch.hip_right_n_per_m.data[i], one.hip_right_n_per_m.data, rtol=1e-12)
        np.testing.assert_array_equal(batch.knee_left_n_per_m.mask[i], one.knee_left_n_per_m.mask)
    med = batch.summary()["knee"]["left"].median
    assert np.shape(med) == (3,)


# --- subject path, harmonics and cohort table ----------------------------------------------------------------------


def test_subject_path_reproduces_universal(zup):
    """Feeding the universal signals as a 'subject' (right limb and right force missing) recovers the profile."""
    T = 1 / F
    sub = subject_stiffness_profile(
        thigh_left_z_m=zup.thigh_left_z_m + 0.45, shank_left_z_m=zup.shank_left_z_m + 0.25,
        vgrf_left_n=zup.vgrf_left_n, mass_kg=M, cycle_period_s=T, pelvis_z_m=zup.reference_pelvis_z_m,
    )  # fmt: skip
    np.testing.assert_allclose(sub.knee_left_n_per_m.data, zup.knee_left_n_per_m.data, rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(sub.hip_right_n_per_m.data, zup.hip_right_n_per_m.data, rtol=1e-6, atol=1e-4)
    assert any("eq. 9" in n for n in sub.notes) and any("eq. 11" in n for n in sub.notes)
    assert sub.fit_r2["thigh_left"] == pytest.approx(1.0)
    assert pelvis_validation(sub).e_pp == pytest.approx(0.207, abs=5e-4)


def test_subject_partial_force_filled_by_symmetry(zup):
    right = zup.vgrf_right_n.copy()
    right[100:300] = np.nan
    sub = subject_stiffness_profile(
        thigh_left_z_m=zup.thigh_left_z_m, shank_left_z_m=zup.shank_left_z_m, vgrf_left_n=zup.vgrf_left_n,
        vgrf_right_n=right, mass_kg=M, cycle_period_s=1 / F,
    )  # fmt: skip
    np.testing.assert_allclose(sub.vgrf_right_n, zup.vgrf_right_n, atol=1e-9)
    assert any("200/1000" in n for n in sub.notes)


def test_harmonics_and_cohort_table_recover_table1():
    s = cycle_grid(256)
    subjects = []
    for leg, mass, dphi in ((0.85, 60.0, 0.05), (0.95, 80.0, -0.05)):
        thigh = leg * TABLE1["thigh"].unit_series()(s)
        f = mass * G * (0.5 + TABLE1["vgrf"].unit_series()(s + dphi / (2 * np.pi)))
        subjects.append({
            "thigh": harmonic_coefficients(thigh, leg, n_harmonics=4),
            "vgrf": harmonic_coefficients(f, mass * G, scale="body_weight", n_harmonics=6),
        })  # fmt: skip
    h = subjects[0]["thigh"]
    np.testing.assert_allclose(h.amplitudes[:3], TABLE1["thigh"].amplitudes, atol=1e-12)
    np.testing.assert_allclose(h.phases[:3], TABLE1["thigh"].phases, atol=1e-12)
    table = cohort_table(subjects)
    np.testing.assert_allclose(table["thigh"].amplitudes[:3], TABLE1["thigh"].amplitudes, atol=1e-12)
    # phases ±π wrap (VGRF φ2 = 3.18 > π): atan2 + circular mean recover them modulo 2π
    d = np.angle(np.exp(1j * (table["vgrf"].phases - TABLE1["vgrf"].phases)))
    np.testing.assert_allclose(d, 0, atol=1e-9)
    cplx = cohort_coefficients([sub["vgrf"] for sub in subjects], method="complex")
    np.testing.assert_allclose(cplx.amplitudes[0], 0.58 * np.cos(0.05), rtol=1e-9)  # phase scatter shrinks amplitude
    # a cohort table plugs into the universal equations
    p = universal_stiffness_profile(M, L, F, table={**TABLE1, **table}, n_points=200)
    assert np.isfinite(p.knee_left_n_per_m.data).all()


# --- bad input ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"mass_kg": 0.0}, "mass_kg"),
        ({"mass_kg": -5.0}, "mass_kg"),
        ({"leg_length_m": 0.4}, "leg_length_m"),
        ({"leg_length_m": 1.4}, "leg_length_m"),
        ({"stride_frequency_hz": 2.0}, "stride_frequency_hz"),
        ({"sex": "other"}, "sex"),
        ({"pelvis_method": "quadratic"}, "pelvis_method"),
        ({"vgrf_negative": "drop"}, "vgrf_negative"),
    ],
)
def test_bad_inputs(kwargs, field):
    args = {"mass_kg": M, "leg_length_m": L, "stride_frequency_hz": F} | kwargs
    with pytest.raises(InvalidParameterError, match=field):
        universal_stiffness_profile(**args)


def test_cadence_conversion_and_range():
    assert stride_frequency_from_cadence(108.0) == pytest.approx(0.9)
    for bad in (39.0, 201.0, float("nan")):
        with pytest.raises(InvalidParameterError, match="cadence_steps_per_min"):
            stride_frequency_from_cadence(bad)


def test_subject_missing_force():
    z = np.zeros(100)
    with pytest.raises(MissingDataError, match="vertical GRF"):
        subject_stiffness_profile(thigh_left_z_m=z, shank_left_z_m=z, vgrf_left_n=None, mass_kg=M, cycle_period_s=1.0)


# --- CLI ---------------------------------------------------------------------------------------------------------


def test_cli_json(capsys):
    from gaitmodels.cli import main

    assert main(["stiffness", "--mass", "70", "--leg-length", "0.9", "--cadence", "108", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["knee_stiffness_n_per_m"]) == {"left", "right"}
    assert set(doc["hip_stiffness_n_per_m"]["left"]) == {
        "median", "loading_response", "mid_stance", "terminal_stance", "swing"}  # fmt: skip
    np.testing.assert_allclose(doc["pole_locations_cycle_fraction"]["knee_left"], [0.1603, 0.9115], atol=1e-4)
    assert doc["pelvis_error_pp"] == pytest.approx(0.207, abs=5e-4)
    assert doc["pelvis_error_paper"] == pytest.approx(0.655, abs=5e-4)


def test_cli_out_and_errors(tmp_path, capsys):
    from gaitmodels.cli import main

    code = main(["stiffness", "--mass", "70", "--leg-length", "0.9", "--cadence", "108", "--paper-literal",
                 "--sex", "female", "--out", str(tmp_path)])  # fmt: skip
    assert code == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"stiffness_profile.csv", "universal_knee_stiffness.png", "universal_hip_stiffness.png",
            "universal_pelvis.png"} <= names  # the trial's (here: "universal") name in every figure's file name
    assert main(["stiffness", "--mass", "70", "--leg-length", "0.9", "--cadence", "250"]) == 2
    assert "cadence_steps_per_min" in capsys.readouterr().err
    assert main(["stiffness", "--leg-length", "0.9", "--cadence", "108"]) == 2
    assert "--mass" in capsys.readouterr().err


def test_coefficient_table_csv_round_trip_and_cli_table(tmp_path, capsys):
    import pandas as pd

    from gaitmodels.cli import main
    from gaitmodels.models.mass_spring.table1 import table_from_frame, table_to_frame

    frame = table_to_frame(TABLE1)
    assert len(frame) == 2 + 3 + 3 + 4 + 4 + 6 and set(frame.scale) == {"leg_length", "body_weight"}
    back = table_from_frame(frame)
    for sig, c in TABLE1.items():
        np.testing.assert_array_equal(back[sig].amplitudes, c.amplitudes)
        np.testing.assert_array_equal(back[sig].phases, c.phases)
        assert back[sig].scale == c.scale
    with pytest.raises(InvalidParameterError, match="no rows for signal 'vgrf'"):
        table_from_frame(frame[frame.signal != "vgrf"])
    with pytest.raises(InvalidParameterError, match="'knee' needs harmonics 1…N"):
        table_from_frame(frame.drop(index=frame.index[(frame.signal == "knee") & (frame.harmonic == 2)]))
    with pytest.raises(InvalidParameterError, match="'vgrf' has scale.*body weight"):
        table_from_frame(frame.assign(scale="leg_length"))
    # --table with Table 1 itself gives exactly the default numbers; a changed table changes them
    base = ["stiffness", "--mass", "70", "--leg-length", "0.9", "--cadence", "108", "--json"]
    assert main(base) == 0
    default = json.loads(capsys.readouterr().out)
    csv = tmp_path / "table1.csv"
    frame.to_csv(csv, index=False)
    assert main([*base, "--table", str(csv)]) == 0
    assert json.loads(capsys.readouterr().out) == default
    scaled = frame.assign(amplitude=np.where(frame.signal == "thigh", 1.1 * frame.amplitude, frame.amplitude))
    scaled.to_csv(csv, index=False)
    assert main([*base, "--table", str(csv)]) == 0
    changed = json.loads(capsys.readouterr().out)
    assert changed["knee_stiffness_n_per_m"] != default["knee_stiffness_n_per_m"]
    pd.DataFrame({"signal": ["knee"]}).to_csv(csv, index=False)
    assert main([*base, "--table", str(csv)]) == 2
    err = capsys.readouterr().err
    assert "table1.csv: columns ['harmonic', 'amplitude', 'phase_rad', 'scale'] are missing" in err
