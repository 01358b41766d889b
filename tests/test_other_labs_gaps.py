"""Marker gaps judged per window and per use (issue 22 item 3), on files built from the shared recordings: gaps
(NaN) inserted into real bmc_walk / addbio markers, written with the package's TRC writer into tmp_path."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_data

import gaitmodels as gm
from gaitmodels.cli import main
from gaitmodels.errors import MissingDataError
from gaitmodels.gait.averaging import average_cycle
from gaitmodels.io.trc import write_trc
from gaitmodels.trial import Markers

BMC_MASS_KG = 72.5  # estimated from its force (test_gait_real)
ADDBIO_MASS_KG = 62.6


def _gappy(path: Path, out: Path, gaps: dict[str, list[tuple[float, float]]], drop: tuple[str, ...] = ()) -> Path:
    """``path``'s markers with NaN in each named marker over each (t0, t1) (open interval, file time) and the
    ``drop`` markers removed, written as a TRC to ``out``."""
    m = gm.read_trial(path).markers
    pos = {}
    for name, p in m.positions.items():
        if name in drop:
            continue
        p = p.copy()
        for t0, t1 in gaps.get(name, ()):
            p[(m.time > t0) & (m.time < t1)] = np.nan
        pos[name] = p
    return write_trc(out, Markers(m.time, pos, m.rate_hz))


def _cli(capsys, *args: str) -> tuple[int, dict | str]:
    code = main([*args, "--json"])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if code == 0 else out.err)


@pytest.fixture
def bmc_pair(tmp_path: Path) -> tuple[Path, Path, Path]:
    """bmc walk1 written back unchanged, and with a 0.13 s R.ASIS gap at 0.02–0.16 s (its cycles are 0.21–2.39 s),
    and its forces file."""
    src = shared_data("bmc_walk", "walk1.trc")
    whole = _gappy(src, tmp_path / "whole.trc", {})
    gappy = _gappy(src, tmp_path / "gappy.trc", {"R.ASIS": [(0.02, 0.16)]})
    return whole, gappy, shared_data("bmc_walk", "walk1.forces")


def test_a_pelvis_gap_outside_the_window_changes_nothing(bmc_pair, capsys):
    whole, gappy, forces = bmc_pair
    a = gm.read_trial(whole, forces=forces, mass_kg=BMC_MASS_KG)
    b = gm.read_trial(gappy, forces=forces, mass_kg=BMC_MASS_KG)
    assert np.isnan(b.markers.positions["R.ASIS"]).any()
    ca, cb = average_cycle(a), average_cycle(b)
    assert cb.n_cycles == ca.n_cycles == 2
    for sig in ("com_z_m", "com_x_m"):
        np.testing.assert_allclose(cb.per_cycle[sig], ca.per_cycle[sig], atol=1e-9, rtol=0)
    assert cb.duration_s == pytest.approx(ca.duration_s, abs=1e-9)
    assert cb.interpolated_gaps == {}  # the gap is outside the cycles: nothing bridged there
    # the CLI: plain, with --window and with --start/--end around the pass (the gap inside the crop)
    for extra in ((), ("--window", "0"), ("--start", "0.0", "--end", "2.42")):
        code, doc = _cli(capsys, "cycles", str(gappy), "--forces", str(forces), "--mass", str(BMC_MASS_KG), *extra)
        code0, doc0 = _cli(capsys, "cycles", str(whole), "--forces", str(forces), "--mass", str(BMC_MASS_KG), *extra)
        assert code == code0 == 0, doc
        for key in ("n_cycles", "cycle_duration_s", "speed_m_s", "com_vertical_range_m"):
            assert doc[key] == pytest.approx(doc0[key], abs=1e-9), key


def test_grf_com_refuses_when_no_cycle_is_whole_on_the_plates(bmc_pair, capsys):
    """walk1's second cycle is on the plates, but the right forefoot runs past plate 4's front edge at push-off
    (tests/test_other_labs_plausibility.py): with the first cycle's off-plate stance, no cycle is left, and the
    refusal says why for each."""
    _, gappy, forces = bmc_pair
    code, err = _cli(capsys, "cycles", str(gappy), "--forces", str(forces), "--mass", str(BMC_MASS_KG),
                     "--com", "grf")
    assert code == 2, err
    assert "cycle 0" in err and "right foot stance no force plate saw" in err
    assert "cycle 1" in err and "right foot partly off plate 4" in err and "--com pelvis" in err


@pytest.fixture
def addbio(tmp_path: Path) -> tuple[Path, Path]:
    return shared_data("addbio_subject4", "walking4.trc"), shared_data("addbio_subject4", "walking4_grf.mot")


def test_max_gap_on_the_cli_bridges_a_longer_pelvis_gap(addbio, tmp_path, capsys):
    src, forces = addbio
    gappy = _gappy(src, tmp_path / "walking4.trc", {"r.ASIS": [(0.5, 0.62)]})  # 0.12 s inside the one cycle
    base = ("cycles", str(gappy), "--forces", str(forces), "--mass", str(ADDBIO_MASS_KG))
    code, err = _cli(capsys, *base)
    assert code == 2 and "--max-gap 0.13" in err and "r.ASIS 0.120 s" in err, err
    code, doc = _cli(capsys, *base, "--max-gap", "0.15")
    assert code == 0, doc
    assert doc["max_gap_s"] == 0.15 and doc["n_cycles"] == 1
    assert doc["interpolated_gaps"]["r.ASIS"] == {"spans": 1, "frames": 11, "longest_s": pytest.approx(0.12)}
    assert any("interpolated by a cubic spline" in n and "r.ASIS 1 span(s), 11 frame(s)" in n for n in doc["notes"])
    # the spline over 0.12 s of a walking pelvis: the CoM height within 2 mm of the recording without the gap
    whole = average_cycle(gm.read_trial(src, forces=forces, mass_kg=ADDBIO_MASS_KG))
    bridged = average_cycle(gm.read_trial(gappy, forces=forces, mass_kg=ADDBIO_MASS_KG), max_gap_s=0.15)
    assert np.abs(bridged.com_z.mean - whole.com_z.mean).max() < 2e-3


def test_a_hip_centre_missing_in_two_frames_stays_in_the_average(addbio, tmp_path):
    src, forces = addbio
    only_hjc = ("R_HJC_reg", "L_HJC_reg")  # a lab with one hip-centre marker per side
    gappy = _gappy(src, tmp_path / "walking4.trc", {"R_HJC": [(0.395, 0.405), (0.795, 0.805)]}, drop=only_hjc)
    whole = _gappy(src, tmp_path / "whole.trc", {}, drop=only_hjc)
    trial = gm.read_trial(gappy, forces=forces, mass_kg=ADDBIO_MASS_KG)
    assert np.isnan(trial.markers.positions["R_HJC"][:, 2]).sum() == 2
    avg = average_cycle(trial)
    ref = average_cycle(gm.read_trial(whole, forces=forces, mass_kg=ADDBIO_MASS_KG))
    assert avg.marker_cycles["R_HJC"] == 1
    assert avg.interpolated_gaps["R_HJC"]["spans"] == 2 and avg.interpolated_gaps["R_HJC"]["frames"] == 2
    assert np.abs(avg.heights["R_HJC"].mean - ref.heights["R_HJC"].mean).max() < 5e-4
    res = gm.vertical_stiffness(avg)
    assert res.signals.markers_used["hip_right"] == "R_HJC"


def test_markers_present_lists_a_hip_centre_with_a_long_gap(addbio, tmp_path):
    src, forces = addbio
    gappy = _gappy(src, tmp_path / "walking4.trc", {"R_HJC": [(0.3, 0.7)]}, drop=("R_HJC_reg", "L_HJC_reg"))
    avg = average_cycle(gm.read_trial(gappy, forces=forces, mass_kg=ADDBIO_MASS_KG))
    assert "R_HJC" not in avg.heights
    with pytest.raises(MissingDataError, match=r"present with gaps longer than --max-gap.*: R_HJC"):
        gm.vertical_stiffness(avg)


# --- the hip-joint centre from the pelvis markers (Harrington et al. 2007) ----------------------------------------


@pytest.mark.parametrize("name", ["walking1.trc", "walking2.trc", "walking4.trc"])
def test_harrington_hip_centres_against_addbio_markers(name):
    from gaitmodels.gait.kinematics import harrington_hip_centres

    p = gm.read_trial(shared_data("addbio_subject4", name)).markers.positions
    psis = 0.5 * (p["r.PSIS"] + p["L.PSIS"])
    hjc = harrington_hip_centres(p["r.ASIS"], p["L.ASIS"], psis)
    for side, marker in (("right", "R_HJC"), ("left", "L_HJC")):
        err = np.linalg.norm(hjc[side] - p[marker], axis=1)
        assert np.nanmean(err) < 0.020 and np.nanmax(err) < 0.022, (side, 1e3 * np.nanmean(err))
    # the anatomy: 5–10 cm below mid-ASIS as the real centre (~8.9 cm), each on its own side, behind the ASIS line
    mid = 0.5 * (p["r.ASIS"] + p["L.ASIS"])
    drop = np.nanmean(mid[:, 2] - hjc["right"][:, 2])
    assert 0.05 < drop < 0.10 and drop == pytest.approx(np.nanmean(mid[:, 2] - p["R_HJC"][:, 2]), abs=0.015)
    lateral = p["r.ASIS"] - p["L.ASIS"]
    assert np.nanmean(np.sum((hjc["right"] - mid) * lateral, axis=1)) > 0
    assert np.nanmean(np.sum((hjc["left"] - mid) * lateral, axis=1)) < 0
    forward = mid - psis
    assert np.nanmean(np.sum((hjc["right"] - mid) * forward, axis=1)) < 0


def test_a_missing_hip_centre_is_derived_and_said(addbio, tmp_path):
    src, forces = addbio
    hips = ("R_HJC", "R_HJC_reg", "L_HJC", "L_HJC_reg")
    none = _gappy(src, tmp_path / "walking4.trc", {}, drop=hips)
    avg = average_cycle(gm.read_trial(none, forces=forces, mass_kg=ADDBIO_MASS_KG))
    assert set(avg.derived_markers) == {"RHJC", "LHJC"}
    assert "Harrington et al. 2007" in avg.to_dict()["derived_markers"]["RHJC"]
    assert any(n.startswith("RHJC derived:") for n in avg.notes)
    real = average_cycle(gm.read_trial(src, forces=forces, mass_kg=ADDBIO_MASS_KG))
    for derived, marker in (("RHJC", "R_HJC"), ("LHJC", "L_HJC")):  # heights within 2 cm of the real centres
        assert np.abs(avg.heights[derived].mean - real.heights[marker].mean).max() < 0.02
    res = gm.vertical_stiffness(avg)
    assert res.signals.markers_used["hip_right"] == "RHJC"
    length = gm.gait.kinematics.leg_length(replace(avg.subject, leg_length_m=None), cycle=avg)
    assert length is not None and "hip-joint-centre height" in length.source
    assert length.value_m == pytest.approx(0.885, abs=0.02)  # the real HJC markers give 0.885 m
