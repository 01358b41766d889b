"""Multi-cycle synthetic recordings from a periodic template gait (ground truth for the demo and recovery tests).

A :class:`~.periodic.PeriodicGait` is repeated cycle after cycle (each cycle shifted forward by the stride length)
and sampled at the rates of a motion-capture system (CoM) and a force plate (per-foot GRF), optionally with seeded
Gaussian noise. In the treadmill frame every x (CoM and feet) has ``v_belt·t`` subtracted, so a foot in stance moves
backward at the belt speed, as on an instrumented treadmill; the overground frame keeps the template's own x.
Forces are frame-independent. Time 0 is heel strike of leg A unless ``start_offset_s`` shifts the window.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gaitmodels.errors import InvalidParameterError
from gaitmodels.models.templates.periodic import PeriodicGait
from gaitmodels.models.templates.simulate import GaitEvent, Trajectory


@dataclass(frozen=True)
class SyntheticRecording:
    """Sampled template walking; leg arrays have columns (A, B).

    Attributes
    ----------
    time_com_s : (n,) CoM sample times [s]; com : (n, 2) CoM (x, z) [m].
    time_force_s : (m,) force sample times [s].
    grf_x, grf_z : (m, 2) fore-aft and vertical ground reaction force per foot [N] (0 in swing, plus noise).
    foot_x : (m, 2) foot contact (centre-of-pressure) x per foot [m], NaN in swing.
    events : noise-free touchdowns and liftoffs inside the window (times in this recording's clock, x in its frame).
    frame : "treadmill" or "overground"; belt_speed_m_per_s : belt speed subtracted (0 overground).
    gait : the periodic gait it was built from (the ground truth).
    com_noise_m, force_noise_n, seed : noise standard deviations and the generator seed.
    """

    time_com_s: np.ndarray
    com: np.ndarray
    time_force_s: np.ndarray
    grf_x: np.ndarray
    grf_z: np.ndarray
    foot_x: np.ndarray
    events: tuple[GaitEvent, ...]
    frame: str
    belt_speed_m_per_s: float
    gait: PeriodicGait
    com_noise_m: float
    force_noise_n: float
    seed: int | None

    @property
    def mass_kg(self) -> float:
        return self.gait.params.mass_kg

    @property
    def rest_length_m(self) -> float:
        return self.gait.params.rest_length_m


def _evaluate_cycles(gait: PeriodicGait, t: np.ndarray, offset_s: float) -> tuple[Trajectory, np.ndarray]:
    """Trajectory at recording times t (cycle-wrapped) and the forward shift of each sample [m]."""
    period = gait.cycle_time_s
    t_gait = t + offset_s
    n_cycle = np.floor(t_gait / period)
    local = np.clip(t_gait - n_cycle * period, 0.0, period)
    return gait.cycle.evaluate(local), n_cycle * gait.stride_length_m


def synthesize_recording(
    gait: PeriodicGait,
    *,
    n_cycles: int = 10,
    com_rate_hz: float = 100.0,
    force_rate_hz: float = 1000.0,
    frame: Literal["treadmill", "overground"] = "treadmill",
    belt_speed_m_per_s: float | None = None,
    start_offset_s: float = 0.0,
    com_noise_m: float = 0.0,
    force_noise_n: float = 0.0,
    seed: int | None = None,
) -> SyntheticRecording:
    """Repeat a periodic gait ``n_cycles`` times and sample CoM, per-foot GRF and foot positions.

    Parameters
    ----------
    gait : PeriodicGait
    n_cycles : number of gait cycles; the recording lasts ``n_cycles · T`` (samples at ``k/rate`` below it).
    com_rate_hz, force_rate_hz : sample rates [Hz].
    frame : "treadmill" (x − v_belt·t) or "overground".
    belt_speed_m_per_s : treadmill belt speed; default the gait's mean speed (the CoM then stays in place on
        average). Ignored overground.
    start_offset_s : gait time at recording time 0 (0 = heel strike of leg A).
    com_noise_m, force_noise_n : standard deviations of independent Gaussian noise on each CoM coordinate and each
        force component (also in swing, as on a real plate); 0 = exact.
    seed : seed of ``numpy.random.default_rng`` for the noise.
    """
    if n_cycles < 1 or com_rate_hz <= 0 or force_rate_hz <= 0 or com_noise_m < 0 or force_noise_n < 0:
        raise InvalidParameterError(
            "synthesize_recording needs n_cycles ≥ 1, positive sample rates and non-negative noise levels, got "
            f"n_cycles={n_cycles}, rates={com_rate_hz}/{force_rate_hz} Hz, noise={com_noise_m} m/{force_noise_n} N"
        )
    if frame not in ("treadmill", "overground"):
        raise InvalidParameterError(f"frame must be 'treadmill' or 'overground', got {frame!r}")
    belt = 0.0 if frame == "overground" else float(
        gait.speed_m_per_s if belt_speed_m_per_s is None else belt_speed_m_per_s)
    duration = n_cycles * gait.cycle_time_s
    rng = np.random.default_rng(seed)

    t_com = np.arange(int(np.ceil(duration * com_rate_hz - 1e-9))) / com_rate_hz
    traj, shift = _evaluate_cycles(gait, t_com, start_offset_s)
    com = np.column_stack([traj.state[:, 0] + shift - belt * t_com, traj.state[:, 1]])
    com = com + rng.normal(0.0, com_noise_m, com.shape) if com_noise_m > 0 else com

    t_force = np.arange(int(np.ceil(duration * force_rate_hz - 1e-9))) / force_rate_hz
    traj, shift = _evaluate_cycles(gait, t_force, start_offset_s)
    grf_x, grf_z = traj.grf_x.copy(), traj.grf_z.copy()
    if force_noise_n > 0:
        grf_x = grf_x + rng.normal(0.0, force_noise_n, grf_x.shape)
        grf_z = grf_z + rng.normal(0.0, force_noise_n, grf_z.shape)
    foot_x = traj.foot_x + (shift - belt * t_force)[:, None]

    events: list[GaitEvent] = []
    cycle_events = gait.cycle.events
    for c in range(-1, n_cycles + 2):
        for ev in cycle_events:
            t_rec = ev.time_s + c * gait.cycle_time_s - start_offset_s
            if 0.0 <= t_rec < duration:
                x = ev.foot_x_m + c * gait.stride_length_m - belt * t_rec
                events.append(GaitEvent(float(t_rec), ev.leg, ev.kind, float(x)))
    events.sort(key=lambda e: e.time_s)
    return SyntheticRecording(
        time_com_s=t_com, com=com, time_force_s=t_force, grf_x=grf_x, grf_z=grf_z, foot_x=foot_x,
        events=tuple(events), frame=frame, belt_speed_m_per_s=belt, gait=gait, com_noise_m=float(com_noise_m),
        force_noise_n=float(force_noise_n), seed=seed,
    )
