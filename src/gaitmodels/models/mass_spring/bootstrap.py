"""Bootstrap intervals of a subject's own knee and hip stiffness over the recorded cycles (Zhao et al. 2023 model).

Each resample draws the window's cycles with replacement (:func:`gaitmodels.gait.bootstrap.resample_cycle` of the
pelvis-CoM average: the pelvis, every joint marker's height and each foot's vertical force re-averaged over the
drawn cycles) and goes through :func:`~gaitmodels.models.mass_spring.recording.recording_stiffness` as the full
average does (without the error budget). Collected per resample: the knee and hip stiffness summaries of each leg
(median over the cycle and over the Perry phase windows from that leg's own heel strike, eqs. 3 and 5), the subject
model's pelvis E_pp, and the stiffness over the cycle (for bands in the figures). The percentile interval of each
is reported with the number of resamples that gave a profile. The spread is the cycle-to-cycle variation of the
recording, not the model's structural error.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from gaitmodels._result import jsonable
from gaitmodels.errors import GaitModelsError
from gaitmodels.gait.averaging import AverageCycle
from gaitmodels.gait.bootstrap import percentile_interval, resample_cycle, resample_rows
from gaitmodels.models.mass_spring.recording import SIDES, RecordingStiffness, pelvis_cycle, recording_stiffness
from gaitmodels.trial import Trial

JOINTS = ("knee", "hip")


def _values(res: RecordingStiffness) -> dict[str, float]:
    """``<joint>_<leg>_<window>_n_per_m`` of each summary, and ``pelvis_e_pp``."""
    out = {f"{j}_{sd}_{w}_n_per_m": float(v) for j, sides in res.summary().items() for sd, s in sides.items()
           for w, v in asdict(s).items()}  # fmt: skip
    return out | {"pelvis_e_pp": float(res.validation["subject"].e_pp)}


@dataclass(frozen=True)
class StiffnessBootstrap:
    """The resampled stiffness summaries and their 95% percentile intervals.

    Attributes
    ----------
    n_resamples, n_succeeded : draws, and those that gave a stiffness profile
    values : ``<joint>_<leg>_<window>_n_per_m`` and ``pelvis_e_pp`` → (n_succeeded,) values
    ci95 : the same keys → (low, high)
    profiles : ``<joint>_<leg>`` → (n_succeeded, n) stiffness over the cycle [N/m] (NaN where masked at a pole),
        on ``cycle_fraction`` from the left heel strike
    cycle_fraction : (n,) array
    """

    n_resamples: int
    n_succeeded: int
    values: dict[str, np.ndarray]
    ci95: dict[str, tuple[float, float]]
    profiles: dict[str, np.ndarray] = field(repr=False)
    cycle_fraction: np.ndarray = field(repr=False)

    def band(self, joint: str, leg: str, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
        """Pointwise percentile band of the stiffness over the cycle [N/m] (NaN where no resample has a value)."""
        k = self.profiles[f"{joint}_{leg}"]
        a = 100 * (1 - level) / 2
        if not np.isfinite(k).any():
            nan = np.full(self.cycle_fraction.shape, np.nan)
            return nan, nan
        with np.errstate(all="ignore"):
            seen = np.isfinite(k).any(axis=0)
            lo, hi = np.full(k.shape[1], np.nan), np.full(k.shape[1], np.nan)
            lo[seen], hi[seen] = np.nanpercentile(k[:, seen], [a, 100 - a], axis=0)
        return lo, hi

    def to_dict(self) -> dict[str, Any]:
        """Nested like :meth:`RecordingStiffness.to_dict`: ``{"knee_stiffness_n_per_m": {"left": {"median_ci95":
        [low, high], ...}}, ..., "pelvis_e_pp_ci95": [...], "bootstrap": {"n_resamples", "n_succeeded"}}``
        (JSON-safe)."""
        doc: dict[str, Any] = {f"{j}_stiffness_n_per_m": {sd: {} for sd in SIDES} for j in JOINTS}
        for key, ci in self.ci95.items():
            if key == "pelvis_e_pp":
                doc["pelvis_e_pp_ci95"] = list(ci)
                continue
            joint, side, window = key.removesuffix("_n_per_m").split("_", 2)
            doc[f"{joint}_stiffness_n_per_m"][side][f"{window}_ci95"] = list(ci)
        return jsonable(doc | {"bootstrap": {"n_resamples": self.n_resamples, "n_succeeded": self.n_succeeded}})


def bootstrap_stiffness(trial: Trial, cycle: AverageCycle | None = None, *, n_resamples: int = 20, seed: int = 0,
                        **options: Any) -> StiffnessBootstrap:
    """Bootstrap the subject's own stiffness over the cycles of the window (module docstring).

    Parameters
    ----------
    trial : Trial
        The recording (markers and forces) the stiffness is computed from.
    cycle : AverageCycle, optional
        An average of ``trial`` whose events and window to use (any CoM: the pelvis average is made from it);
        default detected afresh.
    n_resamples, seed : the number of resamples and the seed of their draw (the same rows as the template fits'
        bootstrap of the same cycle and seed).
    **options
        Passed on to :func:`recording_stiffness` (``sex``, ``leg_length_m``, ``n_harmonics``, ``symmetry``, …).

    Raises
    ------
    InsufficientDataError
        Fewer than two cycles in the window.
    """
    avg = pelvis_cycle(trial, cycle)
    rows = resample_rows(avg.n_cycles, n_resamples, seed)
    values: dict[str, list[float]] = {}
    profiles: dict[str, list[np.ndarray]] = {f"{j}_{sd}": [] for j in JOINTS for sd in SIDES}
    grid = np.array([])
    for r in rows:
        try:
            res = recording_stiffness(trial, cycle=resample_cycle(avg, r), budget=False, **options)
        except GaitModelsError:  # e.g. a draw whose cycles leave a foot's force unknown throughout
            continue
        for k, v in _values(res).items():
            values.setdefault(k, []).append(v)
        for key, stack in profiles.items():
            stack.append(np.ma.filled(res.profile.stiffness(*key.split("_")).astype(float), np.nan))
        grid = np.asarray(res.profile.cycle_fraction)
    arrays = {k: np.array(v, dtype=float) for k, v in values.items()}
    n_ok = len(next(iter(arrays.values()))) if arrays else 0
    return StiffnessBootstrap(
        n_resamples=n_resamples, n_succeeded=n_ok, values=arrays,
        ci95={k: percentile_interval(a) for k, a in arrays.items()},
        profiles={k: np.array(v, dtype=float).reshape(len(v), grid.size) for k, v in profiles.items()},
        cycle_fraction=grid,
    )  # fmt: skip


__all__ = ["StiffnessBootstrap", "bootstrap_stiffness"]
