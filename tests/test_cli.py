"""The command line on real recordings and on bad input: JSON payloads, exit status 2 with a specific message."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.cli import main
from gaitmodels.io import read_trial
from gaitmodels.io.trc import write_trc
from gaitmodels.trial import Markers


def run(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cycles_json_on_camargo_lists_windows(capsys, tmp_path):
    path = shared_data("camargo_treadmill", "treadmill_01_01_grf.mot")
    code, out, _ = run(capsys, "cycles", path, "--mass", 74.8, "--leg-length", 0.95, "--json", "--out", tmp_path)
    assert code == 0
    d = json.loads(out)
    for key in ("n_cycles", "cycle_duration_s", "phase_durations_s", "duty_factor", "speed_m_s",
                "com_vertical_range_m", "windows"):
        assert key in d
    assert len(d["phase_durations_s"]) == 4 and len(d["windows"]) == 4
    assert set(d["windows"][0]) == {"start_s", "end_s", "cycles", "mean_stride_time_s", "sd_stride_time_s", "pass"}
    assert d["windows"][0]["pass"] is None and d["passes"] == []  # a treadmill has no overground pass
    assert d["n_cycles"] == max(w["cycles"] for w in d["windows"])
    for suffix in ("csv", "parquet", "png"):
        assert (tmp_path / f"treadmill_01_01_grf_cycle.{suffix}").stat().st_size > 0
    import pandas as pd

    df = pd.read_parquet(tmp_path / "treadmill_01_01_grf_cycle.parquet")
    assert len(df) == 1001 and df["time_s"].iloc[-1] == pytest.approx(d["cycle_duration_s"])
    code, out, _ = run(capsys, "cycles", path, "--mass", 74.8, "--leg-length", 0.95, "--json", "--window", 3)
    assert json.loads(out)["cycle_duration_s"] == pytest.approx(d["windows"][3]["mean_stride_time_s"])


def test_cycles_json_on_gait2354_reports_the_estimated_belt_speed(capsys):
    path = shared_data("opensim_gait2354", "subject01_walk1_grf.mot")  # either file of the pair
    code, out, _ = run(capsys, "cycles", path, "--mass", 72.6, "--json")
    assert code == 0
    d = json.loads(out)
    assert d["n_cycles"] == 1 and d["treadmill"] is True
    assert d["belt_speed_m_s"] == pytest.approx(1.13, abs=0.05) and d["belt_speed_source"] == "foot markers"
    assert all(p > 0.1 for p in d["phase_durations_s"])


def test_inspect_reports_markers_plates_cycles_and_mass_estimate(capsys):
    code, out, _ = run(capsys, "inspect", shared_data("bmc_walk", "walk1.trc"), "--json")
    assert code == 0
    d = json.loads(out)
    assert len(d["markers"]["names"]) == 28 and d["markers"]["rate_hz"] == 150
    assert len(d["plates"]) == 7 and d["plates"][0]["rate_hz"] == 450
    assert d["mass_estimate_kg"]["value"] == pytest.approx(72.5, abs=1.0)
    assert "mass" in d["events"]["error"]  # events need the mass: the error says so and gives the estimate
    code, out, _ = run(capsys, "inspect", shared_data("bmc_walk", "walk1.trc"), "--mass", 72.5, "--json")
    assert json.loads(out)["events"]["cycles"] == 2
    code, out, _ = run(capsys, "inspect", shared_data("bmc_walk", "walk1.trc"))
    assert code == 0 and "plate 7" in out and "mass estimate │ 72.5 kg" in out


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["--mass", -5], "--mass must be a body mass in kg within the human range 5–400 kg, got -5"),
        (["--mass", 74.8, "--leg-length", 0.95, "--require", 50], "fewer than the 50 required"),
        (["--mass", 74.8, "--leg-length", 0.95, "--com", "pelvis"], "pelvis"),
        (["--mass", 74.8, "--leg-length", 0.95, "--window", 7], "window 7 does not exist"),
        (["--mass", 74.8], "reference height"),
    ],
)
def test_bad_options_exit_2_with_a_specific_message(capsys, args, pattern):
    code, out, err = run(capsys, "cycles", shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), *args)
    assert code == 2 and out == ""
    assert pattern in " ".join(err.split())
    assert "Traceback" not in err


def test_missing_mass_gives_the_fix(capsys):
    code, _, err = run(capsys, "cycles", shared_data("bmc_walk", "walk1.trc"))
    assert code == 2 and "--mass" in err and "72." in err


def test_no_walking_in_a_force_signal(capsys, tmp_path):
    t = np.arange(0, 10, 0.01)
    standing = tmp_path / "standing.csv"
    standing.write_text("\n".join(f"{a:.2f},{700 + np.sin(a):.2f}" for a in t))
    code, _, err = run(capsys, "cycles", standing, "--mass", 70)
    assert code == 2 and "no complete gait cycle" in err
    empty_plate = tmp_path / "nothing.csv"
    empty_plate.write_text("\n".join(f"{a:.2f},{np.sin(a):.2f}" for a in t))
    code, _, err = run(capsys, "cycles", empty_plate, "--mass", 70)
    assert code == 2 and "no stance" in err


def test_all_nan_pelvis_marker_and_unknown_format(capsys, tmp_path):
    trial = read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    pos = dict(trial.markers.positions)
    pos["R.ASIS"] = np.full_like(pos["R.ASIS"], np.nan)
    write_trc(tmp_path / "walk.trc", Markers(trial.markers.time, pos, trial.markers.rate_hz))
    (tmp_path / "walk_grf.mot").write_text(shared_data("opensim_gait2354", "subject01_walk1_grf.mot").read_text())
    code, _, err = run(capsys, "cycles", tmp_path / "walk.trc", "--mass", 72.6, "--com", "pelvis")
    assert code == 2 and "R.ASIS" in err and "NaN" in err
    odd = tmp_path / "walk.xyz"
    odd.write_text("hello")
    code, _, err = run(capsys, "inspect", odd)
    assert code == 2 and "walk.xyz" in err


def test_units_that_cannot_be_right(capsys, tmp_path):
    trial = read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    big = Markers(trial.markers.time, {k: v * 1000 for k, v in trial.markers.positions.items()}, 60.0)
    write_trc(tmp_path / "huge.trc", big, units="m")  # a pelvis 900+ m above the floor
    code, _, err = run(capsys, "inspect", tmp_path / "huge.trc")
    assert code == 2 and "huge.trc" in err and "units" in err.lower()


def test_units_and_axes_overrides_fix_a_misread_file(capsys, tmp_path):
    """The same huge.trc read with --units mm loads; a wrong --vertical-axis is refused with the axis named."""
    trial = read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    big = Markers(trial.markers.time, {k: v * 1000 for k, v in trial.markers.positions.items()}, 60.0)
    write_trc(tmp_path / "huge.trc", big, units="m")
    code, out, _ = run(capsys, "inspect", tmp_path / "huge.trc", "--units", "mm", "--json")
    assert code == 0 and json.loads(out)["notes"]["marker_units"].startswith("mm")
    code, _, err = run(capsys, "inspect", shared_data("opensim_gait2354", "subject01_walk1.trc"),
                       "--vertical-axis", "x")
    assert code == 2 and "vertical" in err.lower()
    code, out, _ = run(capsys, "inspect", shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"),
                       "--forward", "+z", "--json")
    assert code == 0 and "forward= argument" in json.loads(out)["notes"]["forward"]


def test_wbds_pair_with_subjects_table(capsys, tmp_path):
    """A WBDS-layout trial (written in the real file format) takes mass, leg length and belt speed from the table."""
    from gaitmodels.study.synthetic_data import SYNTHETIC_SPEEDS, SYNTHETIC_SUBJECTS, write_synthetic_wbds

    files = write_synthetic_wbds(tmp_path, subjects=SYNTHETIC_SUBJECTS[:1], speeds={"T05": SYNTHETIC_SPEEDS["T05"]})
    table = next(tmp_path.glob("*.csv"))
    grf = tmp_path / "WBDS01walkT05grf.txt"
    assert grf.exists() and files[0].name == "WBDS01walkT05mkr.txt"
    code, out, _ = run(capsys, "cycles", grf, "--subjects", table, "--json")  # the grf file finds its partner
    assert code == 0
    d = json.loads(out)
    s = SYNTHETIC_SUBJECTS[0]
    assert d["subject"]["mass_kg"] == pytest.approx(s.mass_kg) and d["subject"]["leg_length_m"] == pytest.approx(
        s.leg_length_m)
    assert d["treadmill"] is True and d["belt_speed_source"] == "given"
    from gaitmodels.io.wbds import read_subjects_speeds

    assert d["belt_speed_m_s"] == pytest.approx(read_subjects_speeds(table)["WBDS01"]["T05"])  # the T05 column


def test_alias_maps_a_lab_s_own_marker_names(capsys, tmp_path):
    # addbio_subject4 with its knee markers renamed as another lab might name them
    trial = read_trial(shared_data("addbio_subject4", "walking4.trc"))
    grf = shared_data("addbio_subject4", "walking4_grf.mot").read_bytes()
    lab = {"r_knee": "KneeLatRight", "L_knee": "KneeLatLeft"}
    for stem, names in (("orig", {}), ("lab", lab)):
        m = trial.markers
        write_trc(tmp_path / f"{stem}.trc", Markers(m.time, {names.get(k, k): v for k, v in m.positions.items()},
                                                    m.rate_hz))  # fmt: skip
        (tmp_path / f"{stem}_grf.mot").write_bytes(grf)
    base = ["stiffness", "--mass", "62.6", "--json"]
    assert main([*base[:1], str(tmp_path / "orig.trc"), *base[1:]]) == 0
    ref = json.loads(capsys.readouterr().out)
    assert main([*base[:1], str(tmp_path / "lab.trc"), *base[1:]]) == 2
    assert "missing: LKNE, RKNE" in capsys.readouterr().err
    args = [*base[:1], str(tmp_path / "lab.trc"), *base[1:], "--alias", "RKNE=KneeLatRight", "--alias",
            "lkne=kneelatleft"]  # names compared like the alias table: case, dots, underscores ignored
    assert main(args) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["knee_stiffness_n_per_m"] == ref["knee_stiffness_n_per_m"]
    assert got["hip_stiffness_n_per_m"] == ref["hip_stiffness_n_per_m"]
    for bad, msg in ((["--alias", "RKNE"], "write CANONICAL=YOUR_NAME"), (["--alias", "KNEE=KneeLatRight"],
                     "'KNEE' is not a canonical marker name"), (["--alias", "RKNE=Nope"], "no marker 'Nope'")):
        assert main([*base[:1], str(tmp_path / "lab.trc"), *base[1:], *bad]) == 2
        assert msg in capsys.readouterr().err
    assert main(["inspect", str(tmp_path / "lab.trc"), "--json", "--alias", "RKNE=KneeLatRight"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert "RKNE" in info["markers"]["names"]
    assert info["notes"]["aliases"] == "renamed by --alias: KneeLatRight → RKNE"
    # an alias chooses a substitute even where the file has a marker for that name: the file's is set aside
    assert main(["inspect", str(tmp_path / "lab.trc"), "--json", "--alias", "RASI=KneeLatRight"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert "RASI" in info["markers"]["names"] and "r.ASIS (set aside by --alias)" in info["markers"]["names"]
    assert info["notes"]["aliases"].endswith("set aside: r.ASIS")


def test_brackets_in_names_are_printed_not_read_as_markup(capsys, tmp_path):
    # a file and a marker named with square brackets (as rich markup would read them) in the table and the error
    trial = read_trial(shared_data("bmc_walk", "walk1.trc"))
    m = trial.markers
    path = tmp_path / "trial[bold].trc"
    odd = "[/red]L.Iliac.Crest"
    write_trc(path, Markers(m.time, {(odd if k == "L.Iliac.Crest" else k): v for k, v in m.positions.items()},
                            m.rate_hz))  # fmt: skip
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "trial[bold].trc" in out and odd in out
    assert main(["stiffness", str(path), "--mass", "72.5"]) == 2  # no forces file: the error names the file
    assert "trial[bold].trc: per-foot vertical GRF is missing" in capsys.readouterr().err.replace("\n", "")


def test_every_option_a_message_names_exists():
    # an error message that names a CLI option must name one the app has (and the reader options are on every
    # command that reads a recording)
    import re
    from pathlib import Path

    from typer.main import get_command

    from gaitmodels.cli import app

    def options(command, path=()):
        found = {o for p in getattr(command, "params", []) for o in (*p.opts, *p.secondary_opts)}
        per = {path: found}
        for name, sub in getattr(command, "commands", {}).items():
            per |= options(sub, (*path, name))
        return per

    per_command = options(get_command(app))
    known = set().union(*per_command.values())
    src = Path(__file__).resolve().parents[1] / "src" / "gaitmodels"
    named = {m.group(1): f for f in src.rglob("*.py")
             for m in re.finditer(r"(?<![\w-])(--[a-z][a-z0-9-]*)", f.read_text(encoding="utf-8"))}
    assert not {o: str(f) for o, f in named.items() if o not in known}
    for command in (("inspect",), ("cycles",), ("fit",), ("stiffness",), ("rollfactor",)):
        assert {"--units", "--vertical-axis", "--forward", "--mirror", "--alias", "--forces", "--start",
                "--end"} <= per_command[command], command


def test_units_option_reaches_the_reader_of_every_command(tmp_path, capsys):
    from conftest import shared_data

    from gaitmodels.cli import main

    src = shared_data("opensim_gait2354", "subject01_walk1.trc")
    lines = src.read_text().split("\n")
    keys, vals = lines[1].split("\t"), lines[2].split("\t")
    i = keys.index("Units")
    lines[1], lines[2] = "\t".join(keys[:i] + keys[i + 1:]), "\t".join(vals[:i] + vals[i + 1:])
    p = tmp_path / "subject01_walk1.trc"
    p.write_text("\n".join(lines))
    (tmp_path / "subject01_walk1_grf.mot").write_bytes(src.with_name("subject01_walk1_grf.mot").read_bytes())
    args = ["fit", str(p), "--mass", "72.6", "--leg-length", "1.067", "--stiffness", "constant", "--json"]
    assert main(args) == 2
    assert "header field Units is missing; pass --units mm" in capsys.readouterr().err
    assert main([*args, "--units", "mm"]) == 0 and json.loads(capsys.readouterr().out)["success"]
    assert main(["rollfactor", str(p), "--units", "mm", "--foot-length", "0.26", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["roll_factor"]["median"] > 1


def test_start_and_end_crop_the_recording_on_every_command(capsys):
    from conftest import shared_data

    import gaitmodels as gm
    from gaitmodels.cli import main

    path = str(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"))
    assert main(["cycles", path, "--mass", "74.8", "--leg-length", "0.95", "--start", "20", "--end", "60",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    windows = out["windows"] if "windows" in out else out["events"]["windows"]
    assert windows and all(20.0 <= w["start_s"] and w["end_s"] <= 60.0 for w in windows)
    cropped = gm.read_trial(path, mass_kg=74.8, start_s=20, end_s=60)
    assert cropped.plates[0].time[0] >= 20.0 and cropped.plates[0].time[-1] <= 60.0 and "crop" in cropped.notes
    assert main(["fit", path, "--mass", "74.8", "--leg-length", "0.95", "--start", "200", "--json"]) == 2
    assert "holds no samples" in capsys.readouterr().err
    assert main(["rollfactor", path, "--mass", "74.8", "--start", "30", "--end", "10", "--json"]) == 2
    assert "start < end" in capsys.readouterr().err


@pytest.mark.parametrize(("args", "message"), [
    (["stiffness", "--mass", "1e6", "--leg-length", "0.9", "--cadence", "108"],
     "--mass must be a body mass in kg within the human range 5–400 kg, got 1e+06"),
    (["fit", "{camargo}", "--mass", "1e308", "--leg-length", "0.95"],
     "--mass must be a body mass in kg within the human range 5–400 kg"),
    (["fit", "{camargo}", "--mass", "70", "--leg-length", "-0.9"],
     "--leg-length must be a leg length in m within the human range 0.3–1.5 m"),
    (["cycles", "{camargo}", "--mass", "74.8", "--leg-length", "0.95", "--belt-speed", "-1"],
     "belt speed (--belt-speed) must be a treadmill speed in m/s"),
    (["cycles", "{camargo}", "--mass", "74.8", "--leg-length", "0.95", "--belt-speed", "nan"], "got nan"),
    (["cycles", "{camargo}", "--mass", "74.8", "--leg-length", "0.95", "--belt-speed", "1e6"], "0–5"),
    (["cycles", "{camargo}", "--mass", "74.8", "--leg-length", "0.95", "--min-cycles", "-5"],
     "min_cycles (--min-cycles) must be a whole number ≥ 1"),
    (["cycles", "{camargo}", "--mass", "74.8", "--leg-length", "0.95", "--require", "0"], "--require"),
])
def test_out_of_range_numbers_are_refused_with_the_option_and_unit(args, message, capsys):
    from conftest import shared_data

    from gaitmodels.cli import main

    camargo = str(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"))
    assert main([a.format(camargo=camargo) for a in args] + ["--json"]) == 2
    captured = capsys.readouterr()
    assert message in captured.err and "Traceback" not in captured.err and captured.out == ""
