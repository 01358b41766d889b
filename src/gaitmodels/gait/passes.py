"""Straight passes of an overground trial: where the subject walks straight, and which way.

An overground recording may hold more than one walk: standing, a pass, a U-turn, a pass back. Gait cycles are
averaged only within one *straight pass* (:func:`gaitmodels.gait.cycles.detect_gait_events`):

* **Walking velocity.** The horizontal velocity of the pelvis centroid (the four pelvis markers, or both ASIS with
  a sacral marker, in the frames where all of them are seen), as the displacement over ``PASS_WINDOW_S`` (one
  stride, centred; one-sided at the record's ends) so that the step-to-step sway averages out. Where the pelvis is
  not seen, the mean of the foot markers' velocities over the same window stands in (a foot moves one stride per
  stride, so over a stride its mean velocity is the walking velocity).
* **Standing.** Frames slower than :data:`PASS_MIN_SPEED_M_S` (the reader's overground/treadmill threshold).
* **Turning.** Frames where the heading changes by more than :data:`PASS_MAX_TURN_DEG` over ± half a window.
* **A pass** is a run of walking, non-turning frames of at least half a window, split where the heading strays
  more than :data:`PASS_MAX_TURN_DEG` from the heading at the start of the run (a gradual curve). Its heading is
  the direction of its mean velocity (0° = lab +x, 90° = +y, the left); its fore-aft axis, along which the CoM
  progression, the fore-aft force and the toe-behind-pelvis liftoff are measured, is the signed lab axis nearest
  to the heading (so a pass back along −x has forward speed > 0, as the pass there).

A treadmill trial has no pass (the pelvis stays put); its cycles are not restricted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitmodels.markers import find_marker
from gaitmodels.trial import Markers

PASS_MIN_SPEED_M_S = 0.3
"""Walking speed [m/s] below which a frame counts as standing (= ``io.frame.OVERGROUND_MIN_SPEED_M_S``)."""
PASS_MAX_TURN_DEG = 20.0
"""Heading change [°] within a window (or from a pass's start) that marks a turn."""
PASS_WINDOW_S = 1.0
"""Window of the walking velocity [s] (about one stride)."""
_FEET = ("RHEE", "LHEE", "RTOE", "LTOE", "RANK", "LANK")


@dataclass(frozen=True)
class Pass:
    """One straight pass: walking at a near-constant heading.

    Attributes
    ----------
    start_s, end_s : float
        First and last frame of the pass [s].
    heading_deg : float
        Direction of travel in the lab's horizontal plane (0° = +x, 90° = +y).
    speed_m_s : float
        Median walking speed over the pass.
    source : str
        What the velocity came from: ``"pelvis"``, ``"feet"`` or ``"pelvis and feet"`` (pelvis gaps).
    """

    start_s: float
    end_s: float
    heading_deg: float
    speed_m_s: float
    source: str

    @property
    def direction(self) -> np.ndarray:
        """Unit vector (x, y) of the heading."""
        a = np.radians(self.heading_deg)
        return np.array([np.cos(a), np.sin(a)])

    @property
    def axis(self) -> np.ndarray:
        """The signed lab axis (x, y) nearest to the heading: the pass's fore-aft direction. (The reader snaps the
        walking direction to a source axis in the same way, so on a one-pass trial this is +x.)"""
        d = self.direction
        k = int(np.argmax(np.abs(d)))
        out = np.zeros(2)
        out[k] = np.sign(d[k])
        return out

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def contains(self, start_s: float, end_s: float) -> bool:
        return self.start_s - 1e-9 <= start_s and end_s <= self.end_s + 1e-9

    def to_dict(self) -> dict[str, float | str]:
        return {"start_s": self.start_s, "end_s": self.end_s, "heading_deg": self.heading_deg,
                "speed_m_s": self.speed_m_s, "velocity_from": self.source}

    def describe(self) -> str:
        return (f"{self.start_s:.2f}–{self.end_s:.2f} s, heading {self.heading_deg:.0f}°, "
                f"{self.speed_m_s:.2f} m/s")


def _window(t: np.ndarray, h: float, seen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame, the first and last frame of [t − h, t + h] clipped to the run of ``seen`` frames holding it."""
    n = len(t)
    edges = np.flatnonzero(np.diff(np.r_[0, seen.astype(np.int8), 0]))
    lo, hi = np.arange(n), np.arange(n)
    for a, b in zip(edges[::2], edges[1::2]):
        lo[a:b], hi[a:b] = a, b - 1
    j0 = np.maximum(np.searchsorted(t, t - h - 1e-9), lo)
    j1 = np.minimum(np.searchsorted(t, t + h + 1e-9, side="right") - 1, hi)
    return j0, j1


def _window_velocity(t: np.ndarray, p: np.ndarray, h: float) -> np.ndarray:
    """Horizontal velocity (n, 2) as the displacement over [t − h, t + h], clipped to the stretch of frames where
    ``p`` is seen (NaN where it is not, or the clipped window is shorter than h)."""
    seen = np.isfinite(p).all(axis=1)
    j0, j1 = _window(t, h, seen)
    dt = t[j1] - t[j0]
    v = (p[j1] - p[j0]) / np.where(dt > 0, dt, np.nan)[:, None]
    v[(dt < h - 1e-9) | ~seen] = np.nan
    return v


def _pelvis_xy(markers: Markers) -> np.ndarray | None:
    """Horizontal pelvis centroid (n, 2), NaN in frames where one of its markers is missing; None if absent."""
    names = [find_marker(markers, c) for c in ("RASI", "LASI", "RPSI", "LPSI")]
    if not all(names):
        names = [find_marker(markers, c) for c in ("RASI", "LASI", "SACR")]
    if not all(names):
        return None
    return np.mean([markers.positions[n][:, :2] for n in names], axis=0)


def walking_velocity(markers: Markers) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal walking velocity (n, 2) [m/s] per frame and, per frame, True where it came from the pelvis (False:
    the feet; NaN velocity where neither is seen). See the module docstring."""
    t, h = markers.time, PASS_WINDOW_S / 2
    v = np.full((len(t), 2), np.nan)
    pelvis = _pelvis_xy(markers)
    if pelvis is not None:
        v = _window_velocity(t, pelvis, h)
    from_pelvis = np.isfinite(v).all(axis=1)
    feet = [n for c in _FEET if (n := find_marker(markers, c)) is not None]
    if feet and not from_pelvis.all():
        import warnings

        vf = np.array([_window_velocity(t, markers.positions[n][:, :2], h) for n in feet])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # frames where no foot is seen stay NaN
            mean = np.nanmean(vf, axis=0)
        v[~from_pelvis] = mean[~from_pelvis]
    return v, from_pelvis


def detect_passes(markers: Markers) -> tuple[Pass, ...]:
    """Straight passes of a recording (module docstring); ``()`` when nobody walks (a treadmill, standing)."""
    t = markers.time
    if len(t) < 3:
        return ()
    v, from_pelvis = walking_velocity(markers)
    speed = np.linalg.norm(v, axis=1)
    heading = np.unwrap(np.where(np.isfinite(speed), np.arctan2(v[:, 1], v[:, 0]), 0.0))
    walking = np.nan_to_num(speed) >= PASS_MIN_SPEED_M_S
    # heading change over ± half a window (clipped at the ends and at non-walking frames)
    h = PASS_WINDOW_S / 2
    j0, j1 = _window(t, h, walking)
    turn = np.degrees(np.abs(heading[j1] - heading[j0]))
    ok = walking & (turn <= PASS_MAX_TURN_DEG)
    passes: list[Pass] = []
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        start = a
        for i in range(a, b + 1):
            if i == b or np.degrees(abs(heading[i] - heading[start])) > PASS_MAX_TURN_DEG:
                if t[i - 1] - t[start] >= h:
                    passes.append(_make_pass(t, v, from_pelvis, start, i))
                start = i
    return tuple(passes)


def _make_pass(t: np.ndarray, v: np.ndarray, from_pelvis: np.ndarray, a: int, b: int) -> Pass:
    mean = v[a:b].mean(axis=0)
    pel = from_pelvis[a:b]
    source = "pelvis" if pel.all() else "feet" if not pel.any() else "pelvis and feet"
    return Pass(float(t[a]), float(t[b - 1]), float(np.degrees(np.arctan2(mean[1], mean[0]))),
                float(np.median(np.linalg.norm(v[a:b], axis=1))), source)


def heading_per_frame(time: np.ndarray, passes: tuple[Pass, ...]) -> np.ndarray:
    """Fore-aft unit vector (n, 2) at each time: the :attr:`Pass.axis` of the pass holding it, else of the nearest
    pass in time; +x when there is no pass."""
    out = np.tile([1.0, 0.0], (len(time), 1))
    if not passes:
        return out
    mids = np.array([[p.start_s, p.end_s] for p in passes])
    dist = np.maximum(mids[None, :, 0] - time[:, None], 0) + np.maximum(time[:, None] - mids[None, :, 1], 0)
    nearest = np.argmin(dist, axis=1)
    return np.array([p.axis for p in passes])[nearest]
