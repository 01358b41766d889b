"""Kinematics the models share, measured once in the gait layer: heel strikes with the heel's position, the leg
length from markers, and the markers that give each leg's joint centres.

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
* **Joint centres** (:class:`LegMarkers`): hip = HJC marker, else the greater-trochanter marker (a skin marker over
  the trochanter, ~at hip-centre height), else the hip-joint centre derived from the pelvis markers by the
  Harrington et al. 2007 regression (:func:`derive_hip_centres`; the averaged cycle adds it, noted as derived); knee = midpoint of the lateral and medial knee markers, else the lateral
  one; ankle = midpoint of the malleoli, else the lateral malleolus; foot = heel → toe marker (the midpoint of the
  1st and 5th metatarsal heads where there is no toe marker). Thigh/shank cluster markers are not used.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from gaitmodels.gait.passes import Pass, heading_per_frame
from gaitmodels.markers import SIDE_PREFIX, find_marker, toe_markers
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


#: The marker roles of :class:`LegMarkers`, in order.
LEG_MARKER_ROLES = ("hip", "knee_lateral", "knee_medial", "ankle_lateral", "ankle_medial", "heel", "toe", "toe_mt5")


@dataclass(frozen=True)
class LegMarkers:
    """Source names of the markers that give one leg's joint centres (None where not used / absent)."""

    hip: str
    knee_lateral: str
    knee_medial: str | None
    ankle_lateral: str
    ankle_medial: str | None
    heel: str | None
    toe: str | None
    hip_is_trochanter: bool
    toe_mt5: str | None = None
    """Set when the metatarsal heads stand for the toe: ``toe`` is then MT1 and the toe point their midpoint."""

    def centres(self, values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``hip``, ``knee``, ``ankle`` (joint centres), ``lateral_malleolus``, and ``heel``, ``toe`` when used,
        from ``values`` (marker name → positions (n, 3) per frame, or heights (n,) of an averaged cycle)."""

        def mid(a: str, b: str | None) -> np.ndarray:
            return values[a] if b is None else 0.5 * (values[a] + values[b])

        out = {"hip": values[self.hip], "knee": mid(self.knee_lateral, self.knee_medial),
               "ankle": mid(self.ankle_lateral, self.ankle_medial), "lateral_malleolus": values[self.ankle_lateral]}
        if self.heel is not None and self.toe is not None:
            out |= {"heel": values[self.heel], "toe": mid(self.toe, self.toe_mt5)}
        return out

    def describe(self) -> dict[str, str]:
        """Joint → the markers that give it, in words (for the JSON and the notes)."""
        out = {"hip": self.hip + (" (greater trochanter as hip-centre substitute)" if self.hip_is_trochanter else ""),
               "knee": (f"midpoint {self.knee_lateral}/{self.knee_medial}" if self.knee_medial else
                        f"{self.knee_lateral} (single marker)"),
               "ankle": (f"midpoint {self.ankle_lateral}/{self.ankle_medial}" if self.ankle_medial else
                         f"{self.ankle_lateral} (single marker)")}
        if self.heel is not None and self.toe is not None:
            out["heel"] = self.heel
            out["toe"] = (self.toe if self.toe_mt5 is None else
                          f"midpoint of {self.toe} and {self.toe_mt5} (metatarsal heads for the toe)")
        return out


def leg_markers(
    names: Markers | Iterable[str],
    side: str,
    *,
    foot: bool = True,
    aliases: Mapping[str, Iterable[str]] | None = None,
) -> tuple[LegMarkers | None, list[str]]:
    """The markers of one leg's joint centres (module docstring), with the foot's heel and toe when ``foot``; and
    the canonical names that are missing. Returns ``(None, missing)`` when a required marker is absent."""
    p = SIDE_PREFIX[side]
    got = {c: find_marker(names, p + c, aliases) for c in ("HJC", "GTR", "KNE", "KNM", "ANK", "MED", "HEE")}
    toe = toe_markers(names, p, aliases)
    missing = []
    if got["HJC"] is None and got["GTR"] is None:
        missing.append(f"{p}HJC (or {p}GTR)")
    missing += [p + c for c in ("KNE", "ANK") if got[c] is None]
    if foot and got["HEE"] is None:
        missing.append(p + "HEE")
    if foot and not toe:
        missing.append(f"{p}TOE (or {p}MT1+{p}MT5)")
    if missing:
        return None, missing
    return LegMarkers(
        hip=got["HJC"] or got["GTR"], knee_lateral=got["KNE"], knee_medial=got["KNM"], ankle_lateral=got["ANK"],
        ankle_medial=got["MED"], heel=got["HEE"] if foot else None, toe=toe[0] if foot else None,
        hip_is_trochanter=got["HJC"] is None, toe_mt5=toe[1] if foot and len(toe) == 2 else None,
    ), []  # fmt: skip


#: Harrington et al. 2007 (J Biomech 40:595–602), the regression on pelvis width and depth only: hip-joint centre
#: in the pelvis frame [mm] = coefficient × PD or PW [mm] + constant, per axis (x anterior, y superior, z lateral).
HARRINGTON_2007_MM = MappingProxyType({"x": (-0.24, "PD", -9.9), "y": (-0.30, "PW", -10.9), "z": (0.33, "PW", 7.3)})


def harrington_hip_centres(rasi: np.ndarray, lasi: np.ndarray, mid_psis: np.ndarray) -> dict[str, np.ndarray]:
    """Hip-joint centres (n, 3) [m] per side from the pelvis markers, by the Harrington et al. 2007 regression.

    The pelvis frame (ISB): origin O = mid-ASIS; z = unit(RASI − LASI) (to the right); x = the unit component of
    O − mid-PSIS normal to z (anterior); y = z × x (superior). With the pelvis width PW = |RASI − LASI| and depth
    PD = |O − mid-PSIS| in mm, per frame (Harrington et al. 2007, J Biomech 40:595–602, the equations on PW and PD
    only, without leg length)::

        x = −0.24·PD − 9.9 mm      y = −0.30·PW − 10.9 mm      z = ±(0.33·PW + 7.3) mm  (+ right, − left)

    i.e. behind, below and lateral of mid-ASIS. Checked on the shared addbio_subject4 recordings against their
    hip-joint-centre markers (docs/methods.md, Kinematics). NaN in a frame where a marker is missing.

    Parameters
    ----------
    rasi, lasi, mid_psis : (n, 3) arrays, m (lab frame; ``mid_psis`` the PSIS midpoint, or a sacral marker)
    """
    origin = 0.5 * (rasi + lasi)
    width = np.linalg.norm(rasi - lasi, axis=1)
    z = (rasi - lasi) / width[:, None]
    back = origin - mid_psis
    depth = np.linalg.norm(back, axis=1)
    x = back - np.sum(back * z, axis=1)[:, None] * z
    x /= np.linalg.norm(x, axis=1)[:, None]
    y = np.cross(z, x)
    pd_mm, pw_mm = 1e3 * depth, 1e3 * width
    k = HARRINGTON_2007_MM
    hx = 1e-3 * (k["x"][0] * pd_mm + k["x"][2])
    hy = 1e-3 * (k["y"][0] * pw_mm + k["y"][2])
    hz = 1e-3 * (k["z"][0] * pw_mm + k["z"][2])
    return {side: origin + hx[:, None] * x + hy[:, None] * y + sign * hz[:, None] * z
            for side, sign in (("right", 1.0), ("left", -1.0))}


def derive_hip_centres(markers: Markers, aliases: Mapping[str, Iterable[str]] | None = None
                       ) -> tuple[Markers, dict[str, str]]:
    """``markers`` with ``RHJC``/``LHJC`` added from the pelvis markers (:func:`harrington_hip_centres`) for each
    side that has neither a hip-joint-centre nor a greater-trochanter marker, and how each was derived (name →
    words, for the notes and the JSON). Needs RASI and LASI with RPSI + LPSI (their midpoint), else a sacral marker
    SACR standing for it; unchanged otherwise."""
    need = [side for side, p in SIDE_PREFIX.items()
            if find_marker(markers, p + "HJC", aliases) is None and find_marker(markers, p + "GTR", aliases) is None]
    if not need:
        return markers, {}
    got = {c: find_marker(markers, c, aliases) for c in ("RASI", "LASI", "RPSI", "LPSI", "SACR")}
    if not (got["RASI"] and got["LASI"]):
        return markers, {}
    pos = markers.positions
    if got["RPSI"] and got["LPSI"]:
        back, used = 0.5 * (pos[got["RPSI"]] + pos[got["LPSI"]]), f"mid-PSIS {got['RPSI']}/{got['LPSI']}"
    elif got["SACR"]:
        back, used = pos[got["SACR"]], f"{got['SACR']} for mid-PSIS"
    else:
        return markers, {}
    hjc = harrington_hip_centres(pos[got["RASI"]], pos[got["LASI"]], back)
    added, how = {}, {}
    for side in need:
        name = SIDE_PREFIX[side] + "HJC"
        added[name] = hjc[side]
        how[name] = (f"{side} hip-joint centre from the pelvis markers ({got['RASI']}, {got['LASI']}, {used}) by the "
                     "Harrington et al. 2007 regression on pelvis width and depth (no HJC or GTR marker)")
    return replace(markers, positions={**pos, **added}), how


def marker_pair(m: Markers | None, canon: str) -> dict[str, str | None]:
    """Source names of the left/right marker ``L<canon>``/``R<canon>`` (None where absent)."""
    return {side: (find_marker(m, p + canon) if m is not None else None) for side, p in SIDE_PREFIX.items()}


def walking_frame(markers: Markers, passes: tuple[Pass, ...]) -> Markers:
    """The markers in each frame's walking frame: x along the fore-aft axis of the straight pass holding the frame
    (:func:`~gaitmodels.gait.passes.heading_per_frame`), y to its left, z up — so a pass back walks towards +x
    too and its sagittal angles keep their sign. The markers themselves when there is no pass or every pass is +x."""
    if not passes or all(np.array_equal(p.axis, [1.0, 0.0]) for p in passes):
        return markers
    u = heading_per_frame(markers.time, passes)
    left = np.column_stack([-u[:, 1], u[:, 0]])
    pos = {k: np.column_stack([(p[:, :2] * u).sum(axis=1), (p[:, :2] * left).sum(axis=1), p[:, 2]])
           for k, p in markers.positions.items()}
    return replace(markers, positions=pos)


def heel_strikes(trial: Trial, events: GaitEvents, within: tuple[float, float] | None = None) -> HeelStrikes | None:
    """Heel strikes per foot from ``events`` (module docstring), those inside ``within`` (s) when given; heel
    position along the walking direction (:func:`walking_frame`). None when the events have neither kinematic
    touchdowns of both heels nor force touchdowns with a centre of pressure."""
    m = trial.markers if trial.markers is None else walking_frame(trial.markers, events.passes)
    names = marker_pair(m, "HEE")
    lo, hi = within if within is not None else (-np.inf, np.inf)
    kin = [f for f in events.kinematic_footfalls if np.isfinite(f.touchdown_s) and lo <= f.touchdown_s <= hi]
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
        if plate is None or not np.isfinite(f.touchdown_s) or not lo <= f.touchdown_s <= hi:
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


def _from_markers(m: Markers, stat: Callable[[str, np.ndarray], float], where: str, how: str) -> Length | None:
    """The first marker rule that gives a length (module docstring), each leg's value ``stat(side, values)``."""
    for canon, what in (("HJC", "hip-joint-centre height"), ("GTR", "greater-trochanter marker height")):
        names = marker_pair(m, canon)
        per = {side: stat(side, m.positions[name][:, 2]) for side, name in names.items() if name}
        per = {k: v for k, v in per.items() if np.isfinite(v)}
        if per:
            used = ", ".join(name for name in names.values() if name)
            return Length(float(np.mean(list(per.values()))), f"{where}: {what} above the floor ({used}), {how}", per)
    per, used = {}, []
    for side, p in SIDE_PREFIX.items():
        asis, mal = find_marker(m, p + "ASI"), _malleolus(m, p)
        if asis and mal:
            v = stat(side, np.linalg.norm(m.positions[asis] - m.positions[mal], axis=1))
            if np.isfinite(v):
                per[side] = v
                used.append(f"{asis}–{mal}")
    if per:
        return Length(float(np.mean(list(per.values()))),
                      f"{where}: ASIS-to-malleolus distance ({', '.join(used)}), {how}", per)
    return None


def _from_static(tr: Trial) -> Length | None:
    def median(_side: str, values: np.ndarray) -> float:
        v = values[np.isfinite(values)]
        return float(np.median(v)) if v.size else float("nan")

    if tr.markers is None:
        return None
    return _from_markers(tr.markers, median, f"static trial {tr.source.name}", "median over frames")


def _from_walking(trial: Trial, events: GaitEvents, window: tuple[float, float] | None) -> Length | None:
    m = trial.markers
    if m is None:
        return None
    mid = mid_single_support_s(events, window)

    def at_mid(side: str, values: np.ndarray) -> float:
        ok = np.isfinite(values)
        if ok.sum() < 2 or not len(mid[side]):
            return float("nan")
        return float(np.median(np.interp(mid[side], m.time[ok], values[ok])))

    n = min(len(v) for v in mid.values())
    return _from_markers(m, at_mid, f"walking trial {trial.source.name}",
                         f"at each leg's mid single support, median over {n}+ single supports per leg")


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
        derived = [] if cycle is None else [n for n in cycle.derived_markers if f"{n}" in found.source] if found else []
        if found is not None and derived:  # say it: a regression's centre, not a marker
            found = replace(found, source=f"{found.source}; {', '.join(derived)} derived from the pelvis markers "
                                          "(Harrington et al. 2007)")
    return found
