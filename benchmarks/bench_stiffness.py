"""Benchmark: Zhao et al. 2023 stiffness profiles for 10,000 (mass, leg length, cadence) combinations.

One vectorised call of :func:`universal_stiffness_profile` (numpy broadcasting over a (10000, 1000) batch × cycle
grid) versus a naive Python loop of per-combination calls over a subset, scaled to 10,000 in the same run.
Run: ``/work/venv/bin/python benchmarks/bench_stiffness.py [n_combinations] [n_points] [loop_subset] [chunk]``.
Then the recording path on ``addbio_subject4/walking4`` (../shared/data): :func:`recording_stiffness` without and
with the pelvis error budget (issue 15), both symmetries.
A single (10000, 1000) batch allocates ~80 MB per temporary (page-fault bound, ~2.6 GB peak); chunks of a few hundred
combinations are ~4× faster with the same code.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from gaitmodels.models.mass_spring import stride_frequency_from_cadence, universal_stiffness_profile


def main(n: int = 10_000, n_points: int = 1000, subset: int = 200, chunk: int = 250) -> None:
    rng = np.random.default_rng(0)
    mass = rng.uniform(45.0, 110.0, n)
    leg = rng.uniform(0.7, 1.1, n)
    freq = stride_frequency_from_cadence(rng.uniform(80.0, 130.0, n))

    t0 = time.perf_counter()
    batch = universal_stiffness_profile(mass, leg, freq, n_points=n_points)
    t_vec = time.perf_counter() - t0

    t0 = time.perf_counter()  # same broadcasting in chunks: (chunk, n_points) temporaries stay cache/page friendly
    for i in range(0, n, chunk):
        universal_stiffness_profile(mass[i : i + chunk], leg[i : i + chunk], freq[i : i + chunk], n_points=n_points)
    t_chunk = time.perf_counter() - t0

    t0 = time.perf_counter()
    for i in range(subset):
        one = universal_stiffness_profile(mass[i], leg[i], freq[i], n_points=n_points)
    t_loop = (time.perf_counter() - t0) * n / subset
    assert np.allclose(one.knee_left_n_per_m.data, batch.knee_left_n_per_m.data[subset - 1], equal_nan=True)

    masked = np.mean(batch.knee_left_n_per_m.mask)
    print(f"stiffness profiles: {n} combinations × {n_points}-point cycle (knee+hip, both legs, Newton pelvis)")
    print(f"  vectorised      : {t_vec:8.3f} s  ({t_vec / n * 1e6:.1f} µs per profile)")
    print(f"  vectorised/chunk: {t_chunk:8.3f} s  (chunks of {chunk})")
    print(f"  per-combination : {t_loop:8.3f} s  (loop over {subset}, scaled ×{n / subset:g})")
    print(f"  speed-up        : {t_loop / t_vec:8.1f} × one batch, {t_loop / t_chunk:.1f} × chunked"
          f"   (knee_left masked fraction {masked:.4f})")


def recording(repeat: int = 3) -> None:
    """Seconds per :func:`recording_stiffness` call on a real recording (best of ``repeat``), budget off/on."""
    from pathlib import Path

    from gaitmodels.cli.gait import load_trial
    from gaitmodels.models.mass_spring.recording import recording_stiffness

    path = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "addbio_subject4" / "walking4.trc"
    if not path.exists():
        print(f"recording benchmark skipped: {path} not found")
        return
    trial = load_trial(path, mass=62.6)
    recording_stiffness(trial)  # warm-up (imports, caches)
    for symmetry in ("paper", "measured"):
        for budget in (False, True):
            best = min(_timed(recording_stiffness, trial, symmetry=symmetry, budget=budget) for _ in range(repeat))
            print(f"  recording_stiffness symmetry={symmetry:8s} budget={budget!s:5s}: {best:6.2f} s")


def _timed(func, *args, **kwargs) -> float:  # noqa: ANN001
    t0 = time.perf_counter()
    func(*args, **kwargs)
    return time.perf_counter() - t0


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
    recording()
