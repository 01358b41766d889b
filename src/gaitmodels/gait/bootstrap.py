"""Uncertainty from the cycles: bootstrap resamples of an averaged cycle.

A resample draws the window's cycles with replacement and re-averages them exactly as
:func:`~gaitmodels.gait.averaging.average_cycle` does from its per-cycle rows (``AverageCycle.per_cycle``): mean and SD
of the CoM and of each foot's vertical force, the mean cycle and phase durations, the Fourier fits of the mean CoM
(linear + 8 harmonics fore-aft, 8 vertical), each marker's height over the drawn cycles that see it whole (a marker
no drawn cycle sees keeps the full average's) and, overground, the mean progression speed. Fitting a model to every
resample gives the spread of its parameters over the recorded cycles (Efron's percentile interval).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gaitmodels.errors import InsufficientDataError
from gaitmodels.gait.averaging import AverageCycle, _mean_sd, height_key  # the same mean ± SD as the average
from gaitmodels.gait.cycles import sample_sd
from gaitmodels.gait.fourier import fit_fourier


def resample_cycle(cycle: AverageCycle, rows: np.ndarray) -> AverageCycle:
    """The averaged cycle of the cycles ``rows`` (indices into ``cycle.per_cycle``, repeats allowed)."""
    pc = cycle.per_cycle
    if "phase_durations_s" not in pc:
        raise InsufficientDataError(f"{cycle.source}: this averaged cycle keeps no per-cycle rows to resample")
    rows = np.asarray(rows, dtype=int)
    phases = pc["phase_durations_s"][rows]
    durations = phases.sum(axis=1)
    t_mean = float(durations.mean())
    time = np.linspace(0.0, t_mean, cycle.time.size)
    comx, comz = pc["com_x_m"][rows], pc["com_z_m"][rows]
    cx, cz = _mean_sd(comx), _mean_sd(comz)
    force_z = {foot: _mean_sd(pc[f"force_z_{foot}_n"][rows]) for foot in cycle.force_z if f"force_z_{foot}_n" in pc}
    speed = cycle.belt_speed.value_m_s if cycle.treadmill else float(np.mean(comx[:, -1] / durations))
    heights, counts = dict(cycle.heights), dict(cycle.marker_cycles)
    for name in cycle.heights:
        st = pc.get(height_key(name))
        if st is not None and (seen := np.isfinite(st[rows]).all(axis=1)).any():
            heights[name], counts[name] = _mean_sd(st[rows][seen].astype(float)), int(seen.sum())
    return replace(
        cycle, n_cycles=len(rows), time=time, duration_s=t_mean,
        duration_sd_s=sample_sd(durations),
        phase_durations_s=phases.mean(axis=0),
        phase_durations_sd_s=sample_sd(phases, axis=0),
        com_x=cx, com_z=cz, force_z=force_z | {f: v for f, v in cycle.force_z.items() if f not in force_z},
        heights=heights, marker_cycles=counts,
        com_fourier_x=fit_fourier(time, cx.mean, t_mean, 8, linear=True),
        com_fourier_z=fit_fourier(time, cz.mean, t_mean, 8), speed_m_s=float(speed),
        per_cycle={k: v[rows] for k, v in pc.items()},
        notes=cycle.notes + (f"bootstrap resample of {len(rows)} of the {cycle.n_cycles} cycles",),
    )  # fmt: skip


def resample_rows(n_cycles: int, n_resamples: int, seed: int = 0) -> np.ndarray:
    """``n_resamples`` draws of ``n_cycles`` cycle indices with replacement, (n_resamples, n_cycles), reproducible
    from ``seed``."""
    if n_cycles < 2:
        raise InsufficientDataError(f"a bootstrap needs at least 2 cycles to resample, the window has {n_cycles}")
    return np.random.default_rng(seed).integers(0, n_cycles, size=(n_resamples, n_cycles))


def percentile_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """The bootstrap percentile interval of the finite ``values`` (NaN, NaN when none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan")
    a = 100 * (1 - level) / 2
    lo, hi = np.percentile(v, [a, 100 - a])
    return float(lo), float(hi)


def bootstrap_median(values: np.ndarray, *, n_resamples: int = 200, seed: int = 0) -> tuple[float, float]:
    """95% percentile interval of the median of ``values`` (e.g. the per-step roll factors) over resamples."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 2:
        return float("nan"), float("nan")
    draws = np.random.default_rng(seed).integers(0, v.size, size=(n_resamples, v.size))
    return percentile_interval(np.median(v[draws], axis=1))
