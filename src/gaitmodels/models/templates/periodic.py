"""Periodic walking gaits of the constant-stiffness B-SLIP (Geyer, Seyfarth & Blickhan 2006).

The bipedal spring-mass walker of Geyer et al. 2006 is the B-SLIP of Kelly & Wensing 2024 (eq. 4) with equal,
constant leg stiffness and the touchdown rule of :mod:`.simulate` (swing leg lands at rest length when the hip falls
to ``ℓ0 cos θ_TD``; a leg lifts off at rest length). Its mechanical energy is conserved, so gaits are labelled by the
energy E (or by the mean forward speed, which then fixes E).

Poincaré section (a decision, documented): the instant of **vertical leg orientation (VLO) in single support**,
``x = p_stance``. On it the state is (z, ż) with ẋ > 0 fixed by the energy, so the one-step return map is 2-D;
legs A and B are identical, so a fixed point of one step gives a period-two-step (one gait cycle) gait. The fixed
point is found with ``scipy.optimize.root`` (MINPACK hybrd) from the best point of a coarse scan of z along ż = 0
(symmetric gaits have ż = 0 at VLO). The returned cycle starts at heel strike of leg A (x = 0) as the fits do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, root

from gaitmodels.errors import FitFailedError, InvalidParameterError
from gaitmodels.models.templates.dynamics import KN, TemplateParams
from gaitmodels.models.templates.simulate import PhaseDurations, Simulation, simulate


@dataclass(frozen=True)
class PeriodicGait:
    """A periodic B-SLIP walking gait: one gait cycle from heel strike of leg A at t = 0, x = 0.

    Attributes
    ----------
    params : TemplateParams (mass, ℓ0; the VPP presets are unused).
    stiffness_kn_per_m : leg stiffness of both legs [kN/m].
    touchdown_angle_rad : θ_TD from the vertical [rad] (Geyer's α0 = 90° − θ_TD from the horizontal).
    energy_j : conserved mechanical energy E = ½m|v|² + m g z + Σ ½k(ℓ0 − ℓ)² [J].
    midstance_state : B-SLIP state at the VLO fixed point (x = stance foot = 0).
    initial_state, initial_feet : state and (p_A, p_B) at heel strike of leg A (start of DS1).
    cycle : Simulation of DS1 → SS1 → DS2 → SS2 (dense; ``cycle.evaluate(t)`` for any t in [0, T]).
    durations : the four phase durations.
    stride_length_m : forward shift of state and feet over the cycle.
    periodicity_error : max |state(T) − state(0) − stride·e_x| and foot mismatch after one cycle.
    """

    params: TemplateParams
    stiffness_kn_per_m: float
    touchdown_angle_rad: float
    energy_j: float
    midstance_state: np.ndarray
    initial_state: np.ndarray
    initial_feet: np.ndarray
    cycle: Simulation
    durations: PhaseDurations
    stride_length_m: float
    periodicity_error: float

    @property
    def cycle_time_s(self) -> float:
        return self.durations.cycle_s

    @property
    def speed_m_per_s(self) -> float:
        """Mean forward speed, stride length / cycle time."""
        return self.stride_length_m / self.cycle_time_s

    @property
    def duty_factor(self) -> float:
        return self.durations.duty_factor


def _horizontal_speed(params: TemplateParams, k_kn: float, energy_j: float, z: float, zdot: float) -> float:
    """ẋ at VLO (stance leg vertical, ℓ = z) from the energy; NaN if the energy is too low."""
    m, g, ell0 = params.mass_kg, params.g, params.rest_length_m
    v2 = 2.0 * (energy_j - m * g * z - 0.5 * KN * k_kn * (ell0 - z) ** 2) / m - zdot**2
    return float(np.sqrt(v2)) if v2 > 0 else float("nan")


def _one_step(params: TemplateParams, k_kn: float, theta: float, energy_j: float, z: float, zdot: float,
              ) -> tuple[np.ndarray, float, float, Simulation] | None:
    """From VLO on leg B (x = p_B = 0) to the next VLO on leg A: (state, time, foot A, simulation) or None."""
    vx = _horizontal_speed(params, k_kn, energy_j, z, zdot)
    if not np.isfinite(vx) or not params.rest_length_m * np.cos(theta) < z < params.rest_length_m:
        return None
    sim = simulate("bslip", [0.0, z, vx, zdot, k_kn, k_kn], [np.nan, 0.0], params, touchdown_angle_rad=theta,
                   support="B", n_phases=3, samples_per_phase=2)
    if not sim.completed:
        return None
    single = sim.phases[2]
    foot = float(single.feet[0])
    offset = lambda t: float(single.solution(t)[0]) - foot  # noqa: E731
    if offset(single.t_start_s) * offset(single.t_end_s) > 0:
        return None
    t_vlo = brentq(offset, single.t_start_s, single.t_end_s, xtol=1e-14, rtol=1e-14)
    return np.asarray(single.solution(t_vlo)), t_vlo, foot, sim


def find_periodic_gait(
    params: TemplateParams,
    stiffness_kn_per_m: float,
    touchdown_angle_rad: float,
    *,
    energy_j: float | None = None,
    speed_m_per_s: float | None = None,
    midstance_height_guess_m: float | None = None,
    samples_per_phase: int = 201,
) -> PeriodicGait:
    """Find a periodic B-SLIP walking gait as a fixed point of the VLO return map (Geyer et al. 2006).

    Parameters
    ----------
    params : TemplateParams
        Mass and rest length ℓ0 (the other fields are unused by the B-SLIP).
    stiffness_kn_per_m : float
        Leg stiffness, equal for both legs and constant [kN/m].
    touchdown_angle_rad : float
        θ_TD from the vertical [rad], e.g. ``np.deg2rad(90 - 69)`` for Geyer's α0 = 69°.
    energy_j, speed_m_per_s : float
        Exactly one: the system energy [J], or the mean forward speed [m/s] (the energy is then solved for).
    midstance_height_guess_m : float, optional
        Start the search at this VLO height instead of scanning.
    samples_per_phase : int
        Samples per phase in the returned cycle's trajectory.

    Returns
    -------
    PeriodicGait

    Raises
    ------
    InvalidParameterError
        Neither or both of energy and speed given, or a non-positive value.
    FitFailedError
        No walking fixed point found (e.g. the parameters give running or falling).
    """
    if (energy_j is None) == (speed_m_per_s is None):
        raise InvalidParameterError("give exactly one of energy_j and speed_m_per_s for find_periodic_gait")
    if stiffness_kn_per_m <= 0 or not 0 < abs(touchdown_angle_rad) < np.pi / 2:
        raise InvalidParameterError(
            f"stiffness must be > 0 kN/m and |θ_TD| in (0, π/2) rad, got {stiffness_kn_per_m}, {touchdown_angle_rad}"
        )
    theta, k_kn = abs(float(touchdown_angle_rad)), float(stiffness_kn_per_m)
    m, g, ell0 = params.mass_kg, params.g, params.rest_length_m
    if energy_j is None:
        z_ref = ell0 - m * g / (KN * k_kn) / 2
        energy0 = 0.5 * m * float(speed_m_per_s) ** 2 + m * g * z_ref  # type: ignore[arg-type]
    else:
        energy0 = float(energy_j)

    def residual(z: float, zdot: float, energy: float) -> np.ndarray:
        step = _one_step(params, k_kn, theta, energy, z, zdot)
        if step is None:
            return np.full(3, 1.0)
        state, t_vlo, foot, _ = step
        return np.array([state[1] - z, state[3] - zdot, foot / t_vlo - (speed_m_per_s or 0.0)])

    def start(energy: float) -> float:
        if midstance_height_guess_m is not None:
            return float(midstance_height_guess_m)
        grid = np.linspace(ell0 * max(np.cos(theta), 0.9), ell0 * 0.999, 25)
        scores = [np.linalg.norm(residual(z, 0.0, energy)[:2]) for z in grid]
        return float(grid[int(np.argmin(scores))])

    z0 = start(energy0)
    fixed_energy = root(lambda v: residual(v[0], v[1], energy0)[:2], [z0, 0.0], method="hybr",
                        options={"xtol": 1e-12})
    guess = [*fixed_energy.x, energy0]
    if speed_m_per_s is None:
        solution, unknowns = fixed_energy, guess
    else:
        solution = root(lambda v: residual(*v), guess, method="hybr", options={"xtol": 1e-12})
        unknowns = list(solution.x)
    z, zdot, energy = unknowns
    final = residual(z, zdot, energy)
    # judge the fixed point by its residual: hybr may report "not making good progress" at a 1e-15 residual
    if np.max(np.abs(final[: 2 if speed_m_per_s is None else 3])) > 1e-8:
        raise FitFailedError(
            f"no periodic B-SLIP walking gait found for k = {k_kn} kN/m, θ_TD = {np.rad2deg(theta):.2f}° from "
            f"vertical, {'E = %.1f J' % energy0 if speed_m_per_s is None else 'v = %.3f m/s' % speed_m_per_s} "
            f"(residual {np.max(np.abs(final)):.2e}: {solution.message}); try another touchdown angle, stiffness or "
            "energy (walking needs the swing leg to land before the stance leg extends to ℓ0)"
        )
    return _build_gait(params, k_kn, theta, float(energy), float(z), float(zdot), samples_per_phase)


def _build_gait(params: TemplateParams, k_kn: float, theta: float, energy: float, z: float, zdot: float,
                samples_per_phase: int) -> PeriodicGait:
    step = _one_step(params, k_kn, theta, energy, z, zdot)
    assert step is not None
    sim = step[3]
    t_hs = sim.phases[1].t_start_s
    heel = np.asarray(sim.phases[1].solution(t_hs), dtype=float)
    x_hs = float(heel[0])
    feet = np.array(sim.phases[1].feet, dtype=float) - x_hs
    heel[0] = 0.0
    cycle = simulate("bslip", heel, feet, params, touchdown_angle_rad=theta, n_phases=4,
                     samples_per_phase=samples_per_phase)
    if not cycle.completed:
        raise FitFailedError(f"periodic gait cycle did not complete: {cycle.message}")
    stride = float(cycle.final_feet[0] - feet[0])
    shifted = heel.copy()
    shifted[0] += stride
    error = max(float(np.max(np.abs(cycle.final_state - shifted))),
                float(np.max(np.abs(cycle.final_feet - feet - stride))))
    vx = _horizontal_speed(params, k_kn, energy, z, zdot)
    return PeriodicGait(
        params=params, stiffness_kn_per_m=k_kn, touchdown_angle_rad=theta, energy_j=energy,
        midstance_state=np.array([0.0, z, vx, zdot, k_kn, k_kn]), initial_state=heel, initial_feet=feet,
        cycle=cycle, durations=cycle.phase_durations(), stride_length_m=stride, periodicity_error=error,
    )
