"""Roll factor from recordings (gaitmodels.models.rocker.recording) and ``gaitmodels rollfactor PATH``.

Real recordings with heel markers (../shared/data): bmc_walk walk1/walk2 and addbio_subject4 walking1/2/4
(overground), opensim_gait2354 subject01_walk1 (treadmill, belt speed not recorded) with subject01_static.trc.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from conftest import shared_data

from gaitmodels.cli import main
from gaitmodels.errors import MissingDataError
from gaitmodels.io import read_trial
from gaitmodels.models import rocker
from gaitmodels.models.rocker.recording import analyse_recording
from gaitmodels.trial import Markers

OVERGROUND = [("bmc_walk", "walk1.trc"), ("bmc_walk", "walk2.trc"), ("addbio_subject4", "walking1.trc"),
              ("addbio_subject4", "walking2.trc"), ("addbio_subject4", "walking4.trc")]
GAIT2354 = ("opensim_gait2354", "subject01_walk1.trc")
STATIC = ("opensim_gait2354", "subject01_static.trc")


def _read(parts):
    return read_trial(shared_data(*parts))


@pytest.fixture(scope="module")
def static():
    return _read(STATIC)


@pytest.fixture(scope="module")
def gait2354(static):
    trial = _read(GAIT2354)
    return trial, analyse_recording(trial, static=static)


def _without(trial, *fragments):
    """The trial with every marker whose name contains one of ``fragments`` (case-insensitive) removed."""
    m = trial.markers
    keep = {k: v for k, v in m.positions.items() if not any(f in k.lower() for f in fragments)}
    return replace(trial, markers=Markers(m.time, keep, m.rate_hz))


def _check_recording(a):
    """The issue's acceptance: every step inverted-pendulum walking, ρ in 1.3–1.9, measured and predicted CoM
    excursion and cadence side by side (finite), and the model consistent with its own inputs."""
    assert a.steps.n_steps >= 1
    assert set(a.steps.style) == {"inverted_pendulum"}
    assert a.steps.style_shares()["inverted_pendulum"] == 1.0
    assert np.all((a.steps.roll_factor >= 1.3) & (a.steps.roll_factor <= 1.9))
    d = json.loads(json.dumps(a.to_dict(), default=float))
    meas, pred = d["measured"], d["predicted"]
    for key in ("step_length_m", "cadence_steps_per_min", "speed_m_s", "com_excursion_m"):
        assert np.isfinite(meas[key]) and np.isfinite(pred[key]), key
    # eq. 3 at the median ρ returns the median step length (odd step counts: exactly that step's length)
    if a.steps.n_steps % 2:
        assert pred["step_length_m"] == pytest.approx(meas["step_length_m"], rel=1e-9)
    # eq. 10 = eq. 3 × eq. 9 and eq. 12 = S_l²/(8ρL) hold in what is reported
    rho, leg = d["roll_factor"]["median"], d["parameters"]["leg_length_m"]
    assert pred["speed_m_s"] == pytest.approx(pred["step_length_m"] * pred["cadence_steps_per_min"] / 60)
    assert pred["com_excursion_m"] == pytest.approx(pred["step_length_m"] ** 2 / (8 * rho * leg))
    # real walking: measured cadence within 20 % of the printed-dynamics prediction (the widest gap, gait2354:
    # 98.1 measured vs 83.0 steps/min at ρ = 1.70); CoM excursions 1.5–6 cm and within a factor 2 of each other
    assert meas["cadence_steps_per_min"] == pytest.approx(pred["cadence_steps_per_min"], rel=0.20)
    # a gap over 15% is said where the reader looks, never reported silently as agreement
    gap = abs(pred["cadence_steps_per_min"] / meas["cadence_steps_per_min"] - 1)
    assert (gap > 0.15) == any(n.startswith("model cadence") and "more than 15%" in n for n in d["notes"])
    assert 0.015 < meas["com_excursion_m"] < 0.06 and 0.015 < pred["com_excursion_m"] < 0.06
    assert 0.5 < meas["com_excursion_m"] / pred["com_excursion_m"] < 2.0
    # the exact 1/ρ dynamics always predict a higher cadence than the printed (2 − ρ) ones (1/ρ > 2 − ρ)
    assert d["predicted_exact"]["cadence_steps_per_min"] > pred["cadence_steps_per_min"]
    return d


@pytest.mark.parametrize("parts", OVERGROUND, ids=[p[1] for p in OVERGROUND])
def test_overground_recordings(parts):
    trial = _read(parts)
    a = analyse_recording(trial)
    d = _check_recording(a)
    par = d["parameters"]
    assert par["treadmill"] is False and par["belt_speed_m_s"] is None
    assert "heel markers" in par["heel_strikes"] and "pelvis centroid" in par["com_excursion_method"]
    # step time ≈ half a stride; steps alternate feet
    assert np.all((a.steps.step_time_s > 0.4) & (a.steps.step_time_s < 0.7))
    assert np.all(a.steps.leading_foot[1:] != a.steps.leading_foot[:-1])
    # measured speed from the steps agrees with the pelvis progression the reader found (1.18–1.27 m/s)
    assert 1.1 < d["measured"]["speed_m_s"] < 1.3


def test_bmc_markers_substitutes_and_characteristic_points():
    a = analyse_recording(_read(("bmc_walk", "walk1.trc")))
    assert a.steps.n_steps == 3 and a.median_roll_factor == pytest.approx(1.49, abs=0.02)
    assert "MT2" in a.foot.source and "underestimates" in a.foot.source  # no toe-tip marker in the BMC set
    assert 0.20 < a.foot.value_m < 0.23
    assert "greater-trochanter" in a.leg.source and 0.9 < a.leg.value_m < 1.0
    cp = a.characteristic_points_deg()
    assert len(cp["per_cycle"]) == 2  # right 0.74–1.85 s, left 1.31–2.39 s
    assert "greater trochanter as hip-centre substitute" in cp["markers"]["right"]["hip"]
    assert cp["markers"]["right"]["knee"].startswith("midpoint")  # lateral + medial epicondyle markers
    med = cp["median"]
    assert 45 < med["Kmax2"] < 75 and med["Kmax2"] > med["Kmax1"] > 0  # swing peak above the loading peak
    assert 25 < med["Hspan"] < 50 and med["Hspan"] == pytest.approx(med["Hmax"] - med["Hmin"])
    assert med["Amin2"] < med["Amin1"] < med["Amax2"]  # push-off plantarflexion is the deepest
    for c in cp["per_cycle"]:
        assert 55 <= c["phase_percent"]["Kmax2"] <= 90 and c["end_s"] - c["start_s"] == pytest.approx(1.1, abs=0.1)


def test_addbio_leg_length_from_hip_joint_centres():
    a = analyse_recording(_read(("addbio_subject4", "walking4.trc")))
    # subject 1.68 m tall: hip-centre height ≈ 0.53 × height ≈ 0.89 m
    assert "hip-joint-centre" in a.leg.source and a.leg.value_m == pytest.approx(0.89, abs=0.03)
    assert "toe" in a.foot.source and "MT2" not in a.foot.source
    assert a.foot.value_m == pytest.approx(0.22, abs=0.01)
    # one step per trial: no complete cycle for the joint angles, said so
    assert a.characteristic_points_deg() is None and any("no complete gait cycle" in n for n in a.notes)


def test_gait2354_treadmill_belt_speed_and_static_lengths(gait2354, static):
    trial, a = gait2354
    d = _check_recording(a)
    par = d["parameters"]
    assert par["treadmill"] is True and par["belt_speed_source"] == "foot markers"
    assert 1.0 < par["belt_speed_m_s"] < 1.25  # the feet move ~1.11 m/s backward in stance (reader note)
    assert "static trial" in par["foot_length_source"] and "Toe.Tip" in par["foot_length_source"]
    assert "ASIS-to-malleolus" in par["leg_length_source"] and 0.9 < par["leg_length_m"] < 1.05
    # the walking trial's own 3-D heel-to-toe distance agrees with the standing foot length (rigid-marker invariance)
    walking = analyse_recording(trial)
    assert walking.foot.value_m == pytest.approx(a.foot.value_m, abs=0.01)
    # no hip marker while walking: the hip-joint centres derived from the pelvis markers (Harrington et al. 2007),
    # said; their height agrees with the standing ASIS-to-malleolus length within 2 cm
    assert "hip-joint-centre height" in walking.leg.source and "Harrington et al. 2007" in walking.leg.source
    assert walking.leg.value_m == pytest.approx(par["leg_length_m"], abs=0.02)
    # step length in the belt frame: heel displacement + belt speed × step time, > 2 foot lengths
    assert np.all(a.steps.step_length_m > 2 * a.foot.value_m)
    # joint angles need knee/ankle markers this trial does not have
    assert d["characteristic_points_deg"] is None
    assert any("omitted: markers missing" in n for n in d["notes"])


def test_gait2354_given_belt_speed_replaces_estimate(gait2354, static):
    trial, a = gait2354
    given = analyse_recording(trial, static=static, belt_speed_m_s=1.0)
    assert given.belt.source == "given"
    extra = (a.belt.value_m_s - 1.0) * a.steps.step_time_s
    np.testing.assert_allclose(a.steps.step_length_m - given.steps.step_length_m, extra, atol=1e-12)


def test_force_route_without_heel_markers_matches_markers():
    trial = _read(("bmc_walk", "walk1.trc"))
    marker = analyse_recording(trial, foot_length_m=0.25)
    force = analyse_recording(_without(trial, "heel"), foot_length_m=0.25)
    assert "force touchdowns" in force.strikes.source
    assert any("estimated from the force" in n for n in force.notes)  # the BMC files give no mass
    common = 0
    for t, s in zip(force.steps.strike_time_s, force.steps.step_length_m):
        k = np.flatnonzero(np.abs(marker.steps.strike_time_s - t) < 0.03)
        if k.size:
            common += 1
            assert s == pytest.approx(marker.steps.step_length_m[k[0]], abs=0.025)  # COP vs heel marker
    assert common >= 2


def test_missing_heel_markers_and_no_force():
    trial = replace(_read(GAIT2354), plates=())
    with pytest.raises(MissingDataError, match=r"need heel markers \(RHEE and LHEE or an alias\).*--alias RHEE="):
        analyse_recording(_without(trial, "heel"))


def test_wbds_marker_set_without_toe_marker():
    # bmc_walk uses the Duarte-lab (WBDS) marker set; the WBDS files themselves have no MT2: MT1/MT5 only
    full = _read(("bmc_walk", "walk1.trc"))
    m = full.markers
    trial = replace(full, markers=Markers(m.time, {k: v for k, v in m.positions.items() if "MT2" not in k},
                                          m.rate_hz))  # fmt: skip
    with pytest.raises(MissingDataError, match=r"metatarsal-head markers lie about a quarter .* foot_length_m"):
        analyse_recording(trial)  # the heads do not give the foot length
    a, b = analyse_recording(trial, foot_length_m=0.25), analyse_recording(full, foot_length_m=0.25)
    np.testing.assert_array_equal(a.steps.roll_factor, b.steps.roll_factor)  # heel strikes from the heels
    cp, cp_mt2 = a.characteristic_points_deg(), b.characteristic_points_deg()
    assert cp["markers"]["right"]["toe"] == "midpoint of R.MT1 and R.MT5 (metatarsal heads for the toe)"
    assert len(cp["per_cycle"]) == len(cp_mt2["per_cycle"]) == 2
    for point in ("Hmax", "Kmax2"):  # hip and knee angles do not use the foot
        assert cp["median"][point] == pytest.approx(cp_mt2["median"][point], abs=1e-9)
    for point in ("Amax1", "Amin1", "Amax2", "Amin2"):  # the foot axis turns by the MT2-vs-midpoint offset (≤ 1.1°)
        assert cp["median"][point] == pytest.approx(cp_mt2["median"][point], abs=2.0)


def test_foot_length_not_derivable(static):
    trial = _without(_read(GAIT2354), "toe")
    with pytest.raises(MissingDataError, match=r"foot length unknown.*--foot-length M.*--static PATH"):
        analyse_recording(trial)
    with pytest.raises(MissingDataError, match="--foot-length"):  # a static trial without toe markers does not help
        analyse_recording(trial, static=_without(static, "toe"))
    # (without toe markers there is no kinematic toe-off, so no cycle to estimate the belt speed from: give it)
    a = analyse_recording(trial, foot_length_m=0.27, belt_speed_m_s=1.13)
    assert a.foot.source == "given" and a.steps.roll_factor == pytest.approx(
        rocker.roll_factor(a.steps.step_length_m, 0.27))


# --- CLI ----------------------------------------------------------------------------------------------------------


def test_cli_recording_json_and_outputs(capsys, tmp_path):
    path, st = shared_data(*GAIT2354), shared_data(*STATIC)
    code = main(["rollfactor", str(path), "--static", str(st), "--leg-length", "0.95", "--out", str(tmp_path),
                 "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("roll_factor", "predicted", "measured", "style_shares", "characteristic_points_deg", "notes"):
        assert key in d
    assert set(d["roll_factor"]) >= {"median", "per_step"} and len(d["roll_factor"]["per_step"]) == d["n_steps"]
    for k in ("step_length_m", "cadence_steps_per_min", "speed_m_s", "com_excursion_m"):
        assert k in d["predicted"] and k in d["measured"]
    par = d["parameters"]
    assert par["leg_length_m"] == 0.95 and par["leg_length_source"] == "subject (command line)"
    csv = pd.read_csv(tmp_path / "subject01_walk1_rollfactor_steps.csv")
    assert len(csv) == d["n_steps"]
    np.testing.assert_allclose(csv["roll_factor"], d["roll_factor"]["per_step"])
    for name in ("steps", "parameters"):
        png = tmp_path / f"subject01_walk1_rollfactor_{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.with_suffix(".svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")
    assert len(d["outputs"]) == 5  # the steps CSV and each figure as PNG + SVG


def test_cli_recording_human_output_and_errors(capsys):
    walk = str(shared_data("bmc_walk", "walk1.trc"))
    assert main(["rollfactor", walk, "--foot-length", "0.25"]) == 0
    out = capsys.readouterr().out
    assert "measured vs model" in out and "inverted" in out and "cadence (steps/min)" in out
    assert main(["rollfactor", walk, "--foot-length", "25"]) == 2
    assert "metres" in capsys.readouterr().err
    assert main(["rollfactor", walk, "--step-length", "0.7"]) == 2
    assert "model-only" in capsys.readouterr().err
    assert main(["rollfactor", "--step-length", "0.7", "--foot-length", "0.25", "--leg-length", "0.9",
                 "--belt-speed", "1.0"]) == 2
    assert "need(s) a recording PATH" in capsys.readouterr().err
