"""Other labs' recordings in a study (issue 22 items 6 and 8): a study processes what the CLI processes and gives
the same numbers (ρ, one cadence, the universal stiffness with a derived leg length), its reasons name the manifest
column that fixes them (and adding that column does), and its report has no empty column header.

Built from the shared recordings (never copied into the repository): manifests and derived files go to tmp_path.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest

from conftest import shared_data
from gaitmodels.errors import InvalidParameterError
from gaitmodels.study import StudyStore, load_definition, run_study
from gaitmodels.study.analyses import REGISTRY
from gaitmodels.study.definition import _MANIFEST_COLUMNS

ADDBIO_MASS = 62.6


def _run(tmp_path: Path, name: str, header: str, rows: list[str], analyses: tuple[str, ...],
         ) -> tuple[pd.DataFrame, dict[str, list[str]]]:
    """Run a manifest study in this process; the metrics (one row per task, indexed by (trial_id, analysis)) and
    the task notes by key."""
    manifest = tmp_path / f"{name}.csv"
    manifest.write_text(header + "\n" + "\n".join(rows) + "\n")
    db = tmp_path / f"{name}.sqlite"
    run_study(load_definition(manifest, analyses=analyses), db, workers=0)
    with StudyStore(db) as s:
        return s.metrics_frame().set_index(["trial_id", "analysis"]), s.task_notes()


def _cli_json(args: list[str], capsys: pytest.CaptureFixture[str]) -> dict:
    from gaitmodels.cli import main

    capsys.readouterr()
    assert main([*args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


_COLUMN = re.compile(r"the manifest columns? ([a-z_]+(?:(?:, | and )[a-z_]+)*)")


def _named_columns(text: str) -> set[str]:
    """The manifest columns a reason or note names ("the manifest column mass_kg")."""
    return {c for m in _COLUMN.finditer(text) for c in re.split(r", | and ", m[1])}


def test_cadence_roll_factor_and_universal_stiffness_agree_across_cli_api_and_study(tmp_path, capsys):
    # no leg_m: the study derives it from the hip-joint-centre markers exactly as `analyse` does, and says so
    import gaitmodels as gm

    trc = shared_data("addbio_subject4", "walking4.trc")
    w, notes = _run(tmp_path, "m", "trial,trial_id,mass_kg", [f"{trc},ab4,{ADDBIO_MASS}"],
                    ("rollfactor", "stiffness"))
    roll, stiff = w.loc[("ab4", "rollfactor")], w.loc[("ab4", "stiffness")]
    assert roll.status == "done" and stiff.status == "done"
    assert "measured_cadence_steps_per_min" not in w.columns  # one cadence, its unit in the name
    assert stiff.leg_length_from_markers == 1 and roll.leg_length_from_markers == 1
    assert any("derived from" in n and "HJC" in n for n in notes[stiff.key])

    cli_roll = _cli_json(["rollfactor", str(trc), "--mass", str(ADDBIO_MASS)], capsys)
    cli = _cli_json(["analyse", str(trc), "--mass", str(ADDBIO_MASS), "--bootstrap", "0", "--out",
                     str(tmp_path / "analyse")], capsys)
    universal = cli["stiffness"]["universal"]
    api = gm.analyse(gm.read_trial(trc, mass_kg=ADDBIO_MASS))
    api_roll = gm.roll_factor(gm.average_cycle(gm.read_trial(trc, mass_kg=ADDBIO_MASS)))

    cadence = roll.cadence_steps_per_min  # steps/min: 60 × steps / their time
    for other in (cli_roll["measured"]["cadence_steps_per_min"],
                  cli["roll_factor"]["measured"]["cadence_steps_per_min"],
                  api_roll.measured["cadence_steps_per_min"], api.rolling.measured["cadence_steps_per_min"]):
        assert other == pytest.approx(cadence, rel=1e-9, abs=0)
    assert 100 < cadence < 115  # 4 heel strikes over ~1.3 s of walking
    for other in (cli_roll["roll_factor"]["median"], cli["roll_factor"]["roll_factor"]["median"],
                  api_roll.median_roll_factor):
        assert other == pytest.approx(roll.roll_factor, rel=1e-9, abs=0)
    assert universal["inputs"]["leg_length_m"] == pytest.approx(stiff.leg_length_used_m, rel=1e-9, abs=0)
    assert api.universal.leg_length_m == pytest.approx(stiff.leg_length_used_m, rel=1e-9, abs=0)
    for joint in ("knee", "hip"):
        for side in ("left", "right"):
            study = stiff[f"{joint}_{side}_median_n_per_m"]
            assert universal[f"{joint}_stiffness_n_per_m"][side]["median"] == pytest.approx(study, rel=1e-9, abs=0)
            assert float(api.universal.summary()[joint][side].median) == pytest.approx(study, rel=1e-9, abs=0)


@pytest.mark.parametrize(("folder", "name", "mass"), [
    ("bmc_walk", "walk1.trc", ""),  # no mass: the CLI's cycle of the markers alone
    ("addbio_subject4", "walking1.trc", ADDBIO_MASS),  # starts mid-stance, no complete cycle: the events alone
    ("opensim_gait2354", "subject01_walk1.trc", 72.6),  # no marker gives the leg length: ρ without predictions
])
def test_roll_factor_in_a_study_is_processable_step_by_step_where_the_cli_is(tmp_path, capsys, folder, name, mass):
    trc = shared_data(folder, name)
    w, notes = _run(tmp_path, "m", "trial,trial_id,mass_kg", [f"{trc},t,{mass}"], ("rollfactor",))
    row = w.loc[("t", "rollfactor")]
    assert row.status == "done", row.reason
    assert row.roll_factor_per_step == 1
    cli = _cli_json(["rollfactor", str(trc), *(["--mass", str(mass)] if mass else [])], capsys)
    assert cli["roll_factor"]["median"] == pytest.approx(row.roll_factor, rel=1e-9, abs=0)
    assert cli["measured"]["cadence_steps_per_min"] == pytest.approx(row.cadence_steps_per_min, rel=1e-9, abs=0)
    if cli["parameters"]["leg_length_m"] is None:  # both omit the predictions; the study's note names leg_m
        assert pd.isna(row.model_cadence_steps_per_min) and pd.isna(row.leg_length_used_m)
        assert any("leg_m" in _named_columns(n) for n in notes[row.key])
    else:
        assert cli["parameters"]["leg_length_m"] == pytest.approx(row.leg_length_used_m, rel=1e-9, abs=0)
        assert cli["predicted"]["cadence_steps_per_min"] == pytest.approx(row.model_cadence_steps_per_min, rel=1e-9)


def test_every_command_line_fix_has_its_study_column_or_option():
    from gaitmodels.study.advice import FLAG_FIXES, study_advice

    options = {k for a in REGISTRY.values() for k in a.defaults}
    for flag, (kind, name) in FLAG_FIXES.items():
        text = study_advice(f"x; pass {flag} VALUE to fix it")
        assert flag not in text, text
        if kind == "column":
            assert _named_columns(text) and _named_columns(text) <= _MANIFEST_COLUMNS, text
        elif kind == "option":
            assert name in options, flag
    assert study_advice("pass --mass to use the force") == "set the manifest column mass_kg to use the force"
    assert study_advice("use --com grf") == "use the study option com=grf (--option '*.com=grf')"
    assert "--option rollfactor.foot_length_from_height=true" in study_advice(  # the study's own option stays
        "in a study, --option rollfactor.foot_length_from_height=true estimates it")


def _no_flags(text: str) -> None:
    assert not re.search(r"--(?!option\b)[a-z]", text), f"command-line advice in a study reason: {text}"


def test_a_missing_mass_names_mass_kg_and_the_suggested_value_makes_the_task_processable(tmp_path):
    trc = shared_data("bmc_walk", "walk1.trc")  # force plates, no mass
    w, _ = _run(tmp_path, "a", "trial,trial_id", [f"{trc},t"], ("cycles", "stiffness"))
    cyc, stiff = w.loc[("t", "cycles")], w.loc[("t", "stiffness")]
    assert cyc.status == "unprocessable" and stiff.status == "unprocessable"
    for reason in (cyc.reason, stiff.reason):
        _no_flags(reason)
        assert "mass_kg" in _named_columns(reason)
    mass = re.search(r"mass_kg = ([0-9.]+)", cyc.reason)[1]  # the force's estimate, as the column's value
    w, notes = _run(tmp_path, "b", "trial,trial_id,mass_kg", [f"{trc},t,{mass}"], ("cycles", "stiffness"))
    assert (w["status"] == "done").all(), w["reason"].tolist()
    assert w.loc[("t", "stiffness"), "leg_length_from_markers"] == 1  # GTR markers: no leg_m needed either


def test_leg_length_from_derived_hip_centres_and_a_leg_m_column_overrides_it(tmp_path):
    # opensim walk1: ASIS and a sacral marker, no malleolus, HJC or GTR markers: the hip centres are derived from the
    # pelvis (Harrington 2007, test_other_labs_gaps), so the study has a leg length without leg_m, and says so
    trc = shared_data("opensim_gait2354", "subject01_walk1.trc")
    w, notes = _run(tmp_path, "a", "trial,trial_id,mass_kg", [f"{trc},t,72.6"], ("stiffness",))
    row = w.loc[("t", "stiffness")]
    assert row.status == "done" and row.leg_length_from_markers == 1
    assert 0.9 < row.leg_length_used_m < 1.05
    assert any("Harrington" in n for n in notes.get(row.key, [])), notes
    w, notes = _run(tmp_path, "b", "trial,trial_id,mass_kg,leg_m", [f"{trc},t,72.6,0.93"], ("stiffness",))
    row = w.loc[("t", "stiffness")]
    assert row.status == "done" and row.leg_length_used_m == 0.93 and row.leg_length_from_markers == 0
    assert notes.get(row.key) in (None, [])


def test_renamed_heel_markers_name_the_aliases_column_and_the_aliases_it_suggests_work(tmp_path):
    from gaitmodels.io import read_trial
    from gaitmodels.io.trc import write_trc
    from gaitmodels.trial import Markers

    m = read_trial(shared_data("bmc_walk", "walk1.trc")).markers  # markers only: the heel strikes need heels
    lab = {"L.Heel": "LeftCalc", "R.Heel": "RightCalc"}
    trc = tmp_path / "lab.trc"
    write_trc(trc, Markers(m.time, {lab.get(k, k): v for k, v in m.positions.items()}, m.rate_hz))
    w, _ = _run(tmp_path, "a", "trial,trial_id", [f"{trc},t"], ("cycles", "rollfactor"))
    for analysis in ("cycles", "rollfactor"):
        row = w.loc[("t", analysis)]
        assert row.status == "unprocessable"
        _no_flags(row.reason)
        assert "aliases" in _named_columns(row.reason), row.reason
    w, _ = _run(tmp_path, "b", "trial,trial_id,aliases", [f"{trc},t,RHEE=RightCalc; LHEE=LeftCalc"],
                ("cycles", "rollfactor"))
    assert (w["status"] == "done").all(), w["reason"].tolist()
    plain, _ = _run(tmp_path, "c", "trial,trial_id", [f"{shared_data('bmc_walk', 'walk1.trc')},t"], ("rollfactor",))
    assert w.loc[("t", "rollfactor"), "roll_factor"] == plain.loc[("t", "rollfactor"), "roll_factor"]


def test_the_sex_note_names_the_sex_column_and_the_column_is_used(tmp_path):
    trc = shared_data("addbio_subject4", "walking4.trc")
    rows = [f"{trc},default,{ADDBIO_MASS},", f"{trc},female,{ADDBIO_MASS},female"]
    w, notes = _run(tmp_path, "a", "trial,trial_id,mass_kg,sex", rows, ("stiffness-subject", "stiffness"))
    default, female = w.loc[("default", "stiffness-subject")], w.loc[("female", "stiffness-subject")]
    assert default.status == "done" and female.status == "done"
    sex_note = [n for n in notes[default.key] if "sex" in n]
    assert sex_note and "sex" in _named_columns(sex_note[0]) and "--sex" not in sex_note[0]
    assert not any("sex not given" in n for n in notes[female.key])
    assert female.knee_left_median_n_per_m != default.knee_left_median_n_per_m  # de Leva female fractions
    assert w.loc[("female", "stiffness"), "sex_male"] == 0 and w.loc[("default", "stiffness"), "sex_male"] == 1


def test_duplicate_trial_ids_ask_for_a_trial_id_column_and_it_resolves_them(tmp_path):
    a, b = shared_data("bmc_walk", "walk1.trc"), shared_data("bmc_walk", "walk2.trc")
    twins = tmp_path / "twins"
    twins.mkdir()
    copy = twins / "walk1.trc"  # another lab's file of the same name
    copy.write_bytes(b.read_bytes())
    manifest = tmp_path / "m.csv"
    manifest.write_text(f"trial\n{a}\n{copy}\n")
    with pytest.raises(InvalidParameterError, match=r"repeated: 'walk1': .*walk1\.trc, .*walk1\.trc\. Add a trial_id "
                                                    r"column"):
        load_definition(manifest)
    w, _ = _run(tmp_path, "ids", "trial,trial_id", [f"{a},lab_a", f"{copy},lab_b"], ("rollfactor",))
    assert (w["status"] == "done").all() and {i for i, _ in w.index} == {"lab_a", "lab_b"}


def test_a_frame_override_column_reaches_the_reader(tmp_path):
    trc = shared_data("addbio_subject4", "walking4.trc")  # Y up, as the reader finds by itself
    rows = [f"{trc},auto,{ADDBIO_MASS},", f"{trc},given,{ADDBIO_MASS},y"]
    w, _ = _run(tmp_path, "a", "trial,trial_id,mass_kg,vertical_axis", rows, ("cycles",))
    assert (w["status"] == "done").all()
    assert w.loc[("given", "cycles"), "cycle_duration_s"] == w.loc[("auto", "cycles"), "cycle_duration_s"]
    with StudyStore(tmp_path / "a.sqlite") as s:
        info = s.trial_info()
    assert "given" in info["given"]["notes"]["vertical_axis"] and "detected" in info["auto"]["notes"]["vertical_axis"]
    assert "the manifest column vertical_axis" in info["auto"]["notes"]["vertical_axis"]  # the override, study-side
    assert "--" not in info["auto"]["notes"]["vertical_axis"]
    bad = tmp_path / "bad.csv"
    bad.write_text(f"trial,vertical_axis,sex\n{trc},up,\n")
    with pytest.raises(Exception, match=r"bad\.csv, row 2: vertical_axis is 'up'"):
        load_definition(bad)


def test_study_report_tables_have_no_empty_column_header_without_speed_label(tmp_path):
    from gaitmodels.report.study_report import build_study_report

    trc = shared_data("addbio_subject4", "walking4.trc")
    manifest = tmp_path / "m.csv"
    manifest.write_text(f"trial,trial_id,mass_kg\n{trc},ab4,{ADDBIO_MASS}\n")  # no speed_label column
    db = tmp_path / "s.sqlite"
    assert run_study(load_definition(manifest, analyses=("fit-bslip-c",)), db, workers=0).counts["done"] == 1
    build_study_report(db, tmp_path / "rep")
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "<th>All Trials</th>" in page and "<th></th>" not in page
    tables = sorted((tmp_path / "rep" / "tables").glob("table*.md"))
    assert tables
    for md in tables:
        header = [c.strip() for c in md.read_text().splitlines()[0].strip("|").split("|")]
        assert all(header), f"{md.name}: {header}"
    # beside labelled trials the unlabelled ones keep their own, named column
    from gaitmodels.report.study_report import NO_SPEED_LABEL, _speed_columns

    mixed = _speed_columns(pd.DataFrame({"": [1], "T05": [2], "All Trials": [3]}))
    assert list(mixed.columns) == [NO_SPEED_LABEL, "T05", "All Trials"]


def test_the_treadmill_column_decides_the_treadmill_as_the_flag_does(tmp_path):
    """opensim walk1 reads as a treadmill; the manifest column treadmill = false makes it overground, as
    ``--overground`` does, and the reader's note names the column once."""
    trc = shared_data("opensim_gait2354", "subject01_walk1.trc")
    _run(tmp_path, "a", "trial,trial_id,mass_kg", [f"{trc},t,72.6"], ("cycles",))
    _run(tmp_path, "b", "trial,trial_id,mass_kg,treadmill", [f"{trc},t,72.6,false"], ("cycles",))
    with StudyStore(tmp_path / "a.sqlite") as a, StudyStore(tmp_path / "b.sqlite") as b:
        auto, given = a.trial_info()["t"], b.trial_info()["t"]
    assert auto["treadmill"] is True and given["treadmill"] is False
    assert given["notes"]["treadmill"] == "overground (given by the manifest column treadmill)"
