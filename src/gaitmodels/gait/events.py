"""Gait events: touchdown and liftoff per foot.

From force (Kelly & Wensing 2024 §2.2; SPEC_NOTES §3.3 item 6): a foot is in contact while its vertical ground
reaction force exceeds 1% of body weight. Touchdown is the upward crossing, liftoff the downward crossing, each
placed by linear interpolation between the two samples around it.

Real plates and belts are not that clean (see ``../shared/data/README.md``): an unloaded belt can read 6–23 N
(above 1% BW), a plate can dip to −23 N between stances. So detection uses hysteresis — a *stance* is a run of
at least ``min_stance_s`` above ``core_fraction`` × BW (well above any baseline); its touchdown and liftoff are the
1% BW crossings just outside that run, measured from the plate's unloaded baseline (the median of the samples far
from any stance). Two stances separated by less than ``min_gap_s`` below threshold are one stance (debounce).

Without force, :func:`heel_strikes_from_markers` gives the kinematic fallback: heel strike where the heel marker
reaches its lowest point at the end of the swing descent.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gaitmodels.errors import InsufficientDataError, InvalidParameterError


@dataclass(frozen=True)
class EventOptions:
    """Options of force-based event detection (defaults: the paper's 1% BW rule plus documented safeguards).

    Attributes
    ----------
    threshold_fraction : float
        Contact threshold as a fraction of body weight (Kelly & Wensing 2024: 0.01).
    core_fraction : float
        Hysteresis level, fraction of body weight, that a stance must exceed (not in the paper; 0.10).
    min_stance_s : float
        Runs above the core level shorter than this are spikes, not stances [s].
    min_gap_s : float
        Gaps below the threshold shorter than this do not split a stance [s] (debounce, SPEC_NOTES §3.3 item 6).
    baseline_margin_s : float
        Samples closer than this to a stance are not used to estimate the unloaded baseline [s].
    smoothing_window_s : float
        Moving-mean window applied to the vertical force before detection [s], rounded to whole samples (0 = none,
        the default: hysteresis and debounce handle the noise). The authors of Kelly & Wensing 2024 smooth with
        MATLAB ``movmean(F, 20)`` on the 300 Hz WBDS force, i.e. 20/300 s = 66.7 ms; that lengthens double support
        by 43–45 ms on camargo_treadmill. At the record's ends the window narrows symmetrically, not as movmean's
        (:func:`moving_mean`), so a touchdown just inside a short record is kept.
    """

    threshold_fraction: float = 0.01
    core_fraction: float = 0.10
    min_stance_s: float = 0.10
    min_gap_s: float = 0.02
    baseline_margin_s: float = 0.05
    smoothing_window_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.smoothing_window_s <= 0.5:
            raise InvalidParameterError(f"smoothing_window_s must be within 0–0.5 s, got {self.smoothing_window_s!r}")
        if not 0 < self.threshold_fraction < self.core_fraction < 1:
            raise InvalidParameterError(
                "event options need 0 < threshold_fraction < core_fraction < 1, got "
                f"{self.threshold_fraction} and {self.core_fraction}"
            )


@dataclass(frozen=True)
class Stances:
    """Stance intervals found on one vertical-force signal.

    Attributes
    ----------
    touchdown_s, liftoff_s : (k,) arrays, s
        Interpolated 1% BW crossings; NaN where the stance was already under way at the start of the record
        (touchdown) or still under way at its end (liftoff).
    threshold_n : float
        Absolute threshold used (baseline + fraction × BW) [N].
    baseline_n : float
        Estimated unloaded reading of the plate [N].
    flagged : tuple of str
        Notes on events that needed a fallback (e.g. the force never fell below threshold between two stances).
    """

    touchdown_s: np.ndarray
    liftoff_s: np.ndarray
    threshold_n: float
    baseline_n: float
    flagged: tuple[str, ...] = field(default=())

    def __len__(self) -> int:
        return int(len(self.touchdown_s))

    @property
    def complete(self) -> np.ndarray:
        """Boolean mask of stances with both touchdown and liftoff inside the record."""
        return np.isfinite(self.touchdown_s) & np.isfinite(self.liftoff_s)


def moving_mean(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving mean: MATLAB ``movmean(x, window)`` away from the record's ends, narrowed symmetrically near
    them.

    Parameters
    ----------
    x : (n,) array
    window : int
        Window length in samples (for an even window one more sample before than after, as ``movmean``); ≤ 1
        returns ``x``.

    Returns
    -------
    (n,) array

    Notes
    -----
    Within half a window of an end the window shrinks on *both* sides to the distance from that end, so it stays
    centred and the first and last samples are kept as recorded. MATLAB's ``movmean`` (default ``'Endpoints',
    'shrink'``) truncates only the missing side: its first sample is the mean of the next half window (33 ms at
    66.7 ms), which pulls the loading that follows onto it. On a record that starts in swing just before a
    touchdown (addbio_subject4 walking4: unloaded until 0.011 s) the first sample is then above 1% BW, and the
    touchdown, with it the only complete cycle, is lost. Padding does not help: holding the edge value (right for
    a foot in swing, whose force stays unloaded before the record) puts the smoothed crossing 10 ms before the
    record's start; mirroring reflects the loading ramp into a stance before the record that never happened and
    loses the touchdown too. The symmetric window uses recorded samples only and keeps an unloaded end unloaded,
    so an event the raw force has inside the record the smoothed force has too; such an event moves less than one
    in the interior (walking4's first touchdown −7 ms instead of about −23 ms). Samples at least half a window from
    both ends are ``movmean``'s.
    """
    if window <= 1:
        return x
    before, after = window // 2, (window - 1) // 2
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(len(x))
    reach = np.minimum(i, len(x) - 1 - i)  # samples on the side of the nearer end
    lo, hi = i - np.minimum(before, reach), i + np.minimum(after, reach) + 1
    return (c[hi] - c[lo]) / (hi - lo)


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the runs of True in ``mask``."""
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _crossing(t: np.ndarray, f: np.ndarray, i: int, level: float) -> float:
    """Time where f crosses ``level`` between samples i and i+1 (linear interpolation)."""
    f0, f1 = f[i], f[i + 1]
    if f1 == f0:
        return float(t[i])
    return float(t[i] + (level - f0) / (f1 - f0) * (t[i + 1] - t[i]))


def detect_stances(
    time: np.ndarray,
    vertical_force: np.ndarray,
    body_weight_n: float,
    options: EventOptions | None = None,
    *,
    label: str = "force",
) -> Stances:
    """Touchdowns and liftoffs on one vertical-force signal (Kelly & Wensing 2024 §2.2, with hysteresis).

    Parameters
    ----------
    time : (n,) array, s
    vertical_force : (n,) array, N (NaN samples are treated as unloaded)
    body_weight_n : float
        m·g [N]; sets the 1% BW threshold (6.867 N at 70 kg).
    options : EventOptions, optional
    label : str
        Name used in messages (plate name and file).

    Raises
    ------
    InsufficientDataError
        No stance in the signal (no walking in it).
    """
    opt = options or EventOptions()
    if not (np.isfinite(body_weight_n) and body_weight_n > 0):
        raise InvalidParameterError(f"{label}: body weight must be positive to set the 1% BW threshold")
    t = np.asarray(time, dtype=float)
    f = np.nan_to_num(np.asarray(vertical_force, dtype=float), nan=0.0)
    if len(t) < 3:
        raise InsufficientDataError(f"{label}: only {len(t)} force samples; a recording of walking is needed")
    dt = float(np.median(np.diff(t)))
    f = moving_mean(f, int(round(opt.smoothing_window_s / dt)))

    # Stance cores: long runs well above the baseline; then bridge short dips (debounce).
    starts, ends = _runs(f > opt.core_fraction * body_weight_n)
    keep = (t[np.minimum(ends, len(t)) - 1] - t[starts]) >= opt.min_stance_s - dt / 2
    starts, ends = starts[keep], ends[keep]
    if len(starts) == 0:
        raise InsufficientDataError(
            f"{label}: no stance found — the vertical force never stays above {opt.core_fraction:.0%} of body weight "
            f"({opt.core_fraction * body_weight_n:.0f} N) for {opt.min_stance_s} s. Is there walking in this signal, "
            "and are the mass and the vertical axis right?"
        )

    # Baseline: median of samples far from every stance core.
    margin = int(round(opt.baseline_margin_s / dt))
    near = np.zeros(len(f), dtype=bool)
    for s, e in zip(starts, ends):
        near[max(s - margin, 0) : min(e + margin, len(f))] = True
    baseline = float(np.median(f[~near])) if (~near).sum() >= 5 else 0.0
    level = baseline + opt.threshold_fraction * body_weight_n

    below = f < level
    td = np.full(len(starts), np.nan)
    lo = np.full(len(starts), np.nan)
    flagged: list[str] = []
    prev_end = 0
    for k, (s, e) in enumerate(zip(starts, ends)):
        nxt = starts[k + 1] if k + 1 < len(starts) else len(f)
        # Touchdown: last below-threshold sample before the core, searched back to the previous core.
        idx = np.flatnonzero(below[prev_end:s])
        if len(idx):
            i = prev_end + int(idx[-1])
            td[k] = _crossing(t, f, i, level)
        elif k > 0:
            i = prev_end + int(np.argmin(f[prev_end:s]))
            td[k] = t[i]
            flagged.append(f"touchdown at {t[i]:.3f} s placed at the force minimum (never below {level:.1f} N)")
        # Liftoff: first below-threshold sample after the core, searched up to the next core.
        idx = np.flatnonzero(below[e:nxt])
        if len(idx):
            i = e + int(idx[0]) - 1
            lo[k] = _crossing(t, f, i, level)
        elif k + 1 < len(starts):
            i = e + int(np.argmin(f[e:nxt]))
            lo[k] = t[i]
            flagged.append(f"liftoff at {t[i]:.3f} s placed at the force minimum (never below {level:.1f} N)")
        prev_end = e

    # Debounce: merge stances whose gap (liftoff → next touchdown) is shorter than min_gap_s.
    gap = td[1:] - lo[:-1]
    merge = np.flatnonzero(np.isfinite(gap) & (gap < opt.min_gap_s))
    if len(merge):
        lo = np.delete(lo, merge)
        td = np.delete(td, merge + 1)
    return Stances(td, lo, threshold_n=level, baseline_n=baseline, flagged=tuple(flagged))


def _end_of_descent(t: np.ndarray, z: np.ndarray, start: int, end: int, level: float) -> float:
    """Time of the first sample in ``start … end − 1`` after which ``z`` no longer falls, refined to the vertex of
    the parabola through it and its neighbours when it rises again; when the record ends before the descent does,
    the time ``z`` crossed ``level`` into the band (``start`` is the first sample inside it)."""
    stops = np.flatnonzero(np.diff(z[start:end]) >= 0)
    if not len(stops):
        return _crossing(t, z, start - 1, level)
    j = start + int(stops[0])
    a, b, c = z[j - 1], z[j], z[j + 1]
    if c > b and a - 2 * b + c > 0:  # a rise follows: the vertex between the samples
        return float(t[j] + np.clip(0.5 * (a - c) / (a - 2 * b + c), -0.5, 0.5) * (t[j + 1] - t[j]))
    return float(t[j])


def floor_contacts(
    time: np.ndarray,
    height_m: np.ndarray,
    *,
    min_clearance_m: float = 0.02,
    floor_tolerance_m: float = 0.005,
    min_stride_s: float = 0.5,
) -> tuple[np.ndarray, np.ndarray]:
    """Arrivals on and departures from the floor of a foot marker (kinematic fallback; Xiang et al. 2023 §2.4).

    Each swing is a peak of the marker height at least ``min_clearance_m`` above the lowest height around it. The
    *arrival* after a swing is where the descent ends — the heel "reaches its lowest point" (heel strike, for a heel
    marker): the first frame, once within ``floor_tolerance_m`` of the lowest height before the next swing, after
    which the height no longer falls, refined by a parabola through it and its neighbours. (The marker sinks a few
    millimetres more as the heel pad is loaded, and on some recordings rises again at once, so the first frame
    inside the tolerance band came 3–67 ms before the force-plate touchdown on the shared recordings; the end of the
    descent comes 2–20 ms after it. A record that ends during the descent gives the entry into the band.) The
    *departure* before a swing is the last frame within the tolerance before the rise (toe-off, for a toe marker),
    refined by linear interpolation. Arrivals and departures too close to the record's ends to be bracketed by a
    floor phase and a swing are not reported.

    Parameters
    ----------
    time : (n,) array, s
    height_m : (n,) array, m (vertical marker coordinate; NaN gaps are interpolated linearly)

    Returns
    -------
    arrivals, departures : arrays of times [s]
    """
    from scipy.signal import find_peaks

    t = np.asarray(time, dtype=float)
    z = np.asarray(height_m, dtype=float)
    ok = np.isfinite(z)
    if ok.sum() < 5:
        raise InsufficientDataError("foot marker has fewer than 5 valid frames; cannot find floor contacts")
    z = np.interp(t, t[ok], z[ok])
    dt = float(np.median(np.diff(t)))
    peaks, _ = find_peaks(z, prominence=min_clearance_m, distance=max(1, int(0.5 * min_stride_s / dt)))
    arrivals, departures = [], []
    bounds = np.concatenate(([0], peaks, [len(z)]))
    for k, p in enumerate(peaks):
        after = z[p : bounds[k + 2]]
        floor = after.min()
        low = np.flatnonzero(after <= floor + floor_tolerance_m)
        if z[p] - floor >= min_clearance_m and len(low) and p + low[0] < len(z) - 1 and low[-1] > low[0]:
            arrivals.append(_end_of_descent(t, z, p + int(low[0]), bounds[k + 2], floor + floor_tolerance_m))
        before = z[bounds[k] : p + 1]
        floor = before.min()
        low = np.flatnonzero(before <= floor + floor_tolerance_m)
        if z[p] - floor >= min_clearance_m and len(low) and bounds[k] + low[-1] > 0 and low[-1] > low[0]:
            departures.append(_crossing(t, z, bounds[k] + int(low[-1]), floor + floor_tolerance_m))
    return np.asarray(arrivals, dtype=float), np.asarray(departures, dtype=float)
