"""Benchmark: study throughput with 1 and 2 local workers, where a fit task's time goes, and the 768-fit study
(Kelly & Wensing 2024: 192 trials × 4 variants) extrapolated from the measured rate.

``python benchmarks/bench_study.py [n_subjects] [n_speeds]``: a SYNTHETIC WBDS set (default 3 × 3 trials, 14
cycles), the four template fits and the fast analyses (issue 6).

``python benchmarks/bench_study.py --real``: the four template fits on a data set built in a temporary folder
from the shared recordings in ../shared/data (never copied into the repository): each steady window of
``camargo_treadmill`` as its own trial (the .mot cropped to the window ± 0.5 s; 74.8 kg, leg 0.95 m),
``opensim_gait2354`` walk1 (72.6 kg, leg 1.067 m), the BMC walks 1–2 (mass estimated from the force, said in the
output; leg length from the markers) and the AddBiomechanics walking4 (62.6 kg; leg from the markers), listed in
a manifest; plus a WBDS-like SYNTHETIC set with 30 cycles per trial and measurement noise like the real
recordings (the force noise is the SD of camargo's unloaded belt, 1 mm marker noise). From ONE run it prints
fits/s with 1 and 2 workers, the scaling efficiency, the time per fit task split into averaging, build, guess,
solve (each attempt), result/metrics, re-simulation and the rest (output, storing), the load per trial, the peak
RSS per worker, and the 768-fit extrapolation — for the speed-ups on (the default protocol) and, as a baseline
measured in the same run, with every speed-up off (``FitOptions(resimulation="full", retry_rule="paper")``), so
the ratios hold on a loaded machine. The load average is printed before and after. Targets (issue 13): median
fit task ≤ 0.3 s with the solve share > 60%, no variant's median > 0.45 s, 768 fits ≤ 4 min with 2 workers,
scaling efficiency ≥ 85%, peak RSS per worker ≤ 350 MB.

``--real --repeat K`` lists each real trial K times under its own id (a full-size study's share of solver builds).

Last run (2026-12-16, quiet machine, load 0.7 → 1.7; ``--real --repeat 6``, 192 real fit tasks, 2 workers): median
fit task 0.222 s (solve share 88%), per variant 0.215 / 0.177 / 0.226 / 0.273 s (B-SLIP C/V, VPP C/V), 768 fits
2.1 min, scaling 101%, peak RSS 285 MB; baseline in the same run: median 0.433 s, 768 fits 4.1 min. The commit
before the element-wise NLP, right after on the same machine: median 0.238 s, 768 fits 2.3 min, RSS 556 MB.
"""

from __future__ import annotations

import json
import os
import resource
import sqlite3
import statistics
import sys
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitmodels.study import StudyStore, load_definition, run_study
from gaitmodels.study.analyses import FIT_VARIANTS
from gaitmodels.study.synthetic_data import SYNTHETIC_SUBJECTS, SyntheticSubject, write_synthetic_wbds

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
BASELINE = {"resimulation": "full", "retry_rule": "paper"}
"""FitOptions of the baseline: every speed-up of issue 13 that has an option switched off."""


def main(n_subjects: int = 3, n_speeds: int = 3) -> None:
    subjects = tuple(SyntheticSubject(s.mass_kg + 3 * k, s.leg_length_m, s.stiffness_kn_per_m)
                     for k in range(-(-n_subjects // 3)) for s in SYNTHETIC_SUBJECTS)[:n_subjects]
    speeds = {f"T{2 * i + 1:02d}": v for i, v in enumerate((1.0, 1.1, 1.2, 1.05, 1.15)[:n_speeds])}
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        t0 = time.perf_counter()
        write_synthetic_wbds(data, subjects=subjects, speeds=speeds)
        print(f"data set: {n_subjects} subjects × {n_speeds} speeds written in {time.perf_counter() - t0:.1f} s "
              f"(cpu count {os.cpu_count()})")
        rates = {}
        for workers in (1, 2):
            for label, analyses in (("fits", tuple(FIT_VARIANTS)), ("fast", ("cycles", "stiffness", "rollfactor"))):
                db = Path(tmp) / f"{label}{workers}.sqlite"
                s = run_study(load_definition(data, analyses=analyses), db, workers=workers)
                with StudyStore(db) as store:
                    done = store.status_counts()["done"]
                rates[(label, workers)] = s.ran / s.elapsed_s
                print(f"{label:4s} workers={workers}: {s.ran} tasks ({done} done) in {s.elapsed_s:6.1f} s → "
                      f"{rates[(label, workers)]:.2f} tasks/s")
        for label in ("fits", "fast"):
            eff = rates[(label, 2)] / (2 * rates[(label, 1)])
            print(f"{label}: speed-up with 2 workers {rates[(label, 2)] / rates[(label, 1)]:.2f}× "
                  f"(scaling efficiency {100 * eff:.0f}%)")
        best = max(rates[("fits", 1)], rates[("fits", 2)])
        print(f"768-fit study extrapolated at {best:.2f} fits/s: {768 / best / 60:.1f} min "
              f"(target ≤ 10 min; the real WBDS trials are longer (≈ 30 cycles) and slower to fit than these)")


# --- the real-trial benchmark (issue 13) ------------------------------------------------------------------------
def _crop_mot(src: Path, dst: Path, start_s: float, end_s: float) -> None:
    """Write the rows of an OpenSim .mot with start_s ≤ time ≤ end_s (header kept, nRows updated)."""
    lines = src.read_text(encoding="utf-8").splitlines()
    head_end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    header, columns, rows = lines[:head_end + 1], lines[head_end + 1], lines[head_end + 2:]
    kept = [r for r in rows if r.strip() and start_s <= float(r.split()[0]) <= end_s]
    header = [f"nRows={len(kept)}" if h.startswith("nRows=") else h for h in header]
    dst.write_text("\n".join(header + [columns] + kept) + "\n", encoding="utf-8")


def _unloaded_plate_sd(path: Path) -> float:
    """SD [N] of camargo's belt-2 vertical force while unloaded (< 30 N): the recordings' force noise."""
    from gaitmodels.io import read_trial

    fz = np.asarray(read_trial(path).plates[1].force[:, 1], float)
    low = fz[np.abs(fz - np.median(fz[fz < 30.0])) < 15.0]
    return float(np.std(low))


def build_real_set(folder: Path) -> tuple[Path, list[str]]:
    """The manifest of the real trials (module docstring) in ``folder``; returns it and what was estimated."""
    from gaitmodels.gait.cycles import CycleOptions, detect_gait_events, estimate_mass
    from gaitmodels.gait.kinematics import leg_length
    from gaitmodels.io import read_trial

    folder.mkdir(parents=True, exist_ok=True)
    notes: list[str] = []
    mot = SHARED / "camargo_treadmill" / "treadmill_01_01_grf.mot"
    trial = read_trial(mot)
    trial = trial.with_subject(replace(trial.subject, mass_kg=74.8, leg_length_m=0.95))
    rows = ["trial,forces,subject,mass_kg,leg_m,condition"]
    for i, w in enumerate(detect_gait_events(trial, CycleOptions(min_cycles=12)).windows, start=1):
        dst = folder / f"camargo_w{i}.mot"
        _crop_mot(mot, dst, w.start_s - 0.5, w.end_s + 0.5)
        rows.append(f"{dst.name},,camargo,74.8,0.95,treadmill")
        notes.append(f"camargo window {i}: {w.start_s:.1f}–{w.end_s:.1f} s, {w.n_cycles} cycles, stride "
                     f"{w.mean_stride_s:.3f} s")
    osim = SHARED / "opensim_gait2354"
    rows.append(f"{osim / 'subject01_walk1.trc'},{osim / 'subject01_walk1_grf.mot'},opensim,72.6,1.067,treadmill")
    bmc, addbio = SHARED / "bmc_walk", SHARED / "addbio_subject4"
    mass = estimate_mass(read_trial(bmc / "walk1.trc", forces=bmc / "walk1.forces"), CycleOptions(min_cycles=1))
    notes.append(f"bmc: mass {mass[0]:.1f} kg ESTIMATED from walk1's force ({mass[1]} cycle), used for both walks")
    walks = [(bmc / f"walk{k}.trc", bmc / f"walk{k}.forces", "bmc", mass[0]) for k in (1, 2)]
    walks.append((addbio / "walking4.trc", addbio / "walking4_grf.mot", "addbio4", 62.6))
    for trc, forces, subject, kg in walks:
        tr = read_trial(trc, forces=forces)
        tr = tr.with_subject(replace(tr.subject, mass_kg=kg))
        leg = leg_length(tr.subject, trial=tr, events=detect_gait_events(tr, CycleOptions(min_cycles=1)))
        rows.append(f"{trc},{forces},{subject},{kg:.1f},{leg.value_m:.4f},overground")
        notes.append(f"{subject} {trc.stem}: leg length {leg.value_m:.3f} m from {leg.source}")
    manifest = folder / "manifest.csv"
    manifest.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return manifest, notes


def _fit_tasks(db: Path) -> list[dict]:
    """Every fit task of a study database: analysis, status, times and the fit's solver timings."""
    con = sqlite3.connect(db)
    try:
        rows = con.execute("SELECT t.analysis, t.status, t.worker, t.started_at, t.finished_at, t.load_s, t.run_s, "
                           "t.trial_id, t.reason, s.stats FROM tasks t LEFT JOIN solver s ON s.task_key = t.key"
                           ).fetchall()
    finally:
        con.close()
    names = ("analysis", "status", "worker", "start", "end", "load_s", "run_s", "trial", "reason")
    tasks = [dict(zip(names, r[:9])) | {"solver": json.loads(r[9]) if r[9] else {}} for r in rows]
    for t in tasks:
        if not t["solver"] and t["analysis"] == "fit-bslip-c":
            print(f"  (not fitted: {t['trial']}, {t['status']}: {t['reason']})")
    return [t for t in tasks if t["solver"]]


def _measure(defn, db: Path, workers: int) -> dict:
    t0 = time.time()
    s = run_study(defn, db, workers=workers)
    tasks = _fit_tasks(db)
    fixed = min(t["start"] for t in tasks) - t0  # pool start-up and the first trial's reading
    builds: dict[str, float] = {}
    for t in tasks:
        builds[t["worker"]] = builds.get(t["worker"], 0.0) + t["solver"].get("build_time_s", 0.0)
    fixed += max(builds.values())
    steady = len(tasks) / max(s.elapsed_s - fixed, 1e-9)
    return {"summary": s, "tasks": tasks, "rate": s.ran / s.elapsed_s, "fixed_s": fixed, "steady": steady,
            "t768_s": fixed + 768 / steady, "workers": workers}


def _split(tasks: list[dict]) -> dict[str, float]:
    """Mean seconds per fit task of each part (load per trial spread over its tasks)."""
    parts = {k: [] for k in ("load", "average", "build", "guess", "solve", "result", "resimulation", "other")}
    per_trial_load = {}
    for t in tasks:
        per_trial_load.setdefault((t["worker"], t["start"] - t["load_s"]), t["load_s"])
    for t in tasks:
        tm = t["solver"].get("timings_s", {})
        solve = sum(tm.get("attempts", []))
        known = {"average": tm.get("average", 0.0), "build": tm.get("build", 0.0), "guess": tm.get("guess", 0.0),
                 "solve": solve, "result": tm.get("result", 0.0), "resimulation": tm.get("resimulation", 0.0)}
        for k, v in known.items():
            parts[k].append(v)
        parts["other"].append(t["run_s"] - sum(known.values()))
    parts["load"] = [sum(per_trial_load.values()) / max(len(tasks), 1)]
    return {k: statistics.fmean(v) if v else 0.0 for k, v in parts.items()}


def _report(label: str, m1: dict, m2: dict) -> dict:
    tasks = m2["tasks"]
    eff = m2["steady"] / (2 * m1["steady"])
    print(f"\n== {label}: {len(tasks)} fit tasks "
          f"({sum(t['status'] == 'done' for t in tasks)} done, {sum(t['status'] == 'failed' for t in tasks)} failed)")
    for m in (m1, m2):
        print(f"  workers={m['workers']}: {m['summary'].elapsed_s:6.1f} s → {m['rate']:.2f} fits/s "
              f"(steady {m['steady']:.2f} fits/s after {m['fixed_s']:.1f} s of start-up and solver builds)")
    print(f"  scaling efficiency 1 → 2 workers (steady rates): {100 * eff:.0f}% "
          f"(whole runs: {100 * m2['rate'] / (2 * m1['rate']):.0f}%)")
    run = [t["run_s"] for t in tasks]
    solve = [sum(t["solver"].get("timings_s", {}).get("attempts", [])) for t in tasks]
    by_var: dict[str, list[float]] = {}
    for t in tasks:
        by_var.setdefault(t["analysis"], []).append(t["run_s"])
    built = [t["run_s"] - t["solver"].get("build_time_s", 0.0) for t in tasks]
    cpu = [t["solver"].get("timings_s", {}).get("cpu", float("nan")) for t in tasks]
    print(f"  fit task wall time (2 workers): median {statistics.median(run):.3f} s, mean {statistics.fmean(run):.3f}"
          f" s; without the solver builds (once per worker and variant) median {statistics.median(built):.3f} s; "
          f"CPU time median {statistics.median(cpu):.3f} s; solve share {100 * sum(solve) / sum(run):.0f}% of the "
          f"task time ({100 * sum(solve) / sum(built):.0f}% without the builds)")
    for name, v in by_var.items():
        att = [len(t["solver"].get("timings_s", {}).get("attempts", [])) for t in tasks if t["analysis"] == name]
        sol = [sum(t["solver"].get("timings_s", {}).get("attempts", [])) for t in tasks if t["analysis"] == name]
        print(f"    {name:12s} median {statistics.median(v):.3f} s (solve {statistics.median(sol):.3f} s, "
              f"attempts mean {statistics.fmean(att):.2f}, max {max(att)})")
    split = _split(tasks)
    per_attempt = [a for t in tasks for a in t["solver"].get("timings_s", {}).get("attempts", [])]
    print("  mean time per fit task [s]: " + ", ".join(f"{k} {v:.3f}" for k, v in split.items())
          + f"; per attempt median {statistics.median(per_attempt):.3f} s over {len(per_attempt)} attempts")
    rss = max((t["solver"]["worker_peak_rss_mb"] for t in m1["tasks"] + tasks if "worker_peak_rss_mb" in t["solver"]),
              default=float("nan"))
    print(f"  peak RSS per worker: {rss:.0f} MB")
    print(f"  768-fit study extrapolated (2 workers): {m2['t768_s'] / 60:.1f} min; (1 worker): "
          f"{m1['t768_s'] / 60:.1f} min")
    return {"median": statistics.median(run), "t768": m2["t768_s"], "eff": eff, "rate2": m2["steady"], "rss": rss,
            "solve_share": sum(solve) / sum(run), "split": split,
            "var_median": {k: statistics.median(v) for k, v in by_var.items()}}


def _checks(tasks: list[dict], base: list[dict]) -> None:
    """The speed-ups must not change which fits succeed (the numbers are compared in tests/test_speed.py)."""
    ok = sorted((t["analysis"], t["status"]) for t in tasks)
    ok0 = sorted((t["analysis"], t["status"]) for t in base)
    print(f"  statuses identical to the baseline: {ok == ok0}")


def repeated(manifest: Path, times: int) -> Path:
    """The manifest with each trial listed ``times`` times under its own id (``<trial>_r<k>``): a study of that size
    reads, averages and fits every listing like a distinct trial, so the solver builds (once per worker and
    variant) weigh on the per-task figures as in a full-size study instead of on a quarter of the tasks."""
    lines = manifest.read_text(encoding="utf-8").splitlines()
    rows = [f"{r.split(',')[0]},{Path(r.split(',')[0]).stem}_r{k}," + r.split(",", 1)[1]
            for k in range(1, times + 1) for r in lines[1:]]
    out = manifest.with_name(f"manifest_x{times}.csv")
    out.write_text("\n".join([lines[0].replace("trial,", "trial,trial_id,", 1), *rows]) + "\n", encoding="utf-8")
    return out


def main_real(times: int = 1) -> None:
    if not SHARED.is_dir():
        raise SystemExit(f"--real needs the shared recordings at {SHARED}")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (cpu count {os.cpu_count()})")
    fits = tuple(FIT_VARIANTS)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with warnings.catch_warnings():  # numpy's SD of a window with one cycle (leg length, mass estimate)
            warnings.simplefilter("ignore", RuntimeWarning)
            manifest, notes = build_real_set(tmp / "real")
        if times > 1:
            manifest = repeated(manifest, times)
            notes.append(f"each real trial listed {times} times under its own id (--repeat {times})")
        for n in notes:
            print("  " + n)
        noise = _unloaded_plate_sd(SHARED / "camargo_treadmill" / "treadmill_01_01_grf.mot")
        synth = tmp / "synthetic"
        write_synthetic_wbds(synth, subjects=SYNTHETIC_SUBJECTS[:2], speeds={"T03": 1.0, "T07": 1.2}, n_cycles=30,
                             com_noise_m=0.001, force_noise_n=noise)
        print(f"  SYNTHETIC set: 2 subjects × 2 speeds, 30 cycles, noise 1 mm markers, {noise:.1f} N force (SD of "
              "camargo's unloaded belt)")
        results = {}
        base_opts = {f"{a}.{k}": v for a in fits for k, v in BASELINE.items()}
        for name, data, opts in (("real", manifest, {}), ("real, baseline (speed-ups off)", manifest, base_opts),
                                 ("SYNTHETIC 30-cycle", synth, {})):
            from gaitmodels.study.definition import load_definition as load

            defn = load(data, analyses=fits, options=_nested(opts))
            m1 = _measure(defn, tmp / f"{len(results)}_1.sqlite", 1)
            m2 = _measure(defn, tmp / f"{len(results)}_2.sqlite", 2)
            results[name] = (_report(name, m1, m2), m2["tasks"])
        new, base = results["real"][0], results["real, baseline (speed-ups off)"][0]
        _checks(results["real"][1], results["real, baseline (speed-ups off)"][1])
        print("\n== speed-ups on / baseline (same run, same load): "
              f"median fit task {new['median'] / base['median']:.2f}×, "
              f"768-fit time {new['t768'] / base['t768']:.2f}×, "
              f"steady 2-worker rate {new['rate2'] / base['rate2']:.2f}×")
        print("   per part: " + ", ".join(f"{k} {new['split'][k]:.3f}/{base['split'][k]:.3f}" for k in new["split"]))
        print(f"targets (real, 2 workers): median ≤ 0.3 s: {new['median']:.3f}; solve share > 60%: "
              f"{100 * new['solve_share']:.0f}%; variant medians ≤ 0.45 s: "
              + ", ".join(f"{k} {v:.3f}" for k, v in new["var_median"].items())
              + f"; 768 fits ≤ 4 min: {new['t768'] / 60:.1f}; efficiency ≥ 85%: {100 * new['eff']:.0f}%; "
              f"RSS ≤ 350 MB: {new['rss']:.0f}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; this process's children peak RSS "
          f"{resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024:.0f} MB")


def _nested(flat: dict[str, object]) -> dict[str, dict[str, object]]:
    out: dict[str, dict[str, object]] = {}
    for key, value in flat.items():
        analysis, option = key.split(".", 1)
        out.setdefault(analysis, {})[option] = value
    return out


if __name__ == "__main__":
    if "--real" in sys.argv[1:]:
        args = sys.argv[1:]
        main_real(int(args[args.index("--repeat") + 1]) if "--repeat" in args else 1)
    else:
        main(*(int(a) for a in sys.argv[1:3]))
