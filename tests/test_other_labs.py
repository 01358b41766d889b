"""Recordings as other labs make them (issue 11), built by the tests from the shared recordings: a there-and-back
overground trial (standing, a pass, a U-turn, a pass back), marker gaps, kinematic heel strikes without plates,
and text exports gaitmodels does not read."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_data

import gaitmodels as gm
from gaitmodels.cli import main
from gaitmodels.gait.averaging import average_cycle
from gaitmodels.gait.cycles import detect_gait_events
from gaitmodels.io.mot import write_mot
from gaitmodels.io.trc import write_trc
from gaitmodels.trial import ForcePlate, Markers

BMC_MASS_KG = 72.5  # the bmc_walk subject's mass estimated from its force (test_gait_real)
RATE_HZ, PLATE_RATE_HZ = 150.0, 450.0


def _bmc(name: str):
    return gm.read_trial(shared_data("bmc_walk", name), mass_kg=BMC_MASS_KG)


def _pelvis(pos: dict[str, np.ndarray], frame: int) -> np.ndarray:
    return np.mean([pos[n][frame, :2] for n in ("R.ASIS", "L.ASIS", "R.PSIS", "L.PSIS")], axis=0)


def _turned(pos: dict[str, np.ndarray], centre: np.ndarray, angle: np.ndarray) -> dict[str, np.ndarray]:
    """Positions (n, 3) rotated about the vertical through ``centre`` by ``angle`` (n,) [rad]."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    out = {}
    for n, p in pos.items():
        d = p[:, :2] - centre
        out[n] = np.column_stack([centre + np.hstack([c * d[:, :1] - s * d[:, 1:], s * d[:, :1] + c * d[:, 1:]]),
                                  p[:, 2]])
    return out


def there_and_back(directory: Path, *, stand_s: float = 1.0, turn_s: float = 1.5) -> tuple[Path, Path]:
    """A there-and-back overground trial from bmc_walk (lab frame, written as OpenSim .trc + .mot):

    standing → walk2 (its own pass, 1 cycle) → standing → a U-turn in place (the last pose turned 180° about the
    pelvis) → standing → walk1 turned 180° about the vertical (x and y negated about the point that makes it start
    where the turned pose stands; plates, forces and COP turned with it; 2 cycles) → standing.
    Between a standing pose and the next pass the markers blend linearly over 0.4 s (no swing arc).
    """
    first, second = _bmc("walk2.trc"), _bmc("walk1.trc")
    names = [n for n in second.markers.names
             if n in first.markers.positions and np.isfinite(first.markers.positions[n]).all()
             and np.isfinite(second.markers.positions[n]).all()]
    a = {n: first.markers.positions[n] for n in names}
    b = {n: second.markers.positions[n] for n in names}
    end = _pelvis(a, -1)
    q = 0.5 * (end + _pelvis(b, 0))  # b turned 180° about q starts where a ends
    b = _turned(b, q, np.full(len(second.markers.time), np.pi))

    def hold(pose: dict[str, np.ndarray], frame: int, seconds: float) -> dict[str, np.ndarray]:
        k = round(seconds * RATE_HZ)
        return {n: np.repeat(p[frame:frame + 1] if frame >= 0 else p[frame:], k, axis=0) for n, p in pose.items()}

    def blend(p0: dict[str, np.ndarray], p1: dict[str, np.ndarray], seconds: float = 0.4) -> dict[str, np.ndarray]:
        w = np.linspace(0, 1, round(seconds * RATE_HZ) + 2)[1:-1, None]
        return {n: (1 - w) * p0[n][-1] + w * p1[n][0] for n in p0}

    still = hold(a, 0, stand_s)
    after = hold(a, -1, stand_s)
    k_turn = round(turn_s * RATE_HZ)
    turn = _turned(hold(a, -1, turn_s), end, np.pi * (1 - np.cos(np.linspace(0, np.pi, k_turn))) / 2)
    turned = hold(turn, -1, stand_s)
    tail = hold(b, -1, stand_s)
    parts = [still, blend(still, a), a, after, turn, turned, blend(turned, b), b, tail]
    kinds = ["still", "blend", "first", "still", "still", "still", "blend", "second", "still"]
    markers = {n: np.vstack([p[n] for p in parts]) for n in names}
    n_frames = len(markers[names[0]])
    time = np.arange(n_frames) / RATE_HZ
    # plates: loaded only during the passes (3 force samples per marker frame), turned with the pass back
    plates = []
    for pa, pb in zip(first.plates, second.plates):
        f, cop, mz = [], [], []
        for part, kind in zip(parts, kinds):
            k = 3 * len(next(iter(part.values())))
            if kind == "first":
                f.append(pa.force[:k]), cop.append(pa.cop[:k]), mz.append(pa.free_moment[:k])
            elif kind == "second":
                f.append(pb.force[:k] * [-1, -1, 1]), mz.append(pb.free_moment[:k])
                cop.append(np.column_stack([2 * q - pb.cop[:k, :2], pb.cop[:k, 2]]))
            else:
                f.append(np.zeros((k, 3))), cop.append(np.full((k, 3), np.nan)), mz.append(np.zeros(k))
        plates.append(ForcePlate(pa.name, np.arange(3 * n_frames) / PLATE_RATE_HZ, np.vstack(f), np.vstack(cop),
                                 PLATE_RATE_HZ, np.concatenate(mz)))
    trc = write_trc(directory / "there_and_back.trc", Markers(time, markers, RATE_HZ))
    mot = write_mot(directory / "there_and_back_grf.mot", plates)
    return trc, mot


@pytest.fixture(scope="module")
def round_trip(tmp_path_factory):
    return there_and_back(tmp_path_factory.mktemp("there_and_back"))


# the construction's times [s]: walk2 is frames [1.4, 3.073) s, walk1 (turned) from frame 1046 (6.973 s) to 9.393 s
FIRST_PASS, SECOND_PASS = (1.4, 3.07), (1046 / RATE_HZ, 9.40)


def _cycles(capsys, *args: str) -> tuple[int, dict]:
    code = main(["cycles", *args, "--mass", str(BMC_MASS_KG), "--json"])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if code == 0 else {"error": out.err})


def test_there_and_back_averages_the_longest_straight_pass(round_trip, capsys):
    trc, mot = round_trip
    code, out = _cycles(capsys, str(trc), "--forces", str(mot))
    assert code == 0, out
    passes = out["passes"]
    assert len(passes) == 2
    heading = abs((passes[1]["heading_deg"] - passes[0]["heading_deg"] + 180) % 360 - 180)
    assert heading == pytest.approx(180, abs=5)  # a pass there and a pass back
    assert all(0.8 < p["speed_m_s"] < 1.3 for p in passes)  # median, the ramps into and out of standing included
    for p, (a, b) in zip(passes, (FIRST_PASS, SECOND_PASS)):  # no pass reaches into the standing or the turn
        assert a - 0.5 <= p["start_s"] and p["end_s"] <= b + 0.5
    # every window lies in one pass; stride-time SD stays that of steady walking (was 0.8 s across passes)
    for w in out["windows"]:
        p = passes[w["pass"]]
        assert p["start_s"] <= w["start_s"] and w["end_s"] <= p["end_s"]
        assert (w["sd_stride_time_s"] is None) if w["cycles"] == 1 else w["sd_stride_time_s"] < 0.02  # 1: no SD
    # the default is the longest window: walk1's 2 cycles on the pass back, overground, forward speed > 0
    walk1 = average_cycle(_bmc("walk1.trc"))
    assert out["n_cycles"] == 2 and out["pass"]["index"] == 1
    assert out["treadmill"] is False and out["belt_speed_m_s"] is None
    assert out["speed_m_s"] == pytest.approx(walk1.speed_m_s, abs=0.03)
    assert out["duty_factor"] == pytest.approx(walk1.duty_factor, abs=0.01)
    assert any(n.startswith("2 straight pass(es)") for n in out["notes"])
    # the pass there, chosen by window, is walk2's walking
    code, first = _cycles(capsys, str(trc), "--forces", str(mot), "--window", "0")
    assert code == 0 and first["pass"]["index"] == 0
    assert first["speed_m_s"] == pytest.approx(average_cycle(_bmc("walk2.trc")).speed_m_s, abs=0.03)


def test_the_pass_back_reads_forward(round_trip):
    """On the pass back the CoM progresses forward and the fore-aft force brakes, then propels (as on the pass
    there): fore-aft is the pass's heading, not lab +x."""
    trial = gm.read_trial(round_trip[0], forces=round_trip[1], mass_kg=BMC_MASS_KG)
    ev = detect_gait_events(trial)
    for w in range(len(ev.windows)):
        avg = average_cycle(trial, events=ev, window=w)
        assert np.all(np.diff(avg.com_x.mean) > 0)
        fx = avg.force_x[avg.lead_foot].mean
        stance = int(avg.duty_factor * len(fx))
        assert np.nanmean(fx[: stance // 4]) < -20 and np.nanmean(fx[3 * stance // 4 : stance]) > 20
    # the stances on plates are on the foot the heel markers say, on both passes
    plates = [(f.touchdown_s - SECOND_PASS[0], f.foot) for f in ev.footfalls
              if f.source != "kinematic" and f.touchdown_s > SECOND_PASS[0]]
    walk1 = [(f.touchdown_s, f.foot) for f in detect_gait_events(_bmc("walk1.trc")).footfalls
             if f.source != "kinematic"]
    assert [f for _, f in plates] == [f for _, f in walk1] == ["left", "right", "left", "right"]
    np.testing.assert_allclose([t for t, _ in plates], [t for t, _ in walk1], atol=1e-6)


def test_roll_factor_on_the_pass_back_is_walk1s(round_trip):
    """The roll factor of a there-and-back trial: the steps of the averaged pass (walk1 turned), heel positions along
    the pass and sagittal angles in its walking frame — the same as walk1 on its own."""
    from gaitmodels.models.rocker.recording import analyse_recording

    trial = gm.read_trial(round_trip[0], forces=round_trip[1], mass_kg=BMC_MASS_KG)
    cycle = average_cycle(trial)
    a = analyse_recording(trial, cycle=cycle, foot_length_m=0.25)
    walk1 = _bmc("walk1.trc")
    b = analyse_recording(walk1, cycle=average_cycle(walk1), foot_length_m=0.25)
    # walk1's steps, found again at its own times on the pass back (the frames before the pass add two earlier
    # steps the standalone file starts too late for; its last strike sits against the held end pose)
    assert a.steps.n_skipped == 0 and set(a.steps.style) == {"inverted_pendulum"} and a.steps.n_steps >= 3
    shifted = a.steps.strike_time_s - SECOND_PASS[0]
    same = [int(np.argmin(abs(shifted - t))) for t in b.steps.strike_time_s[:-1]]
    np.testing.assert_allclose(shifted[same], b.steps.strike_time_s[:-1], atol=0.02)
    np.testing.assert_allclose(a.steps.step_length_m[same], b.steps.step_length_m[:-1], atol=2e-3)
    assert a.median_roll_factor == pytest.approx(b.median_roll_factor, abs=0.05)
    assert any(n.startswith("steps of straight pass 1 only") for n in a.notes)
    pa, pb = a.characteristic_points_deg(), b.characteristic_points_deg()
    assert pa is not None and pb is not None
    for name, v in pb["median"].items():  # the knee and hip angles keep their sign on the pass back
        assert pa["median"][name] == pytest.approx(v, abs=3.0), name


def test_inspect_reads_a_there_and_back_trial_as_overground_and_not_mirrored(round_trip, capsys):
    """Issue 22: the passes there and back cancel in one progression slope over the record (0.07 m/s: "treadmill
    unknown: no walking in the markers"), and the pass back put the right markers on the lab's left ("MIRRORED").
    Per-second progression and left taken from where the pelvis faces read it as written: overground, forward +X
    (the pass there), right-handed."""
    trc, mot = round_trip
    assert main(["inspect", str(trc), "--forces", str(mot), "--json"]) == 0
    notes = json.loads(capsys.readouterr().out)["notes"]
    assert notes["treadmill"].startswith("overground: pelvis progression 1.1"), notes["treadmill"]
    assert notes["source_axes"] == "vertical +Y, forward +X"
    assert notes["lab_transform"] == "x = +X, y = -Z, z = +Y (source axes; right-handed)"


def test_standing_gives_no_cycle_and_a_pelvis_gap_no_treadmill(round_trip, capsys):
    trc, mot = round_trip
    code, out = _cycles(capsys, str(trc), "--forces", str(mot), "--end", "1.3")  # standing only
    assert code == 2 and "no stance on any force plate" in out["error"]
    # the pass there, then standing and the turn: the cycles are the pass's only
    code, out = _cycles(capsys, str(trc), "--forces", str(mot), "--end", "6.5")
    assert code == 0 and len(out["passes"]) == 1 and out["pass"]["end_s"] < FIRST_PASS[1] + 0.5
    assert out["n_cycles"] == 1 and out["cycle_duration_sd_s"] is None  # one cycle: no SD (never 0)
    # the pelvis occluded for 0.6 s in the pass back: the feet carry the pass through the gap; still overground
    trial = gm.read_trial(trc, forces=mot, mass_kg=BMC_MASS_KG)
    m = trial.markers
    gap = (m.time > 7.6) & (m.time < 8.2)
    pos = {n: np.where(gap[:, None], np.nan, p) if "ASIS" in n or "PSIS" in n else p for n, p in m.positions.items()}
    gappy = replace(trial, markers=Markers(m.time, pos, m.rate_hz))
    ev = detect_gait_events(gappy)
    assert [p.source for p in ev.passes] == ["pelvis", "pelvis and feet"]
    avg = average_cycle(gappy, events=ev, com="pelvis", max_gap_s=1.0)  # a stance off the plates: no GRF CoM
    assert not avg.treadmill and avg.belt_speed is None and avg.window.pass_index == 1
    assert trial.treadmill is False  # the reader sees the passes (per-second progression), no pass-based fallback


def test_a_marker_gap_leaves_one_cycle_out_of_that_marker_only():
    """bmc walk1: the right greater trochanter (the stiffness model's hip) unseen for 0.2 s of its first cycle."""
    trial = _bmc("walk1.trc")
    m = trial.markers
    hip = "R.GTR"
    gap = (m.time > 0.5) & (m.time < 0.7)
    pos = dict(m.positions) | {hip: np.where(gap[:, None], np.nan, m.positions[hip])}
    gappy = replace(trial, markers=Markers(m.time, pos, m.rate_hz))
    whole, avg = average_cycle(trial), average_cycle(gappy)
    assert avg.n_cycles == whole.n_cycles == 2
    assert avg.marker_cycles[hip] == 1 and avg.marker_cycles["L.GTR"] == 2
    assert avg.to_dict()["marker_cycles"][hip] == 1
    assert any(f"{hip} 1/2" in n for n in avg.notes)
    # that marker's height is the second cycle's; the others are unchanged
    second = average_cycle(trial.cropped(1.2, None))
    np.testing.assert_allclose(avg.heights[hip].mean, second.heights[hip].mean, atol=2e-3)
    np.testing.assert_array_equal(avg.heights["L.GTR"].mean, whole.heights["L.GTR"].mean)
    stiffness = gm.vertical_stiffness(avg)
    assert stiffness is not None


def _touchdown_bias_ms(trial) -> list[float]:
    """Kinematic − force touchdown [ms] of each plate stance with a heel strike of the same foot within 0.15 s."""
    ev = detect_gait_events(trial, require_cycle=False)
    out = []
    for f in ev.footfalls:
        if f.source != "kinematic" and np.isfinite(f.touchdown_s):
            k = [x.touchdown_s for x in ev.kinematic_footfalls
                 if x.foot == f.foot and abs(x.touchdown_s - f.touchdown_s) < 0.15]
            out += [1000 * (k[0] - f.touchdown_s)] if k else []
    return out


def test_kinematic_heel_strike_bias_is_measured_and_reported(tmp_path, capsys):
    from gaitmodels.gait.cycles import KINEMATIC_BIAS_NOTE, KINEMATIC_TOUCHDOWN_BIAS_S

    recordings = [("bmc_walk", "walk1.trc", BMC_MASS_KG), ("bmc_walk", "walk2.trc", BMC_MASS_KG),
                  *(("addbio_subject4", f"walking{i}.trc", 62.6) for i in (1, 2, 4)),
                  ("opensim_gait2354", "subject01_walk1.trc", 72.6), ("c3d_gait", "Gait.c3d", 70.0)]
    bias = np.concatenate([_touchdown_bias_ms(gm.read_trial(shared_data(d, n), mass_kg=m)) for d, n, m in recordings])
    assert len(bias) == 16
    median, lo, hi = (1000 * b for b in KINEMATIC_TOUCHDOWN_BIAS_S)
    assert np.median(bias) == pytest.approx(median, abs=1.0)
    assert bias.min() == pytest.approx(lo, abs=1.0) and bias.max() == pytest.approx(hi, abs=1.0)
    # a marker-only export of bmc walk1: the events are kinematic and the cycle says what that costs
    trc = write_trc(tmp_path / "walk1_markers_only.trc", _bmc("walk1.trc").markers)
    code, out = _cycles(capsys, str(trc))
    assert code == 0 and KINEMATIC_BIAS_NOTE in out["notes"] and "+9 ms (median; +2…+20 ms" in KINEMATIC_BIAS_NOTE
    # with plates, the note comes with the stances that no plate saw
    assert KINEMATIC_BIAS_NOTE in detect_gait_events(_bmc("walk1.trc")).notes


def test_a_one_leg_one_plate_text_export_is_named_not_misread(tmp_path, capsys):
    """Another lab's text export (tab-separated, Time, one leg's landmarks and one plate, in mm and N) looks like
    a WBDS marker file by its first column; it is named for what it is, with the supported formats."""
    trial = gm.read_trial(shared_data("addbio_subject4", "walking4.trc"))
    m, plate = trial.markers, trial.plates[0]
    legs = ["R_HJC", "r_knee", "r_ankle", "r_calc", "r_5meta", "r_toe"]  # the right leg's landmarks
    cols, head = [m.time], ["Time"]
    for n in legs:
        cols += list(1000 * m.positions[n].T)
        head += [n + a for a in "XYZ"]
    force = np.array([np.interp(m.time, plate.time, plate.force[:, k]) for k in range(3)])
    cols += list(force) + list(np.zeros((3, m.time.size)))
    head += ["Fx", "Fy", "Fz", "COPx", "COPy", "COPz"]
    path = tmp_path / "S01_walk_export.txt"
    rows = ["\t".join(f"{v:.6g}" for v in row) for row in np.column_stack(cols)]
    path.write_text("\t".join(head) + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    code = main(["inspect", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    msg = " ".join(err.split())
    assert "this looks like a text export with markers and forces in one table" in msg
    assert f"{len(legs)} marker(s) of the right side only" in msg and "force columns Fx, Fy, Fz, COPx" in msg
    assert "which gaitmodels does not read; supported: OpenSim .trc/.mot/.sto, C3D" in msg
    assert "lacks one of its X, Y, Z columns" not in msg
    # a real WBDS marker header still reads as one
    from gaitmodels.io.reader import detect_format

    assert detect_format(shared_data("wbds_format", "WBDS01walkT05mkr_head.txt")) == "wbds_mkr"


def test_slow_walking_window_keeps_its_fore_aft_axis_when_read_on_its_own(tmp_path):
    """camargo's first steady window (0.35 m/s) written as its own .mot: the fore-aft axis is the one whose
    braking-then-propulsion sign agrees over the stances (Z, 45 of 46), not the one with the larger horizontal
    force variation (X, which split the stances 28/18 and swapped the feet: 1 cycle instead of 22)."""
    src = shared_data("camargo_treadmill", "treadmill_01_01_grf.mot")
    full = gm.read_trial(src, mass_kg=74.8, leg_length_m=0.95)
    first = detect_gait_events(full).windows[0]
    lines = src.read_text(encoding="utf-8").splitlines()
    end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    rows = [r for r in lines[end + 2:] if r.strip() and first.start_s - 0.5 <= float(r.split()[0]) <= first.end_s + 0.5]
    head = [f"nRows={len(rows)}" if h.startswith("nRows=") else h for h in lines[: end + 1]]
    path = tmp_path / "camargo_window1_grf.mot"
    path.write_text("\n".join([*head, lines[end + 1], *rows]) + "\n", encoding="utf-8")
    alone = gm.read_trial(path, mass_kg=74.8, leg_length_m=0.95)
    assert alone.notes["source_axes"] == full.notes["source_axes"] == "vertical +Y, forward -Z"
    assert "in 45 of 46 stances" in alone.notes["forward"]
    cycle = average_cycle(alone)
    assert cycle.n_cycles == first.n_cycles == 22
    assert cycle.speed_m_s == pytest.approx(0.35, abs=0.02)


# ---- issue 22: the frame read from walking, not from marker medians --------------------------------------------

#: model outputs that Vicon stores as POINT entries (parameter → label → (x, y, z) value scale: deg, N·mm/kg, W/kg,
#: N/kg) and unlabelled points metres from the walkway [mm]
MODEL_OUTPUTS = {"ANGLES": {"LKneeAngles": (30, 2, -5), "RKneeAngles": (30, -2, 5), "LHipAngles": (10, 3, 2)},
                 "MOMENTS": {"RHipMoment": (800, -200, 50), "LKneeMoment": (300, 100, -20)},
                 "POWERS": {"RHipPower": (0, 0, 1.2)}, "FORCES": {"RGroundReactionForce": (100, 50, 900)}}
FAR_POINTS = {"*34": (6000.0, -4000.0, 300.0), "*35": (-3000.0, 5000.0, 2500.0)}


def c3d_variant(path: Path, *, outputs: bool = True, processing: dict[str, float] | None = None) -> Path:
    """c3d_gait/Gait.c3d written again by ezc3d with the model outputs of :data:`MODEL_OUTPUTS` (listed in their
    POINT parameters) and the unlabelled :data:`FAR_POINTS` appended to its POINT block, and ``processing`` as
    PROCESSING parameters (Vicon's subject parameters: kg, mm)."""
    import ezc3d

    c = ezc3d.c3d(str(shared_data("c3d_gait", "Gait.c3d")))
    if outputs:
        points = c["data"]["points"]
        n = points.shape[2]
        wave = 1 + 0.5 * np.sin(2 * np.pi * np.arange(n) / 100.0)
        extra = {k: np.outer(v, wave) for group in MODEL_OUTPUTS.values() for k, v in group.items()}
        extra |= {k: np.repeat(np.array(v)[:, None], n, axis=1) for k, v in FAR_POINTS.items()}
        new = np.concatenate([points, np.ones((4, len(extra), n))], axis=1)
        new[:3, points.shape[1]:] = np.stack(list(extra.values()), axis=1)
        point = c["parameters"]["POINT"]
        c["data"]["points"] = new
        point["LABELS"]["value"] = list(point["LABELS"]["value"]) + list(extra)
        point["DESCRIPTIONS"]["value"] = list(point["DESCRIPTIONS"]["value"]) + [""] * len(extra)
        point["USED"]["value"][0] = new.shape[1]
        for group, labels in MODEL_OUTPUTS.items():
            c.add_parameter("POINT", group, list(labels))
        del c["data"]["meta_points"]  # ezc3d rebuilds the residuals for the new point count
    for name, value in (processing or {}).items():
        c.add_parameter("PROCESSING", name, [float(value)])
    c.write(str(path))
    return path


def test_c3d_model_outputs_and_unlabelled_points_are_left_out(tmp_path):
    """Gait.c3d with angles, moments, powers and a force stored as points and two unlabelled points metres away
    (the marker medians then spanned 9 m along X: "X looks vertical"): the model outputs and unlabelled points are
    left out and counted, Z is found vertical, and the cycle is the unmodified file's."""
    path = c3d_variant(tmp_path / "gait_model_outputs.c3d")
    trial = gm.read_trial(path, mass_kg=70.0)
    plain = gm.read_trial(shared_data("c3d_gait", "Gait.c3d"), mass_kg=70.0)
    assert trial.markers.names == plain.markers.names and len(trial.markers.names) == 33
    assert trial.notes["c3d_points"].startswith(
        "33 labelled marker(s) read; left out 7 model output(s) (angles: LKneeAngles, RKneeAngles, LHipAngles; "
        "moments: RHipMoment, LKneeMoment; powers: RHipPower; forces: RGroundReactionForce) and 2 unlabelled "
        "point(s) (*34, *35)")
    assert trial.notes["source_axes"] == plain.notes["source_axes"] == "vertical +Z, forward -X"
    assert trial.notes["vertical_axis"].startswith("+Z (detected: the pelvis markers (RASI, LASI, VSAC) lie 0.833 m "
                                                   "above the foot markers")
    a, b = average_cycle(trial), average_cycle(plain)
    assert a.n_cycles == b.n_cycles == 1
    assert a.speed_m_s == pytest.approx(b.speed_m_s, abs=1e-6) and a.speed_m_s == pytest.approx(1.457, abs=1e-3)
    assert a.duration_s == pytest.approx(b.duration_s, abs=1e-6)


def test_c3d_processing_parameters_are_subject_defaults(tmp_path):
    """Vicon's PROCESSING parameters (Bodymass kg, LLegLength/RLegLength and Height mm) are the subject's values,
    with their source; an unset one (0) is not used; anything the user gives overrides them."""
    path = c3d_variant(tmp_path / "gait_subject.c3d", outputs=False,
                       processing={"Bodymass": 72.0, "LLegLength": 905.0, "RLegLength": 915.0, "Height": 0.0})
    s = gm.read_trial(path).subject
    assert (s.mass_kg, s.leg_length_m, s.height_m) == (72.0, pytest.approx(0.910), None)
    assert dict(s.sources) == {"mass_kg": "C3D PROCESSING:Bodymass of gait_subject.c3d",
                               "leg_length_m": "C3D PROCESSING:LLegLength/RLegLength (mean) of gait_subject.c3d"}
    assert gm.read_trial(path).notes["c3d_processing"] == ("PROCESSING Height=0.0: unset or outside the human range, "
                                                          "not used")
    given = gm.read_trial(path, mass_kg=70.0).subject
    assert given.mass_kg == 70.0 and given.sources["mass_kg"] == "given" and given.leg_length_m == pytest.approx(0.91)
    one = c3d_variant(tmp_path / "gait_leg.c3d", outputs=False, processing={"LegLength": 930.0, "Height": 1780.0})
    s = gm.read_trial(one).subject
    assert (s.leg_length_m, s.height_m, s.mass_kg) == (pytest.approx(0.93), pytest.approx(1.78), None)


def long_overground_walk(directory: Path, *, strides: int = 4) -> tuple[Path, float, float]:
    """A long overground walk from bmc_walk/walk1 (markers only, written as .trc): its first force-plate stride
    (frames 32–197, heel strike to heel strike, 1.1 s) repeated ``strides`` times, each copy moved forward by the
    stride's displacement (1.28 m), so the walk covers 5 m. The thigh markers and medial knees are seen in the first
    stride only, the iliac crests and medial ankles in the last only (markers seen over different stretches: their
    medians lie 3.8 m apart along the walkway). Returns the path, the stride time [s] and the stride's speed
    [m/s]."""
    m = _bmc("walk1.trc").markers
    a, b = 32, 197
    shift = np.nanmedian([p[b] - p[a] for p in m.positions.values()], axis=0) * [1, 1, 0]
    pos = {k: np.vstack([p[a:b] + i * shift for i in range(strides)]) for k, p in m.positions.items()}
    n = b - a
    for k in ("R.HF", "R.TT", "L.HF", "L.TT", "R.Knee.Medial", "L.Knee.Medial"):
        pos[k][n:] = np.nan
    for k in ("L.Iliac.Crest", "R.Iliac.Crest", "R.Ankle.Medial", "L.Ankle.Medial"):
        pos[k][: (strides - 1) * n] = np.nan
    path = write_trc(directory / "long_walk.trc", Markers(np.arange(strides * n) / RATE_HZ, pos, RATE_HZ))
    return path, n / RATE_HZ, float(np.hypot(*shift[:2]) / (n / RATE_HZ))


def test_long_overground_trc_with_markers_seen_over_different_stretches(tmp_path):
    path, stride_s, stride_speed = long_overground_walk(tmp_path)
    medians = np.array([np.nanmedian(p, axis=0) for p in gm.read_trial(path).markers.positions.values()])
    assert np.ptp(medians[:, 0]) > 3.5 * np.ptp(medians[:, 2])  # what set the former check off
    trial = gm.read_trial(path, mass_kg=BMC_MASS_KG)
    assert trial.notes["source_axes"] == "vertical +Y, forward +X" and trial.treadmill is False
    assert trial.notes["vertical_axis"].startswith("+Y (detected: the pelvis markers (R.ASIS, L.ASIS, R.PSIS, "
                                                   "L.PSIS) lie 0.97 m above the foot markers")
    cycle = average_cycle(trial)
    assert cycle.n_cycles == 3  # kinematic heel strikes; the first stride's opening strike is the record's start
    assert cycle.duration_s == pytest.approx(stride_s, abs=0.01)
    assert cycle.speed_m_s == pytest.approx(stride_speed, abs=0.005) == pytest.approx(1.161, abs=0.001)
    # the unmodified walk1's markers: the same speed within 0.03 m/s (its cycle is a slightly faster stride)
    walk1 = gm.read_trial(write_trc(tmp_path / "walk1_markers.trc", _bmc("walk1.trc").markers), mass_kg=BMC_MASS_KG)
    assert cycle.speed_m_s == pytest.approx(average_cycle(walk1).speed_m_s, abs=0.03)


def _z_up_trc(path: Path, markers: Markers) -> Path:
    """Lab-frame markers written as a .trc whose own axes are X forward, Y left, Z up (write_trc writes OpenSim's
    Y up: ``p_file = LAB_TO_OPENSIM @ p``, so it is given ``LAB_TO_OPENSIM.T @ p_lab``)."""
    from gaitmodels.io.trc import LAB_TO_OPENSIM

    return write_trc(path, Markers(markers.time, {k: p @ LAB_TO_OPENSIM for k, p in markers.positions.items()},
                                   markers.rate_hz))


def test_vertical_axis_override_and_refusals_name_the_flag(tmp_path, capsys):
    """A wrong --vertical-axis is refused with the axis the data show, in the flag's own syntax, and that advice
    works; where the data show no vertical (pelvis markers only, Z up) the refusal names the flag, which then
    reads the file."""
    c3d = c3d_variant(tmp_path / "gait_model_outputs.c3d")

    def inspect(*args: str) -> tuple[int, str, dict]:
        code = main(["inspect", *map(str, args), "--json"])
        out = capsys.readouterr()
        return code, " ".join(out.err.split()), json.loads(out.out) if code == 0 else {}

    code, err, _ = inspect(c3d, "--vertical-axis", "x")
    assert code == 2 and "Z looks vertical: the pelvis markers (RASI, LASI, VSAC) lie 0.833 m above" in err
    assert err.endswith("pass --vertical-axis z")  # the CLI's own syntax only (cli_advice)
    code, err, _ = inspect(c3d, "--vertical-axis", "-z")
    assert code == 2 and "points down" in err and err.endswith("pass --vertical-axis +z")
    code, _, out = inspect(c3d, "--vertical-axis", "z")
    assert code == 0 and out["notes"]["vertical_axis"] == "+Z (given by --vertical-axis / vertical_axis=)"
    # the pelvis alone, written Z up: nothing shows the vertical, the format's Y is refused, the flag reads it
    m = _bmc("walk1.trc").markers
    pelvis = Markers(m.time, {k: m.positions[k] for k in ("R.ASIS", "L.ASIS", "R.PSIS", "L.PSIS")}, m.rate_hz)
    trc = _z_up_trc(tmp_path / "pelvis_z_up.trc", pelvis)
    code, err, _ = inspect(trc)
    assert code == 2 and "the vertical axis points down; nothing in the data shows the vertical" in err
    assert err.endswith("pass the source axis pointing up, --vertical-axis x, y or z with an optional sign")
    code, _, out = inspect(trc, "--vertical-axis", "z")
    assert code == 0 and out["notes"]["source_axes"] == "vertical +Z, forward +X"
    # with the feet it is detected: Z up, no flag needed
    code, _, out = inspect(_z_up_trc(tmp_path / "walk1_z_up.trc", m))
    assert code == 0 and out["notes"]["vertical_axis"].startswith("+Z (detected: the pelvis markers")


def test_force_on_the_plate_and_plates_in_another_frame_get_no_axis_advice(tmp_path):
    """With the markers showing +Y up, a negative vertical force is the force on the plate (the advice is not an
    axis, which the markers would refuse next); plates in another frame than the markers are named as such, also
    when an axis is given."""
    from gaitmodels.errors import UnitsError

    src = shared_data("opensim_gait2354", "subject01_walk1.trc")
    (tmp_path / "walk.trc").write_bytes(src.read_bytes())
    grf = gm.read_trial(src).plates
    write_mot(tmp_path / "walk_grf.mot", [replace(p, force=-p.force) for p in grf])
    with pytest.raises(UnitsError, match=r"mostly negative while loaded, and the markers show \+Y up, so the file "
                                         r"stores the force on the plate.*export the ground reaction force") as info:
        gm.read_trial(tmp_path / "walk.trc")
    assert "--vertical-axis" not in str(info.value)
    # the plates written Z up (lab frame: x forward, y left, z up) beside markers Y up
    swap = [replace(p, force=p.force[:, [0, 2, 1]] * [1, 1, -1], cop=p.cop[:, [0, 2, 1]] * [1, 1, -1]) for p in grf]
    write_mot(tmp_path / "walk_grf.mot", swap)
    for given in (None, "y", "z"):
        with pytest.raises(UnitsError, match="the markers and the force plates are in different frames: the pelvis "
                                             "markers .* along \\+Y, .* but the loaded force plates push along Z"):
            gm.read_trial(tmp_path / "walk.trc", vertical_axis=given)


def test_mirroring_is_decided_by_the_flag_when_given(capsys):
    """bmc walk1.trc is read mirrored (its right-side markers lie left of the left-side ones), walk2.trc not; the
    note names --no-mirror, and --mirror/--no-mirror decide it (the right ASIS then lies at y > 0 or y < 0)."""

    def inspect(name: str, *flags: str) -> tuple[str, float]:
        assert main(["inspect", str(shared_data("bmc_walk", name)), *flags, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        trial = gm.read_trial(shared_data("bmc_walk", name), mirror={"--mirror": True, "--no-mirror": False}.get(
            next(iter(flags), ""), None))
        y = np.nanmedian(trial.markers.positions["R.ASIS"][:, 1] - trial.markers.positions["L.ASIS"][:, 1])
        return out["notes"]["lab_transform"], float(y)

    note, y = inspect("walk1.trc")
    assert "MIRRORED: read as right-handed" in note and "--no-mirror, Python: mirror=False, keeps it" in note
    assert y == pytest.approx(-0.23, abs=0.02)
    note, y = inspect("walk1.trc", "--no-mirror")
    assert note.endswith("not mirrored, by --no-mirror / mirror=False, although the right-side markers lie left of "
                         "the left-side ones") and y == pytest.approx(0.23, abs=0.02)
    note, y = inspect("walk2.trc", "--mirror")
    assert note.endswith("(source axes; MIRRORED by --mirror / mirror=True)") and y > 0.1


def test_the_treadmill_decision_has_its_flag(capsys):
    """Issue 22: every automatic frame decision is overridable from the CLI. opensim walk1 reads as a treadmill
    (the pelvis stays, the feet move back); --overground makes it overground (no belt speed, the CoM in the lab
    frame), and the note names the flag; --treadmill on bmc walk1 (overground) the reverse."""
    path = str(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    assert main(["inspect", path, "--json"]) == 0
    auto = json.loads(capsys.readouterr().out)
    assert auto["treadmill"] is True and auto["notes"]["treadmill"].startswith("treadmill: pelvis progression")
    assert main(["inspect", path, "--overground", "--json"]) == 0
    given = json.loads(capsys.readouterr().out)
    assert given["treadmill"] is False and "given by --treadmill / --overground" in given["notes"]["treadmill"]
    code = main(["cycles", path, "--mass", "72.6", "--overground", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["treadmill"] is False and out["belt_speed_m_s"] is None
    assert gm.read_trial(shared_data("bmc_walk", "walk1.trc"), treadmill=True).treadmill is True
