"""From a :class:`~gaitmodels.trial.Trial` to per-foot forces, gait events, gait cycles and steady-state windows.

* **Footfalls.** Every plate or belt is searched for stances (:func:`gaitmodels.gait.events.detect_stances`). A
  stance is given to a foot by, in this order: the foot the source states for the plate (per-foot files); the
  foot of the marker-based footfall (heel strike, toe-off) that matches it in time; the lateral position of the
  centre of pressure (left of the walking line = left foot). Feet are called ``"right"``/``"left"``.
* **Per-foot force.** The sum, over the plates, of each plate's force (minus its unloaded baseline) inside that
  foot's stances; zero outside them. So a foot's force is assembled across several overground plates.
* **Kinematic fallback.** With no plates, touchdowns come from heel markers (lowest point after swing) and liftoffs
  from toe markers (last frame on the floor before the toe rises).
* **Cycles.** Heel strike to heel strike of the lead foot (default: the foot with more complete cycles, right on a
  tie), with the four phases of Kelly & Wensing 2024 (SPEC_NOTES §3.3 item 6): DS1 = TD_A→LO_B, SS1 = LO_B→TD_B,
  DS2 = TD_B→LO_A, SS2 = LO_A→TD_A'.
* **Straight passes.** On an overground trial with markers, only cycles inside one straight pass
  (:mod:`gaitmodels.gait.passes`: walking ≥ 0.3 m/s at a steady heading) are kept; cycles that reach into standing
  or a turn are left out and counted. Fore-aft is then the pass's heading (a pass back is not a negative speed).
* **Steady-state windows.** Consecutive cycles whose stride time stays within ``rel_tol`` of the running window
  median form a window; windows with fewer than ``min_cycles`` cycles (speed transitions) are dropped. Windows are
  found within each pass, so none spans a turn or standing.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from gaitmodels._repr import short_repr
from gaitmodels.constants import G
from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError, RunningError
from gaitmodels.gait.events import EventOptions, Stances, detect_stances, floor_contacts
from gaitmodels.gait.gait_type import GaitType, classify_gait
from gaitmodels.gait.passes import Pass, detect_passes, heading_per_frame
from gaitmodels.gait.plausibility import PartialStance, partial_stances
from gaitmodels.trial import ForcePlate, Markers, Trial

FEET = ("right", "left")
PHASES = ("DS1", "SS1", "DS2", "SS2")
KINEMATIC_TOUCHDOWN_BIAS_S = (0.009, 0.002, 0.020)
"""Expected bias of the kinematic heel strike [s]: median, smallest and largest of kinematic − force (1% BW)
touchdown over the 16 plate stances of the shared recordings with heel markers (bmc_walk, addbio_subject4,
opensim_gait2354, c3d_gait; docs/methods.md, measured by tests/test_other_labs.py)."""
KINEMATIC_BIAS_NOTE = (
    "heel-strike touchdowns from heel markers come later than a force plate's: expected bias "
    f"+{1000 * KINEMATIC_TOUCHDOWN_BIAS_S[0]:.0f} ms (median; +{1000 * KINEMATIC_TOUCHDOWN_BIAS_S[1]:.0f}…"
    f"+{1000 * KINEMATIC_TOUCHDOWN_BIAS_S[2]:.0f} ms on the recordings with plates; a heel marker that sinks slowly "
    "after contact can be later)"
)


@dataclass(frozen=True)
class Footfall:
    """One stance of one foot: interpolated touchdown/liftoff [s] (NaN = outside the record) and its source."""

    foot: str
    touchdown_s: float
    liftoff_s: float
    source: str


@dataclass(frozen=True)
class FootForces:
    """Ground reaction force per foot on the force time base.

    Attributes
    ----------
    time : (n,) array, s
    force : Mapping foot → (n, 3) array, N, lab frame; zero outside the foot's stances
    cop : Mapping foot → (n, 3) array, m; NaN outside stances
    complete : Mapping foot → (n,) bool: True where the foot's force is known (on a plate, or known to be in swing);
        False inside stances that were not on any plate.
    """

    time: np.ndarray
    force: dict[str, np.ndarray]
    cop: dict[str, np.ndarray]
    complete: dict[str, np.ndarray]

    @property
    def total(self) -> np.ndarray:
        return sum(self.force.values())


@dataclass(frozen=True)
class GaitCycle:
    """One gait cycle: events [s] TD_A, LO_B, TD_B, LO_A, TD_A' of lead foot A and the other foot B."""

    events_s: np.ndarray

    @property
    def start_s(self) -> float:
        return float(self.events_s[0])

    @property
    def end_s(self) -> float:
        return float(self.events_s[-1])

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    @property
    def phase_durations_s(self) -> np.ndarray:
        """DS1, SS1, DS2, SS2 [s]."""
        return np.diff(self.events_s)


def sample_sd(values: np.ndarray, axis: int | None = None) -> Any:
    """Sample standard deviation (ddof = 1), NaN with fewer than two values: one cycle has no spread to report, and
    0 would claim a perfectly repeatable gait."""
    values = np.asarray(values, float)
    if (values.size if axis is None else values.shape[axis]) > 1:
        return float(values.std(ddof=1)) if axis is None else values.std(axis=axis, ddof=1)
    return float("nan") if axis is None else np.full(np.delete(values.shape, axis), np.nan)


@dataclass(frozen=True)
class SteadyWindow:
    """A run of consecutive cycles at near-constant stride time."""

    start_s: float
    end_s: float
    cycle_indices: tuple[int, ...]
    mean_stride_s: float
    sd_stride_s: float
    pass_index: int | None = None
    """Index into :attr:`GaitEvents.passes` of the straight pass holding the window (None: no passes, e.g. a
    treadmill)."""

    @property
    def n_cycles(self) -> int:
        return len(self.cycle_indices)

    def to_dict(self) -> dict[str, float | int | None]:
        return {
            "start_s": self.start_s,
            "end_s": self.end_s,
            "cycles": self.n_cycles,
            "mean_stride_time_s": self.mean_stride_s,
            "sd_stride_time_s": None if np.isnan(self.sd_stride_s) else self.sd_stride_s,  # None: one cycle
            "pass": self.pass_index,
        }


@dataclass(frozen=True)
class GaitEvents:
    """Everything event detection found in one trial."""

    __repr__ = short_repr

    lead_foot: str
    footfalls: tuple[Footfall, ...]
    cycles: tuple[GaitCycle, ...]
    windows: tuple[SteadyWindow, ...]
    foot_forces: FootForces | None
    body_weight_n: float | None
    plate_stances: dict[str, Stances] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    kinematic_footfalls: tuple[Footfall, ...] = ()
    """The marker-based footfalls (heel marker's lowest point after swing, :func:`kinematic_footfalls`), found
    whenever both heel markers are present, also on a trial with plates (the roll factor's heel strikes)."""
    passes: tuple[Pass, ...] = ()
    """The straight passes of an overground trial (:func:`~gaitmodels.gait.passes.detect_passes`); the cycles all
    lie inside one of them. Empty on a treadmill or without markers (then the cycles are not restricted)."""
    gait: GaitType | None = None
    """Walking, with the evidence (:func:`~gaitmodels.gait.gait_type.classify_gait`; a running trial raises)."""
    partial_stances: tuple[PartialStance, ...] = ()
    """Plate stances the foot partly left (:func:`~gaitmodels.gait.plausibility.partial_stances`): their force is
    marked unknown in :attr:`foot_forces` (``complete`` False), so the force-based models leave them out."""

    def direction(self, window: SteadyWindow) -> np.ndarray:
        """Unit fore-aft vector (x, y) of a window: its pass's axis (:attr:`~gaitmodels.gait.passes.Pass.axis`),
        else lab +x."""
        return np.array([1.0, 0.0]) if window.pass_index is None else self.passes[window.pass_index].axis

    def foot_footfalls(self, foot: str) -> list[Footfall]:
        return [f for f in self.footfalls if f.foot == foot]


# ---------------------------------------------------------------------------------------------------------------
# footfalls and per-foot force


def _stance_cop(plate: ForcePlate, td: float, lo: float) -> np.ndarray:
    """Mean COP over the middle half of a stance (NaN if unknown)."""
    t = plate.time
    a, b = (td if np.isfinite(td) else t[0]), (lo if np.isfinite(lo) else t[-1])
    q = (b - a) / 4
    sel = (t >= a + q) & (t <= b - q)
    cop = plate.cop[sel]
    cop = cop[np.all(np.isfinite(cop), axis=1)]
    return cop.mean(axis=0) if len(cop) else np.full(3, np.nan)


def _assign_foot(plate: ForcePlate, td: float, lo: float, kinematic: list[Footfall]) -> str | None:
    """Foot of one stance: the plate's stated foot, else the foot of the marker-based footfall whose touchdown and
    liftoff match it best (mean |Δt| over the events both know, below 0.15 s); None if neither decides. (The nearest
    heel is not used: at mid-stance the swinging foot passes right beside the stance foot.)"""
    if plate.foot is not None:
        return plate.foot
    best, best_err = None, 0.15
    for k in kinematic:
        diffs = [abs(a - b) for a, b in ((td, k.touchdown_s), (lo, k.liftoff_s)) if np.isfinite(a) and np.isfinite(b)]
        if diffs and np.mean(diffs) < best_err:
            best, best_err = k.foot, float(np.mean(diffs))
    return best


def _kinematic_or_none(markers: Markers | None, passes: tuple[Pass, ...] = ()) -> list[Footfall]:
    """Marker-based footfalls where the markers allow them, else an empty list."""
    if markers is None:
        return []
    try:
        return kinematic_footfalls(markers, passes=passes)
    except (MissingDataError, InsufficientDataError):
        return []


def detect_footfalls(
    trial: Trial,
    body_weight_n: float,
    options: EventOptions | None = None,
    *,
    kinematic: list[Footfall] | None = None,
    passes: tuple[Pass, ...] = (),
) -> tuple[list[Footfall], FootForces, dict[str, Stances], list[str]]:
    """Stances on every plate, assigned to feet, and the per-foot force assembled across plates.

    ``kinematic``: marker-based footfalls used to tell the feet apart (computed from ``trial.markers`` if None).
    ``passes``: the straight passes; with them, a stance no marker footfall matches is the left foot's when its
    centre of pressure lies left of the pelvis (left = vertical × the pass's fore-aft axis), so a pass back is not
    read mirrored.
    """
    notes: list[str] = []
    found: list[tuple[int, float, float, str | None, np.ndarray]] = []
    stances: dict[str, Stances] = {}
    if kinematic is None:
        kinematic = _kinematic_or_none(trial.markers)
    for i, plate in enumerate(trial.plates):
        label = f"{trial.source.name}: {plate.name}"
        try:
            st = detect_stances(plate.time, plate.vertical, body_weight_n, options, label=label)
        except InsufficientDataError:
            notes.append(f"{plate.name}: no stance")
            continue
        stances[plate.name] = st
        notes.extend(f"{plate.name}: {m}" for m in st.flagged)
        for td, lo in zip(st.touchdown_s, st.liftoff_s):
            cop = _stance_cop(plate, td, lo)
            found.append((i, td, lo, _assign_foot(plate, td, lo, kinematic), cop))
    if not found:
        raise InsufficientDataError(
            f"{trial.source}: no stance on any force plate — the vertical force never shows walking "
            f"(threshold {0.01 * body_weight_n:.1f} N = 1% of body weight). Check the mass, the vertical axis, "
            "and that the file holds walking"
        )
    if not any(np.isfinite(td) and np.isfinite(lo) for _, td, lo, _, _ in found):
        raise InsufficientDataError(
            f"{trial.source}: no complete gait cycle — the vertical force never goes from unloaded to loaded and "
            f"back on any plate (standing, or no walking in this signal?)"
        )
    # Unassigned stances: left of the walking line (larger y) is the left foot.
    lateral = np.array([f[4][1] for f in found])
    if any(f[3] is None for f in found):
        if not np.isfinite(lateral).all() or np.ptp(lateral) < 0.02:
            raise MissingDataError(
                f"{trial.source}: cannot tell which foot made each stance (no per-foot plates, no heel markers, "
                "no usable lateral centre of pressure). Give per-foot forces or a markers file with heel markers"
            )
        side = _lateral_of_pelvis(trial, found, passes) if passes else None
        if side is None:
            mid_line = np.median(lateral)
            side = lateral - mid_line
            notes.append("feet assigned from the lateral centre of pressure (left of the walking line = left foot)")
        else:
            notes.append("feet assigned from the lateral centre of pressure (left of the pelvis, facing the pass's "
                         "direction = left foot)")
        found = [(i, td, lo, foot or ("left" if y > 0 else "right"), c) for (i, td, lo, foot, c), y in
                 zip(found, side)]

    time = trial.plates[0].time
    force = {f: np.zeros((len(time), 3)) for f in FEET}
    cop = {f: np.full((len(time), 3), np.nan) for f in FEET}
    footfalls = []
    for i, td, lo, foot, _ in sorted(found, key=lambda f: _event_key(f[1], f[2])):
        plate = trial.plates[i]
        if len(plate.time) != len(time) or not np.allclose(plate.time, time):
            raise InsufficientDataError(f"{trial.source}: force plates on different time bases are not supported")
        a = td if np.isfinite(td) else -np.inf
        b = lo if np.isfinite(lo) else np.inf
        sel = (time >= a) & (time <= b)
        base = stances[plate.name].baseline_n
        force[foot][sel] += plate.force[sel] - np.array([0.0, 0.0, base])
        cop[foot][sel] = plate.cop[sel]
        footfalls.append(Footfall(foot, float(td), float(lo), plate.name))
    complete = {f: np.ones(len(time), dtype=bool) for f in FEET}
    return footfalls, FootForces(time, force, cop, complete), stances, notes


def _lateral_of_pelvis(trial: Trial, found: list, passes: tuple[Pass, ...]) -> np.ndarray | None:
    """Per stance, the COP's distance to the left of the pelvis centroid at mid-stance [m] (left = z × the pass's
    fore-aft axis); None when the pelvis is not seen at every mid-stance."""
    from gaitmodels.gait.passes import _pelvis_xy

    m = trial.markers
    pelvis = _pelvis_xy(m) if m is not None else None
    if pelvis is None:
        return None
    mids = np.array([np.nanmean([np.nan_to_num(td, nan=lo), np.nan_to_num(lo, nan=td)]) for _, td, lo, _, _ in found])
    ok = np.isfinite(pelvis).all(axis=1)
    if ok.sum() < 2 or not np.isfinite(mids).all():
        return None
    at = np.column_stack([np.interp(mids, m.time[ok], pelvis[ok, k], left=np.nan, right=np.nan) for k in (0, 1)])
    u = heading_per_frame(mids, passes)
    left = np.column_stack([-u[:, 1], u[:, 0]])
    side = np.sum((np.array([f[4][:2] for f in found]) - at) * left, axis=1)
    return side if np.isfinite(side).all() else None


def kinematic_footfalls(markers: Markers, *, where: str = "", passes: tuple[Pass, ...] = ()) -> list[Footfall]:
    """Footfalls from markers alone.

    Touchdown: the heel marker reaches its lowest point after swing (:func:`~gaitmodels.gait.events.floor_contacts`;
    Xiang et al. 2023). Liftoff: the toe marker is farthest behind the pelvis (minimum of (p_toe − p_pelvis)·u
    along the fore-aft axis u of the nearest pass, lab +x without ``passes``; Zeni, Richards & Higginson 2008), which
    holds overground and on a treadmill; without pelvis markers, the last frame
    of the toe marker on the floor before it rises (later than the force-based toe-off by up to ~0.1 s). Without a
    toe marker the midpoint of the 1st and 5th metatarsal heads stands in
    (:func:`~gaitmodels.markers.toe_markers`).
    """
    from scipy.signal import find_peaks

    from gaitmodels.gait.com import pelvis_centroid
    from gaitmodels.markers import find_marker, mean_position, toe_markers

    t = markers.time
    u = heading_per_frame(t, passes) if passes else None

    def forward(p: np.ndarray) -> np.ndarray:
        return p[:, 0] if u is None else np.sum(p[:, :2] * u, axis=1)

    try:
        pelvis_x = forward(pelvis_centroid(markers).position)
    except (MissingDataError, InsufficientDataError):
        pelvis_x = None
    out = []
    for foot, side in (("right", "R"), ("left", "L")):
        hname, toe = find_marker(markers, side + "HEE"), toe_markers(markers, side)
        if hname is None:
            raise MissingDataError(
                f"{where + ': ' if where else ''}kinematic gait events (there is no force) need heel markers (RHEE "
                f"and LHEE or an alias); markers present: {', '.join(markers.names)}. Map your names with --alias "
                "RHEE=NAME --alias LHEE=NAME (Python: gaitmodels.markers.with_canonical_names), or give the forces "
                "file"
            )
        tds, _ = floor_contacts(t, markers.positions[hname][:, 2])
        los = np.array([])
        if toe:
            toe_pos = mean_position(markers, toe)
            if pelvis_x is not None:
                rel = forward(toe_pos) - pelvis_x
                ok = np.isfinite(rel)
                rel = np.interp(t, t[ok], rel[ok]) if ok.sum() > 5 else rel
                idx, _ = find_peaks(-rel, prominence=0.1, distance=max(1, int(0.4 * markers.rate_hz)))
                los = t[idx]
            else:
                los = floor_contacts(t, toe_pos[:, 2])[1]
        for k, td in enumerate(tds):
            nxt = tds[k + 1] if k + 1 < len(tds) else np.inf
            after = los[(los > td) & (los < nxt)]
            out.append(Footfall(foot, float(td), float(after[0]) if len(after) else np.nan, "kinematic"))
        first_lo = los[los < (tds[0] if len(tds) else np.inf)]
        if len(first_lo):  # a stance under way at the start of the record
            out.append(Footfall(foot, np.nan, float(first_lo[-1]), "kinematic"))
    return sorted(out, key=_footfall_key)


def _event_key(touchdown_s: float, liftoff_s: float) -> float:
    """Sort key of a stance: its touchdown, or (under way at the record start) well before its liftoff."""
    return touchdown_s if np.isfinite(touchdown_s) else liftoff_s - 10.0


def _footfall_key(f: Footfall) -> float:
    return _event_key(f.touchdown_s, f.liftoff_s)


def _add_off_plate_footfalls(
    kin: list[Footfall], footfalls: list[Footfall], forces: FootForces, notes: list[str]
) -> list[Footfall]:
    """Add kinematic footfalls for stances that no plate saw (overground trials); mark their force incomplete."""
    added = []
    for k in kin:
        a = k.touchdown_s if np.isfinite(k.touchdown_s) else -np.inf
        b = k.liftoff_s if np.isfinite(k.liftoff_s) else np.inf
        overlaps = any(
            f.foot == k.foot
            and a <= (f.liftoff_s if np.isfinite(f.liftoff_s) else np.inf)
            and (f.touchdown_s if np.isfinite(f.touchdown_s) else -np.inf) <= b
            for f in footfalls
        )
        if not overlaps:
            added.append(k)
            forces.complete[k.foot][(forces.time >= a) & (forces.time <= b)] = False
    if added:
        notes.append(f"{len(added)} stance(s) off the force plates: events from heel/toe markers, force unknown")
    return sorted(footfalls + added, key=_footfall_key)


# ---------------------------------------------------------------------------------------------------------------
# cycles and windows


def build_cycles(footfalls: list[Footfall], lead_foot: str) -> list[GaitCycle]:
    """Gait cycles of ``lead_foot`` with all five events known and in order (TD_A, LO_B, TD_B, LO_A, TD_A')."""
    other = "left" if lead_foot == "right" else "right"
    a = [f for f in footfalls if f.foot == lead_foot and np.isfinite(f.touchdown_s)]
    b = [f for f in footfalls if f.foot == other]
    cycles = []
    for f0, f1 in zip(a[:-1], a[1:]):
        t0, t1 = f0.touchdown_s, f1.touchdown_s
        lo_a = f0.liftoff_s
        # the other foot's stance under way at TD_A (its liftoff ends DS1) and the one it starts inside the cycle
        lo_b = [g.liftoff_s for g in b if g.touchdown_s < t0 < g.liftoff_s or (np.isnan(g.touchdown_s) and
                                                                              t0 < g.liftoff_s < lo_a)]
        td_b = [g.touchdown_s for g in b if t0 < g.touchdown_s < t1]
        if len(lo_b) != 1 or len(td_b) != 1 or not np.isfinite(lo_a):
            continue
        ev = np.array([t0, lo_b[0], td_b[0], lo_a, t1])
        if np.all(np.isfinite(ev)) and np.all(np.diff(ev) > 0):
            cycles.append(GaitCycle(ev))
    return cycles


def steady_windows(cycles: list[GaitCycle], *, rel_tol: float = 0.05, min_cycles: int = 12) -> list[SteadyWindow]:
    """Runs of consecutive cycles at near-constant stride time (see module docstring).

    A cycle joins the current window when its duration is within ``rel_tol`` of the window's median stride time
    and it starts where the previous one ended (no missing cycle between); a single cycle outside the tolerance
    between two inside it stays in the window (stride-time scatter of slow walking). Edge cycles more than three
    robust SDs from the window median are then trimmed as part of the speed transition.
    """
    windows: list[SteadyWindow] = []
    run: list[int] = []

    def _trim_edges(idx: list[int]) -> None:
        """Drop edge cycles that are transition, not plateau: > 3 robust SD (1.4826·MAD, at least 1% of the
        median) from the window median."""
        while len(idx) > 2:
            d = np.array([cycles[i].duration_s for i in idx])
            med = np.median(d)
            tol = max(3 * 1.4826 * np.median(np.abs(d - med)), 0.01 * med)
            if abs(d[0] - med) > tol:
                idx.pop(0)
            elif abs(d[-1] - med) > tol:
                idx.pop()
            else:
                break

    def close() -> None:
        _trim_edges(run)
        if len(run) >= min_cycles:
            d = np.array([cycles[i].duration_s for i in run])
            windows.append(SteadyWindow(cycles[run[0]].start_s, cycles[run[-1]].end_s, tuple(run),
                                        float(d.mean()), sample_sd(d)))

    def fits(i: int, med: float) -> bool:
        return abs(cycles[i].duration_s - med) <= rel_tol * med

    for i, c in enumerate(cycles):
        if run:
            med = float(np.median([cycles[j].duration_s for j in run]))
            contiguous = abs(c.start_s - cycles[run[-1]].end_s) < 1e-9
            # one odd cycle inside a plateau does not end it; two in a row do
            lone_outlier = i + 1 < len(cycles) and fits(i + 1, med) and abs(
                cycles[i + 1].start_s - c.end_s) < 1e-9
            if contiguous and (fits(i, med) or lone_outlier):
                run.append(i)
                continue
            close()
        run = [i]
    if run:
        close()
    return windows


@dataclass(frozen=True)
class CycleOptions:
    """Options of cycle detection and averaging.

    Attributes
    ----------
    events : EventOptions
    min_cycles : int
        Fewest cycles to average (Kelly & Wensing 2024 average at least 12 cycles).
    window_rel_tol : float
        Stride-time tolerance of a steady-state window (fraction of the window median).
    lead_foot : {"right", "left"} or None
        Foot whose heel strikes start the cycles; None = the foot with more complete cycles (right on a tie).
    """

    events: EventOptions = field(default_factory=EventOptions)
    min_cycles: int = 12
    window_rel_tol: float = 0.05
    lead_foot: str | None = None

    def __post_init__(self) -> None:
        if isinstance(self.min_cycles, bool) or int(self.min_cycles) != self.min_cycles or self.min_cycles < 1:
            raise InvalidParameterError(
                f"min_cycles (--min-cycles) must be a whole number ≥ 1, got {self.min_cycles!r}")
        if not 0 < self.window_rel_tol < 1:
            raise InvalidParameterError(f"window_rel_tol must be a fraction in (0, 1), got {self.window_rel_tol!r}")
        if self.lead_foot not in (None, "right", "left"):
            raise InvalidParameterError(f"lead_foot must be 'right', 'left' or None, got {self.lead_foot!r}")


def detect_gait_events(trial: Trial, options: CycleOptions | None = None, *,
                       require_cycle: bool = True) -> GaitEvents:
    """Footfalls, per-foot force, cycles and steady-state windows of one trial.

    With fewer complete cycles than ``min_cycles`` (short overground trials), the single window holds all the
    cycles found and a note says so; the caller decides whether that is enough. Without a complete cycle it raises
    InsufficientDataError, unless ``require_cycle`` is False (the footfalls alone serve, e.g. the roll factor's heel
    strikes): then no cycle and no window, with a note.
    """
    opt = options or CycleOptions()
    notes: list[str] = []
    passes = () if trial.markers is None or trial.treadmill else detect_passes(trial.markers)
    mass = trial.subject.mass_kg
    foot_forces, stances = None, {}
    bw = mass * G if mass else None
    if trial.plates:
        if bw is None:
            est = estimate_mass(trial, opt)
            hint = (f" The force suggests {est[0]:.1f} kg (mean vertical GRF over {est[1]} whole cycle(s) on the "
                    f"plates); pass --mass {est[0]:.1f} to use it." if est else "")
            raise MissingDataError(
                f"{trial.source}: body mass is needed (1% body-weight contact threshold) but is unknown; pass "
                f"--mass KG or a subjects table (--subjects CSV).{hint}"
            )
        kin = _kinematic_or_none(trial.markers, passes)
        footfalls, foot_forces, stances, more = detect_footfalls(trial, bw, opt.events, kinematic=kin,
                                                                 passes=passes)
        notes += more
        footfalls = _add_off_plate_footfalls(kin, footfalls, foot_forces, notes)
        if any(f.source == "kinematic" for f in footfalls):
            notes.append(KINEMATIC_BIAS_NOTE)
        partial = _exclude_partial_stances(trial, footfalls, foot_forces, stances, bw, notes)
    elif trial.markers is not None:
        partial = []
        footfalls = kin = kinematic_footfalls(trial.markers, where=str(trial.source), passes=passes)
        notes += ["no force plates: events from heel (touchdown) and toe (liftoff) markers", KINEMATIC_BIAS_NOTE]
    else:
        raise MissingDataError(f"{trial.source}: neither force plates nor markers — nothing to find gait events in")
    gait = _walking_or_raise(trial, footfalls, passes)

    by_foot = {f: build_cycles(footfalls, f) for f in FEET}
    outside = {f: 0 for f in FEET}
    if passes:  # only cycles inside one straight pass (never across standing or a turn)
        for f in FEET:
            inside = [c for c in by_foot[f] if any(p.contains(c.start_s, c.end_s) for p in passes)]
            outside[f], by_foot[f] = len(by_foot[f]) - len(inside), inside
    lead = opt.lead_foot or max(FEET, key=lambda f: (len(by_foot[f]), f == "right"))
    cycles = by_foot[lead]
    if len(passes) > 1 or outside[lead]:
        notes.append(f"{len(passes)} straight pass(es) (heading and speed of the {_pass_sources(passes)}): "
                     + "; ".join(f"pass {i} {p.describe()}" for i, p in enumerate(passes))
                     + (f"; {outside[lead]} cycle(s) reaching into standing or a turn left out" if outside[lead]
                        else ""))
    if not cycles and not require_cycle:
        notes.append(f"no complete gait cycle in {len(footfalls)} footfalls: footfalls only")
        return GaitEvents(lead, tuple(footfalls), (), (), foot_forces, bw, stances, tuple(notes), tuple(kin),
                          passes, gait, tuple(partial))
    if not cycles:
        where = (f" inside a straight pass ({outside[lead]} reach into standing or a turn; passes: "
                 + "; ".join(p.describe() for p in passes) + ")") if outside[lead] else ""
        raise InsufficientDataError(
            f"{trial.source}: no complete gait cycle{where} (heel strike to heel strike of one foot with both double "
            f"supports inside) — found {len(footfalls)} footfalls. A trial needs at least one full stride with the "
            "other foot's liftoff and touchdown"
        )
    windows = _windows(cycles, passes, opt, notes)
    return GaitEvents(lead, tuple(footfalls), tuple(cycles), tuple(windows), foot_forces, bw, stances, tuple(notes),
                      tuple(kin), passes, gait, tuple(partial))


def _exclude_partial_stances(trial: Trial, footfalls: list[Footfall], forces: FootForces,
                             stances: dict[str, Stances], body_weight_n: float, notes: list[str]
                             ) -> list[PartialStance]:
    """Find the plate stances the foot partly left and mark their force unknown (``complete`` False), noted."""
    found = partial_stances({p.name: p for p in trial.plates}, footfalls,
                            {name: st.baseline_n for name, st in stances.items()}, body_weight_n)
    for s in found:
        end = s.liftoff_s if np.isfinite(s.liftoff_s) else np.inf
        forces.complete[s.foot][(forces.time >= s.touchdown_s) & (forces.time <= end)] = False
        notes.append(s.describe())
    return found


def _walking_or_raise(trial: Trial, footfalls: list[Footfall], passes: tuple[Pass, ...]) -> GaitType:
    """The trial's :class:`~gaitmodels.gait.gait_type.GaitType`; a running trial raises RunningError (every walking
    model gets its events here, so none of them reports numbers for running)."""
    speed = float(np.median([p.speed_m_s for p in passes])) if passes else trial.belt_speed_m_s
    gait = classify_gait(footfalls, speed_m_s=speed)
    if gait.running:
        raise RunningError(
            f"{trial.source}: this is running, not walking — {gait.evidence()}. Walking has double support (both "
            "feet on the ground between the stances); running has flight phases instead, so the walking models "
            "(template fits, the Zhao mass-spring stiffness, the roll factor) do not describe it and give no numbers "
            "for it. Give a walking trial, or crop this one to its walking part (--start/--end; Python: "
            "Trial.cropped(start_s, end_s))", gait)
    return gait


def _pass_sources(passes: tuple[Pass, ...]) -> str:
    return " / ".join(dict.fromkeys(p.source for p in passes)) if passes else "pelvis"


def _windows(cycles: list[GaitCycle], passes: tuple[Pass, ...], opt: CycleOptions,
             notes: list[str]) -> list[SteadyWindow]:
    """Steady windows within each pass (the whole trial without passes); a pass with too few steady cycles gets one
    window of all its cycles (noted)."""
    groups: list[tuple[int | None, list[int]]] = [(None, list(range(len(cycles))))]
    if passes:
        groups = [(k, [i for i, c in enumerate(cycles) if p.contains(c.start_s, c.end_s)])
                  for k, p in enumerate(passes)]
        groups = [(k, idx) for k, idx in groups if idx]
    windows = []
    for k, idx in groups:
        sub = [cycles[i] for i in idx]
        found = steady_windows(sub, rel_tol=opt.window_rel_tol, min_cycles=opt.min_cycles)
        if not found:
            d = np.array([c.duration_s for c in sub])
            found = [SteadyWindow(sub[0].start_s, sub[-1].end_s, tuple(range(len(sub))), float(d.mean()),
                                  sample_sd(d))]
            notes.append(f"fewer than {opt.min_cycles} consecutive steady cycles: one window holds all {len(sub)} "
                         f"cycles" + ("" if k is None else f" of pass {k}"))
        windows += [replace(w, cycle_indices=tuple(idx[j] for j in w.cycle_indices), pass_index=k) for w in found]
    return windows


def mass_from_force(events: GaitEvents) -> tuple[float, int] | None:
    """Body mass [kg] implied by the force: mean total vertical GRF / g over the cycles whose every stance was on a
    plate (momentum balance over a whole cycle of steady walking). Returns (mass, number of cycles) or None. A
    stance the foot partly left (:attr:`GaitEvents.partial_stances`) still counts, as before such stances were
    detected; it makes the estimate low."""
    ff = events.foot_forces
    if ff is None:
        return None
    ok = np.logical_and.reduce([ff.complete[f] for f in FEET])
    for s in events.partial_stances:  # on a plate, only partly: kept here, as before they were detected (a bias
        ok |= (ff.time >= s.touchdown_s) & (ff.time <= (np.inf if np.isnan(s.liftoff_s) else s.liftoff_s))  # low)
    total = ff.total[:, 2]
    means = []
    for c in events.cycles:
        sel = (ff.time >= c.start_s) & (ff.time <= c.end_s)
        if sel.sum() > 2 and ok[sel].all():
            means.append(np.trapezoid(total[sel], ff.time[sel]) / (ff.time[sel][-1] - ff.time[sel][0]))
    return (float(np.mean(means)) / G, len(means)) if means else None


def estimate_mass(trial: Trial, options: CycleOptions | None = None) -> tuple[float, int] | None:
    """Mass estimate for a trial without one: events with a provisional body weight (the 99th percentile of the
    largest plate's vertical force / 1.15, a typical first-peak height), then :func:`mass_from_force`. A running
    trial raises :class:`~gaitmodels.errors.RunningError`."""
    if not trial.plates:
        return None
    peak = max(float(np.nanpercentile(p.vertical, 99)) for p in trial.plates)
    provisional = trial.with_subject(replace(trial.subject, mass_kg=peak / 1.15 / G))
    try:
        return mass_from_force(detect_gait_events(provisional, options))
    except RunningError:  # running is said as such, not as an unknown mass
        raise
    except (InsufficientDataError, MissingDataError):
        return None
