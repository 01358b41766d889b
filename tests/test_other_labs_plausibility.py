"""Plausibility that speaks (issue 22 item 5), on files built from the shared recordings: the belt speed
cross-checked between its sources, a foot that leaves the force plate during stance, and the GRF-integrated CoM
against the pelvis markers."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_data

import gaitmodels as gm
from gaitmodels.cli import main
from gaitmodels.constants import G
from gaitmodels.errors import InsufficientDataError
from gaitmodels.gait.averaging import average_cycle
from gaitmodels.gait.cycles import detect_gait_events
from gaitmodels.io.mot import write_mot

def _limits():
    """The plausibility module (imported per test, so that each test fails on its own where it is missing)."""
    from gaitmodels.gait import plausibility

    return plausibility


OPENSIM_MASS_KG, BMC_MASS_KG, CAMARGO_MASS_KG, ADDBIO_MASS_KG = 72.6, 72.5, 74.8, 62.6


def _cli(capsys, *args: str) -> tuple[int, dict | str]:
    code = main([*args, "--json"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if code == 0 else err)


def _opensim() -> gm.Trial:
    return gm.read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"), mass_kg=OPENSIM_MASS_KG)


def _pair(directory: Path, plates) -> Path:
    """The opensim walk's markers beside a forces file of ``plates`` (paired by name)."""
    trc = directory / "subject01_walk1.trc"
    trc.write_bytes(shared_data("opensim_gait2354", "subject01_walk1.trc").read_bytes())
    write_mot(directory / "subject01_walk1_grf.mot", plates)
    return trc


# --- belt speed --------------------------------------------------------------------------------------------------

def test_a_given_belt_speed_the_feet_contradict_is_flagged(capsys):
    path = str(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    code, doc = _cli(capsys, "cycles", path, "--mass", str(OPENSIM_MASS_KG), "--belt-speed", "1.5")
    assert code == 0, doc
    check = doc["belt_speed_check"]
    assert check["used"] == "given" and check["value_m_s"] == 1.5 and check["flagged"]
    assert check["estimates_m_s"]["foot markers"] == pytest.approx(1.128, abs=0.005)
    assert check["estimates_m_s"]["centre of pressure"] == pytest.approx(0.846, abs=0.005)
    assert any("given 1.500 m/s against foot markers 1.128 m/s (33% apart, tolerance 10%)" in f for f in check["flags"])
    assert any(n.startswith("⚠ belt speed sources disagree") for n in doc["notes"])
    # the same file without --belt-speed: the feet are used, the COP agrees within its known bias, no flag
    code, doc = _cli(capsys, "cycles", path, "--mass", str(OPENSIM_MASS_KG))
    check = doc["belt_speed_check"]
    assert check["used"] == "foot markers" and check["cross_checked"] and not check["flagged"]
    assert check["estimates_m_s"]["centre of pressure"] / check["value_m_s"] == pytest.approx(0.75, abs=0.01)


def test_a_belt_faster_than_the_cop_suggests_is_flagged(tmp_path, capsys):
    """The opensim plates with the COP's fore-aft travel halved in every stance (a COP in the wrong units or frame):
    the foot markers still give 1.13 m/s; the COP's 0.42 is far below its known bias."""
    trial = _opensim()
    plates = []
    for p in trial.plates:
        cop = p.cop.copy()
        loaded = np.isfinite(cop[:, 0])
        cop[loaded, 0] = 0.5 * cop[loaded, 0]
        plates.append(replace(p, cop=cop))
    code, doc = _cli(capsys, "cycles", str(_pair(tmp_path, plates)), "--mass", str(OPENSIM_MASS_KG))
    assert code == 0, doc
    check = doc["belt_speed_check"]
    assert check["used"] == "foot markers" and check["value_m_s"] == pytest.approx(1.128, abs=0.005)
    assert check["estimates_m_s"]["centre of pressure"] == pytest.approx(0.423, abs=0.01) and check["flagged"]
    assert any("the centre of pressure gives 0.42" in f and "0.37 of the 1.128 m/s used (foot markers)" in f
               for f in check["flags"])
    assert doc["speed_m_s"] == pytest.approx(1.128, abs=0.005)  # the direct source is the one used


def test_a_cop_only_belt_speed_says_so_and_its_bias(capsys):
    path = str(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"))
    code, doc = _cli(capsys, "cycles", path, "--mass", str(CAMARGO_MASS_KG), "--leg-length", "0.95")
    assert code == 0, doc
    check = doc["belt_speed_check"]
    v = check["value_m_s"]
    assert check["used"] == "centre of pressure" and not check["cross_checked"] and check["flagged"]
    assert check["tolerance"]["cop_bias_measured"] == [0.69, 0.87]
    flag = check["flags"][0]
    assert f"belt speed {v:.3f} m/s is the centre-of-pressure estimate alone" in flag
    assert f"likely ran at {v / 0.87:.2f}–{v / 0.69:.2f} m/s" in flag and "--belt-speed" in flag
    # a given belt speed within the COP's known bias: nothing to flag
    code, doc = _cli(capsys, "cycles", path, "--mass", str(CAMARGO_MASS_KG), "--leg-length", "0.95",
                     "--belt-speed", f"{v / 0.78:.3f}")
    assert doc["belt_speed_check"]["used"] == "given" and not doc["belt_speed_check"]["flagged"]


def test_the_cop_bias_is_measured_where_markers_exist():
    """COP ÷ true speed per stance foot (COP_BELT_RATIO) on the recordings with markers: overground, 1 − the COP's
    roll speed in mid single support ÷ the walking speed; on the opensim treadmill, COP ÷ foot markers."""
    ratios = []
    for folder, name, mass in (("bmc_walk", "walk1.trc", BMC_MASS_KG), ("bmc_walk", "walk2.trc", BMC_MASS_KG),
                               ("addbio_subject4", "walking4.trc", ADDBIO_MASS_KG)):
        trial = gm.read_trial(shared_data(folder, name), mass_kg=mass)
        ev = detect_gait_events(trial)
        avg = average_cycle(trial, events=ev)
        ff = ev.foot_forces
        for c in ev.cycles:
            for foot, (a, b) in ((ev.lead_foot, c.events_s[1:3]), (avg.other_foot, c.events_s[3:5])):
                q = (b - a) / 4
                sel = (ff.time >= a + q) & (ff.time <= b - q)
                v = np.gradient(ff.cop[foot][:, 0], ff.time)[sel]
                if np.isfinite(v).sum() > 3:
                    ratios.append(1 - np.nanmedian(v) / avg.speed_m_s)
    opensim = average_cycle(_opensim()).belt_speed
    ratios.append(opensim.estimates["centre of pressure"] / opensim.estimates["foot markers"])
    lo, hi = _limits().COP_BELT_RATIO
    assert len(ratios) == 9
    assert lo - 0.005 <= min(ratios) < lo + 0.01 and hi - 0.01 < max(ratios) <= hi + 0.005


# --- a foot leaving the plate ------------------------------------------------------------------------------------

def _off_the_edge(trial: gm.Trial, cut_s: float = 1.0, scale: float = 0.45):
    """The opensim right stance (0.609–1.419 s) with the foot running off the plate from ``cut_s``: the COP pushed
    forward past the farthest it reached (+4 cm by liftoff) and the force scaled by ``scale``."""
    plates = []
    for p in trial.plates:
        if p.name != "ground_force":  # the right foot's plate (the other, 1_ground_force, the left's)
            plates.append(p)
            continue
        sel = (p.time >= cut_s) & (p.time <= 1.45)
        force, cop = p.force.copy(), p.cop.copy()
        force[sel] *= scale
        cop[sel, 0] += np.linspace(0.0, 0.04, sel.sum())
        plates.append(replace(p, force=force, cop=cop))
    return plates


def test_a_foot_leaving_the_plate_is_left_out_of_the_force_models(tmp_path, capsys):
    trial = _opensim()
    right = next(p for p in trial.plates if p.name == "ground_force")
    stride = 1.842 - 0.609
    sel = (right.time >= 0.609) & (right.time <= 1.419)
    whole = np.trapezoid(right.vertical[sel], right.time[sel])
    assert whole / (OPENSIM_MASS_KG * G * stride / 2) == pytest.approx(1.01, abs=0.01)  # as recorded: whole
    trc = _pair(tmp_path, _off_the_edge(trial))
    cut = gm.read_trial(trc, mass_kg=OPENSIM_MASS_KG)
    ev = detect_gait_events(cut)
    [s] = ev.partial_stances
    p = next(p for p in cut.plates if p.name == s.plate)
    sel = (p.time >= s.touchdown_s) & (p.time <= s.liftoff_s)
    assert s.foot == "right" and s.touchdown_s == pytest.approx(0.609, abs=0.005)
    assert s.impulse_n_s == pytest.approx(np.trapezoid(p.vertical[sel], p.time[sel]), rel=0.01)
    assert s.ratio == pytest.approx(s.impulse_n_s / (OPENSIM_MASS_KG * G * stride / 2), rel=0.01)
    assert 0.6 < s.ratio < _limits().STANCE_IMPULSE_MIN
    # the GRF CoM has nothing left: it refuses, naming the plate, the foot and the impulse
    code, err = _cli(capsys, "cycles", str(trc), "--mass", str(OPENSIM_MASS_KG), "--com", "grf")
    assert code == 2 and f"the right foot partly off {s.plate} (0.609 s –: vertical impulse {s.ratio:.0%}" in err
    # the pelvis CoM keeps the cycle; the right foot's force is unknown over that stance, and it says so
    code, doc = _cli(capsys, "cycles", str(trc), "--mass", str(OPENSIM_MASS_KG))
    assert code == 0 and doc["n_cycles"] == 1
    assert [d["plate"] for d in doc["partial_stances"]] == [s.plate]
    assert doc["partial_stances"][0]["ratio"] == pytest.approx(s.ratio)
    assert any("the foot partly left the plate" in n for n in doc["notes"])
    avg = average_cycle(cut)
    right_fz = avg.force_z["right"].mean
    assert np.isnan(right_fz[:600]).all() and np.isfinite(avg.force_z["left"].mean).all()


def test_bmc_walk1s_forefoot_past_plate_4_is_found():
    """As recorded: walk1's last right stance on plate 4 (1.858 s – the record's end) bears 77% of the other stances'
    impulse over its second half; its COP stalls 4 cm behind the first metatarsal marker, which is past the plate's
    front edge (plates 0.603 m apart along the walkway, plate 4 centred at x = 2.109 m)."""
    trial = gm.read_trial(shared_data("bmc_walk", "walk1.trc"), mass_kg=BMC_MASS_KG)
    [s] = detect_gait_events(trial).partial_stances
    assert (s.plate, s.foot) == ("plate 4", "right") and np.isnan(s.liftoff_s)
    assert s.impulse_n_s == pytest.approx(157, abs=2) and s.expected_n_s == pytest.approx(203, abs=3)
    mt1 = trial.markers.positions["R.MT1"]
    late = (trial.markers.time > 2.3) & (trial.markers.time < 2.42)
    assert (mt1[late, 0] > 2.109 + 0.603 / 2).all()


def test_no_partial_stance_or_belt_flag_on_the_shared_recordings_as_they_are():
    for folder, name, mass in (("opensim_gait2354", "subject01_walk1.trc", OPENSIM_MASS_KG),
                               ("bmc_walk", "walk2.trc", BMC_MASS_KG),
                               ("addbio_subject4", "walking4.trc", ADDBIO_MASS_KG),
                               ("camargo_treadmill", "treadmill_01_01_grf.mot", CAMARGO_MASS_KG),
                               ("c3d_gait", "Gait.c3d", 70.0)):
        ev = detect_gait_events(gm.read_trial(shared_data(folder, name), mass_kg=mass))
        assert ev.partial_stances == (), (name, [s.describe() for s in ev.partial_stances])
    avg = average_cycle(_opensim())
    assert avg.belt_speed.flags == ()


# --- GRF CoM against the pelvis markers ----------------------------------------------------------------------------

def test_grf_com_is_cross_checked_against_the_pelvis(monkeypatch):
    grf = average_cycle(_opensim(), com="grf")
    [ratio] = grf.com_excursion_ratios.values()
    assert ratio == pytest.approx(1.09, abs=0.02)  # 4.3 vs 3.9 cm: plausible, kept
    assert grf.to_dict()["grf_com_vs_pelvis"]["implausible_cycles"] == []
    # bmc walk1 without the partial-stance check: cycle 1 integrates the truncated force, 6.6 cm against the
    # pelvis's 3.2 cm; the cross-check alone leaves it out, and with it the only cycle
    monkeypatch.setattr(_limits(), "STANCE_IMPULSE_MIN", 0.0)
    trial = gm.read_trial(shared_data("bmc_walk", "walk1.trc"), mass_kg=BMC_MASS_KG)
    with pytest.raises(InsufficientDataError) as err:
        average_cycle(trial, com="grf")
    assert "cycle 1 (1.31–2.39 s): its GRF CoM rises and falls 2.1" in str(err.value)
    assert "as much as the pelvis markers' (6.6 vs 3.2 cm; plausible 0.67–1.50×)" in str(err.value)
