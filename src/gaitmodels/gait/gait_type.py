"""Gait type: walking or running, from the footfalls of both feet.

Walking always has double support (both feet on the ground between the stances: 8–20% of the cycle, 78 ms or
more on the shared recordings); running has none — a *flight phase* with both feet off the ground between one
foot's liftoff and the other's touchdown. So each *step transition* (a stance of one foot followed by the next
stance of the other) is measured as ``touchdown of the next − liftoff of the previous``: negative = double support,
positive = flight. A trial is running when most of its transitions have a flight (:func:`classify_gait`); every
walking model refuses it (:class:`~gaitmodels.errors.RunningError`, raised by
:func:`gaitmodels.gait.cycles.detect_gait_events`, the one place every model gets its events from).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

if TYPE_CHECKING:
    from gaitmodels.gait.cycles import Footfall

FLIGHT_MIN_S = 0.020
"""A transition with both feet off the ground for longer than this [s] has a flight phase. 20 ms is the largest
lateness of a kinematic heel strike against the force plate seen on the shared recordings
(``cycles.KINEMATIC_TOUCHDOWN_BIAS_S``), so event timing error cannot make one. The shortest double support of the
shared walking recordings is 78 ms from force (camargo_treadmill, its fastest plateau; 270 transitions over all of
them) and 69 ms from markers (c3d_gait; 17 transitions); running flights last about 50–150 ms."""
FLIGHT_MIN_SHARE = 0.5
"""Running: flight phases in at least this share of the measured transitions (and in at least two of them)."""
MAX_FLIGHT_S = 0.3
"""A gap between two stances longer than this [s] is a stance nobody saw (off the plates, no markers), not a
flight (sprint flights last ≤ ~0.15 s); such a transition is not measured."""


@dataclass(frozen=True)
class GaitType:
    """Walking or running, and the evidence.

    Attributes
    ----------
    kind : {"walking", "running"}
    n_transitions : int
        Step transitions measured (liftoff of one foot and touchdown of the other both known).
    n_flight : int
        Transitions with a flight phase (> :data:`FLIGHT_MIN_S`).
    median_gap_s : float
        Median of touchdown − liftoff over the transitions [s] (negative: double support; NaN: none measured).
    cadence_steps_per_min : float
        60 × steps / their total time, over the measured transitions' touchdown-to-touchdown step times (NaN: none).
    speed_m_s : float or None
        Walking (running) speed when known: median speed of the straight passes, else the recorded belt speed.
    source : str
        Where the events came from: "force plates", "markers" or "force plates and markers".
    """

    kind: Literal["walking", "running"]
    n_transitions: int
    n_flight: int
    median_gap_s: float
    cadence_steps_per_min: float
    speed_m_s: float | None
    source: str

    @property
    def running(self) -> bool:
        return self.kind == "running"

    def evidence(self) -> str:
        """E.g. "flight phases in 14 of 15 steps (median 0.12 s), 264 steps/min, 9.5 m/s (events from the force
        plates)"."""
        if self.n_transitions == 0:
            parts = ["no step transition measured"]
        elif self.n_flight:
            parts = [f"flight phases in {self.n_flight} of {self.n_transitions} steps (median "
                     f"{self.median_gap_s:+.3f} s)"]
        else:
            parts = [f"double support in all {self.n_transitions} steps (median {-self.median_gap_s:.3f} s), no "
                     "flight phase"]
        if np.isfinite(self.cadence_steps_per_min):
            parts.append(f"{self.cadence_steps_per_min:.0f} steps/min")
        if self.speed_m_s is not None:
            parts.append(f"{self.speed_m_s:.2f} m/s")
        return ", ".join(parts) + f" (events from the {self.source})"

    def to_dict(self) -> dict[str, object]:
        return {"kind": self.kind, "steps_measured": self.n_transitions, "steps_with_flight": self.n_flight,
                "median_liftoff_to_touchdown_s": None if np.isnan(self.median_gap_s) else self.median_gap_s,
                "cadence_steps_per_min": None if np.isnan(self.cadence_steps_per_min) else self.cadence_steps_per_min,
                "speed_m_s": self.speed_m_s, "source": self.source, "evidence": self.evidence(),
                "rule": f"running = both feet off the ground > {1000 * FLIGHT_MIN_S:.0f} ms in ≥ "
                        f"{FLIGHT_MIN_SHARE:.0%} of the steps (and in ≥ 2)"}


def classify_gait(footfalls: Sequence[Footfall], *, speed_m_s: float | None = None) -> GaitType:
    """Walking or running from the footfalls of both feet (module docstring).

    Parameters
    ----------
    footfalls : sequence of :class:`~gaitmodels.gait.cycles.Footfall`
        Stances of both feet (touchdown/liftoff [s], NaN outside the record; ``source`` "kinematic" for marker
        events, else the plate's name).
    speed_m_s : float, optional
        The walking speed, when known (evidence only).

    Returns
    -------
    GaitType
        Running when flight phases (both feet off the ground > :data:`FLIGHT_MIN_S`) are in at least
        :data:`FLIGHT_MIN_SHARE` of the measured step transitions and in at least two.
    """
    ordered = sorted(footfalls, key=lambda f: f.touchdown_s if np.isfinite(f.touchdown_s) else f.liftoff_s - 10.0)
    gaps, step_times, sources = [], [], set()
    for prev, nxt in zip(ordered[:-1], ordered[1:]):
        if prev.foot == nxt.foot or not (np.isfinite(prev.liftoff_s) and np.isfinite(nxt.touchdown_s)):
            continue
        gap = nxt.touchdown_s - prev.liftoff_s
        if gap <= MAX_FLIGHT_S:
            gaps.append(gap)
            if np.isfinite(prev.touchdown_s):
                step_times.append(nxt.touchdown_s - prev.touchdown_s)
            sources.update("markers" if f.source == "kinematic" else "force plates" for f in (prev, nxt))
    gaps_a = np.asarray(gaps, dtype=float)
    n_flight = int(np.sum(gaps_a > FLIGHT_MIN_S))
    running = n_flight >= 2 and n_flight >= FLIGHT_MIN_SHARE * len(gaps_a)
    cadence = 60.0 * len(step_times) / float(np.sum(step_times)) if step_times else float("nan")
    source = " and ".join(s for s in ("force plates", "markers") if s in sources) or "footfalls"
    return GaitType("running" if running else "walking", len(gaps_a), n_flight,
                    float(np.median(gaps_a)) if len(gaps_a) else float("nan"), cadence,
                    None if speed_m_s is None else float(speed_m_s), source)
