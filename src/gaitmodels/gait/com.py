"""Centre of mass (CoM) and treadmill belt speed.

Two CoM methods (the user chooses; ``"pelvis"`` is the default where pelvis markers exist, as in Kelly & Wensing
2024 and the authors' code, SPEC_NOTES §5; ``"grf"`` otherwise):

* ``"pelvis"`` — centroid of the pelvis markers RASI, LASI, RPSI, LPSI. Documented substitute: where the PSIS markers
  are absent a sacral marker SACR stands for their midpoint, i.e. CoM = (RASI + LASI + 2·SACR)/4. Gaps up to
  ``max_gap_s`` are bridged by a cubic spline; longer gaps are refused (never silently bridged).
* ``"grf"`` — double integration of the ground reaction force, cycle by cycle:
  ``a = ΣF/m − g``; over one whole cycle the mean acceleration is removed (it is zero for periodic walking; what is
  left is mass or calibration error, reported), the velocity constant makes the mean vertical velocity zero and the
  mean fore-aft velocity equal the walking speed in the frame chosen (belt speed on a treadmill, belt frame), and the
  position constants put x = 0 at the cycle start and the mean height at the reference height given.

Belt speed, when the treadmill's is not recorded: from foot markers in mid single support (the stance foot moves
with the belt) or, without markers, from the centre-of-pressure velocity in single support (biased: the COP also
rolls forward along the foot, so it underestimates the belt speed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from gaitmodels.constants import G
from gaitmodels.errors import InsufficientDataError, MissingDataError
from gaitmodels.trial import Markers

PELVIS_MARKERS = ("RASI", "LASI", "RPSI", "LPSI")


@dataclass(frozen=True)
class PelvisCentroid:
    """CoM estimate from pelvis markers.

    Attributes
    ----------
    time : (n,) array, s
    position : (n, 3) array, m (NaN where a gap could not be bridged at the edges of the record)
    markers_used : tuple of str
        Names in the source file, in the order RASI, LASI, then RPSI, LPSI or SACR.
    filled_frames : int
        Frames filled by the spline across all markers.
    method : str
        ``"4 markers"`` or ``"ASIS + sacrum substitute"``.
    long_gaps : tuple of Gap
        The gaps longer than ``max_gap_s``, left NaN in ``position``.
    """

    time: np.ndarray
    position: np.ndarray
    markers_used: tuple[str, ...]
    filled_frames: int
    method: str
    long_gaps: tuple[Gap, ...] = ()


@dataclass(frozen=True)
class Gap:
    """An interior run of missing frames of one marker: from the last frame seen before it to the first seen after
    (``duration_s`` is the time a spline has to span)."""

    marker: str
    start_s: float
    end_s: float
    frames: int

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def describe(self) -> str:
        return f"{self.marker} {self.duration_s:.3f} s from t = {self.start_s:.3f} s"


def interior_gaps(time: np.ndarray, xyz: np.ndarray, marker: str = "marker") -> list[Gap]:
    """The interior gaps of ``xyz`` (n, 3) (a frame is missing when any coordinate is NaN); leading and trailing
    runs are not gaps (nothing to interpolate between)."""
    t = np.asarray(time, dtype=float)
    ok = np.all(np.isfinite(xyz), axis=1)
    if not ok.any():
        return []
    first, last = np.flatnonzero(ok)[[0, -1]]
    inner = ~ok
    inner[:first] = False
    inner[last + 1:] = False
    d = np.diff(np.concatenate(([0], inner.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [Gap(marker, float(t[a - 1]), float(t[b]), int(b - a)) for a, b in zip(starts, ends)]


def fill_gaps(
    time: np.ndarray, xyz: np.ndarray, max_gap_s: float, *, label: str = "marker", longer: str = "refuse"
) -> tuple[np.ndarray, int]:
    """Bridge interior NaN gaps of at most ``max_gap_s`` with a cubic spline (through every frame seen).

    Leading and trailing gaps stay NaN (nothing to interpolate between). ``longer``: ``"refuse"`` raises on a
    longer interior gap, ``"keep"`` leaves it NaN (for the caller to judge where it matters).

    Returns
    -------
    filled : (n, 3) array
    n_filled : int
        Number of frames filled.

    Raises
    ------
    InsufficientDataError
        An all-NaN marker, or (``longer="refuse"``) an interior gap longer than ``max_gap_s``.
    """
    t = np.asarray(time, dtype=float)
    xyz = np.asarray(xyz, dtype=float)
    ok = np.all(np.isfinite(xyz), axis=1)
    if ok.sum() < 4:
        raise InsufficientDataError(
            f"{label} has {int(ok.sum())} valid frames of {len(t)} (all or nearly all NaN); "
            "check the marker name; or use another CoM method (--com grf)"
        )
    gaps = interior_gaps(t, xyz, label)
    if not gaps:
        return xyz.copy(), 0
    worst = max(gaps, key=lambda g: g.duration_s)
    if longer == "refuse" and worst.duration_s > max_gap_s:
        raise InsufficientDataError(
            f"{label} has a gap of {worst.duration_s:.3f} s from t = {worst.start_s:.3f} s "
            f"(longest bridgeable: {max_gap_s} s). If you accept a spline over that span, raise the limit: --max-gap "
            f"{_above(worst.duration_s)} (Python: max_gap_s=...); or use another CoM method (--com grf)"
        )
    fill = np.zeros(len(t), dtype=bool)
    for g in gaps:
        if g.duration_s <= max_gap_s:
            fill |= (t > g.start_s) & (t < g.end_s)
    out = xyz.copy()
    if fill.any():
        out[fill] = CubicSpline(t[ok], xyz[ok], axis=0)(t[fill])
    return out, int(fill.sum())


def _above(seconds: float) -> str:
    """A ``--max-gap`` value just above a gap of ``seconds`` (rounded up to 10 ms)."""
    return f"{np.ceil(seconds * 100 + 1e-6) / 100:.2f}"


@dataclass(frozen=True)
class BridgedMarkers:
    """Markers with every interior gap of at most ``max_gap_s`` bridged by a cubic spline (:func:`bridge_gaps`).

    Attributes
    ----------
    markers : Markers
        The positions; a longer gap stays NaN.
    max_gap_s : float
    bridged : tuple of Gap
        The gaps filled (each marker's, in time order).
    longer : tuple of Gap
        The interior gaps left NaN (longer than ``max_gap_s``).
    """

    markers: Markers
    max_gap_s: float
    bridged: tuple[Gap, ...]
    longer: tuple[Gap, ...]


def bridge_gaps(markers: Markers, max_gap_s: float) -> BridgedMarkers:
    """Every marker's interior gaps of at most ``max_gap_s`` [s] bridged by a cubic spline; longer gaps (and the
    markers seen in fewer than 4 frames) left as they are. Where a gap matters is the caller's to judge."""
    if not (np.isfinite(max_gap_s) and max_gap_s >= 0):
        from gaitmodels.errors import InvalidParameterError

        raise InvalidParameterError(f"the longest marker gap to interpolate (--max-gap) must be ≥ 0 s, got "
                                    f"{max_gap_s!r}")
    pos, bridged, longer = {}, [], []
    for name, p in markers.positions.items():
        gaps = interior_gaps(markers.time, p, name)
        short = [g for g in gaps if g.duration_s <= max_gap_s]
        longer += [g for g in gaps if g.duration_s > max_gap_s]
        if short and np.isfinite(p).all(axis=1).sum() >= 4:
            pos[name] = fill_gaps(markers.time, p, max_gap_s, label=name, longer="keep")[0]
            bridged += short
        else:
            pos[name] = p
    return BridgedMarkers(Markers(markers.time, pos, markers.rate_hz), float(max_gap_s), tuple(bridged),
                          tuple(longer))


def pelvis_centroid(markers: Markers, *, max_gap_s: float = 0.1, aliases=None, label: str = "") -> PelvisCentroid:
    """CoM as the centroid of the pelvis markers (Kelly & Wensing 2024 §2.2; SPEC_NOTES §3.3 item 5).

    Gaps up to ``max_gap_s`` are bridged (:func:`fill_gaps`); the centroid is NaN over a longer one (listed in
    ``long_gaps``; the caller judges whether it falls where the centroid is used).

    Raises
    ------
    MissingDataError
        Neither both ASIS with both PSIS nor both ASIS with a sacral marker are present.
    InsufficientDataError
        A pelvis marker seen in fewer than 4 frames.
    """
    from gaitmodels.markers import find_marker

    names = {c: find_marker(markers, c, aliases) for c in (*PELVIS_MARKERS, "SACR")}
    if names["RASI"] and names["LASI"] and names["RPSI"] and names["LPSI"]:
        use, weights, method = [names[c] for c in PELVIS_MARKERS], [1, 1, 1, 1], "4 markers"
    elif names["RASI"] and names["LASI"] and names["SACR"]:
        use, weights, method = [names["RASI"], names["LASI"], names["SACR"]], [1, 1, 2], "ASIS + sacrum substitute"
    else:
        missing = [c for c in (*PELVIS_MARKERS, "SACR") if not names[c]]
        raise MissingDataError(
            f"{label or 'trial'}: the pelvis-marker CoM needs RASI, LASI and RPSI+LPSI (or a sacral marker); "
            f"not found: {', '.join(missing)}. Markers present: {', '.join(markers.names)}. Map your names with --alias "
            "RASI=NAME --alias LASI=NAME --alias RPSI=NAME --alias LPSI=NAME (or SACR=NAME; Python: aliases=); or "
            "use the GRF CoM (--com grf)"
        )
    filled, n_filled, long_gaps = [], 0, []
    for name in use:
        arr, n = fill_gaps(markers.time, markers.positions[name], max_gap_s, label=f"{label} marker {name}".strip(),
                           longer="keep")
        filled.append(arr)
        n_filled += n
        long_gaps += [g for g in interior_gaps(markers.time, arr, name)]
    w = np.asarray(weights, dtype=float)
    pos = np.tensordot(w / w.sum(), np.stack(filled), axes=1)
    return PelvisCentroid(markers.time, pos, tuple(use), n_filled, method, tuple(long_gaps))


@dataclass(frozen=True)
class GrfCom:
    """CoM of one gait cycle from double integration of the GRF.

    Attributes
    ----------
    time : (n,) array, s, from the cycle start
    position, velocity : (n, 3) arrays, m and m/s (x forward in the chosen frame, z up)
    mean_acceleration_removed : (3,) array, m/s²
        What the periodicity assumption removed; |z| above ~0.1 m/s² means the mass or plate calibration is off.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    mean_acceleration_removed: np.ndarray


def com_from_grf(
    time: np.ndarray,
    total_force: np.ndarray,
    mass_kg: float,
    *,
    mean_forward_speed_m_s: float,
    mean_height_m: float,
) -> GrfCom:
    """CoM over one whole gait cycle from the summed GRF (double integration with periodic constants).

    Parameters
    ----------
    time : (n,) array, s, covering one gait cycle (heel strike to heel strike)
    total_force : (n, 3) array, N, sum over all plates/belts, lab frame
    mass_kg : float
    mean_forward_speed_m_s : float
        Mean fore-aft CoM velocity in the output frame: the belt speed for a treadmill trial in the belt frame
        (Kelly & Wensing's x_hum = x_lab + v_belt·t), 0 for the treadmill lab frame, the walking speed overground.
    mean_height_m : float
        Mean CoM height over the cycle (integration constant; e.g. the mean pelvis-marker height, or a documented
        anthropometric value).
    """
    from scipy.integrate import cumulative_trapezoid

    t = np.asarray(time, dtype=float) - time[0]
    acc = np.asarray(total_force, dtype=float) / mass_kg - np.array([0.0, 0.0, G])
    period = t[-1]
    mean_acc = np.trapezoid(acc, t, axis=0) / period
    acc = acc - mean_acc
    vel = cumulative_trapezoid(acc, t, axis=0, initial=0.0)
    vel += np.array([mean_forward_speed_m_s, 0.0, 0.0]) - np.trapezoid(vel, t, axis=0) / period
    pos = cumulative_trapezoid(vel, t, axis=0, initial=0.0)
    mean_z = np.trapezoid(pos[:, 2], t) / period
    pos[:, 2] += mean_height_m - mean_z
    pos[:, 1] -= np.trapezoid(pos[:, 1], t) / period
    return GrfCom(t, pos, vel, mean_acc)


def belt_speed_from_markers(
    time: np.ndarray, foot_x_m: np.ndarray, single_support: list[tuple[float, float]]
) -> float:
    """Belt speed [m/s] as minus the median fore-aft velocity of the stance foot in mid single support.

    Parameters
    ----------
    time : (n,) array, s
    foot_x_m : (n,) array, m: fore-aft position of a marker on the stance foot (heel or toe)
    single_support : list of (start_s, end_s)
        Single-support intervals during which this foot is the stance foot; the middle half of each is used.
    """
    t = np.asarray(time, dtype=float)
    v = np.gradient(np.asarray(foot_x_m, dtype=float), t)
    sel = np.zeros(len(t), dtype=bool)
    for a, b in single_support:
        q = (b - a) / 4
        sel |= (t >= a + q) & (t <= b - q)
    sel &= np.isfinite(v)
    if sel.sum() < 3:
        raise InsufficientDataError("belt speed from markers: fewer than 3 foot-marker frames in mid single support")
    return float(-np.median(v[sel]))


def belt_speed_from_cop(time: np.ndarray, cop_x_m: np.ndarray, single_support: list[tuple[float, float]]) -> float:
    """Belt speed [m/s] from the centre-of-pressure velocity in the middle half of single support.

    A poorer estimate than :func:`belt_speed_from_markers`: the COP also rolls forward along the foot during stance,
    so this underestimates the belt speed (bias measured on ``opensim_gait2354``; see the tests).
    """
    return belt_speed_from_markers(time, cop_x_m, single_support)


def require_mass(mass_kg: float | None, label: str) -> float:
    """The subject's mass, or a MissingDataError saying how to give it."""
    if mass_kg is None:
        raise MissingDataError(
            f"{label}: body mass is needed (1% body-weight contact threshold, GRF integration) but is unknown; "
            "pass --mass KG or a subjects table (--subjects CSV)"
        )
    if not (np.isfinite(mass_kg) and mass_kg > 0):
        from gaitmodels.errors import InvalidParameterError

        raise InvalidParameterError(f"{label}: body mass must be a positive number of kg, got {mass_kg!r}")
    return float(mass_kg)
