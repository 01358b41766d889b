"""Real recordings in ../shared/data load with lab axes (x forward, z up), SI units and exact WBDS parsing."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.constants import G
from gaitmodels.io import find_marker, read_subjects_table, read_trial
from gaitmodels.io.mot import read_mot
from gaitmodels.io.wbds import read_wbds_forces, read_wbds_markers


def _pelvis(trial):
    m = trial.markers
    names = [n for c in ("RASI", "LASI", "RPSI", "LPSI", "SACR") if (n := find_marker(m, c))]
    assert names, m.names
    xyz = np.stack([m.positions[n] for n in names])
    n = np.isfinite(xyz).sum(axis=0)  # frames where every pelvis marker is missing stay NaN (c3d_gait)
    return np.where(n > 0, np.nansum(xyz, axis=0) / np.maximum(n, 1), np.nan)


def _x_progress(p):
    ok = np.isfinite(p[:, 0])
    return p[ok, 0][-1] - p[ok, 0][0]


@pytest.mark.parametrize(
    ("parts", "height", "overground"),
    [
        (("addbio_subject4", "walking1.trc"), (0.92, 1.0), True),
        (("addbio_subject4", "walking2.trc"), (0.92, 1.0), True),
        (("addbio_subject4", "walking4.trc"), (0.92, 1.0), True),
        (("bmc_walk", "walk1.trc"), (0.95, 1.1), True),
        (("bmc_walk", "walk2.trc"), (0.95, 1.1), True),
        (("c3d_gait", "Gait.c3d"), (0.85, 1.0), True),
        (("opensim_gait2354", "subject01_walk1.trc"), (0.95, 1.1), False),
        (("opensim_gait2354", "subject01_static.trc"), (0.95, 1.1), None),
    ],
)
def test_marker_files_lab_frame(parts, height, overground):
    trial = read_trial(shared_data(*parts))
    p = _pelvis(trial)
    assert height[0] < np.nanmedian(p[:, 2]) < height[1]
    assert trial.treadmill is (None if overground is None else not overground)
    if overground:  # walking direction detected: the pelvis progresses along +x, not sideways
        assert _x_progress(p) > 1.0
        assert abs(np.nanmedian(np.diff(p[:, 1]))) < abs(np.nanmedian(np.diff(p[:, 0])))
    heel = trial.markers.positions[find_marker(trial.markers, "RHEE")]
    assert 0.0 < np.nanmin(heel[:, 2]) < 0.12  # heel near the floor: z is up, metres


def test_pair_either_file_and_forces_si():
    a = read_trial(shared_data("addbio_subject4", "walking4.trc"))
    b = read_trial(shared_data("addbio_subject4", "walking4_grf.mot"))
    assert [f.name for f in a.files] == ["walking4.trc", "walking4_grf.mot"] == [f.name for f in b.files]
    assert a.markers.names == b.markers.names and len(a.plates) == len(b.plates) == 2
    plate = a.plates[0]
    assert plate.rate_hz == pytest.approx(100.0)
    loaded = plate.force[:, 2] > 50
    assert np.all(np.isfinite(plate.cop[loaded])) and np.all(np.isnan(plate.cop[plate.force[:, 2] < 10]))
    # COP of the stance lies under the feet: within 0.4 m of the heel markers' x range
    heels = np.concatenate([a.markers.positions[find_marker(a.markers, c)][:, 0] for c in ("RHEE", "LHEE")])
    assert np.nanmin(heels) - 0.4 < np.nanmedian(plate.cop[loaded, 0]) < np.nanmax(heels) + 0.4


def test_opensim_treadmill_pair_mass_and_direction():
    trial = read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    assert trial.treadmill is True and "feet" in trial.notes["forward"]
    assert {p.name for p in trial.plates} == {"ground_force", "1_ground_force"}
    total = sum(p.force[:, 2] for p in trial.plates)
    assert np.mean(total) / G == pytest.approx(72.6, rel=0.05)
    # heel markers move backward (−x) in stance on a treadmill
    heel = trial.markers.positions[find_marker(trial.markers, "RHEE")]
    low = heel[:, 2] < np.nanpercentile(heel[:, 2], 30)
    assert np.median(np.gradient(heel[:, 0], trial.markers.time)[low]) < -0.5


def test_camargo_forces_only_direction_and_weight():
    trial = read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"))
    assert trial.markers is None and len(trial.plates) == 2 and trial.treadmill is True
    assert trial.notes["source_axes"] == "vertical +Y, forward -Z"  # camargo walks towards −Z
    assert trial.duration_s == pytest.approx(143, abs=1)
    total = trial.plates[0].force[:, 2] + trial.plates[1].force[:, 2]
    assert np.mean(total) / G == pytest.approx(77.0, rel=0.03)
    # braking (−x) in the first quarter of a stance, propulsion (+x) in the last
    fz, fx = trial.plates[0].force[:, 2], trial.plates[0].force[:, 0]
    on = np.flatnonzero(np.diff((fz > 100).astype(int)) == 1)[:20]
    off = np.flatnonzero(np.diff((fz > 100).astype(int)) == -1)
    a, b = on[5], off[off > on[5]][0]
    q = (b - a) // 4
    assert fx[a : a + q].mean() < 0 < fx[b - q : b].mean()
    assert trial.plates[0].free_moment is not None


def test_bmc_plates_and_unloaded_cop():
    trial = read_trial(shared_data("bmc_walk", "walk1.forces"))
    assert trial.files[0].name == "walk1.trc" and len(trial.plates) == 7
    assert all(p.rate_hz == 450.0 for p in trial.plates)
    unloaded = trial.plates[0].force[:, 2] == 0
    assert unloaded.any() and np.all(np.isnan(trial.plates[0].cop[unloaded]))
    peak = max(np.max(p.force[:, 2]) for p in trial.plates)
    assert 500 < peak < 1500  # N


def test_c3d_gaps_are_nan_and_platforms():
    trial = read_trial(shared_data("c3d_gait", "Gait.c3d"))
    rasi = trial.markers.positions["RASI"]
    missing = np.isnan(rasi).all(axis=1)
    assert 0.5 < missing.mean() < 0.7 and not np.any(rasi == 0)
    assert "R.Knee.Medial" in trial.markers.names and find_marker(trial.markers, "RKNM") == "R.Knee.Medial"
    assert len(trial.plates) == 2 and trial.plates[0].rate_hz == 1000.0
    assert 600 < np.max(trial.plates[0].force[:, 2]) < 1100


def test_gatk_csv_keeps_negative_baseline():
    trial = read_trial(shared_data("gatk_vgrf", "example_vertical_grf.csv"))
    fz = trial.plates[0].force[:, 2]
    assert trial.plates[0].rate_hz == pytest.approx(100, rel=0.01)
    assert fz.min() < -15 and fz.max() > 500
    assert trial.duration_s == pytest.approx(55.6, abs=0.2)
    assert np.isnan(trial.plates[0].force[:, :2]).all()
    assert trial.plates[0].time[0] == pytest.approx(534.133513)


def test_camargo_mot_columns_by_name():
    rec = read_mot(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"))
    p = rec.plates[0]
    assert p.time.size == 28611 and p.force[0].tolist() == [-7.22787, 354.291, 3.25202]
    assert p.cop[0].tolist() == [0.693603, 0.0, -0.837122] and p.moment[0].tolist() == [296.48, 14.0823, -151.008]


# ---- WBDS excerpts: exact values ----


def test_wbds_markers_exact():
    rec = read_wbds_markers(shared_data("wbds_format", "WBDS01walkT05mkr_head.txt"))
    m = rec.markers
    assert m.time.tolist() == [0.0, 0.007, 0.027] and m.rate_hz == 150.0 and rec.treadmill is True
    assert len(m.positions) == 22 and list(m.positions)[:2] == ["R.ASIS", "L.ASIS"]
    assert m.positions["R.ASIS"][0].tolist() == pytest.approx([2.40098, 0.956231, 1.35077], abs=1e-12)
    assert np.isnan(m.positions["R.ASIS"][2]).all() and not np.isnan(m.positions["L.ASIS"][2]).any()
    assert m.positions["L.MT5"][2].tolist() == pytest.approx([2.29534, 0.0923854, 1.07837], abs=1e-12)


def test_wbds_forces_exact_sample_index_time():
    rec = read_wbds_forces(shared_data("wbds_format", "WBDS01walkT05grf_head.txt"))
    p1, p2 = rec.plates
    assert p1.time.tolist() == pytest.approx([i / 300 for i in range(8)])
    assert p1.rate_hz == 300.0
    assert p1.force[0].tolist() == [0.0, 0.0, 0.0] and np.signbit(p1.force[0]).all()  # "-0" tokens
    assert p1.force[6].tolist() == [-4.88, -15.87, -3.74]
    assert p2.cop[0].tolist() == pytest.approx([2.40083, 0.0, 1.26501])
    assert p2.moment[0].tolist() == pytest.approx([0.0, 17.6345, 0.0])  # Ty 17634.5 N·mm about Y


def test_wbds_trial_with_subjects_table():
    table = shared_data("wbds_format", "wbds_young_subjects.csv")
    trial = read_trial(shared_data("wbds_format", "WBDS01walkT05grf_head.txt"), subjects_table=table)
    assert trial.subject.mass_kg == 74.3 and trial.subject.leg_length_m == 0.89
    assert trial.belt_speed_m_s == 1.21 and trial.treadmill is True
    assert trial.subject.sources["mass_kg"].endswith("wbds_young_subjects.csv")
    assert [f.name for f in trial.files] == [
        "WBDS01walkT05mkr_head.txt", "WBDS01walkT05grf_head.txt", "wbds_young_subjects.csv",
    ]  # fmt: skip
    # lab frame: Y-up file → z up; plate 2 loaded (558 N) with COP at the file's 2.40 m, 1.27 m
    assert trial.plates[1].force[0, 2] == pytest.approx(558.01)
    assert np.isnan(trial.plates[0].cop[0]).all()  # unloaded plate: parked COP → NaN
    subjects = read_subjects_table(table)
    assert len(subjects) == 24 and subjects["WBDS24"].mass_kg == 69.55


# ---- the data set's own subject information (WBDSinfo: one row per file) ----


def _wbds_info_from_young_subjects(path):
    """A WBDSinfo-layout table (FileName, Subject, ..., Mass, Height [cm], LegLength [m], GaitSpeed(m/s), '--')
    holding the values of the shared 24-subject table, one row per file as in the data set."""
    import pandas as pd

    young = pd.read_csv(shared_data("wbds_format", "wbds_young_subjects.csv"), comment="#")
    rows = []
    for _, r in young.iterrows():
        n, base = int(r["subject"]), {"AgeGroup": "Young", "Mass": r["mass_kg"], "Gender": "M"}
        common = {**base, "Subject": n, "Height": 170 + n if n % 2 else "--", "LegLength": r["leg_m"]}
        rows.append({"FileName": f"WBDS{n:02d}static.c3d", **common, "GaitSpeed(m/s)": "--"})
        rows.append({"FileName": f"WBDS{n:02d}walkO01Cmkr.txt", **common, "GaitSpeed(m/s)": 1.37})
        for t in range(1, 9):
            speed = {"GaitSpeed(m/s)": r[f"T{t:02d}"]}
            for kind in ("mkr.txt", "grf.txt"):
                rows.append({"FileName": f"WBDS{n:02d}walkT{t:02d}{kind}", **common, **speed})
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


@pytest.mark.parametrize("suffix", [".csv", ".xlsx"])
def test_wbds_info_layout_gives_the_subjects_table_values(tmp_path, suffix):
    import pandas as pd

    from gaitmodels.io.wbds import read_subjects_speeds

    young = shared_data("wbds_format", "wbds_young_subjects.csv")
    info = _wbds_info_from_young_subjects(tmp_path / "WBDSinfo.csv")
    if suffix == ".xlsx":
        pd.read_csv(info, keep_default_na=False).to_excel(info := tmp_path / "WBDSinfo.xlsx", index=False)
    a, b = read_subjects_table(young), read_subjects_table(info)
    assert sorted(a) == sorted(b) and len(b) == 24
    for key in a:
        assert (b[key].mass_kg, b[key].leg_length_m) == (a[key].mass_kg, a[key].leg_length_m)
    assert b["WBDS01"].height_m == pytest.approx(1.71) and b["WBDS02"].height_m is None  # cm → m; '--' unknown
    assert b["WBDS01"].sex == "male"
    assert read_subjects_speeds(info) == read_subjects_speeds(young)  # belt speeds of the walkT rows only
    trial = read_trial(shared_data("wbds_format", "WBDS01walkT05grf_head.txt"), subjects_table=info)
    assert trial.belt_speed_m_s == 1.21 and trial.subject.mass_kg == 74.3


def test_wbds_info_layout_refuses_wrong_units_and_disagreeing_rows(tmp_path):
    from gaitmodels.errors import DataFormatError, UnitsError

    head = "FileName,Subject,Mass,Height,LegLength,GaitSpeed(m/s)\n"
    p = tmp_path / "WBDSinfo.csv"
    p.write_text(head + "WBDS03walkT01mkr.txt,3,70,1.75,0.9,0.5\n")  # height in m, not cm
    with pytest.raises(UnitsError, match=r"WBDSinfo\.csv: Height of subject WBDS03 is 1\.75.*cm"):
        read_subjects_table(p)
    p.write_text(head + "WBDS03walkT01mkr.txt,3,70,175,0.9,0.5\nWBDS03walkT02mkr.txt,3,72,175,0.9,0.7\n")
    with pytest.raises(DataFormatError, match=r"subject WBDS03 has two values of mass_kg \(70 and 72.*T02mkr"):
        read_subjects_table(p)
    p.write_text(head + "WBDS03walkT01mkr.txt,3,70,175,0.9,0.5\nWBDS03walkT01grf.txt,3,70,175,0.9,0.6\n")
    with pytest.raises(DataFormatError, match="two values of T01"):
        read_subjects_table(p)
    bad = tmp_path / "WBDSinfo.xlsx"
    for data in (b"PK\x03\x04 not a workbook", p.read_bytes()):
        bad.write_bytes(data)
        with pytest.raises(DataFormatError, match=r"WBDSinfo\.xlsx: cannot read the spreadsheet"):
            read_subjects_table(bad)


def test_overground_pass_names_carry_the_speed_condition(tmp_path):
    for kind in ("mkr", "grf"):
        (tmp_path / f"WBDS01walkO02C{kind}.txt").write_bytes(
            shared_data("wbds_format", f"WBDS01walkT05{kind}_head.txt").read_bytes())
    trial = read_trial(tmp_path / "WBDS01walkO02Cgrf.txt")  # the partner is found with the condition letter
    assert [f.name for f in trial.files] == ["WBDS01walkO02Cmkr.txt", "WBDS01walkO02Cgrf.txt"]
    assert trial.treadmill is False and trial.notes["treadmill"] == "overground (walkO) from the file name"


def _tab_run_header(text: str, num_markers_delta: int = 0) -> str:
    """A TRC header as Cortex/EVaRT and older OpenSim examples write it: fields padded and separated by runs of
    tabs (``  100.0\\t\\t  100.0\\t\\t    238 ...``), optionally declaring fewer markers than it names."""
    lines = text.split("\n")
    keys, vals = lines[1].split(), lines[2].split()
    if num_markers_delta:
        vals[keys.index("NumMarkers")] = str(int(vals[keys.index("NumMarkers")]) + num_markers_delta)
    lines[1] = "\t\t".join(f"{k:>12s}" for k in keys) + "\t"
    lines[2] = "\t\t".join(f"{v:>12s}" for v in vals) + "\t\t"
    return "\n".join(lines)


def test_trc_header_fields_found_by_name_whatever_the_whitespace(tmp_path):
    src = shared_data("opensim_gait2354", "subject01_walk1.trc")
    plain = read_trial(src)
    p = tmp_path / "cortex.trc"
    p.write_text(_tab_run_header(src.read_text(), num_markers_delta=-3))
    assert "\t\t" in p.read_text().split("\n")[2] and "  " in p.read_text().split("\n")[1]
    back = read_trial(p)
    assert back.markers.rate_hz == plain.markers.rate_hz == 60.0
    assert set(back.markers.positions) == set(plain.markers.positions)
    for name, xyz in plain.markers.positions.items():
        np.testing.assert_array_equal(back.markers.positions[name], xyz)
    assert "NumMarkers=38 but 41 names" in back.notes["trc_header"]


def test_trc_header_numframes_not_a_number(tmp_path):
    from gaitmodels.errors import DataFormatError

    src = shared_data("opensim_gait2354", "subject01_walk1.trc").read_text().split("\n")
    src[2] = src[2].replace("       151", "inf", 1)
    p = tmp_path / "inf.trc"
    p.write_text("\n".join(src))
    with pytest.raises(DataFormatError, match=r"inf\.trc: header field NumFrames='inf' is not a whole number"):
        read_trial(p)


def test_a_lone_forces_file_with_another_name_is_paired_and_said(tmp_path):
    src = shared_data("opensim_gait2354", "subject01_walk1.trc")
    (tmp_path / "subject01_walk1.trc").write_bytes(src.read_bytes())
    (tmp_path / "ground_reaction_forces.mot").write_bytes(src.with_name("subject01_walk1_grf.mot").read_bytes())
    # an inverse-kinematics .mot beside it is not a forces file
    (tmp_path / "ik.mot").write_text("Coordinates\nversion=1\nnRows=1\nnColumns=2\ninDegrees=yes\nendheader\n"
                                     "time\tpelvis_tilt\n0\t1.0\n")
    trial = read_trial(tmp_path / "subject01_walk1.trc")
    paired = read_trial(src)
    assert len(trial.plates) == len(paired.plates) == 2
    np.testing.assert_array_equal(trial.plates[0].vertical, paired.plates[0].vertical)
    assert "the only forces file beside subject01_walk1.trc" in trial.notes["partner"]
    (tmp_path / "other_forces.mot").write_bytes(src.with_name("subject01_walk1_grf.mot").read_bytes())
    ambiguous = read_trial(tmp_path / "subject01_walk1.trc")
    assert not ambiguous.plates and "2 forces files beside" in ambiguous.notes["partner"]
    assert "--forces" in ambiguous.notes["partner"]


# ---- issue 22: what is recoverable is read, and said ----


def test_trc_with_fewer_rows_than_numframes_and_a_complete_time_column_is_read(tmp_path):
    """addbio walking4.trc with its last 11 rows cut and NumFrames (139) kept: the 128 rows are read with a note,
    and the cycle is the unmodified file's cropped to the same end (the refusal of a real cut is in
    tests/test_io_errors.py)."""
    import gaitmodels as gm

    src = shared_data("addbio_subject4", "walking4.trc")
    lines = src.read_text().split("\n")
    assert lines[2].split("\t")[2] == "139" and lines[5] == ""  # NumFrames; a blank line before the rows
    (tmp_path / "walking4.trc").write_text("\n".join(lines[: 6 + 128]) + "\n")
    (tmp_path / "walking4_grf.mot").write_bytes(src.with_name("walking4_grf.mot").read_bytes())
    cut = gm.read_trial(tmp_path / "walking4.trc", mass_kg=62.6)
    assert len(cut.markers) == 128 and cut.markers.time[-1] == pytest.approx(1.27)
    assert cut.notes["trc_frames"] == ("header field NumFrames says 139 frames but the file holds 128; their time "
                                       "column is complete (0–1.27 s, no gap), so the 128 frames were read")
    whole = gm.read_trial(src, mass_kg=62.6)
    a, b = gm.average_cycle(cut), gm.average_cycle(whole.cropped(None, 1.27))
    assert a.n_cycles == b.n_cycles == 1
    assert a.speed_m_s == pytest.approx(b.speed_m_s, abs=1e-9) == pytest.approx(1.248, abs=1e-3)
    assert a.duration_s == pytest.approx(b.duration_s, abs=1e-9)


def _old_style_mot(src: Path, path: Path, *, sep: str) -> Path:
    """``src`` (an OpenSim .mot) as older exporters wrote it: a blank line after ``endheader``, and every cell
    right-aligned to 20 characters, tab-separated (``sep="\\t"``) or by the padding alone (``sep=""``)."""
    lines = src.read_text().rstrip("\n").split("\n")
    end = next(i for i, ln in enumerate(lines) if ln.strip() == "endheader")
    body = [sep.join(f"{c.strip():>20s}" for c in ln.rstrip("\t").split("\t")) for ln in lines[end + 1:]]
    path.write_text("\n".join([*lines[: end + 1], "", *body]) + "\n")
    return path


@pytest.mark.parametrize(("sep", "note"), [
    ("\t", "1 blank line(s) after endheader skipped; cells padded with spaces (aligned columns): padding ignored"),
    ("", "1 blank line(s) after endheader skipped; columns separated by spaces, not tabs: read as "
         "whitespace-separated"),
])
def test_old_style_mot_with_a_blank_line_and_right_aligned_columns(tmp_path, sep, note):
    import gaitmodels as gm

    src = shared_data("opensim_gait2354", "subject01_walk1_grf.mot")
    mot = _old_style_mot(src, tmp_path / "subject01_walk1_grf.mot", sep=sep)
    blank, names = mot.read_text().split("\n")[6:8]
    assert blank == "" and names.startswith(" " * 16 + "time" + sep + " " * 5 + "ground_force_vx")
    old, new = read_mot(src), read_mot(mot)
    assert new.notes["mot_layout"] == note
    assert [p.name for p in new.plates] == [p.name for p in old.plates] == ["ground_force", "1_ground_force"]
    for a, b in zip(old.plates, new.plates):
        np.testing.assert_array_equal(a.time, b.time)
        for x, y in ((a.force, b.force), (a.cop, b.cop), (a.moment, b.moment)):
            np.testing.assert_array_equal(x, y)
    (tmp_path / "subject01_walk1.trc").write_bytes(src.with_name("subject01_walk1.trc").read_bytes())
    c_new = gm.average_cycle(gm.read_trial(tmp_path / "subject01_walk1.trc", mass_kg=72.6))
    c_old = gm.average_cycle(gm.read_trial(src.with_name("subject01_walk1.trc"), mass_kg=72.6))
    assert c_new.n_cycles == c_old.n_cycles == 1 and c_new.duration_s == c_old.duration_s
    assert c_new.speed_m_s == c_old.speed_m_s


def test_ground_force_r_and_l_columns_are_the_feet(tmp_path):
    """subject01_walk1_grf.mot with its plates renamed ground_force_r_* / ground_torque_r_* (the right foot's, as the
    markers assign them) and ground_force_l_*: each plate is that foot's, with its torque; read without markers the
    feet come from the names, not from the lateral centre of pressure, and are the pair's."""
    import gaitmodels as gm
    from gaitmodels.gait.cycles import detect_gait_events

    src = shared_data("opensim_gait2354", "subject01_walk1_grf.mot")
    pair = gm.read_trial(src.with_name("subject01_walk1.trc"), mass_kg=72.6)
    feet = {f.source: f.foot for f in detect_gait_events(pair).footfalls if f.source != "kinematic"}
    assert feet == {"ground_force": "right", "1_ground_force": "left"}
    mot = tmp_path / "renamed_grf.mot"  # ground_force_vx → ground_force_r_vx, 1_ground_torque_x → ground_torque_l_x
    mot.write_text(re.sub(r"(?<=\t)(1_)?ground_(force|torque)_", lambda m: f"ground_{m[2]}_{'l' if m[1] else 'r'}_",
                          src.read_text()))
    rec = read_mot(mot)
    assert {p.name: p.foot for p in rec.plates} == {"ground_force_r": "right", "ground_force_l": "left"}
    assert all(p.moment is not None and np.abs(p.moment).max() > 1 for p in rec.plates)
    alone = gm.read_trial(mot, mass_kg=72.6)
    ev = detect_gait_events(alone)
    on_plates = [f for f in detect_gait_events(pair).footfalls if f.source != "kinematic"]
    found = [f.foot for f in ev.footfalls]
    assert found == [f.foot for f in on_plates] == ["right", "left", "right", "left", "right"]
    np.testing.assert_array_equal([(f.touchdown_s, f.liftoff_s) for f in ev.footfalls],
                                  [(f.touchdown_s, f.liftoff_s) for f in on_plates])
    assert not any("lateral centre of pressure" in n for n in ev.notes)


def test_lateral_femoral_condyle_names_are_the_knee():
    assert find_marker(["RLFC", "LLFC", "RMFC", "LMFC"], "RKNE") == "RLFC"
    assert find_marker(["RLFC", "LLFC", "RMFC", "LMFC"], "LKNE") == "LLFC"
    assert find_marker(["RLFC", "LLFC", "RMFC", "LMFC"], "LKNM") == "LMFC"
