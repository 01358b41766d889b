"""Benchmark: reading + gait events + averaging of the 143 s camargo treadmill trial (target ≤ 1 s here).

Run from the project root:  python benchmarks/bench_cycles.py [--repeat 5]

Prints the median time of each stage and of the whole pipeline, and the ratio against a naive one-off-script
baseline measured in the same run (Python ``csv`` parsing and a per-sample threshold loop, the way a quick Matlab
port would do it). The data are read from ../shared/data (never copied into the repository).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitmodels.constants import G
from gaitmodels.gait.averaging import average_cycle
from gaitmodels.gait.cycles import detect_gait_events
from gaitmodels.io import read_trial

PATH = Path(__file__).resolve().parents[2] / "shared" / "data" / "camargo_treadmill" / "treadmill_01_01_grf.mot"
MASS = 74.8


def pipeline() -> dict[str, float]:
    t0 = time.perf_counter()
    trial = read_trial(PATH)
    trial = trial.with_subject(replace(trial.subject, mass_kg=MASS, leg_length_m=0.95))
    t1 = time.perf_counter()
    events = detect_gait_events(trial)
    t2 = time.perf_counter()
    average_cycle(trial, events=events)
    t3 = time.perf_counter()
    return {"read": t1 - t0, "events": t2 - t1, "average": t3 - t2, "total": t3 - t0}


def naive() -> float:
    """One-off-script baseline: csv module, per-sample threshold loop, per-cycle interpolation of belt 1."""
    t0 = time.perf_counter()
    with open(PATH, newline="") as fh:
        rows = list(csv.reader(fh, delimiter="\t"))
    start = next(i for i, r in enumerate(rows) if r and r[0] == "endheader") + 1
    header = rows[start]
    data = [[float(v) for v in r] for r in rows[start + 1 :] if r]
    t = [r[0] for r in data]
    for belt in ("1", "2"):
        col = header.index(f"ground_force_{belt}_vy")
        f = [r[col] for r in data]
        thr = 0.01 * MASS * G
        tds = [t[i] for i in range(1, len(f)) if f[i - 1] < thr <= f[i]]
        cycles = []
        for a, b in zip(tds[:-1], tds[1:]):
            seg_t = [ti for ti in t if a <= ti <= b]
            seg_f = [fi for ti, fi in zip(t, f) if a <= ti <= b]
            cycles.append(np.interp(np.linspace(a, b, 1001), seg_t, seg_f))
        np.mean(cycles, axis=0)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    if not PATH.exists():
        raise SystemExit(f"{PATH} not found: run from a checkout with ../shared/data beside it")
    pipeline()  # warm-up (imports, caches)
    runs = [pipeline() for _ in range(args.repeat)]
    base = statistics.median(naive() for _ in range(max(1, args.repeat // 2)))
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    print(f"camargo_treadmill (143 s, 200 Hz, 2 belts), median of {args.repeat} runs")
    for k in ("read", "events", "average", "total"):
        print(f"  {k:<8} {med[k] * 1000:8.1f} ms")
    print(f"  target   {'met' if med['total'] <= 1.0 else 'MISSED'} (≤ 1000 ms)")
    print(f"  naive one-off-script baseline (fewer steps: no hysteresis, no CoM, belt forces only): "
          f"{base * 1000:.0f} ms → gaitmodels is {base / med['total']:.1f}× faster")


if __name__ == "__main__":
    main()
