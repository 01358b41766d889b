"""Study definition, store and execution on a SYNTHETIC WBDS data set: keys, WBDS writer round trip, resumability
after SIGKILL, Dask LocalCluster = process pool, unprocessable trials, a template fit stored with solver stats."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import shared_data
from gaitmodels.errors import DataFormatError, InvalidParameterError
from gaitmodels.io.wbds import (
    read_subjects_speeds,
    read_subjects_table,
    read_wbds_forces,
    read_wbds_markers,
    write_wbds_forces,
    write_wbds_markers,
)
from gaitmodels.study import StudyStore, load_definition, run_study
from gaitmodels.study.synthetic_data import SYNTHETIC_SUBJECTS, write_synthetic_wbds
from gaitmodels.trial import ForcePlate, Markers

FAST = ("cycles", "rollfactor", "stiffness")


@pytest.fixture(scope="module")
def wbds(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("wbds")
    write_synthetic_wbds(d, subjects=SYNTHETIC_SUBJECTS[:2], speeds={"T03": 1.0, "T05": 1.1},
                         corrupt=("WBDS02walkT03",))
    return d


def _metrics(db: Path) -> pd.DataFrame:
    with StudyStore(db) as s:
        return s.metrics_frame(wide=False).sort_values(["key", "name"]).reset_index(drop=True)


def test_wbds_writer_matches_the_real_layout_and_round_trips(tmp_path):
    real = shared_data("wbds_format", "WBDS01walkT05grf_head.txt").read_text().splitlines()[0]
    t = np.arange(30) / 300.0
    force = np.column_stack([np.sin(t), np.zeros(30), 700 + 10 * np.cos(t)])
    cop = np.column_stack([0.1 + t, np.full(30, 0.05), np.zeros(30)])
    cop[:3] = np.nan
    plates = [ForcePlate(f"plate {k}", t, force * k, cop, 300.0, np.full(30, 0.5)) for k in (1, 2)]
    grf = write_wbds_forces(tmp_path / "WBDS07walkT02grf.txt", plates)
    assert grf.read_text().splitlines()[0] == real
    back = read_wbds_forces(grf)
    np.testing.assert_allclose(back.plates[1].time, t, atol=1e-12)
    # lab (x fwd, y left, z up) → file X fwd, Y up, Z right
    np.testing.assert_allclose(back.plates[1].force[:, 1], force[:, 2] * 2, rtol=1e-5)
    np.testing.assert_allclose(back.plates[0].cop[5:, 2], -0.05, rtol=1e-5)
    assert np.isnan(back.plates[0].cop[:3]).all()
    np.testing.assert_allclose(back.plates[0].moment[:, 1], 0.5, rtol=1e-6)
    mk = Markers(np.arange(5) / 150.0, {"R.ASIS": np.tile([1.0, 0.2, 0.9], (5, 1))}, 150.0)
    path = write_wbds_markers(tmp_path / "WBDS07walkT02mkr.txt", mk)
    assert path.read_text().splitlines()[0] == "Time\tR.ASISX\tR.ASISY\tR.ASISZ"
    np.testing.assert_allclose(read_wbds_markers(path).markers.positions["R.ASIS"][0], [1.0, 0.9, -0.2], rtol=1e-6)
    with pytest.raises(InvalidParameterError, match="150 Hz"):
        write_wbds_markers(tmp_path / "x.txt", Markers(np.arange(5) / 100.0, {}, 100.0))


def test_definition_discovers_trials_and_keys_depend_on_content(wbds, tmp_path):
    subjects = read_subjects_table(wbds / "WBDS_SYNTHETIC_subjects.csv")
    assert subjects["WBDS02"].mass_kg == 80.0 and subjects["WBDS01"].foot_length_m == 0.22
    assert read_subjects_speeds(wbds / "WBDS_SYNTHETIC_subjects.csv")["WBDS02"]["T05"] == pytest.approx(1.1)
    d = load_definition(wbds, analyses=FAST)
    assert d.synthetic and d.kind == "wbds" and len(d.trials) == 4
    t = {x.trial_id: x for x in d.trials}["WBDS01walkT05"]
    assert t.speed_label == "T05" and t.mass_kg == 65.0 and t.forces.name == "WBDS01walkT05grf.txt"
    keys = [k.key for k in d.tasks()]
    assert len(set(keys)) == 12 and keys == [k.key for k in load_definition(wbds, analyses=FAST).tasks()]
    other = load_definition(wbds, analyses=FAST, options={"cycles": {"min_cycles": 11}}).tasks()
    assert sum(a.key != b.key for a, b in zip(d.tasks(), other)) == 4  # only the cycles tasks change
    with pytest.raises(InvalidParameterError, match="no option"):
        load_definition(wbds, analyses=FAST, options={"cycles": {"min_cylces": 11}}).tasks()
    # one changed byte in a trial file → new keys for that trial only
    copy = tmp_path / "copy"
    copy.mkdir()
    for f in wbds.iterdir():
        (copy / f.name).write_bytes(f.read_bytes())
    p = copy / "WBDS01walkT05grf.txt"
    p.write_bytes(p.read_bytes().replace(b"\n1\t", b"\n1\t ", 1))
    changed = {(a.trial.trial_id) for a, b in zip(d.tasks(), load_definition(copy, analyses=FAST).tasks())
               if a.key != b.key}
    assert changed == {"WBDS01walkT05"}


def test_fetched_layout_wbds_info_one_folder_up_and_overground_conditions(tmp_path):
    # as `gaitmodels data fetch fukuchi DIR` leaves it: DIR/WBDSinfo.csv (one row per file) and DIR/WBDSascii/
    (tmp_path / "WBDSinfo.csv").write_text(
        "FileName,Subject,AgeGroup,Mass,Height,LegLength,Gender,GaitSpeed(m/s)\n"
        "WBDS01walkT05mkr.txt,1,Young,74.3,181,0.89,M,1.21\n"
        "WBDS01walkT05grf.txt,1,Young,74.3,181,0.89,M,1.21\n"
        "WBDS01walkO01Cmkr.txt,1,Young,74.3,181,0.89,M,1.35\n"
        "WBDS01walkO02Cmkr.txt,1,Young,74.3,181,0.89,M,1.31\n"
        "WBDS01walkO01Fmkr.txt,1,Young,74.3,181,0.89,M,1.72\n"
        "WBDS01static.c3d,1,Young,74.3,181,0.89,M,--\n")
    ascii_dir = tmp_path / "WBDSascii"
    ascii_dir.mkdir()
    for name in ("WBDS01walkT05mkr", "WBDS01walkT05grf", "WBDS01walkO01Cmkr", "WBDS01walkO02Cmkr",
                 "WBDS01walkO01Fmkr", "WBDS02walkT05mkr"):
        (ascii_dir / f"{name}.txt").write_text("Time\n0\n")
    d = load_definition(ascii_dir, analyses=FAST)
    t = {x.trial_id: x for x in d.trials}
    assert sorted(t) == ["WBDS01walkO01C", "WBDS01walkO01F", "WBDS01walkO02C", "WBDS01walkT05", "WBDS02walkT05"]
    assert (t["WBDS01walkT05"].speed_label, t["WBDS01walkT05"].speed_m_s) == ("T05", 1.21)
    assert t["WBDS01walkT05"].forces == ascii_dir / "WBDS01walkT05grf.txt"
    assert (t["WBDS01walkO01C"].speed_label, t["WBDS01walkO02C"].speed_label, t["WBDS01walkO01F"].speed_label) == (
        "OC", "OC", "OF")  # passes of one speed condition form one group
    assert t["WBDS01walkO01C"].condition == "overground" and t["WBDS01walkO01C"].speed_m_s is None
    assert t["WBDS01walkO01C"].mass_kg == 74.3 and t["WBDS01walkO01C"].leg_length_m == 0.89
    assert t["WBDS01walkT05"].height_m == pytest.approx(1.81)  # WBDSinfo Height is in cm
    assert t["WBDS02walkT05"].problem == "subject WBDS02 has no row in the subjects table WBDSinfo.csv"


def test_serial_run_values_and_unprocessable_trials(wbds, tmp_path):
    manifest = tmp_path / "manifest.csv"
    manifest.write_text(
        "trial,subject,mass_kg,leg_m,foot_length_m,speed_label,speed_m_s,condition\n"
        f"{wbds / 'WBDS01walkT05mkr.txt'},S1,65,0.9,0.22,T05,1.04355,treadmill\n"
        "missing_walk.trc,S9,70,0.9,0.22,T05,1.1,treadmill\n")
    db = tmp_path / "m.sqlite"
    summary = run_study(load_definition(manifest, analyses=(*FAST, "fit-bslip-c")), db, workers=0)
    assert summary.counts["done"] == 4 and summary.counts["unprocessable"] == 4
    with StudyStore(db) as s:
        w = s.metrics_frame().set_index(["trial_id", "analysis"])
        solver = s.solver_frame()
        fit_key = w.loc[("WBDS01walkT05mkr", "fit-bslip-c"), "key"]
        traj = s.trajectories(fit_key)
    assert "not found" in w.loc[("missing_walk", "cycles"), "reason"]
    cyc = w.loc[("WBDS01walkT05mkr", "cycles")]
    assert cyc.speed_m_s == pytest.approx(1.04355)  # the belt speed of the definition
    assert 0.9 < cyc.cycle_duration_s < 1.05 and cyc.n_cycles >= 12
    roll = w.loc[("WBDS01walkT05mkr", "rollfactor")]
    step = cyc.speed_m_s * cyc.cycle_duration_s / 2
    assert roll.step_length_mean_m == pytest.approx(step)
    assert roll.roll_factor_mean_step == pytest.approx(step / (step - 0.22))
    assert roll.roll_factor_per_step == 1 and roll.step_length_m == pytest.approx(step, rel=1e-3)  # median step
    fit = w.loc[("WBDS01walkT05mkr", "fit-bslip-c")]
    assert fit.status == "done" and fit.eps_com < 0.01  # a B-SLIP fitted to B-SLIP-generated data
    assert solver.set_index("key").loc[fit_key, "status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert traj["com_m"].shape == traj["human_com_m"].shape and traj["com_m"].shape[1] == 2

    # the corrupt force file of the WBDS folder → unprocessable with the reader's message; the others finish
    db2 = tmp_path / "w.sqlite"
    s2 = run_study(load_definition(wbds, analyses=("cycles",)), db2, workers=0)
    assert s2.counts == {"pending": 0, "running": 0, "done": 3, "failed": 0, "unprocessable": 1}
    with StudyStore(db2) as s:
        bad = s.tasks_frame().set_index("trial_id").loc["WBDS02walkT03"]
    assert bad.status == "unprocessable" and "WBDS02walkT03grf.txt" in bad.reason


_RUNNER = """
import sys
from gaitmodels.study import load_definition, run_study
run_study(load_definition(sys.argv[1], analyses=("cycles", "rollfactor", "stiffness")), sys.argv[2], workers=1)
"""


def test_sigkill_mid_study_then_resume_runs_every_task_exactly_once(wbds, tmp_path):
    # 16 trial entries (the 3 good files listed repeatedly) × 3 analyses = 48 tasks
    good = [f for f in sorted(wbds.glob("*mkr.txt")) if "WBDS02walkT03" not in f.name]
    rows = [f"{good[i % 3]},S{i},70,0.95,0.22,T{i % 3},1.0,{'x' * i}" for i in range(16)]
    manifest = tmp_path / "many.csv"
    manifest.write_text("trial,subject,mass_kg,leg_m,foot_length_m,speed_label,speed_m_s,condition\n"
                        + "\n".join(r.replace(",S", ",S", 1) for r in rows) + "\n")
    text = manifest.read_text().splitlines()
    manifest.write_text("\n".join([text[0].replace("trial,", "trial,trial_id,", 1)]
                                  + [r.replace(",", f",t{i:02d},", 1) for i, r in enumerate(text[1:])]) + "\n")
    db = tmp_path / "kill.sqlite"
    proc = subprocess.Popen([sys.executable, "-c", _RUNNER, str(manifest), str(db)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    done_before = 0
    deadline = time.time() + 60
    try:
        while time.time() < deadline and proc.poll() is None:
            time.sleep(0.05)
            if db.exists():
                try:
                    with sqlite3.connect(db, timeout=1) as c:
                        done_before = c.execute("SELECT COUNT(*) FROM tasks WHERE status = 'done'").fetchone()[0]
                except sqlite3.OperationalError:
                    continue
                if done_before >= 9:
                    break
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its pool worker
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()[-2000:]
    with StudyStore(db) as s:
        before = s.tasks_frame().set_index("key")
    finished = before[before.status == "done"]
    assert 9 <= len(finished) < 48, "the study must be killed in the middle"
    # nobody runs it now: the killed run's tasks in flight are shown as interrupted, not running
    from gaitmodels.cli.study import _status_report

    status = _status_report(db)
    in_flight = int((before.status == "running").sum())
    assert status["runner"] is None and status["counts"].get("interrupted", 0) == in_flight
    assert "running" not in status["counts"] or status["counts"]["running"] == 0

    summary = run_study(load_definition(manifest, analyses=FAST), db, workers=0)
    assert summary.skipped == len(finished) and summary.counts["done"] == 48
    with StudyStore(db) as s:
        after = s.tasks_frame().set_index("key")
        long = s.metrics_frame(wide=False)
    # tasks finished before the kill were not run again
    assert (after.loc[finished.index, "finished_at"] == finished["finished_at"]).all()
    assert (after.loc[finished.index, "attempt"] == 1).all()
    # every task has exactly its metrics, once
    per_task = long.groupby("key").size()
    n_metrics = after["analysis"].map(per_task.groupby(after["analysis"]).max())
    assert len(per_task) == 48 and (per_task.reindex(after.index) == n_metrics).all()
    assert not long.duplicated(["key", "name"]).any()
    # the same file under several trial ids gives the same numbers
    w = long.merge(after[["trial_id", "analysis"]], left_on="key", right_index=True)
    spread = w[w.name == "cycle_duration_s"].groupby(w.trial_id.str[1:].astype(int) % 3)["value"].agg(np.ptp)
    assert (spread == 0).all()


def test_dask_local_cluster_gives_the_process_pool_numbers(wbds, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    d = load_definition(wbds, analyses=FAST)
    run_study(d, tmp_path / "pool.sqlite", workers=2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        s = run_study(d, tmp_path / "dask.sqlite", scheduler=cluster.scheduler_address)
    assert s.counts["done"] == 9 and s.counts["unprocessable"] == 3
    a, b = _metrics(tmp_path / "pool.sqlite"), _metrics(tmp_path / "dask.sqlite")
    assert len(a) > 50
    pd.testing.assert_frame_equal(a, b)


def test_a_killed_runner_s_work_leaves_a_dask_cluster_within_10_s_and_its_workers_stay(wbds, tmp_path):
    """SIGKILL of `study run --scheduler`: the scheduler forgets the run's chunks, and a chunk already executing
    stops after its current task (before: it ran its whole trial); the cluster's workers are the cluster's and
    stay, ready for the next run. Fits on a fine grid make each trial's four fits far longer than 10 s."""
    distributed = pytest.importorskip("dask.distributed")
    gm = [sys.executable, "-c", "import sys; from gaitmodels.cli import main; sys.exit(main(sys.argv[1:]))"]

    def executing(client) -> int:
        return sum(client.run(lambda dask_worker: len(dask_worker.state.executing)).values())

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        proc = subprocess.Popen([*gm, "study", "run", str(wbds), "--db", str(tmp_path / "d.sqlite"), "--scheduler",
                                 cluster.scheduler_address, "--no-progress", "--analyses",
                                 "fit-bslip-c,fit-bslip-v,fit-vpp-c,fit-vpp-v",
                                 "--option", "*.n_elements=80"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and executing(client) < 2:
            time.sleep(0.1)
        assert executing(client) == 2, "the run did not reach the cluster"
        time.sleep(0.5)  # inside the first task of each chunk
        proc.kill()
        proc.wait()
        killed = time.monotonic()
        while time.monotonic() - killed < 10 and (executing(client) or client.run_on_scheduler(
                lambda dask_scheduler: len(dask_scheduler.tasks))):
            time.sleep(0.2)
        held = client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks))
        assert executing(client) == 0 and held == 0
        assert len(client.scheduler_info()["workers"]) == 2


def test_failed_fit_is_recorded_with_its_solver_status_and_the_study_carries_on(wbds, tmp_path, capsys):
    from gaitmodels.cli import main
    from gaitmodels.study.analyses import fit_options
    from gaitmodels.study.statistics import fit_table, inclusion_map

    manifest = tmp_path / "m.csv"
    manifest.write_text("trial,subject,mass_kg,leg_m,foot_length_m,speed_label,speed_m_s\n"
                        f"{wbds / 'WBDS01walkT05mkr.txt'},S1,65,0.9,0.22,T05,1.04355\n"
                        "missing_walk.trc,S9,70,0.9,0.22,T05,1.1\n")
    db = tmp_path / "f.sqlite"
    # the fit runs first, so the trial's cycles task and the other trial come after the failure
    args = ["study", "run", str(manifest), "--db", str(db), "--analyses", "fit-bslip-v,cycles", "--workers", "0",
            "--option", "fit-bslip-v.max_iter=3", "--json"]
    assert main(args) == 0
    counts = json.loads(capsys.readouterr().out)["counts"]
    assert counts == {"pending": 0, "running": 0, "done": 1, "failed": 1, "unprocessable": 2}
    with StudyStore(db) as s:
        w = s.metrics_frame().set_index(["trial_id", "analysis"])
        solver = s.solver_frame().set_index("key")
        inc = inclusion_map(fit_table(s))
    fit = w.loc[("WBDS01walkT05mkr", "fit-bslip-v")]
    assert fit.status == "failed" and fit.reason.startswith("solver_failed (Maximum_Iterations_Exceeded)")
    assert json.loads(fit.options)["max_iter"] == 3
    stats = solver.loc[fit.key]
    assert stats.status == "Maximum_Iterations_Exceeded" and not stats.success
    assert 1 <= stats.attempts and 1 <= stats.iterations <= 3 * stats.attempts
    assert "Maximum_Iterations_Exceeded" in stats.reasons
    assert np.isfinite(fit.eps_com) and fit.objective > 0  # the metrics of the failed fit are kept
    assert w.loc[("WBDS01walkT05mkr", "cycles"), "status"] == "done"
    assert inc.set_index("trial_id").loc["WBDS01walkT05mkr", "inclusion"] == "failed"
    # a rerun does not repeat the failed fit; --retry-failed does
    assert main(args) == 0 and json.loads(capsys.readouterr().out)["ran"] == 0
    # option values are converted and checked when the study is defined
    opts = fit_options({"max_iter": 3.0, "tol": "1e-6", "ipopt_options": [["max_cpu_time", 5]]})
    assert opts.max_iter == 3 and opts.tol == 1e-6 and opts.ipopt_options == (("max_cpu_time", 5),)
    assert main([*args[:-3], "--option", "fit-bslip-v.max_iter=2.5"]) == 2
    assert "max_iter=2.5" in capsys.readouterr().err


def test_subject_stiffness_and_roll_factor_with_lengths_from_the_markers(wbds, tmp_path):
    from gaitmodels.models.mass_spring.recording import recording_stiffness
    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.gait.kinematics import leg_length
    from gaitmodels.study.execution import load_trial_spec

    src, grf = wbds / "WBDS01walkT05mkr.txt", wbds / "WBDS01walkT05grf.txt"
    noknee = tmp_path / "noknee"
    noknee.mkdir()
    mk = pd.read_csv(src, sep="\t")
    mk.drop(columns=[c for c in mk.columns if "Knee" in c]).to_csv(noknee / src.name, sep="\t", index=False)
    # no foot length anywhere; the second trial has no leg length and no knee markers
    manifest = tmp_path / "m.csv"
    manifest.write_text("trial,trial_id,forces,subject,mass_kg,leg_m,speed_label,speed_m_s\n"
                        f"{src},full,{grf},S1,65,0.9,T05,1.04355\n"
                        f"{noknee / src.name},noknee,{grf},S1,65,,T05,1.04355\n")
    db = tmp_path / "s.sqlite"
    d = load_definition(manifest, analyses=("cycles", "stiffness-subject", "rollfactor"))
    summary = run_study(d, db, workers=0)
    assert summary.counts["done"] == 5 and summary.counts["unprocessable"] == 1
    with StudyStore(db) as s:
        w = s.metrics_frame().set_index(["trial_id", "analysis"])
        notes = s.task_notes()
        info = s.trial_info()
    # subject-level stiffness: the stored numbers are recording_stiffness's, and the physics holds
    ref = recording_stiffness(load_trial_spec(d.trials[0]))
    st = w.loc[("full", "stiffness-subject")]
    for joint, sides in ref.summary().items():
        for side, summ in sides.items():
            assert st[f"{joint}_{side}_median_n_per_m"] == pytest.approx(float(summ.median), rel=1e-12)
    # the subject's own model follows its pelvis better than the universal equations; the averaged measured
    # pelvis (stride-to-stride floor) better still; harmonic fits of simulated signals are nearly exact
    assert st.e_pp_measured_average < st.e_pp_subject < st.e_pp_universal
    assert st.e_pp_subject == pytest.approx(ref.validation["subject"].e_pp, rel=1e-12)
    assert st.min_fit_r2 > 0.99 and st.leg_length_used_m == 0.9 and st.n_cycles >= 12
    assert any("pelvis validation" in n for n in notes[st.key])
    # the stored harmonics read back as the subject's own table; one subject → the cohort table is that table
    from gaitmodels.report.study_report import build_study_report
    from gaitmodels.study.analyses import subject_harmonics

    with StudyStore(db) as s:
        stored = subject_harmonics(s.trajectories(st.key))
    for sig, c in ref.table("left").items():
        np.testing.assert_allclose(stored[sig].amplitudes, c.amplitudes, rtol=1e-12)
        np.testing.assert_allclose(stored[sig].phases, c.phases, rtol=1e-12, atol=1e-12)
    build_study_report(db, tmp_path / "rep")
    cohort = pd.read_csv(tmp_path / "rep" / "tables" / "stiffness_cohort_table.csv")
    allt = cohort[cohort.speed_label == "All Trials"].set_index(["signal", "harmonic"])
    assert set(cohort.speed_label) == {"T05", "All Trials"} and (cohort.n_subjects == 1).all()
    np.testing.assert_allclose(allt.loc["thigh"].amplitude, ref.table("left")["thigh"].amplitudes, rtol=1e-9)
    assert allt.loc[("vgrf", 1), "paper_amplitude"] == 0.58 and np.isnan(allt.loc[("pelvis", 3), "paper_amplitude"])
    bad = w.loc[("noknee", "stiffness-subject")]
    assert bad.status == "unprocessable" and "LKNE, RKNE" in bad.reason and "Markers present" in bad.reason
    # roll factor: the foot length is the heel-to-MT2 marker distance of the synthetic feet (0.22 m)
    cyc, roll = w.loc[("full", "cycles")], w.loc[("full", "rollfactor")]
    assert roll.foot_length_from_markers == 1 and roll.foot_length_used_m == pytest.approx(0.22, abs=1e-3)
    step = cyc.speed_m_s * cyc.cycle_duration_s / 2
    assert roll.roll_factor_mean_step == pytest.approx(step / (step - roll.foot_length_used_m), rel=1e-12)
    assert roll.roll_factor == pytest.approx(roll.roll_factor_mean_step, rel=1e-3)  # the per-step median
    assert any("heel-to-toe" in n for n in notes[roll.key])
    # joint-angle characteristic points for the report's regressions on ρ (Xiang Figs. 7–9), where the markers allow
    cps = [c for c in w.columns if c.startswith("cp_")]
    assert len(cps) == 9 and np.isfinite(roll[cps].astype(float)).all()
    assert roll.cp_Hmax_deg > roll.cp_Hmin_deg and roll.cp_Kmax2_deg > roll.cp_Kmax1_deg  # medians over cycles
    r2 = w.loc[("noknee", "rollfactor")]
    assert r2.status == "done" and r2.leg_length_from_markers == 1 and roll.leg_length_from_markers == 0
    assert np.isnan(r2.cp_Kmax2_deg) and any("characteristic points" in n for n in notes[r2.key])  # no knee
    no_knee = load_trial_spec(d.trials[1])  # the one leg length of the gait layer, on the study's averaged cycle
    assert r2.leg_length_used_m == pytest.approx(leg_length(no_knee.subject, cycle=average_cycle(no_knee)).value_m)
    # what the reader found is stored per trial
    assert "R.Knee" not in info["noknee"]["markers"] and info["full"]["notes"]["format"] == "wbds_mkr"
    assert info["full"]["subject"]["mass_kg"] == 65.0 and info["full"]["belt_speed_m_s"] == 1.04355


def test_labelled_walking_styles_are_scored_as_in_xiang_table1(tmp_path):
    # real overground recordings, all walked in the inverted-pendulum style; walk2 is mislabelled on purpose
    from gaitmodels.report.study_report import build_study_report

    data = shared_data("bmc_walk", "walk1.trc").parents[1]
    manifest = tmp_path / "m.csv"
    manifest.write_text("trial,subject,mass_kg,style\n"
                        f"{data / 'bmc_walk' / 'walk1.trc'},B,72.5,inverted_pendulum\n"
                        f"{data / 'bmc_walk' / 'walk2.trc'},B,72.5,small_broken_steps\n"
                        f"{data / 'addbio_subject4' / 'walking4.trc'},A,62.6,inverted_pendulum\n")
    db = tmp_path / "s.sqlite"
    assert run_study(load_definition(manifest, analyses=("rollfactor",)), db, workers=0,
                     ).counts["done"] == 3
    build_study_report(db, tmp_path / "rep")
    rec = pd.read_csv(tmp_path / "rep" / "tables" / "style_recognition.csv").set_index("style")
    # walk1: 3 steps, walk2: 2, walking4: 1 — every one classified as inverted-pendulum walking
    assert rec.loc["inverted_pendulum", "n_steps"] == 4 and rec.loc["inverted_pendulum", "accuracy"] == 1.0
    assert rec.loc["small_broken_steps", "n_steps"] == 2 and rec.loc["small_broken_steps", "accuracy"] == 0.0
    assert rec.loc["small_broken_steps", "as_inverted_pendulum"] == 2
    assert rec.loc["inverted_pendulum", "error_rate"] == 1.0  # both non-IP steps were taken for IP
    assert rec.loc["inefficient", "n_steps"] == 0 and np.isnan(rec.loc["inefficient", "accuracy"])
    bad = tmp_path / "bad.csv"
    bad.write_text(f"trial,style\n{data / 'bmc_walk' / 'walk1.trc'},pendulum\n")
    with pytest.raises(DataFormatError, match=r"bad\.csv, row 2: style is 'pendulum'; it must be one of"):
        load_definition(bad)


def test_a_database_of_an_earlier_version_gains_the_style_column(tmp_path):
    db = tmp_path / "old.sqlite"
    with sqlite3.connect(db) as c:
        c.execute("CREATE TABLE trials (trial_id TEXT PRIMARY KEY, path TEXT NOT NULL, forces TEXT, subject_id TEXT, "
                  "mass_kg REAL, leg_length_m REAL, foot_length_m REAL, speed_label TEXT, speed_m_s REAL, "
                  "condition TEXT, problem TEXT)")
        c.execute("INSERT INTO trials VALUES ('t1', 'a.trc', NULL, 'S1', 70, 0.9, NULL, 'T05', 1.1, '', NULL)")
        from gaitmodels.study.store import _SCHEMA

        c.executescript(_SCHEMA)  # the other tables of an earlier study database (trials keeps its old columns)
    with StudyStore(db) as s:
        trials = s.trials_frame()
    assert list(trials.columns)[-1] == "style" and trials.loc[0, "trial_id"] == "t1"
    assert trials.loc[0, "style"] is None


def test_manifest_aliases_rename_a_lab_s_markers_and_enter_the_key(tmp_path):
    from gaitmodels.io import read_trial
    from gaitmodels.io.trc import write_trc

    trial = read_trial(shared_data("addbio_subject4", "walking4.trc"))
    m = trial.markers
    lab = {"r_knee": "KneeLatRight", "L_knee": "KneeLatLeft"}
    write_trc(tmp_path / "lab.trc", Markers(m.time, {lab.get(k, k): v for k, v in m.positions.items()}, m.rate_hz))
    write_trc(tmp_path / "orig.trc", m)
    for stem in ("lab", "orig"):
        (tmp_path / f"{stem}_grf.mot").write_bytes(shared_data("addbio_subject4", "walking4_grf.mot").read_bytes())
    manifest = tmp_path / "m.csv"
    manifest.write_text("trial,trial_id,subject,mass_kg,aliases\n"
                        "orig.trc,orig,A,62.6,\n"
                        "lab.trc,lab,A,62.6,RKNE=KneeLatRight; LKNE=KneeLatLeft\n"
                        "lab.trc,lab_plain,A,62.6,\n")
    d = load_definition(manifest, analyses=("stiffness-subject",))
    plain = tmp_path / "plain.csv"
    plain.write_text("trial,trial_id,subject,mass_kg\nlab.trc,lab,A,62.6\n")
    key = {t.trial.trial_id: t.key for t in d.tasks()}["lab"]
    assert key != load_definition(plain, analyses=("stiffness-subject",)).tasks()[0].key  # aliases enter the key
    db = tmp_path / "s.sqlite"
    assert run_study(d, db, workers=0).counts == {
        "pending": 0, "running": 0, "done": 2, "failed": 0, "unprocessable": 1}
    with StudyStore(db) as s:
        w = s.metrics_frame().set_index("trial_id")
        info = s.trial_info()
    assert w.loc["lab", "knee_left_median_n_per_m"] == w.loc["orig", "knee_left_median_n_per_m"]
    assert "missing: LKNE, RKNE" in w.loc["lab_plain", "reason"]
    assert info["lab"]["notes"]["aliases"] == ("renamed by the manifest column aliases: KneeLatRight → RKNE, "
                                               "KneeLatLeft → LKNE")
    manifest.write_text("trial,aliases\nlab.trc,RKNE:KneeLatRight\n")
    with pytest.raises(DataFormatError, match=r"m\.csv, row 2, aliases: .*CANONICAL=YOUR_NAME.*';'"):
        load_definition(manifest)


def test_foot_length_from_height_is_opt_in_and_second_to_the_markers(wbds, tmp_path):
    src, grf = wbds / "WBDS01walkT05mkr.txt", wbds / "WBDS01walkT05grf.txt"
    notoe = tmp_path / src.name
    mk = pd.read_csv(src, sep="\t")
    mk.drop(columns=[c for c in mk.columns if "MT2" in c]).to_csv(notoe, sep="\t", index=False)  # like WBDS: no toe
    manifest = tmp_path / "m.csv"
    manifest.write_text("trial,trial_id,forces,subject,mass_kg,leg_m,height_m,speed_label,speed_m_s\n"
                        f"{src},toe,{grf},S1,65,0.9,1.75,T05,1.04355\n"
                        f"{notoe},notoe,{grf},S1,65,0.9,1.75,T05,1.04355\n"
                        f"{notoe},noheight,{grf},S1,65,0.9,,T05,1.04355\n")
    runs = {}
    for opt in (False, True):
        d = load_definition(manifest, analyses=("rollfactor",),
                            options={"rollfactor": {"foot_length_from_height": opt}})
        run_study(d, tmp_path / f"{opt}.sqlite", workers=0)
        with StudyStore(tmp_path / f"{opt}.sqlite") as s:
            runs[opt] = (s.metrics_frame().set_index("trial_id"), s.task_notes())
    off, on = runs[False][0], runs[True][0]
    assert off.loc["notoe", "status"] == "unprocessable" and "foot length unknown" in off.loc["notoe", "reason"]
    assert "--option rollfactor.foot_length_from_height=true" in off.loc["notoe", "reason"]  # the way out
    # opted in: the toe marker still comes first; the height only where no marker gives the foot
    assert on.loc["toe", "foot_length_from_markers"] == 1 and on.loc["toe", "foot_length_from_height"] == 0
    assert on.loc["toe", "foot_length_used_m"] == off.loc["toe", "foot_length_used_m"]
    assert on.loc["notoe", "status"] == "done" and on.loc["notoe", "foot_length_from_height"] == 1
    assert on.loc["notoe", "foot_length_used_m"] == pytest.approx(0.152 * 1.75)
    assert "not measured" in runs[True][1][on.loc["notoe", "key"]][0]
    assert on.loc["noheight", "status"] == "unprocessable" and "body height" in on.loc["noheight", "reason"]
    with pytest.raises(InvalidParameterError, match="true or false"):
        load_definition(manifest, analyses=("rollfactor",),
                        options={"rollfactor": {"foot_length_from_height": 1}}).tasks()


def _one_trial_manifest(folder: Path, trial: Path) -> Path:
    """A manifest of one synthetic WBDS trial: 65 kg, leg 0.9 m, foot 0.22 m, belt 1.04355 m/s."""
    manifest = folder / "m.csv"
    manifest.write_text("trial,subject,mass_kg,leg_m,foot_length_m,speed_label,speed_m_s\n"
                        f"{trial},S1,65,0.9,0.22,T05,1.04355\n")
    return manifest


def test_fit_protocol_option_reaches_the_study_and_matches_the_cli(wbds, tmp_path, capsys):
    # --option protocol=kelly2024: the stored options are the resolved protocol (the authors' GRF smoothing before
    # the events included), the metrics carry both ε_C forms and the bound flags, and the number is the CLI's
    from gaitmodels.cli import main

    trial = wbds / "WBDS01walkT05mkr.txt"
    manifest = _one_trial_manifest(tmp_path, trial)
    db = tmp_path / "p.sqlite"
    assert main(["study", "run", str(manifest), "--db", str(db), "--analyses", "fit-bslip-c", "--workers", "0",
                 "--option", "fit-bslip-c.protocol=kelly2024", "--json"]) == 0
    capsys.readouterr()
    with StudyStore(db) as s:
        row = s.metrics_frame().set_index("analysis").loc["fit-bslip-c"]
        solver = s.solver_frame().set_index("key").loc[row.key]
    options = json.loads(row.options)
    assert options["protocol"] == "kelly2024" and options["weighting"] == "normalised"
    assert options["reference_times"] == "element_end" and options["event_smoothing_s"] == pytest.approx(20 / 300)
    assert solver.protocol == "kelly2024" and solver.fit_status in ("converged", "converged_at_bounds")
    assert row.at_bounds == float(solver.fit_status == "converged_at_bounds")
    assert 0 < row.eps_com and 0 < row.eps_com_authors and row.eps_grf_coverage == 1.0
    assert main(["fit", str(trial), "--mass", "65", "--leg-length", "0.9", "--belt-speed", "1.04355",
                 "--stiffness", "constant", "--protocol", "kelly2024", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["eps_com"] == pytest.approx(row.eps_com, rel=1e-9)
    assert cli["eps_com_authors"] == pytest.approx(row.eps_com_authors, rel=1e-9)
    assert cli["status"] == solver.fit_status


def test_roll_factor_is_the_same_from_the_study_the_cli_and_the_api(wbds, tmp_path, capsys):
    import gaitmodels as gm
    from gaitmodels.cli import main

    trial = wbds / "WBDS01walkT05mkr.txt"
    manifest = _one_trial_manifest(tmp_path, trial)
    db = tmp_path / "r.sqlite"
    run_study(load_definition(manifest, analyses=("rollfactor",)), db, workers=0)
    with StudyStore(db) as s:
        study = s.metrics_frame().set_index("analysis").loc["rollfactor"]
    assert main(["rollfactor", str(trial), "--mass", "65", "--leg-length", "0.9", "--foot-length", "0.22",
                 "--belt-speed", "1.04355", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    api = gm.roll_factor(gm.average_cycle(gm.read_trial(trial, mass_kg=65, leg_length_m=0.9),
                                          belt_speed_m_s=1.04355), foot_length_m=0.22)
    assert study.roll_factor == cli["roll_factor"]["median"] == api.median_roll_factor


def test_another_programs_database_is_refused_untouched(tmp_path, capsys):
    from gaitmodels.cli import main
    from gaitmodels.study.store import APPLICATION_ID

    other = tmp_path / "photos.sqlite"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE albums (id INTEGER PRIMARY KEY, name TEXT)")
    con.execute("INSERT INTO albums (name) VALUES ('holiday')")
    con.commit()
    con.close()
    before = other.read_bytes()
    for args in (["study", "status", "--db", str(other)], ["study", "report", "--db", str(other), "--out",
                                                            str(tmp_path / "rep")]):
        assert main(args) == 2
        err = capsys.readouterr().err
        assert "another program" in err and "albums" in err and "left untouched" in err
    with pytest.raises(DataFormatError, match="another program"):
        StudyStore(other)
    assert other.read_bytes() == before and not (tmp_path / "photos.sqlite-wal").exists()
    empty = tmp_path / "empty.sqlite"
    empty.write_bytes(b"")
    assert main(["study", "status", "--db", str(empty)]) == 2
    assert "exists and is empty" in capsys.readouterr().err and empty.read_bytes() == b""
    # a study database carries its identity; one of an earlier version (no id, its meta table) is still opened
    with StudyStore(tmp_path / "s.sqlite") as s:
        assert s.conn.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    old = tmp_path / "old.sqlite"
    with StudyStore(old) as s:
        s.conn.execute("PRAGMA application_id = 0")
    with StudyStore(old, create=False) as s:
        assert s.conn.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID


def test_one_runner_per_database(wbds, tmp_path):
    from gaitmodels.study.store import RunnerLock

    manifest = _one_trial_manifest(tmp_path, wbds / "WBDS01walkT05mkr.txt")
    db = tmp_path / "busy.sqlite"
    with StudyStore(db) as store, RunnerLock(store.path):
        holder = subprocess.run([sys.executable, "-c", "import sys; from gaitmodels.study.store import RunnerLock; "
                                 "from pathlib import Path; print(RunnerLock(Path(sys.argv[1])).holder())", str(db)],
                                capture_output=True, text=True, check=True).stdout
        assert f"PID {os.getpid()}" in holder  # another process sees who runs it
        with pytest.raises(InvalidParameterError, match=rf"being run by host .* PID {os.getpid()}"):
            run_study(load_definition(manifest, analyses=("cycles",)), db, workers=0)
    # released with its holder: the next run goes ahead
    assert run_study(load_definition(manifest, analyses=("cycles",)), db, workers=0).counts["done"] == 1


@pytest.mark.parametrize(("content", "message"), [
    (b"trial,subject,mass_kg,leg_m\nx.trc,S\xe9,70,0.9\n", r"line 2: not UTF-8 text \(byte 0xe9\)"),
    (b"trial,subject,mass_kg,leg_m\nx.trc,S1,70,0.9,extra\n", r"row 2: 5 fields under a header of 4"),
    (b"trial,subject,mass_kg,leg_m\nx.trc,S1\x00,70,0.9\n", r"line 2: a NUL byte"),
])
def test_hostile_manifests_are_refused_with_the_row(tmp_path, content, message):
    manifest = tmp_path / "bad.csv"
    manifest.write_bytes(content)
    with pytest.raises(DataFormatError, match=rf"bad\.csv, {message}"):
        load_definition(manifest, analyses=("cycles",)).tasks()
    ok = tmp_path / "ok.csv"  # a trailing empty field and a short row are fine
    ok.write_text("trial,subject,mass_kg,leg_m\nx.trc,S1,70,0.9,\ny.trc,S2\n")
    assert [t.trial_id for t in load_definition(ok, analyses=("cycles",)).trials] == ["x", "y"]


def test_a_relaxed_bound_is_stored_with_the_fit(wbds, tmp_path):
    """FitOptions.relax in a study (``--option 'fit-bslip-c.relax=timing'``): the relaxed re-solve is in the task's
    solver record as in ``gaitmodels fit --relax-bound``'s JSON, and relaxing a bound never raises the optimum
    (the re-solve starts at the fit's solution)."""
    manifest = tmp_path / "m.csv"
    manifest.write_text("trial,subject,mass_kg,leg_m\n" f"{wbds / 'WBDS01walkT05mkr.txt'},S1,65,0.9\n")
    d = load_definition(manifest, analyses=("fit-bslip-c",), options={"fit-bslip-c": {"relax": "timing"}})
    db = tmp_path / "relax.sqlite"
    run_study(d, db, workers=0)
    with StudyStore(db) as s:
        solver = s.solver_frame().set_index("key")
        metrics = s.metrics_frame()
    relax = json.loads(solver.iloc[0]["relaxations"])
    assert list(relax) == ["timing"] and relax["timing"]["status"] in ("converged", "converged_at_bounds")
    assert relax["timing"]["objective"] <= metrics["objective"].iloc[0] * (1 + 1e-9)
