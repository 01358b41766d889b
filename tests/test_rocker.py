"""Roll-factor model of Xiang et al. 2023 (gaitmodels.models.rocker) and the ``rollfactor`` command.

Golden values: SPEC_NOTES §2.2 (f = 0.25 m, L = 0.9 m, ξ = 0.1, g = 9.81) and the paper's Table 1.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitmodels.cli import main
from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError
from gaitmodels.models import rocker as r

F, L = 0.25, 0.9

# ρ, S_l, S_l/f, N_C [1/s], N_C [1/min], V [m/s], V [km/h], Δh eq.12 [cm], Δh arc [cm],
# exact-dynamics N_C [1/min], exact-dynamics V [km/h]
GOLDEN = [
    (1.4, 0.8750, 3.500, 2.0459, 122.75, 1.7901, 6.445, 7.595, 7.839, 133.93, 7.032),
    (1.5, 0.7500, 3.000, 1.8676, 112.06, 1.4007, 5.043, 5.208, 5.313, 129.39, 5.823),
    (1.6, 0.6667, 2.667, 1.6704, 100.23, 1.1136, 4.009, 3.858, 3.911, 125.28, 5.011),
    (1.7, 0.6071, 2.429, 1.4467, 86.80, 0.8783, 3.162, 3.012, 3.042, 121.54, 4.428),
    (1.8, 0.5625, 2.250, 1.1812, 70.87, 0.6644, 2.392, 2.441, 2.460, 118.12, 3.987),
]
DECIMALS = (1, 4, 3, 4, 2, 4, 3, 3, 3, 2, 3)


def _close(value: float, table: float, decimals: int) -> bool:
    return abs(value - table) <= 0.51 * 10.0**-decimals


# --- golden table and the paper's ranges ---------------------------------------------------------------------------


@pytest.mark.parametrize("row", GOLDEN, ids=[f"rho={g[0]}" for g in GOLDEN])
def test_golden_table(row):
    rho = row[0]
    p = r.predict(rho, F, L)
    e = r.predict(rho, F, L, dynamics="exact")
    got = (rho, p.step_length_m, p.step_length_m / F, p.cadence_steps_per_s, p.cadence_steps_per_min, p.speed_m_s,
           3.6 * p.speed_m_s, 100 * p.com_excursion_m, 100 * p.com_excursion_exact_arc_m, e.cadence_steps_per_min,
           3.6 * e.speed_m_s)
    for g, t, d in zip(got, row, DECIMALS):
        assert _close(g, t, d), (g, t)


def test_golden_table_vectorised_matches_scalar():
    rhos = np.array([g[0] for g in GOLDEN])
    p = r.predict(rhos, F, L)
    assert isinstance(p.speed_m_s, np.ndarray) and p.speed_m_s.shape == (5,)
    np.testing.assert_allclose(p.cadence_steps_per_min, [g[4] for g in GOLDEN], atol=0.006)
    np.testing.assert_allclose(p.com_excursion_m * 100, [g[7] for g in GOLDEN], atol=6e-4)


def test_time_constant_and_unit_correction():
    assert r.pendulum_time_constant(L) == pytest.approx(0.30289, abs=5e-6)
    # eq. 9 gives steps per SECOND (≈1.9 steps/s here, a human cadence; as steps/min it would be absurd)
    assert r.cadence_steps_per_s(1.5, L) == pytest.approx(0.8 * np.sqrt(0.5) / np.sqrt(L / 9.81))


def test_paper_reported_ranges():
    np.testing.assert_allclose(r.roll_factor(np.array([2.33, 3.48]) * F, F), [1.7519, 1.4032], atol=5e-5)
    np.testing.assert_allclose(r.roll_factor_from_speed(np.array([3.5, 6.0]) / 3.6, F, L), [1.658, 1.428], atol=5e-4)
    np.testing.assert_allclose(r.roll_factor_from_speed(np.array([3.5, 6.0]) / 3.6, F, L, dynamics="exact"),
                               [1.95, 1.48], atol=5e-3)
    np.testing.assert_allclose(r.roll_factor_from_com_excursion([0.03, 0.08], F, L), [1.70, 1.39], atol=5e-3)
    rho5 = r.roll_factor_from_com_excursion(0.05, F, L)
    assert rho5 == pytest.approx(1.512, abs=5e-4)
    assert 3.6 * r.speed_m_s(rho5, F, L) == pytest.approx(4.90, abs=5e-3)
    assert 60 * r.cadence_steps_per_s(rho5, L) == pytest.approx(110.7, abs=0.05)


def test_gard_and_equivalent_rocker_radius():
    np.testing.assert_allclose(r.gard_roll_factor([0.1, 0.2, 0.3], L), [1.1250, 1.2857, 1.5000], atol=5e-5)
    np.testing.assert_allclose(r.equivalent_rocker_radius([1.4, 1.6, 1.8], L), [0.257, 0.338, 0.400], atol=5e-4)
    # the rocker with radius L f/S_l has Gard roll factor equal to Xiang's ρ
    s = np.array([0.55, 0.7, 0.9])
    np.testing.assert_allclose(r.gard_roll_factor(L * F / s, L), r.roll_factor(s, F), rtol=1e-12)


# --- consistency of the model ------------------------------------------------------------------------------------


def test_model_identities():
    rho = np.linspace(1.05, 1.95, 19)
    s = r.step_length(rho, F)
    np.testing.assert_allclose(r.roll_factor(s, F), rho, rtol=1e-12)  # eq. 2 ∘ eq. 3
    np.testing.assert_allclose(r.com_excursion_m(rho, F, L), s**2 / (8 * rho * L), rtol=1e-12)  # eq. 12 = sagitta
    eq10 = 0.8 * F / np.sqrt(L / 9.81) * rho * np.sqrt(2 - rho) / (rho - 1)
    np.testing.assert_allclose(r.speed_m_s(rho, F, L), eq10, rtol=1e-12)
    arc = r.com_excursion_m(rho, F, L, form="exact_arc", invalid="nan")
    defined = rho >= 1 + F / (2 * L)  # S_l/2 ≤ ρL
    assert np.array_equal(np.isfinite(arc), defined)
    assert np.all(arc[defined] > r.com_excursion_m(rho[defined], F, L))  # the small-angle sagitta is too small


def test_printed_dynamics_is_first_order_expansion_of_exact():
    # √(2 − ρ) vs 1/√ρ: ω² differs by (ρ − 1)² + O((ρ − 1)³)
    for d in (1e-2, 1e-3):
        rho = 1 + d
        w2_p = (r.cadence_steps_per_s(rho, L) / 0.8) ** 2
        w2_e = (r.cadence_steps_per_s(rho, L, dynamics="exact") / 0.8) ** 2
        assert (w2_e - w2_p) * L / 9.81 == pytest.approx(d**2, rel=3 * d)


def test_double_support_fraction_scales_cadence():
    n10 = r.cadence_steps_per_s(1.5, L)
    n20 = r.cadence_steps_per_s(1.5, L, double_support_fraction=0.2)
    assert n20 / n10 == pytest.approx(0.6 / 0.8)


@settings(max_examples=60, deadline=None)
@given(rho=st.floats(1.02, 1.98))
def test_inverse_of_forward_printed(rho):
    assert r.roll_factor_from_speed(r.speed_m_s(rho, F, L), F, L) == pytest.approx(rho, rel=1e-9)
    assert r.roll_factor_from_cadence(60 * r.cadence_steps_per_s(rho, L), L) == pytest.approx(rho, rel=1e-9)
    assert r.roll_factor_from_com_excursion(r.com_excursion_m(rho, F, L), F, L) == pytest.approx(rho, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(rho=st.floats(1.2, 6.0))
def test_inverse_of_forward_exact(rho):
    kw = dict(dynamics="exact")
    assert r.roll_factor_from_speed(r.speed_m_s(rho, F, L, **kw), F, L, **kw) == pytest.approx(rho, rel=1e-9)
    n = 60 * r.cadence_steps_per_s(rho, L, **kw)
    assert r.roll_factor_from_cadence(n, L, **kw) == pytest.approx(rho, rel=1e-9)
    dh = r.com_excursion_m(rho, F, L, form="exact_arc")
    assert r.roll_factor_from_com_excursion(dh, F, L, form="exact_arc") == pytest.approx(rho, rel=1e-8)


def test_inverse_vectorised_and_no_solution():
    v = np.array([0.8, 1.2, 1.6])
    rho = r.roll_factor_from_speed(v, F, L)
    np.testing.assert_allclose(r.speed_m_s(rho, F, L), v, rtol=1e-10)
    ceiling = 60 * 0.8 / np.sqrt(L / 9.81)  # 158.47 steps/min as ρ → 1⁺
    assert ceiling == pytest.approx(158.47, abs=0.01)
    with pytest.raises(InvalidParameterError, match="no roll factor .* cadence"):
        r.roll_factor_from_cadence(170.0, L)
    out = r.roll_factor_from_cadence([100.0, 170.0], L, invalid="nan")
    assert out[0] == pytest.approx(1.6, abs=2e-3) and np.isnan(out[1])
    with pytest.raises(InvalidParameterError, match="speed"):
        r.roll_factor_from_speed(-1.0, F, L)
    with pytest.raises(InvalidParameterError):  # exact arc: Δh cannot exceed (1 + f/2L) L
        r.roll_factor_from_com_excursion(1.2, F, L, form="exact_arc")


# --- guards -------------------------------------------------------------------------------------------------------


def test_guards_raise_or_nan():
    with pytest.raises(InvalidParameterError, match=r"not longer than the foot length 0.25 m"):
        r.roll_factor(0.25, F)
    np.testing.assert_array_equal(np.isnan(r.roll_factor([0.2, 0.25, 0.6], F, invalid="nan")), [True, True, False])
    with pytest.raises(InvalidParameterError, match="must be > 1"):
        r.step_length(1.0, F)
    with pytest.raises(InvalidParameterError, match="dynamics='exact'"):
        r.cadence_steps_per_s(2.0, L)  # ρ = 2: printed frequency is zero, outside 1 < ρ < 2
    assert np.isnan(r.speed_m_s([1.5, 2.5], F, L, invalid="nan")).tolist() == [False, True]
    assert r.speed_m_s(2.5, F, L, dynamics="exact") > 0  # the exact dynamics hold for every ρ > 1
    p = r.predict([1.5, 2.5], F, L, invalid="nan")
    assert np.isnan(p.cadence_steps_per_min[1]) and np.isfinite(p.com_excursion_m[1])
    with pytest.raises(InvalidParameterError, match="ONE double-support"):
        r.cadence_steps_per_s(1.5, L, double_support_fraction=0.5)
    with pytest.raises(InvalidParameterError, match="foot_length_m"):
        r.roll_factor(0.7, 0.0)
    with pytest.raises(InvalidParameterError, match="dynamics must be"):
        r.cadence_steps_per_s(1.5, L, dynamics="linear")
    with pytest.raises(InvalidParameterError, match="0 ≤ r < leg length"):
        r.gard_roll_factor(L, L)
    with pytest.raises(InvalidParameterError, match="exact arc"):
        r.com_excursion_m(1.1, F, L, form="exact_arc")  # S_l = 2.75 m > 2ρL
    assert r.speed_m_s(1.001, F, L) * 3.6 == pytest.approx(2378, rel=1e-3)  # ρ → 1⁺ diverges (SPEC_NOTES §2.2)


def test_prediction_to_dict_is_plain():
    d = r.predict(np.array([1.4, 1.6]), F, L).to_dict()
    assert json.loads(json.dumps(d))["cadence_steps_per_min"][0] == pytest.approx(122.75, abs=0.006)
    assert d["dynamics"] == "printed" and d["double_support_fraction"] == 0.1


# --- walking styles and Table 1 ---------------------------------------------------------------------------------


def test_classification_boundaries():
    ratios = np.array([0.5, 1.0, 1.0 + 1e-9, 1.5, 2.0 - 1e-9, 2.0, 2.0 + 1e-9, 3.5])
    assert r.classify_steps(ratios * F, F).tolist() == [
        "small_broken_steps", "small_broken_steps", "inefficient", "inefficient", "inefficient",
        "inverted_pendulum", "inverted_pendulum", "inverted_pendulum",
    ]
    # equivalent to the paper's ρ bands: inverted pendulum ⇔ 1 < ρ ≤ 2, inefficient ⇔ ρ > 2
    s = np.linspace(0.26, 1.2, 200) * 1.0
    rho = r.roll_factor(s, F)
    style = r.classify_steps(s, F)
    assert np.all((style == "inverted_pendulum") == (rho <= 2.0))
    with pytest.raises(InvalidParameterError, match="NaN"):
        r.classify_steps([0.6, np.nan], F)


def test_style_shares():
    shares = r.style_shares(["inverted_pendulum"] * 3 + ["inefficient"])
    assert shares == {"small_broken_steps": 0.0, "inefficient": 0.25, "inverted_pendulum": 0.75}
    with pytest.raises(InvalidParameterError, match="unknown walking styles"):
        r.style_shares(["normal"])
    with pytest.raises(InsufficientDataError):
        r.style_shares([])


SB, IN, IP = r.STYLES
# Table 1, 100 steps per style and subject: misclassified steps (true → predicted), accuracy %, error rate %
TABLE1 = {
    1: ({(IN, IP): 2}, (100, 98, 100), (0, 0, 1)),
    2: ({}, (100, 100, 100), (0, 0, 0)),
    3: ({(SB, IN): 1, (IN, IP): 2}, (99, 98, 100), (0, 0.5, 1)),
    4: ({(SB, IN): 1, (IP, IN): 4}, (99, 100, 96), (0, 2.5, 0)),
    5: ({(IN, IP): 3}, (100, 97, 100), (0, 0, 1.5)),
    6: ({(SB, IN): 1, (IN, IP): 2}, (99, 98, 100), (0, 0.5, 1)),
    7: ({(IN, IP): 4}, (100, 96, 100), (0, 0, 2)),
}


def _labels(mistakes: dict[tuple[str, str], int]) -> tuple[list[str], list[str]]:
    true, pred = [], []
    for style in r.STYLES:
        wrong = [(p, n) for (t, p), n in mistakes.items() if t == style]
        true += [style] * 100
        pred += [style] * (100 - sum(n for _, n in wrong)) + [p for p, n in wrong for _ in range(n)]
    return true, pred


@pytest.mark.parametrize("subject", sorted(TABLE1))
def test_recognition_reproduces_table1(subject):
    mistakes, acc, err = TABLE1[subject]
    res = r.recognition_accuracy(*_labels(mistakes))
    assert [100 * res.accuracy[s] for s in r.STYLES] == pytest.approx(list(acc))
    assert [100 * res.error_rate[s] for s in r.STYLES] == pytest.approx(list(err))
    assert res.confusion.sum() == 300 and res.n_true == {s: 100 for s in r.STYLES}


def test_recognition_table1_averages_and_pipeline():
    results = [r.recognition_accuracy(*_labels(m)) for m, _, _ in TABLE1.values()]
    accs = np.array([[res.accuracy[s] for s in r.STYLES] for res in results])
    np.testing.assert_allclose(np.round(100 * accs.mean(axis=0), 2), [99.57, 98.14, 99.43])
    # classify measured steps, then score against the true labels
    steps = np.array([0.2, 0.24, 0.3, 0.45, 0.26, 0.6, 0.7, 0.49])
    true = [SB, SB, IN, IN, IN, IP, IP, IP]
    res = r.recognition_accuracy(true, r.classify_steps(steps, F))
    assert res.accuracy == {SB: 1.0, IN: 1.0, IP: pytest.approx(2 / 3)}
    assert res.error_rate == {SB: 0.0, IN: pytest.approx(1 / 5), IP: 0.0}
    assert json.loads(json.dumps(res.to_dict()))["confusion"][2] == [0, 1, 2]
    with pytest.raises(InvalidParameterError, match="equally long"):
        r.recognition_accuracy([SB], [SB, IN])


# --- array-level step analysis ------------------------------------------------------------------------------------


def _strikes(step_length: float, step_time: float, n: int, belt: float = 0.0):
    """Alternating heel strikes (left first), constant steps; on a treadmill the heel lands in place."""
    t = np.arange(n) * step_time
    x = np.arange(n) * step_length - belt * t + 0.02 * (np.arange(n) % 2)  # a small left/right asymmetry
    return t[0::2], x[0::2], t[1::2], x[1::2]


def test_analyse_steps_overground():
    lt, lx, rt, rx = _strikes(0.70, 0.55, 11)
    a = r.analyse_steps(lt, lx, rt, rx, foot_length_m=F)
    assert a.n_steps == 10 and a.n_skipped == 0
    np.testing.assert_allclose(a.step_length_m, 0.70 + 0.02 * np.where(np.arange(10) % 2 == 0, 1, -1))
    np.testing.assert_allclose(a.step_time_s, 0.55)
    np.testing.assert_allclose(a.cadence_steps_per_min, 60 / 0.55)
    assert a.mean_speed_m_s == pytest.approx(np.sum(a.step_length_m) / 5.5)
    assert a.mean_cadence_steps_per_min == pytest.approx(60 / 0.55)
    np.testing.assert_allclose(a.roll_factor, a.step_length_m / (a.step_length_m - F))
    assert a.leading_foot.tolist()[:2] == ["right", "left"]
    assert a.style_shares()["inverted_pendulum"] == 1.0
    assert a.median_roll_factor == pytest.approx(0.70 / 0.45, abs=2e-3)
    assert a.to_dataframe().shape == (10, 9) and not a.to_dataframe().end_step.any()  # 8 measures + end_step
    assert json.loads(json.dumps(a.to_dict()))["median_roll_factor"] == pytest.approx(a.median_roll_factor)


def test_analyse_steps_treadmill_and_missed_strike():
    lt, lx, rt, rx = _strikes(0.65, 0.5, 12, belt=1.3)
    # drop the third left strike: two right strikes in a row → one interval skipped, the two steps around it lost
    lt, lx = np.delete(lt, 2), np.delete(lx, 2)
    a = r.analyse_steps(lt, lx, rt, rx, foot_length_m=F, belt_speed_m_s=1.3)
    assert a.n_skipped == 1 and a.n_steps == 11 - 2
    ends = np.array([1, 2, 3, 6, 7, 8, 9, 10, 11])  # strike index ending each step; 5 follows 3 (same foot)
    np.testing.assert_allclose(a.step_length_m, 0.65 + 0.02 * np.where(ends % 2 == 1, 1, -1), atol=1e-12)
    np.testing.assert_allclose(a.speed_m_s, a.step_length_m / 0.5)
    assert a.notes == ()
    without_belt = r.analyse_steps(lt, lx, rt, rx, foot_length_m=F)  # treadmill analysed as overground
    assert without_belt.style_shares()["small_broken_steps"] == 1.0
    assert any("--belt-speed" in n for n in without_belt.notes)
    with pytest.raises(InvalidParameterError, match="walking direction"):  # walking towards −x
        r.analyse_steps(lt, -np.arange(lt.size) * 1.4, rt, -np.arange(rt.size) * 1.4 - 0.7, foot_length_m=F)


def test_analyse_steps_errors():
    with pytest.raises(InsufficientDataError, match="both feet"):
        r.analyse_steps([0.0, 1.0], [0.0, 1.4], [], [], foot_length_m=F)
    with pytest.raises(InvalidParameterError, match="strike times"):
        r.analyse_steps([0.0, 1.0], [0.0], [0.5], [0.7], foot_length_m=F)


def test_foot_length_from_markers():
    n = 50
    yaw = np.radians(np.linspace(-10, 10, n))  # foot direction varies; the horizontal distance does not
    heel = np.column_stack([np.linspace(0, 1, n), 0.1 * np.ones(n), 0.05 * np.ones(n)])
    toe = heel + np.column_stack([0.24 * np.cos(yaw), 0.24 * np.sin(yaw), -0.02 * np.ones(n)])
    toe[:5, 2] += 0.1
    toe[:5, 0] -= 0.05  # a few frames with the heel up (shorter horizontal projection): the median ignores them
    heel[7] = np.nan
    assert r.foot_length_from_markers(heel, toe) == pytest.approx(0.24, abs=1e-12)
    with pytest.raises(MissingDataError, match="foot length"):
        r.foot_length_from_markers(np.full((3, 3), np.nan), toe[:3])


# --- joint angles and characteristic points -----------------------------------------------------------------------


def test_sagittal_joint_angles_recover_known_geometry():
    n = 101
    ph = np.linspace(0, 2 * np.pi, n)
    hip_true = 10 + 25 * np.cos(ph)
    knee_true = 35 - 30 * np.cos(ph + 0.7)
    ankle_true = 15 * np.sin(2 * ph)
    tilt = np.radians(12 + 2 * np.sin(ph))  # anterior pelvic tilt
    d = np.column_stack
    hip = d([np.linspace(0, 1.3, n), 0.1 * np.ones(n), 0.9 + 0.02 * np.sin(2 * ph)])
    thigh = np.radians(hip_true) - tilt
    knee = hip + 0.42 * d([np.sin(thigh), 0.03 * np.ones(n), -np.cos(thigh)])  # lateral offsets must not matter
    shank = thigh - np.radians(knee_true)
    ankle = knee + 0.40 * d([np.sin(shank), -0.02 * np.ones(n), -np.cos(shank)])
    foot = np.radians(ankle_true) + shank
    heel = ankle + d([-0.05 * np.ones(n), np.zeros(n), -0.04 * np.ones(n)])
    toe = heel + 0.2 * d([np.cos(foot), 0.05 * np.ones(n), np.sin(foot)])
    asis = hip + d([0.05 * np.ones(n), np.zeros(n), 0.08 * np.ones(n)])
    psis = asis + 0.16 * d([-np.cos(tilt), np.zeros(n), np.sin(tilt)])
    a = r.sagittal_joint_angles(hip, knee, ankle, heel, toe, asis=asis, psis=psis)
    np.testing.assert_allclose(a.hip_deg, hip_true, atol=1e-9)
    np.testing.assert_allclose(a.knee_deg, knee_true, atol=1e-9)
    np.testing.assert_allclose(a.ankle_deg, ankle_true, atol=1e-9)
    no_pelvis = r.sagittal_joint_angles(hip, knee, ankle, heel, toe)
    np.testing.assert_allclose(no_pelvis.hip_deg, np.degrees(thigh), atol=1e-9)  # thigh angle from the vertical
    with pytest.raises(InvalidParameterError, match="both asis and psis"):
        r.sagittal_joint_angles(hip, knee, ankle, heel, toe, asis=asis)


def _gauss(p, c, w):
    return np.exp(-((p - c) ** 2) / (2 * w**2))


def test_characteristic_points_on_synthetic_cycle():
    p = np.linspace(0, 100, 101)
    hip = 10 + 20 * np.cos(2 * np.pi * (p - 88) / 100)  # max 30 at 88 %, min −10 at 38 %
    knee = 5 + 15 * _gauss(p, 15, 4) + 55 * _gauss(p, 72, 6)
    ankle = 2 * _gauss(p, 0, 1.5) - 5 * _gauss(p, 8, 2) + 10 * _gauss(p, 40, 4) - 18 * _gauss(p, 62, 3)
    cp = r.characteristic_points(hip, knee, ankle)
    want = {"Hmax": (30, 88), "Hmin": (-10, 38), "Kmax1": (20, 15), "Kmax2": (60, 72), "Amax1": (2, 0),
            "Amin1": (-5, 8), "Amax2": (10, 40), "Amin2": (-18, 62)}
    for name, (value, phase) in want.items():
        assert cp.values_deg[name] == pytest.approx(value, abs=0.01), name
        assert cp.phase_percent[name] == phase, name
    assert cp.values_deg["Hspan"] == pytest.approx(40, abs=1e-9)
    with pytest.raises(MissingDataError):
        r.characteristic_points(hip, knee, np.where(p == 50, np.nan, ankle))


def test_regressions_on_roll_factor():
    rho = np.array([1.45, 1.5, 1.55, 1.6, 1.7])
    exact = r.regress_on_roll_factor(rho, 80 - 30 * rho)
    assert exact.slope == pytest.approx(-30) and exact.intercept == pytest.approx(80)
    assert exact.r_squared == pytest.approx(1.0)
    y = 80 - 30 * rho + np.array([0.5, -0.3, 0.2, -0.6, 0.1])
    fit = r.regress_on_roll_factor(rho, y)
    rss = np.sum((y - (fit.slope * rho + fit.intercept)) ** 2)
    assert fit.r_squared == pytest.approx(1 - rss / np.sum((y - y.mean()) ** 2))  # R² = 1 − RSS/TSS
    ph = np.linspace(0, 100, 101)
    cps = [r.characteristic_points(30 * np.cos(2 * np.pi * (ph - 88) / 100) + 40 - 20 * x, 0 * ph + 5 - 0 * x,
                                   np.sin(ph / 10)) for x in rho]
    regs = r.regress_characteristic_points(rho, cps)
    assert regs["Hmax"].slope == pytest.approx(-20) and regs["Hspan"].slope == pytest.approx(0, abs=1e-9)
    with pytest.raises(InsufficientDataError):
        r.regress_on_roll_factor([1.5, 1.5, 1.5], [1, 2, 3])


# --- CLI ------------------------------------------------------------------------------------------------------------


def test_cli_json_golden(capsys):
    args = ["rollfactor", "--step-length", "0.75", "--foot-length", "0.25", "--leg-length", "0.9", "--json"]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["roll_factor"] == pytest.approx(1.5) and doc["style"] == "inverted_pendulum"
    pred = doc["predicted"]
    assert pred["step_length_m"] == pytest.approx(0.75)
    assert pred["cadence_steps_per_min"] == pytest.approx(112.06, abs=0.006)
    assert pred["speed_m_s"] == pytest.approx(1.4007, abs=6e-5)
    assert pred["com_excursion_m"] == pytest.approx(0.05208, abs=6e-6)
    assert doc["notes"] == []


def test_cli_exact_and_inefficient(capsys):
    args = ["rollfactor", "--step-length", "0.4", "--foot-length", "0.25", "--leg-length", "0.9", "--json"]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["style"] == "inefficient" and doc["predicted"]["cadence_steps_per_min"] is None
    assert "--dynamics exact" in doc["notes"][0]
    assert main(args + ["--dynamics", "exact"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["predicted"]["cadence_steps_per_min"] == pytest.approx(60 * 0.8 / np.sqrt(L / 9.81 * 0.4 / 0.15))


def test_cli_errors(capsys):
    assert main(["rollfactor", "--step-length", "0.25", "--foot-length", "0.25", "--leg-length", "0.9"]) == 2
    err = capsys.readouterr().err
    assert "not longer than the foot length" in err and "small broken steps" in err
    assert main(["rollfactor", "--step-length", "70", "--foot-length", "0.25", "--leg-length", "0.9"]) == 2
    assert "metres" in capsys.readouterr().err
    assert main(["rollfactor", "--step-length", "0.7"]) == 2
    assert "--foot-length" in capsys.readouterr().err
    assert main(["rollfactor", "--step-length", "0.7", "--foot-length", "0.25", "--leg-length", "0.9",
                 "--dynamics", "linear"]) == 2


def test_cli_human_output(capsys):
    assert main(["rollfactor", "--step-length", "0.7", "--foot-length", "0.25", "--leg-length", "0.9"]) == 0
    out = capsys.readouterr().out
    assert "1.5556" in out and "105.65" in out


def test_standing_and_turning_steps_are_skipped_not_classified():
    # a pass of 8 steps, then a strike in place (standing) and one behind (turning): skipped and counted, never
    # a walking style
    t = np.arange(11) * 0.5
    x = np.r_[np.arange(9) * 0.65, 8 * 0.65, 8 * 0.65 - 0.4]
    a = r.analyse_steps(t[0::2], x[0::2], t[1::2], x[1::2], foot_length_m=F)
    assert a.n_steps == 8 and a.n_skipped == 2 and np.allclose(a.step_length_m, 0.65)
    assert any("2 step(s) of zero or negative length" in n for n in a.notes)
    assert "small_broken_steps" not in set(a.style)
