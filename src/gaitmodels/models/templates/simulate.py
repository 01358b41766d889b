"""Forward simulation of the B-SLIP and VPP walking templates through their hybrid gait sequence.

The right-hand side and the per-leg forces are the CasADi functions of :mod:`.dynamics` (Kelly & Wensing 2024,
eqs. 1–7 with the SPEC_NOTES §3.1 corrections), evaluated numerically and integrated with scipy's ``solve_ivp``
(DOP853 by default) with event location; the fit and this check therefore share one definition of the dynamics.

Gait events (SPEC_NOTES §3.3 item 7, the rule of Geyer, Seyfarth & Blickhan 2006; the paper gives none):

- **touchdown** of the swing leg during single support when the hip falls through ``z_h = ℓ0 cos θ_TD``; its foot
  is placed at rest length ahead of the hip, ``p = x_h + ℓ0 sin|θ_TD|``. The leg keeps its stiffness state unless a
  touchdown stiffness is given (SPEC_NOTES §3.3 item 8).
- **liftoff** of a stance leg when its length returns to ℓ0 (its spring force reaches zero).

Phases are named from the legs in stance (legs labelled physically, A and B): DS1 = double support after heel
strike of A (A leading), SS1 = single support on A, DS2 = double support after heel strike of B, SS2 = single
support on B. A simulation stops early, with an honest ``status``, when the stance leg of a single support extends
to ℓ0 before the swing leg lands (``"flight"``), the leading leg of a double support lifts off first
(``"leading_liftoff"``), the hip falls below ℓ0/2 (``"fall"``) or a phase exceeds ``max_phase_s`` (``"timeout"``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import OdeSolution, solve_ivp

from gaitmodels.errors import InsufficientDataError, InvalidParameterError
from gaitmodels.models.templates.dynamics import (
    LEG_OUTPUTS,
    LEGS,
    ModelName,
    PsiConvention,
    Support,
    TemplateParams,
    dynamics_function,
    leg_function,
    state_size,
)

RateSchedule = Callable[[float], Sequence[float] | np.ndarray]
"""A stiffness-rate schedule: time [s] → (k̇_A, k̇_B) [kN/m/s]."""

GAIT_PHASES: tuple[str, ...] = ("DS1", "SS1", "DS2", "SS2")


def phase_name(support: Support, leading: str | None = None) -> str:
    """Name of a phase: DS1/DS2 by the leading leg (A/B) of a double support, SS1/SS2 by the stance leg."""
    if support == "AB":
        return "DS1" if leading == "A" else "DS2"
    return "SS1" if support == "A" else "SS2"


@dataclass(frozen=True)
class PiecewiseRate:
    """Piecewise-constant stiffness rate: ``rates[i]`` (k̇_A, k̇_B) [kN/m/s] on ``[times_s[i], times_s[i+1])``.

    Before the first break the first rate holds, after the last the last; the simulator restarts its integration
    at every break, so the discontinuities are resolved exactly.
    """

    times_s: np.ndarray
    rates_kn_per_m_s: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times_s, dtype=float)
        rates = np.asarray(self.rates_kn_per_m_s, dtype=float).reshape(-1, 2)
        if times.ndim != 1 or len(times) != len(rates) + 1 or np.any(np.diff(times) <= 0):
            raise InvalidParameterError(
                "PiecewiseRate needs increasing times_s (n + 1,) and rates_kn_per_m_s (n, 2), "
                f"got shapes {times.shape} and {rates.shape}"
            )
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "rates_kn_per_m_s", rates)

    @property
    def breakpoints(self) -> np.ndarray:
        return self.times_s

    def __call__(self, t: float) -> np.ndarray:
        i = int(np.clip(np.searchsorted(self.times_s, t, side="right") - 1, 0, len(self.rates_kn_per_m_s) - 1))
        return self.rates_kn_per_m_s[i]


@dataclass(frozen=True)
class GaitEvent:
    """A touchdown or liftoff of leg ``leg`` ("A"/"B") at ``time_s`` with its foot at ``foot_x_m``."""

    time_s: float
    leg: str
    kind: str
    foot_x_m: float


@dataclass(frozen=True)
class PhaseDurations:
    """Durations [s] of the four gait phases from heel strike of leg A (SPEC_NOTES §3.3 item 6)."""

    ds1_s: float
    ss1_s: float
    ds2_s: float
    ss2_s: float

    def as_array(self) -> np.ndarray:
        return np.array([self.ds1_s, self.ss1_s, self.ds2_s, self.ss2_s])

    @property
    def cycle_s(self) -> float:
        return float(self.as_array().sum())

    @property
    def duty_factor(self) -> float:
        """Stance fraction of leg A: (DS1 + SS1 + DS2)/cycle."""
        return (self.ds1_s + self.ss1_s + self.ds2_s) / self.cycle_s


@dataclass(frozen=True)
class Phase:
    """One simulated phase: stance legs, time span, foot positions (NaN for a swing foot) and dense state."""

    name: str
    support: str
    t_start_s: float
    t_end_s: float
    feet: np.ndarray
    solution: OdeSolution = field(repr=False)

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s


@dataclass(frozen=True)
class Trajectory:
    """Sampled states and per-leg quantities; leg arrays are (n, 2) with columns (A, B).

    ``foot_x``, ``leg_length`` and ``leg_angle`` are NaN for a leg in swing, its forces 0. ``phase_index`` points
    into :attr:`Simulation.phases`. On the simulation's own grid each phase boundary appears twice (end of one
    phase, start of the next), so forces that jump there (VPP r_VP switch) keep both one-sided values.
    """

    t: np.ndarray
    state: np.ndarray
    phase_index: np.ndarray
    hip: np.ndarray
    foot_x: np.ndarray
    leg_length: np.ndarray
    leg_angle: np.ndarray
    spring_force: np.ndarray
    hip_torque: np.ndarray
    grf_x: np.ndarray
    grf_z: np.ndarray


@dataclass(frozen=True)
class Simulation:
    """Result of :func:`simulate`.

    Attributes
    ----------
    model, params, psi : the model simulated and its parameters.
    phases : tuple of :class:`Phase`, in order.
    events : tuple of :class:`GaitEvent` (every touchdown and liftoff, in time order).
    trajectory : :class:`Trajectory` sampled ``samples_per_phase`` times in each phase.
    final_state, final_feet : state and foot positions after the last phase's transition (e.g. at the next heel
        strike), ready to continue the simulation.
    status : "completed" or the reason it stopped early ("flight", "leading_liftoff", "fall", "timeout").
    """

    model: str
    params: TemplateParams
    psi: str
    phases: tuple[Phase, ...]
    events: tuple[GaitEvent, ...]
    trajectory: Trajectory
    final_state: np.ndarray
    final_feet: np.ndarray
    status: str
    message: str

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def phase_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.phases)

    @property
    def durations_s(self) -> np.ndarray:
        return np.array([p.duration_s for p in self.phases])

    @property
    def t_start_s(self) -> float:
        return self.phases[0].t_start_s

    @property
    def t_end_s(self) -> float:
        return self.phases[-1].t_end_s

    def phase_durations(self) -> PhaseDurations:
        """Durations of the first complete DS1 → SS1 → DS2 → SS2 sequence."""
        names = self.phase_names
        n_done = len(names) if self.completed else len(names) - 1
        for i in range(n_done - 3):
            if names[i : i + 4] == GAIT_PHASES:
                return PhaseDurations(*(float(d) for d in self.durations_s[i : i + 4]))
        raise InsufficientDataError(
            f"simulation phases {names} (status {self.status!r}) contain no complete DS1→SS1→DS2→SS2 sequence; "
            "start at heel strike of leg A (support 'AB', leading 'A') and simulate at least 4 phases"
        )

    def evaluate(self, t: np.ndarray | Sequence[float] | float) -> Trajectory:
        """States and per-leg forces at any times inside the simulation (a boundary belongs to the later phase)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tol = 1e-12 * max(1.0, abs(self.t_end_s))
        if np.any(t < self.t_start_s - tol) or np.any(t > self.t_end_s + tol):
            raise InvalidParameterError(
                f"times outside the simulated span [{self.t_start_s:.6g}, {self.t_end_s:.6g}] s requested"
            )
        starts = np.array([p.t_start_s for p in self.phases])
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.phases) - 1)
        parts = [
            _sample_phase(self.model, self.params, self.psi, self.phases[i], t[index == i], i)
            for i in np.unique(index)
        ]
        order = np.argsort(np.concatenate([np.flatnonzero(index == i) for i in np.unique(index)]), kind="stable")
        return _concat(parts, order)


def _sample_phase(model: str, params: TemplateParams, psi: str, phase: Phase, t: np.ndarray,
                  index: int) -> Trajectory:
    t = np.clip(t, phase.t_start_s, phase.t_end_s)
    state = np.atleast_2d(phase.solution(t).T).reshape(len(t), -1)
    swing = np.isnan(phase.feet)
    feet = np.where(swing, 0.0, phase.feet)
    out = leg_function(model, phase.support, psi).call([state.T, feet, params.vector(phase.support)])
    legs = {key: np.asarray(value).T.reshape(len(t), 2) for key, value in zip(LEG_OUTPUTS, out)}
    for key in ("leg_length", "leg_angle"):
        legs[key][:, swing] = np.nan
    return Trajectory(
        t=t, state=state, phase_index=np.full(len(t), index), foot_x=np.tile(phase.feet, (len(t), 1)), **legs
    )


def _concat(parts: list[Trajectory], order: np.ndarray | None = None) -> Trajectory:
    fields = Trajectory.__dataclass_fields__
    joined = {name: np.concatenate([getattr(p, name) for p in parts]) for name in fields}
    if order is not None:
        joined = {name: value[order] for name, value in joined.items()}
    return Trajectory(**joined)


def _per_touchdown(value: float | Sequence[float] | None, name: str) -> Callable[[int], float | None]:
    if value is None:
        return lambda i: None
    if np.isscalar(value):
        return lambda i: float(value)  # type: ignore[arg-type]
    values = [float(v) for v in value]  # type: ignore[union-attr]

    def pick(i: int) -> float:
        if i >= len(values):
            raise InvalidParameterError(f"{name} lists {len(values)} values but touchdown {i + 1} needs one more")
        return values[i]

    return pick


class _BufferedFunction:
    """Numeric evaluation of a ``casadi.Function`` through its buffer API (~100× less call overhead than
    ``f(...)``); dense column inputs, outputs returned as fresh dense 1-D arrays (column-major)."""

    def __init__(self, f: Any) -> None:
        self._buffer, self._eval = f.buffer()
        self._args = [np.zeros(f.numel_in(i)) for i in range(f.n_in())]
        self._res = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        self._scatter = []
        for i in range(f.n_out()):
            sp = f.sparsity_out(i)
            rows, cols = sp.get_triplet()
            self._scatter.append((sp.numel(), np.asarray(rows, int) + sp.size1() * np.asarray(cols, int)))
        for i, a in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buffer.set_res(i, memoryview(r))

    def __call__(self, *args: Any) -> list[np.ndarray]:
        for slot, value in zip(self._args, args):
            slot[:] = np.ravel(value)
        self._eval()
        out = []
        for (size, index), res in zip(self._scatter, self._res):
            dense = np.zeros(size)
            dense[index] = res
            out.append(dense)
        return out


def _event(fun: Callable[[float, np.ndarray], float], direction: float) -> Callable[[float, np.ndarray], float]:
    fun.terminal = True  # type: ignore[attr-defined]
    fun.direction = direction  # type: ignore[attr-defined]
    return fun


def simulate(
    model: ModelName,
    state0: Sequence[float] | np.ndarray,
    feet: Sequence[float] | np.ndarray,
    params: TemplateParams,
    *,
    touchdown_angle_rad: float | Sequence[float],
    n_phases: int = 4,
    support: Support = "AB",
    leading: str = "A",
    stiffness_rate: RateSchedule | PiecewiseRate | None = None,
    rate_breakpoints_s: Sequence[float] = (),
    touchdown_stiffness_kn_per_m: float | Sequence[float] | None = None,
    psi: PsiConvention = "theta-phi",
    t0_s: float = 0.0,
    max_phase_s: float = 2.0,
    samples_per_phase: int = 201,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-10,
) -> Simulation:
    """Simulate a template through its gait sequence (DS1 → SS1 → DS2 → SS2 → …) with event detection.

    Parameters
    ----------
    model : {"bslip", "vpp"}
    state0 : (6,) or (8,) initial state (:data:`~.dynamics.STATE_NAMES`; stiffness in kN/m).
    feet : (p_A, p_B) [m]; the entry of a leg in swing is ignored (use NaN).
    params : :class:`~.dynamics.TemplateParams` (mass, ℓ0, Table 1 presets).
    touchdown_angle_rad : θ_TD from the vertical [rad], its sign ignored (the foot always lands ahead); one value
        for every touchdown or one per touchdown in order.
    n_phases : number of phases to simulate (4 = one gait cycle from heel strike of A when ``support="AB"``).
    support, leading : stance legs at ``t0_s`` and, for double support, which one is leading (just touched down).
    stiffness_rate : k̇(t) (k̇_A, k̇_B) [kN/m/s]; None keeps the stiffness constant (zero rate).
    rate_breakpoints_s : times where ``stiffness_rate`` is discontinuous (integration restarts there); taken from a
        :class:`PiecewiseRate` automatically.
    touchdown_stiffness_kn_per_m : stiffness a leg is reset to at each touchdown (scalar or one per touchdown);
        None keeps its stiffness state.
    psi : ψ convention of eq. 5 (VPP); "theta-phi" is the SPEC_NOTES §3.1 correction.
    max_phase_s, samples_per_phase, method, rtol, atol : integration limits and ``solve_ivp`` settings.

    Returns
    -------
    Simulation
    """
    n_state = state_size(model)
    y = np.asarray(state0, dtype=float).copy()
    feet_now = np.asarray(feet, dtype=float).copy()
    if y.shape != (n_state,) or not np.all(np.isfinite(y)):
        raise InvalidParameterError(f"{model} state0 must be {n_state} finite numbers, got {np.asarray(state0)!r}")
    if feet_now.shape != (2,) or n_phases < 1 or samples_per_phase < 2:
        raise InvalidParameterError("feet must be (p_A, p_B), n_phases ≥ 1 and samples_per_phase ≥ 2")
    if support == "AB" and leading not in LEGS:
        raise InvalidParameterError(f"leading leg must be 'A' or 'B', got {leading!r}")
    for i, leg in enumerate(LEGS):
        if leg not in support:
            feet_now[i] = np.nan
        elif not np.isfinite(feet_now[i]):
            raise InvalidParameterError(f"stance leg {leg} needs a finite foot position, got {feet_now[i]!r}")
    legs0 = leg_function(model, support, psi)(y, np.nan_to_num(feet_now), params.vector(support))
    ell0 = params.rest_length_m
    for i, leg in enumerate(LEGS):
        if leg in support and float(legs0[1][i]) > ell0 * (1 + 1e-9):
            raise InvalidParameterError(
                f"stance leg {leg} starts longer than its rest length ({float(legs0[1][i]):.6g} m > ℓ0 = {ell0} m): "
                "a leg cannot pull; move the foot or the CoM"
            )

    breaks = np.asarray(getattr(stiffness_rate, "breakpoints", rate_breakpoints_s), dtype=float)
    angle_at = _per_touchdown(touchdown_angle_rad, "touchdown_angle_rad")
    stiffness_at = _per_touchdown(touchdown_stiffness_kn_per_m, "touchdown_stiffness_kn_per_m")
    k_index = n_state - 2
    zero_rate = np.zeros(2)

    phases: list[Phase] = []
    events: list[GaitEvent] = []
    parts: list[Trajectory] = []
    t, status, message, n_touchdowns = float(t0_s), "completed", "", 0
    lead = leading if support == "AB" else support
    for _ in range(n_phases):
        stance = [i for i, leg in enumerate(LEGS) if leg in support]
        par = params.vector(support)
        feet_eval = np.nan_to_num(feet_now)
        f_dyn = _BufferedFunction(dynamics_function(model, support, psi))
        f_leg = _BufferedFunction(leg_function(model, support, psi))
        theta_td = abs(angle_at(n_touchdowns)) if support != "AB" else 0.0

        def rhs(tt: float, yy: np.ndarray, f_dyn: Any = f_dyn, par: np.ndarray = par,
                fe: np.ndarray = feet_eval) -> Any:
            rate = zero_rate if stiffness_rate is None else np.asarray(stiffness_rate(tt), dtype=float)
            return f_dyn(yy, rate, fe, par)[0]

        def legs_at(yy: np.ndarray, f_leg: Any = f_leg, par: np.ndarray = par, fe: np.ndarray = feet_eval) -> Any:
            return f_leg(yy, fe, par)

        names: list[str] = []
        funs: list[Callable[[float, np.ndarray], float]] = []
        for i in stance:
            names.append(f"liftoff_{LEGS[i]}")
            funs.append(_event(lambda tt, yy, i=i: float(legs_at(yy)[1][i]) - ell0, +1.0))
        if support != "AB":
            z_td = ell0 * np.cos(theta_td)
            names.append("touchdown")
            funs.append(_event(lambda tt, yy, z_td=z_td: float(legs_at(yy)[0][1]) - z_td, -1.0))
        names.append("fall")
        funs.append(_event(lambda tt, yy: float(legs_at(yy)[0][1]) - 0.5 * ell0, -1.0))

        t_start, t_limit = t, t + max_phase_s
        ts: list[np.ndarray] = []
        interpolants: list[Any] = []
        fired: str | None = None
        while fired is None and t < t_limit:
            later = breaks[breaks > t + 1e-12]
            t_stop = min(t_limit, float(later[0])) if len(later) else t_limit
            sol = solve_ivp(rhs, (t, t_stop), y, method=method, events=funs, dense_output=True, rtol=rtol, atol=atol)
            if sol.status < 0:
                raise InvalidParameterError(f"{model} integration failed in phase {support} at t = {t:.6g} s: "
                                            f"{sol.message}")
            ts.append(sol.sol.ts if not ts else sol.sol.ts[1:])
            interpolants.extend(sol.sol.interpolants)
            t, y = float(sol.t[-1]), sol.y[:, -1].copy()
            if sol.status == 1:
                hits = [(te[0], j) for j, te in enumerate(sol.t_events) if len(te)]
                t_hit, j = min(hits)
                fired, t, y = names[j], float(t_hit), np.asarray(sol.y_events[j][0], dtype=float).copy()
        phase = Phase(phase_name(support, lead), support, t_start, t, feet_now.copy(),
                      OdeSolution(np.concatenate(ts), interpolants))
        phases.append(phase)
        parts.append(_sample_phase(model, params, psi, phase, np.linspace(t_start, t, samples_per_phase),
                                   len(phases) - 1))

        hip = np.asarray(legs_at(y)[0]).ravel()
        if fired == "touchdown":
            swing = 1 - stance[0]
            feet_now[swing] = hip[0] + ell0 * np.sin(theta_td)
            k_new = stiffness_at(n_touchdowns)
            if k_new is not None:
                y[k_index + swing] = k_new
            n_touchdowns += 1
            events.append(GaitEvent(t, LEGS[swing], "touchdown", float(feet_now[swing])))
            support, lead = "AB", LEGS[swing]
        elif fired is not None and fired.startswith("liftoff") and support == "AB" and fired[-1] != lead:
            trail = LEGS.index(fired[-1])
            events.append(GaitEvent(t, LEGS[trail], "liftoff", float(feet_now[trail])))
            feet_now[trail] = np.nan
            support = lead
        else:
            status = {"fall": "fall", None: "timeout"}.get(fired, "flight" if support != "AB" else "leading_liftoff")
            message = {
                "fall": f"the hip fell below ℓ0/2 at t = {t:.4g} s",
                "timeout": f"phase {phase.name} lasted longer than {max_phase_s} s without an event",
                "flight": f"stance leg {support} reached rest length at t = {t:.4g} s before the swing leg landed "
                          "(a flight phase: running, not walking)",
                "leading_liftoff": f"leading leg {lead} lifted off before the trailing leg at t = {t:.4g} s",
            }[status]
            break

    return Simulation(
        model=model, params=params, psi=psi, phases=tuple(phases), events=tuple(events), trajectory=_concat(parts),
        final_state=y, final_feet=feet_now, status=status, message=message,
    )
