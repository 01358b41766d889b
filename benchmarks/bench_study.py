"""Benchmark: study throughput on a SYNTHETIC WBDS data set with 1 and 2 local workers (scaling efficiency), and
the time of a 768-fit study (Kelly & Wensing 2024: 192 trials × 4 variants) extrapolated from the measured rate.

Run: ``/work/venv/bin/python benchmarks/bench_study.py [n_subjects] [n_speeds]`` (default 3 × 3 = 9 trials, i.e.
36 template fits + 27 fast analyses per run). Each run uses a fresh database, so solver construction (once per
worker and variant) is included, as in a real study. Target of issue 6: the 768-fit study in ≤ 10 minutes here.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from gaitmodels.study import StudyStore, load_definition, run_study
from gaitmodels.study.analyses import FIT_VARIANTS
from gaitmodels.study.synthetic_data import SYNTHETIC_SUBJECTS, SyntheticSubject, write_synthetic_wbds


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


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
