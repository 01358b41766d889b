"""Kinematics the models share, measured once in the gait layer: heel strikes with the heel's position, and the leg
length from markers.

* **Heel strikes** (Xiang et al. 2023 §3.3; SPEC_NOTES §2.3 item 6): the heel marker's lowest point after swing —
  the kinematic touchdowns :func:`~gaitmodels.gait.cycles.detect_gait_events` finds whenever both heel markers are
  present (``GaitEvents.kinematic_footfalls``) — with the heel marker's fore-aft position there. Without heel
  markers on both feet: the force touchdowns of the same events (1% body weight) with the heel position taken as the
  median centre of pressure over the first :data:`COP_WINDOW_S` of the stance (the COP starts under the heel).
* **Leg length** L, first found of: ``Subject.leg_length_m``; a static (standing) trial: hip-joint-centre height
  (HJC marker), else greater-trochanter height (GTR), median over frames, else the ASIS-to-malleolus distance
  (medial malleolus, else lateral; a clinical "true leg length", ≈ hip-centre height because the ASIS–hip-centre and
  malleolus–floor offsets nearly cancel); the walking trial: the same markers' height (ASIS-to-malleolus distance)
  at each leg's own mid single support, when that leg is straight under the body, median over the single supports
  of the averaged cycle's window (or of the whole trial's events). Both legs averaged; heights above the floor
  z = 0. The stiffness model (Zhao et al. 2023) and the roll-factor model use this one length.
  None when nothing gives it (the models then ask for it; never a guessed length).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from gaitmodels.markers import SIDE_PREFIX, find_marker
from gaitmodels.trial import Markers, Subject, Trial

if TYPE_CHECKING:
    from gaitmodels.gait.averaging import AverageCycle
    from gaitmodels.gait.cycles import GaitEvents

#: Heel position at a force touchdown: median centre of pressure over this much of the stance [s].
COP_WINDOW_S = 0.03


@dataclass(frozen=True)
class Length:
    """A length used by a model [m] and where it came from (markers named), per side when measured."""

    value_m: float
    source: str
    per_side_m: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class HeelStrikes:
    """Heel-strike times [s] and heel fore-aft position [m] per foot ("left"/"right"), and how they were found."""

    times_s: dict[str, np.ndarray]
    heel_x_m: dict[str, np.ndarray]
    source: str
    notes: tuple[str, ...] = ()


def _marker_pair(m: Markers | None, canon: str) -> dict[str, str | None]:
    """Source names of the left/right marker ``L<canon>``/``R<canon>`` (None where absent)."""
    return {side: (find_marker(m, p + canon) if m is not None else None) for side, p in SIDE_PREFIX.items()}


def heel_strikes(trial: Trial, events: GaitEvents) -> HeelStrikes | None:
    """Heel strikes per foot from ``events`` (module docstring); None when the events have neither kinematic
    touchdowns of both heels nor force touchdowns with a centre of pressure."""
    m = trial.markers
    names = _marker_pair(m, "HEE")
    kin = [f for f in events.kinematic_footfalls if np.isfinite(f.touchdown_s)]
    if m is not None and all(names.values()) and {f.foot for f in kin} == {"left", "right"}:
        times, xs = {}, {}
        for side, name in names.items():
            pos = m.positions[name]
            t = np.array([f.touchdown_s for f in kin if f.foot == side])
            ok = np.isfinite(pos[:, 0])
            times[side], xs[side] = t, np.interp(t, m.time[ok], pos[ok, 0])
        return HeelStrikes(times, xs, f"heel markers {names['right']}, {names['left']}: lowest point after swing")
    plates = {p.name: p for p in trial.plates}
    times_l: dict[str, list[float]] = {"left": [], "right": []}
    xs_l: dict[str, list[float]] = {"left": [], "right": []}
    for f in events.footfalls:
        plate = plates.get(f.source)
        if plate is None or not np.isfinite(f.touchdown_s):
            continue
        sel = (plate.time >= f.touchdown_s) & (plate.time <= f.touchdown_s + COP_WINDOW_S)
        x = plate.cop[sel, 0]
        if np.isfinite(x).any():
            times_l[f.foot].append(f.touchdown_s)
            xs_l[f.foot].append(float(np.nanmedian(x)))
    if not any(times_l.values()):
        return None
    note = (f"no heel markers on both feet (right {names['right']}, left {names['left']}): heel strikes from force "
            f"touchdowns, heel position = median COP over the first {1000 * COP_WINDOW_S:.0f} ms")
    return HeelStrikes({k: np.array(v) for k, v in times_l.items()}, {k: np.array(v) for k, v in xs_l.items()},
                       "force touchdowns (1% body weight), heel position from the centre of pressure", (note,))


def mid_single_support_s(events: GaitEvents, window: tuple[float, float] | None = None) -> dict[str, np.ndarray]:
    """Times [s] of each foot's mid single support: midway between the other foot's liftoff and its next touchdown
    (inside ``window`` when given)."""
    out: dict[str, list[float]] = {"left": [], "right": []}
    for foot, other in (("left", "right"), ("right", "left")):
        falls = events.foot_footfalls(other)
        for f, nxt in zip(falls[:-1], falls[1:]):
            t = 0.5 * (f.liftoff_s + nxt.touchdown_s)
            if np.isfinite(t) and f.liftoff_s < nxt.touchdown_s and (window is None or window[0] <= t <= window[1]):
                out[foot].append(float(t))
    return {k: np.array(v) for k, v in out.items()}


def _malleolus(m: Markers, prefix: str) -> str | None:
    return find_marker(m, prefix + "MED") or find_marker(m, prefix + "ANK")


def _from_static(tr: Trial) -> Length | None:
    m = tr.markers
    if m is None:
        return None

    def median(values: np.ndarray) -> float:
        v = values[np.isfinite(values)]
        return float(np.median(v)) if v.size else float("nan")

    for canon, what in (("HJC", "hip-joint-centre height"), ("GTR", "greater-trochanter marker height")):
        names = _marker_pair(m, canon)
        per = {s: median(m.positions[n][:, 2]) for s, n in names.items() if n}
        per = {s: v for s, v in per.items() if np.isfinite(v)}
        if per:
            used = ", ".join(n for n in names.values() if n)
            return Length(float(np.mean(list(per.values()))),
                          f"static trial {tr.source.name}: {what} above the floor ({used}), median over frames", per)
    per, used = {}, []
    for side, p in SIDE_PREFIX.items():
        asis, mal = find_marker(m, p + "ASI"), _malleolus(m, p)
        if asis and mal:
            v = median(np.linalg.norm(m.positions[asis] - m.positions[mal], axis=1))
            if np.isfinite(v):
                per[side] = v
                used.append(f"{asis}–{mal}")
    if per:
        return Length(float(np.mean(list(per.values()))), f"static trial {tr.source.name}: ASIS-to-malleolus "
                      f"distance ({', '.join(used)}), median over frames", per)
    return None


def _from_walking(trial: Trial, events: GaitEvents, window: tuple[float, float] | None) -> Length | None:
    m = trial.markers
    if m is None:
        return None
    mid = mid_single_support_s(events, window)
    n = min(len(v) for v in mid.values())
    where = f"walking trial {trial.source.name}"

    def at_mid(side: str, values: np.ndarray) -> float:
        ok = np.isfinite(values)
        if ok.sum() < 2 or not len(mid[side]):
            return float("nan")
        return float(np.median(np.interp(mid[side], m.time[ok], values[ok])))

    how = f"median over {n}+ single supports per leg"
    for canon, what in (("HJC", "hip-joint-centre height"), ("GTR", "greater-trochanter marker height")):
        names = _marker_pair(m, canon)
        per = {side: at_mid(side, m.positions[name][:, 2]) for side, name in names.items() if name}
        per = {k: v for k, v in per.items() if np.isfinite(v)}
        if per:
            used = ", ".join(name for name in names.values() if name)
            return Length(float(np.mean(list(per.values()))), f"{where}: {what} above the floor ({used}) at each "
                          f"leg's mid single support, {how}", per)
    per, used = {}, []
    for side, p in SIDE_PREFIX.items():
        asis, mal = find_marker(m, p + "ASI"), _malleolus(m, p)
        if asis and mal:
            v = at_mid(side, np.linalg.norm(m.positions[asis] - m.positions[mal], axis=1))
            if np.isfinite(v):
                per[side] = v
                used.append(f"{asis}–{mal}")
    if per:
        return Length(float(np.mean(list(per.values()))), f"{where}: ASIS-to-malleolus distance "
                      f"({', '.join(used)}) at each leg's mid single support, {how}", per)
    return None


def leg_length(subject: Subject, *, cycle: AverageCycle | None = None, trial: Trial | None = None,
               events: GaitEvents | None = None, static: Trial | None = None) -> Length | None:
    """Leg length L (module docstring): the subject's, else from a static trial's markers, else from the walking
    trial's markers at each leg's mid single support — of the averaged cycle's window when ``cycle`` is given, else
    of every single support in ``events``; None when nothing gives it."""
    if subject.leg_length_m is not None:
        return Length(float(subject.leg_length_m), f"subject ({subject.sources.get('leg_length_m', 'recording')})")
    found = _from_static(static) if static is not None else None
    window = None
    if cycle is not None:
        trial, events, window = cycle.trial, cycle.events, (cycle.window.start_s, cycle.window.end_s)
    if found is None and trial is not None and events is not None:
        found = _from_walking(trial, events, window)
    return found
