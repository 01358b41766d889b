"""Step-by-step analysis from heel strikes (arrays): step length, ρ and style per step, cadence and speed."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from gaitmodels._repr import short_repr
from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError

if TYPE_CHECKING:
    import pandas as pd
from gaitmodels.models.rocker.equations import WalkingStyle, _positive, roll_factor
from gaitmodels.models.rocker.styles import classify_steps, style_shares

# --- array-level step analysis ------------------------------------------------------------------------------------

END_STEP_FRACTION = 0.5
"""A step at either end of the walk is an *end step* — a closing step (the feet brought together to stop), a first
step from standing, or a heel strike at the edge of the capture volume — when its length or its speed is below this
fraction of the median of the other steps (:func:`end_steps`). Steady steps vary by about 10% from step to step
(the first and last steps of the shared recordings are 0.88–1.06 of the other steps' median length and speed), so
only a grossly short or slow end step is flagged; a walk of short steps throughout (small broken steps) keeps them all."""


def end_steps(step_length_m: npt.ArrayLike, speed_m_s: npt.ArrayLike) -> np.ndarray:
    """Mask of the end steps (:data:`END_STEP_FRACTION`): peeled from either end of the time-ordered steps while the
    first or last remaining step is shorter or slower than that fraction of the median of the other remaining ones.
    Interior steps are never flagged, and at least one step remains."""
    length = np.asarray(step_length_m, dtype=float)
    speed = np.asarray(speed_m_s, dtype=float)
    out = np.zeros(length.size, dtype=bool)
    lo, hi = 0, length.size - 1
    while hi > lo:
        for k in (lo, hi):
            others = [j for j in range(lo, hi + 1) if j != k]
            if (length[k] < END_STEP_FRACTION * np.median(length[others])
                    or speed[k] < END_STEP_FRACTION * np.median(speed[others])):
                out[k] = True
                lo, hi = (lo + 1, hi) if k == lo else (lo, hi - 1)
                break
        else:
            break
    return out


def foot_length_from_markers(
    heel: npt.ArrayLike, toe: npt.ArrayLike, *, distance: Literal["horizontal", "3d"] = "horizontal"
) -> float:
    """Foot length [m]: median over frames of the heel-to-toe marker distance.

    ``distance="horizontal"`` (default; standing trials, foot flat): the x–y distance. ``distance="3d"`` (walking
    trials): the 3-D distance, which does not change as the foot tilts in swing (heel and toe markers sit on one rigid
    segment) and exceeds the flat-foot horizontal length only by Δz²/(2f) (< 1 mm for a 2 cm marker height
    difference). Frames where either marker is NaN are ignored. The foot length is only as good as the markers: a toe
    marker on the 2nd metatarsal head (plug-in gait TOE) gives the heel-to-forefoot length, shorter than the foot;
    give the measured foot length when it is known (the paper measured it directly).
    """
    h = np.asarray(heel, dtype=float)
    t = np.asarray(toe, dtype=float)
    if h.shape != t.shape or h.ndim != 2 or h.shape[1] != 3:
        raise InvalidParameterError(f"heel and toe must be (n, 3) arrays of equal shape, got {h.shape} and {t.shape}")
    if distance not in ("horizontal", "3d"):
        raise InvalidParameterError(f"distance must be 'horizontal' or '3d', got {distance!r}")
    d = np.hypot(t[:, 0] - h[:, 0], t[:, 1] - h[:, 1]) if distance == "horizontal" else np.linalg.norm(t - h, axis=1)
    d = d[np.isfinite(d)]
    if d.size == 0:
        raise MissingDataError("heel and toe markers have no frame in common; foot length cannot be derived — "
                               "give it explicitly (foot_length_m)")
    return float(np.median(d))


@dataclass(frozen=True)
class StepAnalysis:
    """Per-step measures of one trial (Xiang §3.3), one entry per step ending at a heel strike.

    Attributes
    ----------
    strike_time_s : time of the heel strike that ends the step [s].
    leading_foot : "left"/"right", the foot striking at ``strike_time_s``.
    step_length_m : heel-to-heel distance along x between consecutive strikes of opposite feet, plus
        belt speed × step time on a treadmill.
    step_time_s, cadence_steps_per_min (= 60/step time), speed_m_s (= step length/step time).
    roll_factor : eq. 2 per step, NaN where S_l ≤ f.
    style : walking style per step (:func:`classify_steps`).
    foot_length_m, belt_speed_m_s : inputs used.
    n_skipped : intervals between two strikes of the same foot (a missed strike) and steps of zero or negative
        length (standing, turning), not counted as steps.
    notes : hints for the user (e.g. steps shorter than the foot with no belt speed given).
    end_step : True for the end steps (:func:`end_steps`: closing steps, steps at the edge of the capture volume):
        listed with the others, but kept out of the median ρ, the style shares and the mean cadence and speed.
    """

    __repr__ = short_repr

    strike_time_s: np.ndarray
    leading_foot: np.ndarray
    step_length_m: np.ndarray
    step_time_s: np.ndarray
    cadence_steps_per_min: np.ndarray
    speed_m_s: np.ndarray
    roll_factor: np.ndarray
    style: np.ndarray
    foot_length_m: float
    belt_speed_m_s: float
    n_skipped: int = 0
    notes: tuple[str, ...] = field(default=())
    end_step: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.end_step is None:
            object.__setattr__(self, "end_step", np.zeros(self.step_length_m.size, dtype=bool))

    @property
    def n_steps(self) -> int:
        return int(self.step_length_m.size)

    @property
    def included(self) -> np.ndarray:
        """Mask of the steps that enter the medians, shares and means (all but the end steps)."""
        return ~np.asarray(self.end_step, dtype=bool)

    @property
    def median_roll_factor(self) -> float:
        """Median per-step ρ over the included steps inside the model domain (NaN if none)."""
        rho = self.roll_factor[self.included & np.isfinite(self.roll_factor)]
        return float(np.median(rho)) if rho.size else float("nan")

    @property
    def mean_cadence_steps_per_min(self) -> float:
        """Included steps counted over the time they took, ×60 (the paper's counting definition)."""
        return float(60.0 * np.sum(self.included) / np.sum(self.step_time_s[self.included]))

    @property
    def mean_speed_m_s(self) -> float:
        """Total length of the included steps over their total time."""
        return float(np.sum(self.step_length_m[self.included]) / np.sum(self.step_time_s[self.included]))

    def style_shares(self) -> dict[WalkingStyle, float]:
        """Share of each style among the included steps."""
        return style_shares(self.style[self.included])

    def to_dataframe(self) -> pd.DataFrame:
        """One row per step (``end_step``: kept out of the medians, shares and means)."""
        import pandas as pd

        cols = ("strike_time_s", "leading_foot", "step_length_m", "step_time_s", "cadence_steps_per_min",
                "speed_m_s", "roll_factor", "style", "end_step")
        return pd.DataFrame({c: getattr(self, c) for c in cols})

    def to_dict(self) -> dict[str, object]:
        d = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(self).items()}
        d.update(median_roll_factor=self.median_roll_factor, style_shares=self.style_shares(),
                 mean_cadence_steps_per_min=self.mean_cadence_steps_per_min, mean_speed_m_s=self.mean_speed_m_s)
        return d


def analyse_steps(
    left_strike_times_s: npt.ArrayLike,
    left_heel_x_m: npt.ArrayLike,
    right_strike_times_s: npt.ArrayLike,
    right_heel_x_m: npt.ArrayLike,
    *,
    foot_length_m: float,
    belt_speed_m_s: float = 0.0,
) -> StepAnalysis:
    """Per-step step length, step time, cadence, speed, ρ and style from the heel strikes of both feet.

    Parameters
    ----------
    left_strike_times_s, right_strike_times_s : (k,) arrays
        Heel-strike times of each foot [s] (e.g. the heel marker's lowest point, Xiang §3.3).
    left_heel_x_m, right_heel_x_m : (k,) arrays
        Fore-aft (lab x, walking direction) heel-marker position at each of those strikes [m].
    foot_length_m : float
        f [m], given or from :func:`foot_length_from_markers`.
    belt_speed_m_s : float
        Treadmill belt speed [m/s] (belt moving in −x); 0 overground. Step length = Δx_heel + belt speed × step time,
        i.e. the heel-to-heel distance in the belt's frame.

    Notes
    -----
    All strikes are merged in time order; each interval between strikes of opposite feet is one step, ending at the
    later strike. Intervals between two strikes of the same foot (a missed strike) are skipped and counted, and so
    are steps of zero or negative length (standing, turning; they are not a walking style); strikes with a NaN time
    or heel position are dropped first (so they show up as skipped intervals). End steps (:func:`end_steps`) are kept
    in the per-step arrays, flagged in ``end_step`` and said in ``notes``.
    """
    f = float(_positive(foot_length_m, "foot_length_m"))
    v = float(belt_speed_m_s)
    if not np.isfinite(v) or v < 0:
        raise InvalidParameterError(f"belt_speed_m_s must be ≥ 0 (belt moving backwards, −x), got {belt_speed_m_s!r}")
    parts = []
    feet = (("left", left_strike_times_s, left_heel_x_m), ("right", right_strike_times_s, right_heel_x_m))
    for side, times, xs in feet:
        t = np.asarray(times, dtype=float).ravel()
        x = np.asarray(xs, dtype=float).ravel()
        if t.shape != x.shape:
            raise InvalidParameterError(f"{side}: {t.size} strike times but {x.size} heel positions")
        parts.append((t, x, np.full(t.size, side)))
    t = np.concatenate([p[0] for p in parts])
    x = np.concatenate([p[1] for p in parts])
    foot = np.concatenate([p[2] for p in parts])
    keep = np.isfinite(t) & np.isfinite(x)
    order = np.argsort(t[keep], kind="stable")
    t, x, foot = t[keep][order], x[keep][order], foot[keep][order]
    alternate = foot[1:] != foot[:-1]
    if not np.any(alternate):
        raise InsufficientDataError("need heel strikes of both feet in alternation to form at least one step; "
                                    f"got {np.sum(foot == 'left')} left and {np.sum(foot == 'right')} right strikes")
    dt = np.diff(t)[alternate]
    length = np.diff(x)[alternate] + v * dt
    ends, leading = t[1:][alternate], foot[1:][alternate]
    if np.median(length) <= 0:
        raise InvalidParameterError(
            f"median step length {np.median(length):.3f} m is not positive: the heel positions must be along the "
            "walking direction (+x); on a treadmill give the belt speed (--belt-speed M_PER_S; Python: "
            "belt_speed_m_s=)"
        )
    notes = []
    moving = length > 0  # a step of zero or negative length (standing, turning, stepping back) is not walking
    if not np.all(moving):
        notes.append(f"{int(np.sum(~moving))} step(s) of zero or negative length (standing, turning) skipped")
        dt, length, ends, leading = dt[moving], length[moving], ends[moving], leading[moving]
    if v == 0.0 and np.median(length) <= f:
        notes.append(f"median step length {np.median(length):.3f} m is not longer than the foot ({f:.3f} m): small "
                     "broken steps, or a treadmill recording analysed without its belt speed (--belt-speed)")
    end = end_steps(length, length / dt)
    if end.any():
        ref_l, ref_v = np.median(length[~end]), np.median((length / dt)[~end])
        notes.append(
            f"{int(end.sum())} end step(s) kept out of the median ρ, the style shares and the measured cadence and "
            "speed (a closing step or a step at the edge of the capture volume: shorter or slower than "
            f"{END_STEP_FRACTION:.0%} of the other steps' median, {ref_l:.3f} m and {ref_v:.2f} m/s): "
            + "; ".join(f"the step ending at {ends[k]:.2f} s, {length[k]:.3f} m in {dt[k]:.2f} s "
                        f"({length[k] / dt[k]:.3f} m/s)" for k in np.flatnonzero(end)))
    return StepAnalysis(
        strike_time_s=ends,
        leading_foot=leading,
        step_length_m=length,
        step_time_s=dt,
        cadence_steps_per_min=60.0 / dt,
        speed_m_s=length / dt,
        roll_factor=np.asarray(roll_factor(length, f, invalid="nan"), dtype=float),
        style=classify_steps(length, f),
        foot_length_m=f,
        belt_speed_m_s=v,
        n_skipped=int(np.sum(~alternate)) + int(np.sum(~moving)),
        notes=tuple(notes),
        end_step=end,
    )
