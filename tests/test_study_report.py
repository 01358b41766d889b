"""Study report: paper-layout tables, figures, a self-contained index.html that escapes input strings and renders in
headless Chromium; the `gaitmodels study` CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import chromium_screenshot

from gaitmodels.cli import main
from gaitmodels.study import StudyStore, load_definition
from gaitmodels.study.analyses import FIT_VARIANTS
from gaitmodels.study.store import TaskResult
from gaitmodels.report.study_report import build_study_report

EVIL = '<script>alert("x")</script>'


@pytest.fixture(scope="module")
def study_db(tmp_path_factory) -> Path:
    """A study of 6 subjects × 2 speeds × 4 fit variants with fabricated metrics (no solver needed), one
    unprocessable trial whose subject and condition hold markup, one failed fit."""
    d = tmp_path_factory.mktemp("rep")
    rows = ["trial,trial_id,subject,mass_kg,leg_m,speed_label,speed_m_s,condition"]
    for s in range(6):
        for sp in ("T03", "T05"):
            subj = EVIL if s == 0 else f"S{s}"
            tag = "<b>" if s == 0 else ""
            rows.append(f"t{s}{sp}.trc,t{s}{sp}{tag},{subj},70,0.9,{sp},1.1,<img src=x onerror=1>")
    (d / "m.csv").write_text("\n".join(rows) + "\n")
    defn = load_definition(d / "m.csv", analyses=tuple(FIT_VARIANTS))
    rng = np.random.default_rng(1)
    scale = {"fit-bslip-c": 0.06, "fit-bslip-v": 0.009, "fit-vpp-c": 0.045, "fit-vpp-v": 0.008}
    with StudyStore(d / "s.sqlite") as store:
        tasks = defn.tasks()
        store.register(defn, tasks)
        for t in tasks:
            if t.trial.subject_id == EVIL:
                store.write_result(TaskResult(t.key, "unprocessable", f"{t.trial.path}: {EVIL} trial file not found"))
                continue
            m = {"eps_com": scale[t.analysis] * (1 + 0.2 * rng.standard_normal()),
                 "eps_grf": 0.1 + 0.05 * rng.random(), "eps_timing_s": 0.02 * rng.random(),
                 "at_bounds": float(t.analysis == "fit-vpp-v" and t.trial.trial_id.startswith("t1"))}
            m["eps_com_authors"] = 1.5 * m["eps_com"]
            failed = t.trial.trial_id == "t3T05" and t.analysis == "fit-bslip-c"
            store.write_result(TaskResult(t.key, "failed" if failed else "done",
                                          "Maximum_Iterations_Exceeded: not converged" if failed else None, m,
                                          {"status": "Solve_Succeeded", "iterations": 12}))
    return d / "s.sqlite"


def test_report_tables_match_the_statistics_and_escape_markup(study_db, tmp_path):
    rep = build_study_report(study_db, tmp_path / "out")
    out = tmp_path / "out"
    t2 = pd.read_csv(out / "tables" / "table2_paired_counts.csv", index_col=0)
    assert list(t2.columns) == ["T03", "T05", "All Trials"]
    assert t2.loc["B-SLIP (C) vs. B-SLIP (V)", "T05"] <= 4  # 5 processable, minus the failed fit
    assert (t2["All Trials"] == t2["T03"] + t2["T05"]).all()
    t3 = pd.read_csv(out / "tables" / "table3_eps_com.csv", index_col=0)
    assert list(t3.index) == ["B-SLIP (C)", "B-SLIP (V)", "VPP (C)", "VPP (V)"] and "±" in t3.loc["VPP (V)", "T03"]
    assert (out / "tables" / "table3_eps_com.md").read_text().startswith("| variant | T03 | T05 | All Trials |")
    inc = pd.read_csv(out / "tables" / "inclusion.csv")
    assert set(inc.inclusion) <= {"unprocessable", "failed", "outlier", "included"}
    assert (inc.inclusion == "unprocessable").sum() == 8 and (inc.inclusion == "failed").sum() == 1
    for f in ("fig3_inclusion", "fig4_eps_com", "fig6_eps_grf", "fig8_eps_timing"):
        assert (out / "figures" / f"{f}.png").read_bytes()[:4] == b"\x89PNG"
    page = Path(rep["index"]).read_text(encoding="utf-8")
    low = page.lower()
    assert "<script" not in low and "<img src=x" not in low and "<b>" not in page
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;" in page and "&lt;img src=x onerror=1&gt;" in page
    assert "http://" not in page and "https://" not in page and "<link" not in low
    assert page.count("data:image/png;base64,") >= 4
    # 5 processable subjects, one failed fit: the smallest (variant, speed) group has 4 successful fits
    assert "the smallest group here has 4 successful fits" in page
    # fits that converged at bounds are said above the tables, not only in a CSV column
    assert "Converged at bounds: 2 of" in page and "VPP (V) 2 of" in page
    assert inc.loc[inc.at_bounds == 1, "variant"].tolist() == ["VPP (V)", "VPP (V)"]
    t3a = pd.read_csv(out / "tables" / "table3_eps_com_authors.csv", index_col=0)
    assert "the authors&#x27; ε_C metric" in page and list(t3a.index) == list(t3.index)


def test_report_regresses_characteristic_points_on_the_roll_factor(tmp_path):
    rows = ["trial,trial_id,subject,mass_kg,leg_m,speed_label,speed_m_s"]
    rows += [f"t{i}.trc,t{i},S{i},70,0.9,T0{i % 3 + 1},1.1" for i in range(5)]
    (tmp_path / "m.csv").write_text("\n".join(rows) + "\n")
    defn = load_definition(tmp_path / "m.csv", analyses=("rollfactor",))
    rho = {f"t{i}": 1.45 + 0.05 * i for i in range(5)}
    with StudyStore(tmp_path / "s.sqlite") as store:
        tasks = defn.tasks()
        store.register(defn, tasks)
        for t in tasks:
            r = rho[t.trial.trial_id]
            store.write_result(TaskResult(t.key, "done", None, {"roll_factor": r, "cp_Kmax2_deg": 100 - 25 * r}))
    rep = build_study_report(tmp_path / "s.sqlite", tmp_path / "out")
    reg = pd.read_csv(tmp_path / "out" / "tables" / "rollfactor_regressions.csv")
    assert list(reg.point) == ["Kmax2"] and reg.slope_deg[0] == pytest.approx(-25.0) and reg.n[0] == 5
    assert (tmp_path / "out" / "figures" / "rollfactor_regressions.png").read_bytes()[:4] == b"\x89PNG"
    assert "characteristic points vs roll factor" in Path(rep["index"]).read_text(encoding="utf-8")


def test_index_html_renders_in_headless_chromium(study_db, tmp_path):
    rep = build_study_report(study_db, tmp_path / "out")
    shot = tmp_path / "shot.png"
    chromium_screenshot(Path(rep["index"]), shot)
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)[..., :3]
    assert img.shape[0] >= 1000 and img.shape[1] >= 1000
    # non-blank: dark text pixels and many distinct colours (figures, badges)
    assert (img.mean(axis=2) < 0.3).mean() > 0.002
    assert len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50


def test_cli_status_report_export(study_db, tmp_path, capsys):
    assert main(["study", "status", "--db", str(study_db), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["counts"]["done"] == 39 and rep["counts"]["failed"] == 1 and rep["counts"]["unprocessable"] == 8
    assert any(p["status"] == "failed" and "Maximum_Iterations" in p["reason"] for p in rep["problems"])
    assert main(["study", "status", "--db", str(study_db)]) == 0  # the table and the problems as plain text
    out = capsys.readouterr().out
    assert "failed t3T05 fit-bslip-c: Maximum_Iterations_Exceeded" in out and "[yellow]" not in out
    assert "<script>alert" in out  # a reason from the files is printed as it is, never interpreted
    assert main(["study", "report", "--db", str(study_db), "--out", str(tmp_path / "r"), "--json"]) == 0
    assert Path(json.loads(capsys.readouterr().out)["index"]).is_file()
    assert main(["study", "export", "--db", str(study_db), "--out", str(tmp_path / "x"), "--json"]) == 0
    capsys.readouterr()
    m = pd.read_parquet(tmp_path / "x" / "metrics.parquet")
    assert len(m) == 48 and {"eps_com", "eps_grf", "eps_timing_s", "status"} <= set(m.columns)
    assert main(["study", "status", "--db", str(tmp_path / "nope.sqlite")]) == 2
    assert main(["study", "run", str(tmp_path / "nope"), "--db", str(tmp_path / "a.sqlite")]) == 2


def _evil_c3d(path: Path) -> Path:
    """A real C3D file (ezc3d) whose point labels and descriptions hold markup: the first label is a script tag;
    the third repeats RASI, so the reader renames it to its description, an img tag with an onerror handler."""
    ezc3d = pytest.importorskip("ezc3d")
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c["parameters"]["POINT"]["LABELS"]["value"] = ["<script>alert(1)</script>", "RASI", "RASI"]
    c.add_parameter("POINT", "DESCRIPTIONS", ["", "", "<img src=x onerror=alert(1)>"])
    t = np.arange(60) / 100.0
    pts = np.ones((4, 3, t.size))
    for i in range(3):
        pts[0, i], pts[1, i], pts[2, i] = 1000 * t + 10 * i, 100.0 * i, 900 + 5 * np.sin(6 * t)
    c["data"]["points"] = pts
    c.write(str(path))
    return path


def test_c3d_metadata_with_markup_is_shown_escaped_in_the_trial_details(tmp_path):
    from gaitmodels.study import run_study

    c3d = _evil_c3d(tmp_path / "evil.c3d")
    (tmp_path / "m.csv").write_text("trial,subject,mass_kg,leg_m,speed_label\nevil.c3d,<b>S1</b>,70,0.9,T05\n")
    db = tmp_path / "s.sqlite"
    s = run_study(load_definition(tmp_path / "m.csv", analyses=("cycles", "stiffness-subject", "rollfactor")), db,
                  workers=0)
    assert s.counts["unprocessable"] == 3  # 0.6 s of three markers: no gait to analyse
    with StudyStore(db) as store:
        info = store.trial_info()["evil"]
        reasons = store.tasks_frame().set_index("analysis")["reason"]
    assert info["notes"]["format"] == "c3d" and info["markers"][0] == "<script>alert(1)</script>"
    assert "RASI → <img src=x onerror=alert(1)>" in info["notes"]["c3d_labels"]
    assert "<script>alert(1)</script>" in reasons["stiffness-subject"]  # the missing-marker message lists them
    page = Path(build_study_report(db, tmp_path / "out")["index"]).read_text(encoding="utf-8")
    low = page.lower()
    assert "<script" not in low and "<img src=x" not in low and "<b>s1" not in low and "onerror=alert(1)>" not in low
    details = page[page.index("<h2>Trial details</h2>"):]
    assert details.count("<details>") == 1 and str(c3d) in details
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in details and "&lt;img src=x onerror=alert(1)&gt;" in details
    assert "reader note: c3d_labels" in details and "RASI → &lt;img src=x onerror=alert(1)&gt;" in details
    assert "&lt;b&gt;S1&lt;/b&gt;" in details and "task stiffness-subject" in details


def test_report_of_a_study_with_no_tasks_says_so(tmp_path):
    with StudyStore(tmp_path / "e.sqlite"):
        pass
    rep = build_study_report(tmp_path / "e.sqlite", tmp_path / "out")
    page = Path(rep["index"]).read_text(encoding="utf-8")
    assert "No template-fit tasks in this study" in page and "<h2>All tasks</h2><p class=\"note\">None.</p>" in page


def test_report_has_contents_a_stamp_and_readable_numbers(study_db, tmp_path):
    from gaitmodels.constants import VERSION
    from gaitmodels.report.study_report import _text

    rep = build_study_report(study_db, tmp_path / "out", command="gaitmodels study report --db x.sqlite")
    page = Path(rep["index"]).read_text(encoding="utf-8")
    toc = page[page.index("<nav><ol>"):page.index("</ol></nav>")]
    assert toc.count("<li>") == page.count("<h2>") >= 5 and 'href="#s1"' in toc and '<a id="s1"></a><h2>' in page
    assert f"gaitmodels {VERSION}" in page and "<code>gaitmodels study report --db x.sqlite</code>" in page
    assert _text(2.226e-05) == "< 0.0001" and _text(0.012345) == "0.0123" and _text(1234.5678) == "1235"
    assert "e-0" not in page[page.index("<h2>Headline"):]  # no raw exponents in the tables


def test_export_includes_the_stored_trajectories(study_db, tmp_path):
    import shutil as _shutil

    from gaitmodels.study.store import StudyStore, pack_arrays

    db = tmp_path / "s.sqlite"
    _shutil.copy(study_db, db)
    t = np.linspace(0.0, 1.1, 401)
    arrays = {"time_s": t, "com_m": np.column_stack([1.2 * t, 1.0 + 0.02 * np.sin(2 * np.pi * t / 1.1)]),
              "phase_index": (t // 0.3).astype(int), "feet_m": np.array([0.1, 0.7, 1.3])}  # feet: another length
    with StudyStore(db) as store:
        key = store.tasks_frame().query("analysis == 'fit-vpp-v' and status == 'done'")["key"].iloc[0]
        with store.conn:
            store.conn.execute("INSERT OR REPLACE INTO trajectories VALUES (?, ?)", (key, pack_arrays(arrays)))
        paths = store.export(tmp_path / "x", ["parquet", "csv"])
    assert tmp_path / "x" / "trajectories.parquet" in paths and tmp_path / "x" / "trajectories.csv" in paths
    traj = pd.read_parquet(tmp_path / "x" / "trajectories.parquet")
    mine = traj[traj["task_key"] == key]
    assert len(mine) == 401 and set(mine["analysis"]) == {"fit-vpp-v"} and "feet_m" not in traj.columns
    np.testing.assert_array_equal(mine["com_m_1"].to_numpy(), arrays["com_m"][:, 1])
    np.testing.assert_array_equal(mine["time_s"].to_numpy(), t)
    np.testing.assert_array_equal(mine["sample"].to_numpy(), np.arange(401))
