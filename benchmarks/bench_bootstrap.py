"""Benchmark: what the bootstrap intervals of ``gaitmodels analyse`` cost (issue 14 item 2).

``python benchmarks/bench_bootstrap.py [n_resamples]`` (default 20, ``analyse``'s default). On the package's
SYNTHETIC recording (16 cycles, markers and forces) and on ``camargo_treadmill`` (../shared/data; forces only, 74.8
kg, leg 0.95 m), measured in the same run:

* the template fits: the four variants fitted to the full average (the baseline), then ``bootstrap_fits`` over
  ``n_resamples`` resamples (each variant re-fitted once, warm-started) — total, per resample, and the ratio to
  the baseline;
* the Zhao stiffness (synthetic recording only, camargo has no markers): ``recording_stiffness`` on the full
  average (the baseline) and ``bootstrap_stiffness`` — total, per resample, ratio.

Solvers are built before the timings (a first fit per variant), so the numbers are what a second recording costs.

Last run (2026-12-16, load average ≈ 2 on the 2 cores, 20 resamples): SYNTHETIC — four fits 0.92 s, bootstrap
18.6 s (0.93 s per resample, 20×), all 20 converged for each variant; Zhao stiffness 0.44 s, its bootstrap 1.4 s
(0.07 s per resample); camargo (38 cycles) — four fits 5.1 s, bootstrap 35 s (1.8 s per resample, 7×), 20/20.
"""

from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import gaitmodels as gm
from gaitmodels.models.mass_spring.bootstrap import bootstrap_stiffness
from gaitmodels.models.mass_spring.recording import pelvis_cycle, recording_stiffness
from gaitmodels.models.templates.bootstrap import bootstrap_fits
from gaitmodels.synthetic import SyntheticWalk, write_synthetic_recording

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _timed(job):  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    out = job()
    return out, time.perf_counter() - t0


def _fits(name: str, trial: gm.Trial, n: int) -> None:
    cycle = gm.average_cycle(trial)
    gm.fit_templates(cycle)  # builds the four solvers
    fits, base = _timed(lambda: gm.fit_templates(cycle))
    boot, t = _timed(lambda: bootstrap_fits(cycle, fits, n_resamples=n, seed=0))
    converged = ", ".join(f"{k} {b.n_converged}/{b.n_resamples}" for k, b in boot.items())
    print(f"{name} ({cycle.n_cycles} cycles): four fits {base:.2f} s; bootstrap of {n} resamples {t:.1f} s "
          f"({t / n:.2f} s per resample, {t / base:.1f}× the fits); converged {converged}")


def _stiffness(name: str, trial: gm.Trial, n: int) -> None:
    cycle = pelvis_cycle(trial)
    _, base = _timed(lambda: recording_stiffness(trial, cycle=cycle))
    boot, t = _timed(lambda: bootstrap_stiffness(trial, cycle, n_resamples=n, seed=0))
    print(f"{name}: Zhao stiffness {base:.3f} s; bootstrap of {n} resamples {t:.2f} s ({t / n:.3f} s per "
          f"resample, {t / base:.1f}× one analysis; {boot.n_succeeded}/{boot.n_resamples} gave a profile)")


def main(n: int = 20) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        walk = SyntheticWalk()
        trc, _ = write_synthetic_recording(Path(tmp), walk)
        synthetic = gm.read_trial(trc, mass_kg=walk.mass_kg, leg_length_m=walk.rest_length_m)
        _fits("SYNTHETIC recording", synthetic, n)
        _stiffness("SYNTHETIC recording", synthetic, n)
    mot = SHARED / "camargo_treadmill" / "treadmill_01_01_grf.mot"
    if mot.is_file():
        camargo = gm.read_trial(mot)
        camargo = camargo.with_subject(replace(camargo.subject, mass_kg=74.8, leg_length_m=0.95))
        _fits("camargo_treadmill", camargo, n)
    else:
        print(f"(camargo_treadmill not found at {mot}: skipped)")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
