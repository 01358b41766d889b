"""The gait pipeline on the real recordings in ../shared/data: events, windows, averaged cycles, CoM, belt speed."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.constants import G
from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError
from gaitmodels.gait.averaging import average_cycle
from gaitmodels.gait.cycles import detect_gait_events, estimate_mass, mass_from_force
from gaitmodels.gait.events import EventOptions, detect_stances
from gaitmodels.io import read_trial
from gaitmodels.models.templates.options import protocol_cycle_options


def with_mass(trial, mass, leg=None):
    return trial.with_subject(replace(trial.subject, mass_kg=mass, leg_length_m=leg or trial.subject.leg_length_m))


@pytest.fixture(scope="module")
def camargo():
    trial = with_mass(read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot")), 74.8, 0.95)
    return trial, detect_gait_events(trial)


@pytest.fixture(scope="module")
def gait2354():
    trial = with_mass(read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc")), 72.6)
    return trial, detect_gait_events(trial)


def test_camargo_speed_plateaus_are_separate_windows(camargo):
    trial, ev = camargo
    strides = [w.mean_stride_s for w in ev.windows]
    assert strides == pytest.approx([1.56, 1.01, 0.905, 1.24], abs=0.02)  # the plateaus of the data README
    assert all(w.n_cycles >= 15 for w in ev.windows)
    for w in ev.windows:  # a window is contiguous cycles, all near its mean stride time
        d = np.array([ev.cycles[i].duration_s for i in w.cycle_indices])
        assert np.all(np.diff(w.cycle_indices) == 1)
        assert np.abs(d - np.median(d)).max() < 0.1 * np.median(d)
    # windows do not overlap
    assert all(a.end_s <= b.start_s + 1e-9 for a, b in zip(ev.windows[:-1], ev.windows[1:]))


def test_camargo_default_window_is_the_longest_and_never_mixes(camargo):
    trial, ev = camargo
    avg = average_cycle(trial, events=ev)
    longest = max(ev.windows, key=lambda w: w.n_cycles)
    assert avg.window == longest and avg.n_cycles == longest.n_cycles
    assert avg.duration_s == pytest.approx(longest.mean_stride_s)
    assert 0.55 <= avg.duty_factor <= 0.65
    ds = avg.phase_durations_s[[0, 2]] / avg.duration_s
    assert np.all((ds >= 0.06) & (ds <= 0.15))
    assert avg.phase_durations_s.sum() == pytest.approx(avg.duration_s)
    first = average_cycle(trial, events=ev, window=0)
    assert first.duration_s == pytest.approx(1.56, abs=0.02)
    with pytest.raises(InvalidParameterError, match="window 9 does not exist"):
        average_cycle(trial, events=ev, window=9)


def test_camargo_mass_balance_and_grf_com(camargo):
    trial, ev = camargo
    est = mass_from_force(ev)
    assert est is not None and est[1] >= 100
    assert est[0] == pytest.approx(74.8, rel=0.05)  # README: the mean force corresponds to ~77 kg
    avg = average_cycle(trial, events=ev)
    assert avg.com_method == "grf"
    assert avg.belt_speed.source == "centre of pressure"
    assert 1.2 < avg.speed_m_s < 2.0
    # CoM from GRF: the vertical excursion of walking (2–6 cm), mean height = the leg length given
    assert 0.02 < np.ptp(avg.com_z.mean) < 0.06
    assert np.mean(avg.com_z.mean) == pytest.approx(0.95, abs=1e-3)
    # belt frame: x_hum = x_lab + v_belt t progresses at the belt speed
    assert avg.com_x.mean[-1] / avg.duration_s == pytest.approx(avg.speed_m_s, rel=1e-3)
    # Fourier fits reproduce the averaged CoM
    assert np.abs(avg.com_fourier_z(avg.time) - avg.com_z.mean).max() < 5e-4
    assert np.abs(avg.com_fourier_x(avg.time) - avg.com_x.mean).max() < 5e-4


def test_gait2354_single_cycle_with_estimated_belt_speed(gait2354):
    trial, ev = gait2354
    assert trial.treadmill is True and trial.belt_speed_m_s is None
    assert len(ev.cycles) == 1
    c = ev.cycles[0]
    assert c.start_s == pytest.approx(0.61, abs=0.01) and c.end_s == pytest.approx(1.84, abs=0.01)  # README
    assert np.all(c.phase_durations_s > 0.1)
    avg = average_cycle(trial, events=ev)
    assert avg.com_method == "pelvis" and avg.belt_speed.source == "foot markers"
    assert avg.speed_m_s == pytest.approx(1.13, abs=0.05)
    assert 0.9 < np.mean(avg.com_z.mean) < 1.1  # pelvis height
    # mean total vertical force over the whole cycle = body weight (both feet on the belts' plates)
    est = mass_from_force(ev)
    assert est[0] == pytest.approx(72.6, rel=0.02)


def test_one_cycle_has_no_sd_and_many_cycles_do(gait2354, camargo):
    # one cycle has no spread: its SDs are NaN (None in JSON), never the 0 of a perfectly repeatable gait
    one = average_cycle(gait2354[0], events=gait2354[1])
    assert one.n_cycles == 1 and np.isnan(one.duration_sd_s) and np.isnan(one.phase_durations_sd_s).all()
    assert np.isnan(one.com_z.sd).all() and np.isfinite(one.com_z.mean).all()
    doc = one.to_dict()
    assert doc["cycle_duration_sd_s"] is None and doc["phase_durations_sd_s"] == [None] * 4
    many = average_cycle(camargo[0], events=camargo[1])
    assert many.n_cycles > 20 and 0 < many.duration_sd_s < 0.05 and np.isfinite(many.com_z.sd).all()
    stride = [camargo[1].cycles[i].duration_s for i in many.window.cycle_indices]
    assert many.duration_sd_s == pytest.approx(np.std(stride, ddof=1), rel=1e-9)


def test_grf_com_leaves_out_a_cycle_with_a_stance_no_plate_saw():
    # BMC walk1: the first of the window's two cycles has a right stance off the plates (its force cannot be
    # integrated), the second the right forefoot past plate 4's edge at push-off: no cycle left, and it says why
    folder = "bmc_walk"
    trial = with_mass(read_trial(shared_data(folder, "walk1.trc"), forces=shared_data(folder, "walk1.forces")), 72.5)
    with pytest.raises(InsufficientDataError) as err:
        average_cycle(trial, com="grf")
    assert re.search(r"cycle 0 \(0\.2\d–1\.3\d s\): a right foot stance no force plate saw", str(err.value))
    assert "cycle 1 (1.31–2.39 s): the right foot partly off plate 4" in str(err.value)
    assert average_cycle(trial).com_method == "pelvis"  # the default uses the markers


def test_cop_belt_speed_is_biased_low(gait2354):
    """The poorer COP estimate, measured against the foot-marker estimate on the same trial."""
    from gaitmodels.gait import com

    trial, ev = gait2354
    c = ev.cycles[0]
    ff = ev.foot_forces
    right = com.belt_speed_from_cop(ff.time, ff.cop["right"][:, 0], [(c.events_s[1], c.events_s[2])])
    markers = average_cycle(trial, events=ev).belt_speed.value_m_s
    bias = right / markers - 1
    assert -0.35 < bias < -0.15  # ≈ −25%: the COP rolls forward along the foot in stance


@pytest.mark.parametrize(
    ("folder", "name", "mass", "n_cycles"),
    [
        ("bmc_walk", "walk1.trc", 72.5, 2),
        ("addbio_subject4", "walking4.trc", 62.6, 1),
        ("c3d_gait", "Gait.c3d", 70.0, 1),
    ],
)
def test_overground_cycles_mix_plate_and_marker_events(folder, name, mass, n_cycles):
    trial = with_mass(read_trial(shared_data(folder, name)), mass)
    ev = detect_gait_events(trial)
    assert len(ev.cycles) == n_cycles
    assert any(f.source == "kinematic" for f in ev.footfalls)  # stances off the plates
    avg = average_cycle(trial, events=ev)
    assert 0.55 <= avg.duty_factor <= 0.68
    assert np.all(avg.phase_durations_s[[0, 2]] / avg.duration_s < 0.2)
    assert 1.0 < avg.speed_m_s < 1.6
    assert 0.85 < np.mean(avg.com_z.mean) < 1.1


def test_kelly2024_smoothing_keeps_the_one_cycle_of_a_short_recording():
    """walking4 starts in swing 11 ms before a heel strike: the authors' 66.7 ms moving mean keeps its one cycle."""
    trial = with_mass(read_trial(shared_data("addbio_subject4", "walking4.trc")), 62.6)
    strikes = {}
    for protocol in ("gaitmodels", "kelly2024"):
        avg = average_cycle(trial, options=replace(protocol_cycle_options(protocol), min_cycles=1))
        assert avg.n_cycles == 1
        strikes[protocol] = np.array([avg.window.start_s, avg.window.end_s])
    assert strikes["gaitmodels"] == pytest.approx([0.0114, 1.1309], abs=1e-4)
    # the first heel strike, 4 ms into the record, moves less (window narrowed at the end) than the second, which
    # moves as every interior touchdown does (unchanged by the end rule)
    assert (strikes["kelly2024"] - strikes["gaitmodels"]) * 1000 == pytest.approx([-7.1, -23.3], abs=0.2)


def test_kelly2024_smoothing_at_the_ends_leaves_the_camargo_events(camargo):
    trial, _ = camargo
    for plate in trial.plates:
        # the old rule inline: MATLAB's movmean, the window truncated on the missing side at the ends
        f = np.nan_to_num(plate.vertical)
        k = int(round(20 / 300 / np.median(np.diff(plate.time))))
        c, i = np.concatenate([[0.0], np.cumsum(f)]), np.arange(len(f))
        lo, hi = np.maximum(i - k // 2, 0), np.minimum(i + (k - 1) // 2 + 1, len(f))
        old = detect_stances(plate.time, (c[hi] - c[lo]) / (hi - lo), 74.8 * G)
        new = detect_stances(plate.time, plate.vertical, 74.8 * G, EventOptions(smoothing_window_s=20 / 300))
        assert len(new) == len(old) > 100 and new.threshold_n == old.threshold_n
        # no camargo event lies within half a window of the record's ends: every one is unchanged, bit for bit
        assert np.array_equal(new.touchdown_s, old.touchdown_s, equal_nan=True)
        assert np.array_equal(new.liftoff_s, old.liftoff_s, equal_nan=True)


def test_feet_are_assigned_by_marker_events():
    trial = with_mass(read_trial(shared_data("bmc_walk", "walk1.trc")), 72.5)
    ev = detect_gait_events(trial)
    plates = [(f.foot, f.source) for f in ev.footfalls if f.source != "kinematic"]
    # heel markers: left lands on plate 6, right on 5, left on 3, right on 4
    assert plates == [("left", "plate 6"), ("right", "plate 5"), ("left", "plate 3"), ("right", "plate 4")]


def test_missing_mass_names_the_estimate():
    trial = read_trial(shared_data("bmc_walk", "walk1.trc"))
    assert trial.subject.mass_kg is None
    est = estimate_mass(trial)
    assert est is not None and est[0] == pytest.approx(72.5, abs=1.0)
    with pytest.raises(MissingDataError, match=r"pass --mass 72\.\d"):
        detect_gait_events(trial)


def test_noisy_offset_baseline_single_foot_signal():
    """gatk_vgrf: one foot, ~46 stances, baseline dipping to −23 N between stances."""
    trial = read_trial(shared_data("gatk_vgrf", "example_vertical_grf.csv"))
    from gaitmodels.gait.events import detect_stances

    plate = trial.plates[0]
    st = detect_stances(plate.time, plate.vertical, 70 * G)
    assert 44 <= st.complete.sum() <= 47
    stride = np.diff(st.touchdown_s[st.complete])
    stance = (st.liftoff_s - st.touchdown_s)[st.complete]
    assert np.median(stride) == pytest.approx(1.19, abs=0.05)
    assert 0.6 < np.median(stance / np.median(stride)) < 0.7


@pytest.mark.parametrize("name", ["walk1.trc", "walk2.trc"])
def test_right_side_is_right_in_the_lab_frame(name):
    """walk1.trc reads mirrored (right-side markers on the left of a right-handed frame); walk2.trc does not.
    In the lab frame both have the right side at y < 0, and forces/COP follow the same transform."""
    from gaitmodels.markers import get_marker

    trial = read_trial(shared_data("bmc_walk", name))
    m = trial.markers
    for pair in ("ASI", "PSI", "HEE"):
        assert np.nanmedian(get_marker(m, "R" + pair)[:, 1] - get_marker(m, "L" + pair)[:, 1]) < -0.05
    assert ("MIRRORED" in trial.notes["lab_transform"]) == (name == "walk1.trc")
    # the COP of each stance lies under the foot that made it
    trial = with_mass(trial, 72.5)
    ev = detect_gait_events(trial)
    for f in ev.footfalls:
        if f.source == "kinematic" or not np.isfinite(f.liftoff_s) or not np.isfinite(f.touchdown_s):
            continue
        plate = next(p for p in trial.plates if p.name == f.source)
        mid = 0.5 * (f.touchdown_s + f.liftoff_s)
        cop_y = np.nanmedian(plate.cop[np.abs(plate.time - mid) < 0.1, 1])
        heel_y = np.nanmedian(get_marker(m, ("R" if f.foot == "right" else "L") + "HEE")[:, 1])
        assert abs(cop_y - heel_y) < 0.08


def _with_pelvis_gap(trial, start_s, end_s):
    """The trial with every pelvis marker missing between start_s and end_s (a real lab's occlusion)."""
    from dataclasses import replace as _replace

    from gaitmodels.trial import Markers

    m = trial.markers
    gap = (m.time >= start_s) & (m.time <= end_s)
    pos = {n: (np.where(gap[:, None], np.nan, p) if any(k in n.upper() for k in ("ASI", "PSI", "SACR", "SACRAL"))
               else p) for n, p in m.positions.items()}
    return _replace(trial, markers=Markers(m.time, pos, m.rate_hz))


def test_a_pelvis_gap_never_makes_an_overground_trial_a_treadmill():
    # addbio walking4 is overground: with the pelvis occluded the feet still show the progression
    import gaitmodels as gm

    trial = gm.read_trial(shared_data("addbio_subject4", "walking4.trc"), mass_kg=62.6, leg_length_m=0.89)
    trial = replace(trial, treadmill=None)  # as a source that does not say
    gappy = _with_pelvis_gap(trial, 0.3, 0.9)
    # (its cycle has a stance off the plates, so no GRF CoM: the pelvis CoM bridges the gap; the verdict is the feet)
    cycle = gm.average_cycle(gappy, com="pelvis", max_gap_s=1.0)
    assert not cycle.treadmill and cycle.belt_speed is None
    note = next(n for n in cycle.notes if n.startswith("treadmill/overground"))
    # the walking speed through the gap comes from the feet: the window lies in a straight pass at 1.2 m/s
    assert "taken as overground" in note and "straight pass 0" in note and "1.20 m/s (from the feet)" in note
    # gait2354 is on a treadmill: with the pelvis occluded its heel marker barely travels
    treadmill = gm.read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"), mass_kg=72.6,
                              leg_length_m=1.067)
    on_belt = gm.average_cycle(_with_pelvis_gap(replace(treadmill, treadmill=None), 0.0, 3.0), com="grf")
    assert on_belt.treadmill and any("foot's marker" in n and "progresses at" in n for n in on_belt.notes)
    # camargo has force only: a belt plate records every stance
    camargo = gm.read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), mass_kg=74.8,
                            leg_length_m=0.95)
    assert gm.average_cycle(replace(camargo, treadmill=None)).treadmill


def test_average_cycle_keeps_every_cycle_on_the_normalised_time():
    import gaitmodels as gm

    cycle = gm.average_cycle(gm.read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"),
                                           mass_kg=74.8, leg_length_m=0.95))
    n = cycle.n_cycles
    assert n == 38 and cycle.per_cycle["com_z_m"].shape == (n, cycle.time.size)
    np.testing.assert_allclose(cycle.per_cycle["com_z_m"].mean(axis=0), cycle.com_z.mean, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cycle.per_cycle["com_x_m"].std(axis=0, ddof=1), cycle.com_x.sd, atol=1e-12)
    foot = cycle.lead_foot
    np.testing.assert_allclose(np.nanmean(cycle.per_cycle[f"force_z_{foot}_n"], axis=0), cycle.force_z[foot].mean,
                               atol=1e-9)
    assert len(repr(cycle)) < 1000  # the per-cycle arrays stay out of the repr
