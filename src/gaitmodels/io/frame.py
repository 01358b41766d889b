"""Source axes → the library's lab frame (x forward = walking direction, y left = z × x, z up), with checks.

Readers deliver SI values in the file's own axes (:class:`~gaitmodels.io._text.RawRecording`). This module

1. decides the vertical axis from what walking does, unless it is given (``--vertical-axis`` / ``vertical_axis=``):
   the pelvis lies above the feet (per frame, the pelvis markers' centroid minus the foot markers'; without pelvis
   markers every other marker's; the median over the frames must lie along one source axis, at least
   :data:`UP_DOMINANCE` times its other components) and the loaded force plates push along the vertical (the
   median absolute force while loaded, as dominant). Both are per-frame or per-sample, so neither markers seen
   over different stretches of a long walkway nor points far from it move them. When they disagree the recording
   is refused; when neither shows anything the format's convention is used (the note says which);
2. checks that the vertical axis and units are plausible: the pelvis markers' median height is 0.3–2.5 m (any
   marker: 0.05–2.5 m); the ground reaction force is largest along the vertical and mostly positive while loaded;
   the COP lies within 50 m of the origin. A failure is a :class:`~gaitmodels.errors.UnitsError` naming the file,
   the value found and the fix in the command line's syntax and Python's (``--units mm (Python: units='mm')``);
3. detects the walking direction from the data, never assuming it (``--forward`` / ``forward=`` overrides), in this
   order: overground pelvis progression (linear fit of the pelvis markers' horizontal position, ≥ 0.3 m/s; without
   pelvis markers all markers); on a treadmill the feet, which move backward in stance (median horizontal velocity
   of the foot markers while each is in its lowest 40 % of heights); with forces only the ground reaction force
   (fore-aft = the horizontal axis with the larger GRF variation; per stance the late-minus-early fore-aft force
   points forward: braking then propulsion). The detected direction is snapped to the nearest signed source axis;
   if nothing shows a direction (a standing trial, a few samples) the source's first horizontal axis is used and
   the note says "assumed";
4. rotates markers, forces, COP and moments about the vertical with one proper rotation (right-handed) — unless the
   right-side markers then lie left of the left-side ones (a left-handed source frame or swapped R/L labels, as in
   ``bmc_walk/walk1.trc`` but not ``walk2.trc``), where the lateral axis is mirrored and the note says so
   (``--mirror/--no-mirror``, ``mirror=`` decide it) —, sets the
   COP to NaN where the plate is unloaded (vertical force < :data:`COP_MIN_FORCE_N`), and decides
   ``Trial.treadmill`` (format statement, else pelvis progression < 0.3 m/s with moving feet → treadmill, else for
   forces only ≥ 4 stances on one plate → treadmill belt), recording the evidence in the notes.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from gaitmodels.errors import InvalidParameterError, UnitsError
from gaitmodels.io._text import LENGTH_UNITS, RawMarkers, RawPlate
from gaitmodels.markers import find_marker
from gaitmodels.trial import ForcePlate, Markers

__all__ = ["COP_MIN_FORCE_N", "OVERGROUND_MIN_SPEED_M_S", "UP_DOMINANCE", "fix", "option", "parse_axis", "to_lab",
           "rotation"]

COP_MIN_FORCE_N = 10.0
"""Below this vertical force [N] a plate counts as unloaded and its COP is NaN."""
OVERGROUND_MIN_SPEED_M_S = 0.3
"""Pelvis progression speed [m/s] separating overground walking from walking on a treadmill."""
_FEET_MIN_SPEED_M_S = 0.2
UP_DOMINANCE = 2.0
"""The vertical shown by the data (pelvis above the feet, the plates' load) must be this many times any other
component."""
_PELVIS = ("RASI", "LASI", "RPSI", "LPSI", "SACR")
_FEET = ("RHEE", "LHEE", "RTOE", "LTOE", "RMT1", "LMT1", "RMT5", "LMT5", "RANK", "LANK")
_NAMES = "xyz"


def parse_axis(spec: str, *, what: str) -> tuple[int, float]:
    """``"y"``, ``"+y"``, ``"-z"`` (any case) → (axis index, sign); ``what`` is the Python argument's name
    (``"vertical_axis"``), named in the message with its command-line option."""
    text = str(spec).strip().lower()
    sign = -1.0 if text.startswith("-") else 1.0
    text = text.lstrip("+-")
    if text not in ("x", "y", "z"):
        raise InvalidParameterError(f"{option(what)} {spec!r} (Python: {what}={spec!r}): use one of x, y, z with "
                                    "an optional sign, e.g. -z")
    return _NAMES.index(text), sign


def option(name: str) -> str:
    """The command-line option of a :func:`~gaitmodels.io.read_trial` argument: ``vertical_axis`` →
    ``--vertical-axis``."""
    return "--" + name.replace("_", "-")


def fix(name: str, value: str) -> str:
    """Advice in both syntaxes: ``--vertical-axis z (Python: vertical_axis='z')``."""
    return f"{option(name)} {value} (Python: {name}='{value}')"


def _fmt(idx: int, sign: float) -> str:
    return f"{'+' if sign > 0 else '-'}{_NAMES[idx].upper()}"


def rotation(vertical: tuple[int, float], forward: tuple[int, float]) -> np.ndarray:
    """Rows = lab x (forward), y (left = z × x), z (up) in source coordinates: ``p_lab = R @ p_src``."""
    ez = np.zeros(3)
    ez[vertical[0]] = vertical[1]
    ex = np.zeros(3)
    ex[forward[0]] = forward[1]
    return np.vstack([ex, np.cross(ez, ex), ez])


def _apply(R: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``a @ R.T`` for a signed permutation ``R`` without mixing NaN of one component into another."""
    idx = np.argmax(np.abs(R), axis=1)
    return a[:, idx] * R[np.arange(3), idx]


def _nanmedian(a: np.ndarray, axis: int | None = None) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(a, axis=axis)


def _pelvis(markers: RawMarkers, aliases: Mapping[str, Iterable[str]] | None) -> list[str]:
    return [n for c in _PELVIS if (n := find_marker(markers.positions, c, aliases)) is not None]


def _unit_hint(height_m: float, unit: str) -> str:
    """Which length unit would make a median height of ``height_m`` (read as ``unit``) plausible."""
    raw = height_m / LENGTH_UNITS.get(unit.lower(), 1.0)
    for cand in ("mm", "cm", "m"):
        if 0.3 <= raw * LENGTH_UNITS[cand] <= 2.5:
            return "pass " + fix("units", cand)
    return "check the units and the vertical axis (--units, --vertical-axis; Python: units=, vertical_axis=)"


def _centroid(trajectories: list[np.ndarray]) -> np.ndarray:
    """Per-frame mean (n, 3) of the trajectories seen in that frame; NaN where none is."""
    stack = np.stack(trajectories)
    seen = np.isfinite(stack).all(axis=2)
    count = seen.sum(axis=0)[:, None]
    with np.errstate(all="ignore"):
        return np.where(count > 0, np.where(seen[..., None], stack, 0.0).sum(axis=0) / np.maximum(count, 1), np.nan)


def _dominant(v: np.ndarray) -> int | None:
    """The index of the component of ``v`` at least :data:`UP_DOMINANCE` times each other one, else None."""
    size = np.abs(v)
    k = int(np.argmax(size))
    with np.errstate(all="ignore"):  # a corrupt file's 1e308 overflows; it is then no evidence
        return k if np.isfinite(size).all() and size[k] > UP_DOMINANCE * np.sort(size)[-2] else None


def _body_up(
    markers: RawMarkers, aliases: Mapping[str, Iterable[str]] | None
) -> tuple[tuple[int, float], str] | None:
    """The signed source axis pointing from the feet to the pelvis: per frame the pelvis markers' centroid minus the
    foot markers' (without pelvis markers: every other marker's), the median over the frames where both are seen,
    dominant along one axis. None when there are no feet, no other markers or no dominant axis."""
    feet = [n for c in _FEET if (n := find_marker(markers.positions, c, aliases)) is not None]
    pelvis = _pelvis(markers, aliases)
    body = pelvis or [n for n in markers.positions if n not in feet]
    if not feet or not body:
        return None
    with np.errstate(all="ignore"):
        d = _centroid([markers.positions[n] for n in body]) - _centroid([markers.positions[n] for n in feet])
    d = d[np.isfinite(d).all(axis=1)]
    if len(d) < 3:
        return None
    up = np.median(d, axis=0)
    k = _dominant(up)
    if k is None:
        return None
    axis = (k, float(np.sign(up[k])))
    what = f"pelvis markers ({', '.join(pelvis)})" if pelvis else f"{len(body)} markers other than the feet"
    return axis, (f"the {what} lie {abs(up[k]):.3g} m above the foot markers ({', '.join(feet[:4])}"
                  f"{'…' if len(feet) > 4 else ''}) along {_fmt(*axis)}, median of {len(d)} frames")


def _gravity_axis(plates: tuple[RawPlate, ...]) -> tuple[int, str] | None:
    """The source axis along which the loaded plates push (the median absolute force over the samples above 20 %
    of each plate's peak, dominant along one axis); None without loaded plates with all three components."""
    loaded = []
    for p in plates:
        f = p.force[np.isfinite(p.force).all(axis=1)]
        with np.errstate(all="ignore"):
            norm = np.linalg.norm(f, axis=1)
        if len(f) and norm.max() >= 50.0:
            loaded.append(f[norm > max(20.0, 0.2 * norm.max())])
    f = np.vstack(loaded) if loaded else np.empty((0, 3))
    if len(f) < 5:
        return None
    size = np.median(np.abs(f), axis=0)
    k = _dominant(size)
    if k is None:
        return None
    others = " and ".join(f"{size[j]:.0f} N along {_NAMES[j].upper()}" for j in range(3) if j != k)
    return k, f"the loaded force plates push along {_NAMES[k].upper()} (median {size[k]:.0f} N; {others})"


def _detect_up(
    body: tuple[tuple[int, float], str] | None, gravity: tuple[int, str] | None
) -> tuple[tuple[int, float] | None, str, str | None]:
    """The vertical axis the data show (``body``: :func:`_body_up`, ``gravity``: :func:`_gravity_axis`), why, and
    the conflict when the markers and the plates disagree (then no axis); (None, "", None) when neither shows one."""
    if body and gravity and body[0][0] != gravity[0]:
        return None, "", (f"the markers and the force plates are in different frames: {body[1]}, but {gravity[1]}; "
                          "export both in the lab's one frame")
    if body:
        return body[0], body[1] + (f"; {gravity[1]}" if gravity else ""), None
    if gravity:  # the sign: the reaction force pushes up (a file storing the force on the plate is refused later)
        return (gravity[0], 1.0), gravity[1], None
    return None, "", None


#: The fix when the format's convention fails and nothing in the data shows the vertical.
_GIVE_VERTICAL = ("nothing in the data shows the vertical (no foot markers below the pelvis, no loaded force "
                  "plates): pass the source axis pointing up, --vertical-axis x, y or z with an optional sign "
                  "(Python: vertical_axis=)")


def _marker_problem(
    markers: RawMarkers, vertical: tuple[int, float], aliases: Mapping[str, Iterable[str]] | None, *, guessed: bool
) -> tuple[str, str] | None:
    """What is implausible about the markers' heights along ``vertical`` and its fix, or None. ``guessed``: the
    vertical is the format's convention, shown by nothing in the data, so the fix is to give it."""
    medians = np.array([_nanmedian(p, axis=0) for p in markers.positions.values()]).reshape(-1, 3)
    medians = medians[np.all(np.isfinite(medians), axis=1)]
    if medians.shape[0] == 0:
        return None
    idx, sign = vertical
    pelvis = _pelvis(markers, aliases)
    if pelvis:
        heights = np.concatenate([markers.positions[n][:, idx] for n in pelvis]) * sign
        lo, hi, what = 0.3, 2.5, f"pelvis markers ({', '.join(pelvis)})"
    else:
        heights = medians[:, idx] * sign
        lo, hi, what = 0.05, 2.5, "markers"
    h = float(_nanmedian(heights))
    if not np.isfinite(h):
        return None
    if h < 0 and lo <= -h <= hi:
        return (f"the median height of the {what} is {h:.3g} m along {_fmt(idx, sign)}: the vertical axis points "
                "down", _GIVE_VERTICAL if guessed else "pass " + fix("vertical_axis",
                                                                      f"{'-' if sign > 0 else '+'}{_NAMES[idx]}"))
    if not lo <= h <= hi:
        return (f"the median height of the {what} is {h:.4g} m (units read as '{markers.units}', vertical "
                f"{_fmt(idx, sign)}), outside {lo}–{hi} m, so it cannot be right",
                _unit_hint(h, markers.units) + (f"; or {_GIVE_VERTICAL}" if guessed else ""))
    return None


def _loaded(plates: tuple[RawPlate, ...], idx: int, sign: float) -> list[tuple[RawPlate, np.ndarray]]:
    out = []
    for p in plates:
        fz = p.force[:, idx] * sign
        peak = np.nanmax(np.abs(fz)) if np.isfinite(fz).any() else 0.0
        if peak >= 50.0:
            out.append((p, np.abs(fz) > max(20.0, 0.2 * peak)))
    return out


#: No walking force reaches this (a 400 kg subject landing at 10 g is 4·10⁴ N): larger values are corrupt.
MAX_FORCE_N = 1e6


def _check_force_size(plates: tuple[RawPlate, ...], path: Path) -> None:
    for p in plates:
        f = np.abs(p.force[np.isfinite(p.force)])
        if f.size and f.max() > MAX_FORCE_N:
            raise UnitsError(f"{path}: {p.name} holds a force of {f.max():.4g} N, beyond any walking force "
                             f"({MAX_FORCE_N:.0e} N); the file is corrupt or not in N — check the force columns")


def _force_problem(
    plates: tuple[RawPlate, ...], vertical: tuple[int, float], *, markers_up: bool
) -> tuple[str, str] | None:
    """What is implausible about the forces and COP along ``vertical`` and its fix, or None. ``markers_up``: the
    markers show ``vertical`` up (then a negative vertical force is the force on the plate, not a wrong axis)."""
    idx, sign = vertical
    loaded = _loaded(plates, idx, sign)
    if not loaded:
        return None
    f = np.vstack([p.force[m] for p, m in loaded])
    if f.shape[0] == 0:  # loaded plates without a single loaded sample: nothing to check (no mean of nothing)
        return None
    horizontal_known = np.isfinite(f).all(axis=1)
    if horizontal_known.sum() >= 5:
        size = _nanmedian(np.abs(f[horizontal_known]), axis=0)
        best = int(np.argmax(size))
        if best != idx:
            return (f"while loaded the ground reaction force is largest along {_NAMES[best].upper()} (median "
                    f"{size[best]:.0f} N) not along the vertical {_NAMES[idx].upper()} ({size[idx]:.0f} N)",
                    f"{_NAMES[best].upper()} looks vertical — pass " + fix("vertical_axis", _NAMES[best]))
    fz = f[:, idx] * sign
    if np.mean(fz > 0) < 0.5 and markers_up:
        return (f"the vertical force along {_fmt(idx, sign)} is mostly negative while loaded, and the markers show "
                f"{_fmt(idx, sign)} up, so the file stores the force on the plate, not the ground reaction force",
                "export the ground reaction force (or negate the force columns)")
    if np.mean(fz > 0) < 0.5:
        return (f"the vertical force along {_fmt(idx, sign)} is mostly negative while loaded; the file may store "
                "the force on the plate, or the axis points down",
                "pass " + fix("vertical_axis", f"{'-' if sign > 0 else '+'}{_NAMES[idx]}"))
    cops = [p.cop[m] for p, m in loaded]
    cop = np.vstack(cops) if cops else np.empty((0, 3))
    cop = cop[np.isfinite(cop).all(axis=1)]
    if cop.size and np.max(np.abs(cop)) > 50.0:
        return (f"the centre of pressure reaches {np.max(np.abs(cop)):.4g} m from the origin, which cannot be right; "
                "the COP is probably in mm",
                "pass --units mm with a lone force file (Python: units={'cop': 'mm'}, or the unit the file uses)")
    return None


def _snap(v: np.ndarray, horizontal: list[int]) -> tuple[tuple[int, float], float]:
    """Horizontal vector → nearest signed source axis and the angle [deg] between them."""
    comps = np.abs(v[horizontal])
    k = horizontal[int(np.argmax(comps))]
    angle = float(np.degrees(np.arctan2(np.min(comps), np.max(comps))))
    return (k, float(np.sign(v[k]) or 1.0)), angle


def _slope(time: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Least-squares velocity (per column) over the finite samples of ``x`` (n, 3); NaN with < 3 samples."""
    ok = np.isfinite(x).all(axis=1)
    if ok.sum() < 3 or np.ptp(time[ok]) <= 0:
        return np.full(3, np.nan)
    t = time[ok] - time[ok].mean()
    return (t @ (x[ok] - x[ok].mean(axis=0))) / (t @ t)


PROGRESSION_CHUNK_S = 1.0
"""The pelvis progression is measured per chunk of this length [s] (:func:`_progression`): one slope over a
there-and-back trial cancels its passes (0.07 m/s over a bmc walk2-then-walk1 round trip at ~1 m/s)."""


def _progression(markers: RawMarkers, pelvis: list[str], horizontal: list[int]) -> tuple[np.ndarray, str] | None:
    """The horizontal progression velocity of the pelvis (else of all markers): the median over the
    :data:`PROGRESSION_CHUNK_S` chunks that move (≥ :data:`OVERGROUND_MIN_SPEED_M_S`), each turned to agree in sign
    with the first moving one (a pass back counts as walking along the same axis); the median of every chunk when
    none moves (standing, a treadmill)."""
    names = pelvis or list(markers.positions)
    t = markers.time
    n_chunks = max(1, int(np.ptp(t) // PROGRESSION_CHUNK_S)) if len(t) else 1
    edges = np.linspace(t[0], t[-1], n_chunks + 1) if len(t) else np.zeros(2)
    chunks = []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (t >= a) & (t <= b)
        slopes = np.array([_slope(t[sel], markers.positions[n][sel]) for n in names])
        slopes = slopes[np.isfinite(slopes).all(axis=1)]
        if slopes.size:
            chunks.append(_nanmedian(slopes[:, horizontal], axis=0))
    if not chunks:
        return None
    vel = np.array(chunks)
    moving = vel[np.linalg.norm(vel, axis=1) >= OVERGROUND_MIN_SPEED_M_S]
    if len(moving):
        vel = moving * np.where(moving @ moving[0] < 0, -1.0, 1.0)[:, None]
    v = np.zeros(3)
    v[horizontal] = np.median(vel, axis=0)
    return v, ("pelvis" if pelvis else "all-marker") + f" ({', '.join(names[:5])}{'...' if len(names) > 5 else ''})"


def _feet_velocity(
    markers: RawMarkers, vertical: int, horizontal: list[int], aliases: Mapping[str, Iterable[str]] | None
) -> tuple[np.ndarray, list[str]] | None:
    names = [n for c in _FEET if (n := find_marker(markers.positions, c, aliases)) is not None]
    vs = []
    for n in names:
        p = markers.positions[n]
        ok = np.isfinite(p).all(axis=1)
        if ok.sum() < 10:
            continue
        vel = np.gradient(p[ok], markers.time[ok], axis=0)
        h = p[ok, vertical]
        stance = h <= np.percentile(h, 40)
        vs.append(np.median(vel[stance], axis=0))
    if not vs:
        return None
    v = np.zeros(3)
    v[horizontal] = np.median(np.array(vs)[:, horizontal], axis=0)
    return v, names


def _stances(p: RawPlate, idx: int, sign: float) -> list[tuple[int, int]]:
    fz = p.force[:, idx] * sign
    if not np.isfinite(fz).any() or np.nanmax(fz) < 100.0:
        return []
    on = np.nan_to_num(fz, nan=0.0) > max(50.0, 0.2 * np.nanmax(fz))
    edges = np.flatnonzero(np.diff(np.r_[0, on.astype(np.int8), 0]))
    min_len = max(3, int(0.15 * p.rate_hz))
    return [(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= min_len]


def _grf_direction(
    plates: tuple[RawPlate, ...], vertical: tuple[int, float], horizontal: list[int]
) -> tuple[tuple[int, float], str] | None:
    idx, sign = vertical
    runs = [(p, a, b) for p in plates for a, b in _stances(p, idx, sign)]
    runs = [(p, a, b) for p, a, b in runs if np.isfinite(p.force[a:b][:, horizontal]).all()]
    if not runs:
        return None
    pooled = np.vstack([p.force[a:b] for p, a, b in runs])
    spread = dict(zip(horizontal, np.std(pooled[:, horizontal], axis=0), strict=True))

    def votes(k: int) -> np.ndarray:
        """Per stance, the sign of late-stance minus early-stance force along ``k`` (braking then propulsion)."""
        out = []
        for p, a, b in runs:
            q = max(1, (b - a) // 4)
            out.append(np.sign(p.force[b - q : b, k].mean() - p.force[a : a + q, k].mean()))
        return np.array(out)

    # the fore-aft axis is the one whose braking-then-propulsion sign agrees over the stances (the medio-lateral
    # force keeps one sign through a stance, so its votes split); ties go to the larger force variation. The
    # variation alone picked the lateral axis in slow walking (camargo's first window, 0.5 m/s: 28 of 46 agreeing)
    by_axis = {k: votes(k) for k in horizontal}
    k = max(horizontal, key=lambda j: (abs(float(by_axis[j].sum())), spread[j]))
    total = float(by_axis[k].sum())
    if total == 0:
        return None
    s = float(np.sign(total))
    agree = int(np.sum(by_axis[k] == s))
    others = "; ".join(f"{_NAMES[j].upper()} {max(np.sum(by_axis[j] > 0), np.sum(by_axis[j] < 0))} of {len(runs)}"
                       for j in horizontal if j != k)
    return (k, s), (
        f"ground reaction force: fore-aft axis {_NAMES[k].upper()} (braking then propulsion along it in {agree} of "
        f"{len(runs)} stances, the most consistent horizontal axis: {others}); it points {_fmt(k, s)}"
    )


def _describe(R: np.ndarray) -> str:
    """``x = +X, y = -Z, z = +Y`` for a signed permutation ``R`` (lab = R @ source)."""
    idx = np.argmax(np.abs(R), axis=1)
    return ", ".join(
        f"{lab} = {'+' if R[i, idx[i]] > 0 else '-'}{_NAMES[idx[i]].upper()}" for i, lab in enumerate("xyz")
    )


def _right_markers_on_left(pos: Mapping[str, np.ndarray], aliases: Mapping[str, Iterable[str]] | None) -> bool:
    """True when the right-side markers (ASIS, PSIS, heel, knee, ankle pairs) lie on the left of their left-side
    partners in most frames: a left-handed source frame (or a mirrored export). Left is taken from where the pelvis
    faces in each frame (mid-ASIS − mid-PSIS or the sacrum, horizontal), so a pass back or a turn does not read as a
    mirror; without those markers the subject is taken to face +x."""
    heading = None
    front = [find_marker(pos, c, aliases) for c in ("RASI", "LASI")]
    back = [find_marker(pos, c, aliases) for c in ("RPSI", "LPSI")]
    sacrum = find_marker(pos, "SACR", aliases)
    if all(front) and (all(back) or sacrum):
        rear = 0.5 * (pos[back[0]] + pos[back[1]]) if all(back) else pos[sacrum]
        heading = (0.5 * (pos[front[0]] + pos[front[1]]) - rear)[:, :2]
        with np.errstate(invalid="ignore", divide="ignore"):
            heading /= np.linalg.norm(heading, axis=1, keepdims=True)
    votes = []
    for pair in ("ASI", "PSI", "HEE", "KNE", "ANK", "GTR"):
        right, left = find_marker(pos, "R" + pair, aliases), find_marker(pos, "L" + pair, aliases)
        if right and left:
            gap = (pos[right] - pos[left])[:, :2]
            d = _nanmedian(gap[:, 1] if heading is None else heading[:, 0] * gap[:, 1] - heading[:, 1] * gap[:, 0])
            if np.isfinite(d) and abs(d) > 0.02:
                votes.append(d > 0)
    return bool(votes) and sum(votes) > len(votes) / 2


def to_lab(
    markers: RawMarkers | None,
    plates: tuple[RawPlate, ...],
    *,
    path: Path,
    vertical_axis: str | None,
    default_vertical: str = "y",
    forward: str | None = None,
    treadmill: bool | None = None,
    aliases: Mapping[str, Iterable[str]] | None = None,
    mirror: bool | None = None,
) -> tuple[Markers | None, tuple[ForcePlate, ...], bool | None, dict[str, str]]:
    """Decide the vertical, check plausibility, detect the walking direction and rotate everything into the lab
    frame.

    Parameters
    ----------
    markers, plates : source-axis data in SI units (from a reader)
    path : the file named in messages
    vertical_axis : e.g. ``"y"`` or ``"-z"``: the source axis pointing up; None = decide from the data
    default_vertical : the format's convention, used when the data show no vertical
    forward : e.g. ``"-z"``: the source axis of the walking direction; None = detect from the data
    treadmill : what the format states (WBDS walkT/walkO), None = decide from the data
    mirror : mirror the lateral axis (True), keep the source's handedness (False), or None = mirror when the
        right-side markers lie left of the left-side ones

    Returns
    -------
    markers, plates in the lab frame, the treadmill flag, notes (axes, direction evidence, treadmill evidence)
    """
    _check_force_size(plates, path)
    body = _body_up(markers, aliases) if markers is not None and markers.positions else None
    detected, why, conflict = _detect_up(body, _gravity_axis(plates))
    if conflict and vertical_axis is None:
        raise UnitsError(f"{path}: {conflict}")
    notes: dict[str, str] = {}
    if vertical_axis is not None:
        vert = parse_axis(vertical_axis, what="vertical_axis")
        notes["vertical_axis"] = f"{_fmt(*vert)} (given by --vertical-axis / vertical_axis=)" + (
            f"; the data say {_fmt(*detected)}: {why}" if detected is not None and detected != vert else "")
    elif detected is not None:
        vert = detected
        notes["vertical_axis"] = (f"{_fmt(*vert)} (detected: {why}; override with --vertical-axis, Python: "
                                  "vertical_axis=)")
    else:
        vert = parse_axis(default_vertical, what="vertical_axis")
        notes["vertical_axis"] = (f"{_fmt(*vert)} (the format's convention: neither the markers (pelvis above the "
                                  "feet) nor loaded force plates show the vertical; override with --vertical-axis, "
                                  "Python: vertical_axis=)")
    horizontal = [i for i in range(3) if i != vert[0]]
    guessed = vertical_axis is None and detected is None
    problem = (_marker_problem(markers, vert, aliases, guessed=guessed) if markers is not None and markers.positions
               else None)
    problem = problem or _force_problem(plates, vert, markers_up=body is not None and body[0] == vert)
    if problem is not None:
        found, remedy = problem
        if vertical_axis is not None and detected is not None and detected != vert:
            sign = "-" if detected[1] < 0 else ("+" if detected[0] == vert[0] else "")  # "+y" against a given "-y"
            up = sign + _NAMES[detected[0]]
            remedy = f"{_NAMES[detected[0]].upper()} looks vertical: {why} — pass {fix('vertical_axis', up)}"
        elif conflict:
            remedy = conflict
        raise UnitsError(f"{path}: {found}; {remedy}")
    pelvis = _pelvis(markers, aliases) if markers is not None else []

    fwd: tuple[int, float] | None = None
    evidence = ""
    walking_markers: bool | None = None
    speed = np.nan
    if forward is not None:
        fwd = parse_axis(forward, what="forward")
        if fwd[0] == vert[0]:
            raise InvalidParameterError(f"--forward {forward} (Python: forward={forward!r}) is the vertical axis "
                                        f"{_fmt(*vert)}; give a horizontal axis")
        evidence = "given by forward= argument"
    if markers is not None and markers.positions:
        prog = _progression(markers, pelvis, horizontal)
        if prog is not None:
            v, what = prog
            speed = float(np.linalg.norm(v))
            if speed >= OVERGROUND_MIN_SPEED_M_S:
                walking_markers = True
                if fwd is None:
                    fwd, angle = _snap(v, horizontal)
                    evidence = f"{what} progression {speed:.2f} m/s towards {_fmt(*fwd)} (heading {angle:.0f}° off)"
            else:
                feet = _feet_velocity(markers, vert[0], horizontal, aliases)
                if feet is not None and np.linalg.norm(feet[0]) >= _FEET_MIN_SPEED_M_S:
                    walking_markers = True
                    if fwd is None:
                        fwd, angle = _snap(-feet[0], horizontal)
                        evidence = (
                            f"{what} progression only {speed:.2f} m/s; the feet ({', '.join(feet[1][:4])}) move "
                            f"{np.linalg.norm(feet[0]):.2f} m/s backward in stance → forward {_fmt(*fwd)}"
                        )
                else:
                    walking_markers = False
    if fwd is None:
        grf = _grf_direction(plates, vert, horizontal)
        if grf is not None:
            fwd, evidence = grf
    if fwd is None:
        fwd = (horizontal[0], 1.0)
        evidence = (
            f"ASSUMED {_fmt(*fwd)}: the data show no walking direction (no progression, no moving feet, no usable "
            "stance in the forces); set it with --forward, e.g. --forward -z (Python: forward='-z')"
        )
    R = rotation(vert, fwd)
    notes["source_axes"] = f"vertical {_fmt(*vert)}, forward {_fmt(*fwd)}"
    notes["lab_transform"] = _describe(R) + " (source axes; right-handed)"
    notes["forward"] = evidence

    if treadmill is not None:
        pass
    elif walking_markers is not None:
        if walking_markers and speed < OVERGROUND_MIN_SPEED_M_S:
            treadmill = True
            notes["treadmill"] = f"treadmill: pelvis progression {speed:.2f} m/s < 0.3 m/s while the feet move"
        elif walking_markers:
            treadmill = False
            notes["treadmill"] = f"overground: pelvis progression {speed:.2f} m/s ≥ 0.3 m/s"
        else:
            notes["treadmill"] = f"unknown: no walking in the markers (progression {speed:.2f} m/s, feet still)"
    elif plates:
        counts = [len(_stances(p, *vert)) for p in plates]
        if max(counts, default=0) >= 4:
            treadmill = True
            notes["treadmill"] = f"treadmill: {max(counts)} stances on one plate/belt (overground plates take 1–2)"
        else:
            notes["treadmill"] = "unknown: forces only, too few stances per plate to tell"

    lab_markers = None
    right_on_left = markers is not None and _right_markers_on_left(
        {n: _apply(R, p) for n, p in markers.positions.items()}, aliases)
    if (right_on_left if mirror is None else mirror):
        R = np.diag([1.0, -1.0, 1.0]) @ R
        notes["lab_transform"] = _describe(R) + (
            " (source axes; MIRRORED by --mirror / mirror=True)" if mirror else
            " (source axes; MIRRORED: read as right-handed, the right-side markers lay left of the left-side ones — "
            "a left-handed source frame or swapped R/L labels — so the lateral axis is mirrored to put the right "
            "side at y < 0; --no-mirror, Python: mirror=False, keeps it)")
    elif mirror is False and right_on_left:
        notes["lab_transform"] += (" — not mirrored, by --no-mirror / mirror=False, although the right-side markers "
                                   "lie left of the left-side ones")
    if markers is not None:
        pos = {n: _apply(R, p) for n, p in markers.positions.items()}
        lab_markers = Markers(time=markers.time, positions=pos, rate_hz=markers.rate_hz)
    lab_plates = []
    for p in plates:
        force = _apply(R, p.force)
        cop = _apply(R, p.cop)
        with np.errstate(invalid="ignore"):
            cop[~(force[:, 2] >= COP_MIN_FORCE_N)] = np.nan
        free = None if p.moment is None else _apply(R, p.moment)[:, 2] * np.linalg.det(R)  # a pseudovector
        lab_plates.append(ForcePlate(p.name, p.time, force, cop, p.rate_hz, free, p.foot))  # type: ignore[arg-type]
    return lab_markers, tuple(lab_plates), treadmill, notes
