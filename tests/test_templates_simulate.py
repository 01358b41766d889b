"""Forward simulation, periodic B-SLIP walking (Geyer et al. 2006) and synthetic recordings of the templates."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import argrelextrema

from gaitmodels.errors import FitFailedError, InsufficientDataError, InvalidParameterError
from gaitmodels.models.templates import (
    PiecewiseRate,
    TemplateParams,
    energy_function,
    find_periodic_gait,
    synthesize_recording,
)
from gaitmodels.models.templates.simulate import simulate

# The documented walking parameter set: Geyer et al. 2006's m = 80 kg, ℓ0 = 1 m, k = 20 kN/m, α0 = 69° from the
# horizontal (θ_TD = 21° from the vertical), at a mean speed of 1.1 m/s.
PARAMS = TemplateParams(mass_kg=80.0, rest_length_m=1.0)
K, THETA = 20.0, np.deg2rad(21.0)
WEIGHT = 80.0 * 9.81


@pytest.fixture(scope="module")
def gait():
    return find_periodic_gait(PARAMS, K, THETA, speed_m_per_s=1.1)


def _energy(sim) -> np.ndarray:
    tr = sim.trajectory
    out = np.empty(len(tr.t))
    for i, phase in enumerate(sim.phases):
        rows = tr.phase_index == i
        f = energy_function(sim.model, phase.support)
        out[rows] = np.asarray(f(tr.state[rows].T, np.nan_to_num(phase.feet), PARAMS.vector(phase.support))).ravel()
    return out


def test_periodic_gait_is_periodic_and_walks(gait):
    assert gait.periodicity_error < 1e-6
    # independent check: one cycle returns to the heel-strike state shifted by the stride
    start, end = gait.initial_state, gait.cycle.final_state
    assert end[1:] == pytest.approx(start[1:], abs=1e-6)
    assert end[0] - start[0] == pytest.approx(gait.stride_length_m, abs=1e-6)
    assert gait.cycle.final_feet - gait.initial_feet == pytest.approx([gait.stride_length_m] * 2, abs=1e-6)
    assert gait.cycle.phase_names == ("DS1", "SS1", "DS2", "SS2")
    assert gait.speed_m_per_s == pytest.approx(1.1, abs=1e-6)
    assert 0.55 <= gait.duty_factor <= 0.65
    d = gait.durations
    assert d.ds1_s > 0.05 and d.ds1_s == pytest.approx(d.ds2_s, abs=1e-6)
    assert d.ss1_s == pytest.approx(d.ss2_s, abs=1e-6)
    assert d.cycle_s == pytest.approx(gait.cycle.t_end_s) and 0.8 < gait.cycle_time_s < 1.3
    # symmetric gait: vertical velocity zero at midstance, heel strike while the CoM descends (SPEC §3.3 item 10)
    assert gait.midstance_state[3] == pytest.approx(0.0, abs=1e-8)
    assert gait.initial_state[3] < 0
    # energy as documented: E = ½ m v² + m g z + ½ k (ℓ0 − z)² at VLO
    z, vx = gait.midstance_state[1], gait.midstance_state[2]
    assert gait.energy_j == pytest.approx(0.5 * 80 * vx**2 + WEIGHT * z + 0.5 * 20000 * (1 - z) ** 2)


def test_periodic_gait_vertical_grf_is_m_shaped(gait):
    tr = gait.cycle.trajectory
    stance = ~np.isnan(tr.leg_length[:, 0])
    fz = tr.grf_z[stance, 0]
    peaks, troughs = argrelextrema(fz, np.greater)[0], argrelextrema(fz, np.less)[0]
    assert len(peaks) == 2 and len(troughs) == 1 and peaks[0] < troughs[0] < peaks[1]
    assert fz[peaks].min() > WEIGHT > fz[troughs[0]]
    assert fz[0] == pytest.approx(0, abs=1e-6) and fz[-1] == pytest.approx(0, abs=1e-6)  # touchdown/liftoff at ℓ0


def test_periodic_gait_from_energy_matches_speed_solution(gait):
    again = find_periodic_gait(PARAMS, K, THETA, energy_j=gait.energy_j, midstance_height_guess_m=0.97)
    assert again.speed_m_per_s == pytest.approx(1.1, abs=1e-6)
    assert again.midstance_state == pytest.approx(gait.midstance_state, abs=1e-6)


def test_periodic_gait_errors():
    with pytest.raises(InvalidParameterError, match="exactly one"):
        find_periodic_gait(PARAMS, K, THETA)
    with pytest.raises(FitFailedError, match="no periodic"):
        find_periodic_gait(PARAMS, K, THETA, energy_j=700.0)  # too little energy to vault over the leg


def test_energy_conserved_constant_stiffness(gait):
    # start off the periodic orbit: a different, non-periodic walking step still conserves energy
    state = gait.initial_state + np.array([0.0, 0.0, 0.05, 0.02, 0.0, 0.0])
    sim = simulate("bslip", state, gait.initial_feet, PARAMS, touchdown_angle_rad=THETA, n_phases=4)
    assert sim.completed
    energy = _energy(sim)
    assert np.ptp(energy) / energy.mean() < 1e-6


def test_grf_sum_equals_mass_times_acceleration(gait):
    sim = gait.cycle
    h = 1e-5
    for phase in sim.phases:
        t = np.linspace(phase.t_start_s + 2 * h, phase.t_end_s - 2 * h, 15)
        acc = (phase.solution(t + h)[2:4] - phase.solution(t - h)[2:4]) / (2 * h)
        tr = sim.evaluate(t)
        assert tr.grf_x.sum(axis=1) == pytest.approx(80 * acc[0], abs=1e-3)
        assert tr.grf_z.sum(axis=1) == pytest.approx(80 * (acc[1] + 9.81), abs=1e-3)


def test_event_geometry(gait):
    sim = gait.cycle
    ell0 = PARAMS.rest_length_m
    assert [(e.leg, e.kind) for e in sim.events] == [("B", "liftoff"), ("B", "touchdown"), ("A", "liftoff"),
                                                     ("A", "touchdown")]
    for event in sim.events:
        leg = "AB".index(event.leg)
        state = sim.evaluate(event.time_s - 1e-12 if event.kind == "touchdown" else event.time_s).state[0]
        if event.kind == "touchdown":  # hip at ℓ0 cos θ_TD, foot ℓ0 sin θ_TD ahead
            assert state[1] == pytest.approx(ell0 * np.cos(THETA), abs=1e-9)
            assert event.foot_x_m - state[0] == pytest.approx(ell0 * np.sin(THETA), abs=1e-9)
        else:  # liftoff at rest length
            assert np.hypot(state[0] - event.foot_x_m, state[1]) == pytest.approx(ell0, abs=1e-9)
        assert sim.evaluate(event.time_s).grf_z[0, leg] == pytest.approx(0.0, abs=1e-5)
    # in stance every leg is compressed (no tension)
    assert np.nanmax(sim.trajectory.leg_length) <= ell0 + 1e-9
    assert np.all(sim.trajectory.spring_force >= -1e-6)


def test_varying_stiffness_schedules(gait):
    rates = PiecewiseRate(times_s=[0.0, 0.1, 0.3, 2.0], rates_kn_per_m_s=[[20.0, -30.0], [0.0, 0.0], [-10.0, 5.0]])
    sim = simulate("bslip", gait.initial_state, gait.initial_feet, PARAMS, touchdown_angle_rad=THETA,
                   stiffness_rate=rates, n_phases=4)
    assert sim.completed
    t_end = sim.t_end_s
    expected = np.array([20.0 + 20 * 0.1 - 10 * (t_end - 0.3), 20.0 - 30 * 0.1 + 5 * (t_end - 0.3)])
    assert sim.final_state[4:] == pytest.approx(expected, abs=1e-8)
    # a callable schedule equal to a constant reproduces the piecewise one segment
    sim_c = simulate("bslip", gait.initial_state, gait.initial_feet, PARAMS, touchdown_angle_rad=THETA,
                     stiffness_rate=lambda t: (5.0, -5.0), n_phases=2)
    assert sim_c.final_state[4:] == pytest.approx([20 + 5 * sim_c.t_end_s, 20 - 5 * sim_c.t_end_s], abs=1e-8)
    # stiffness reset at touchdown (SPEC_NOTES §3.3 item 8) and per-touchdown angles
    sim_r = simulate("bslip", gait.initial_state, gait.initial_feet, PARAMS, touchdown_angle_rad=[THETA, THETA],
                     touchdown_stiffness_kn_per_m=[15.0, 25.0], n_phases=4)
    assert sim_r.final_state[4:] == pytest.approx([25.0, 15.0])


def test_honest_failures(gait):
    # far too fast for walking at this touchdown angle: the stance leg extends before the swing leg lands
    fast = gait.initial_state + np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0])
    sim = simulate("bslip", fast, gait.initial_feet, PARAMS, touchdown_angle_rad=THETA, n_phases=4)
    assert not sim.completed and sim.status in {"flight", "leading_liftoff"} and sim.message
    with pytest.raises(InsufficientDataError, match="DS1"):
        sim.phase_durations()
    with pytest.raises(InvalidParameterError, match="rest length"):
        simulate("bslip", [0.0, 1.2, 1.0, 0.0, 20, 20], [0.0, 0.1], PARAMS, touchdown_angle_rad=THETA)
    with pytest.raises(InvalidParameterError, match="outside"):
        gait.cycle.evaluate([gait.cycle_time_s + 1.0])


def test_vpp_cycle_uses_the_same_dynamics(gait):
    # VPP with upright trunk, CoM r_h above the B-SLIP hip, through a full cycle
    s = gait.initial_state
    state = np.array([0.0, s[1] + 0.1, 0.0, s[2], s[3], 0.0, K, K])
    sim = simulate("vpp", state, gait.initial_feet, PARAMS, touchdown_angle_rad=THETA, n_phases=4)
    assert sim.completed and sim.phase_names == ("DS1", "SS1", "DS2", "SS2")
    tr = sim.trajectory
    for i, phase in enumerate(sim.phases):  # every stance GRF points at the VP of its phase (r_VP 0 DS, 0.25 SS)
        rows = tr.phase_index == i
        r_vp = PARAMS.vp_radius_m(phase.support)
        x, z, phi = tr.state[rows, 0], tr.state[rows, 1], tr.state[rows, 2]
        for leg in (0, 1):
            if np.isnan(phase.feet[leg]):
                continue
            cross = (x + r_vp * np.sin(phi) - phase.feet[leg]) * tr.grf_z[rows, leg] \
                - (z + r_vp * np.cos(phi)) * tr.grf_x[rows, leg]
            assert np.max(np.abs(cross)) < 1e-8
    ds = tr.phase_index == 0  # trunk coasts in DS1 (r_VP = 0): φ̇ constant
    assert np.ptp(tr.state[ds, 5]) < 1e-9


def test_synthetic_recording_treadmill_and_overground(gait):
    rec = synthesize_recording(gait, n_cycles=4, com_rate_hz=100.0, force_rate_hz=500.0)
    T, stride = gait.cycle_time_s, gait.stride_length_m
    assert len(rec.time_com_s) == int(np.ceil(4 * T * 100)) and rec.time_com_s[1] == pytest.approx(0.01)
    assert len(rec.time_force_s) == int(np.ceil(4 * T * 500))
    assert rec.belt_speed_m_per_s == pytest.approx(gait.speed_m_per_s)
    # on the treadmill the CoM stays put on average; the vertical force averages body weight over whole cycles
    n_whole = int(3 * T * 500)
    assert abs(rec.com[:, 0].mean()) < 0.05
    assert rec.grf_z[:n_whole].sum(axis=1).mean() == pytest.approx(WEIGHT, rel=0.01)
    # a stance foot moves backward at the belt speed; swing feet are NaN with zero force
    stance_a = ~np.isnan(rec.foot_x[:, 0])
    first = np.flatnonzero(stance_a)[:50]
    assert np.diff(rec.foot_x[first, 0]) == pytest.approx(-gait.speed_m_per_s / 500.0, rel=1e-9)
    assert np.all(rec.grf_z[~stance_a, 0] == 0.0)
    # 4 events per cycle, heel strike of A at t = 0
    first_event = rec.events[0]
    assert len(rec.events) == 4 * 4
    assert (first_event.leg, first_event.kind, first_event.time_s) == ("A", "touchdown", 0)
    # overground: repeating the cycle shifts x by the stride
    over = synthesize_recording(gait, n_cycles=3, com_rate_hz=200.0, frame="overground", start_offset_s=0.1)
    shift = int(round(T * 200))
    t = over.time_com_s
    later = np.interp(t[:100] + T, t, over.com[:, 0])
    assert later - over.com[:100, 0] == pytest.approx(stride, abs=1e-3)
    assert np.diff(over.com[:, 0]).min() > 0 and shift > 0
    assert over.events[0].time_s == pytest.approx(gait.cycle.events[0].time_s - 0.1)


def test_synthetic_recording_noise_is_seeded(gait):
    clean = synthesize_recording(gait, n_cycles=2)
    noisy = synthesize_recording(gait, n_cycles=2, com_noise_m=0.001, force_noise_n=3.0, seed=42)
    again = synthesize_recording(gait, n_cycles=2, com_noise_m=0.001, force_noise_n=3.0, seed=42)
    assert np.array_equal(noisy.com, again.com) and np.array_equal(noisy.grf_z, again.grf_z)
    assert np.std(noisy.com - clean.com) == pytest.approx(0.001, rel=0.1)
    assert np.std(noisy.grf_z - clean.grf_z) == pytest.approx(3.0, rel=0.05)
    with pytest.raises(InvalidParameterError, match="frame"):
        synthesize_recording(gait, frame="moon")  # type: ignore[arg-type]
