"""Gait layer on signals with known answers: events, Fourier fits, GRF integration, gap filling, windows."""

from __future__ import annotations

import numpy as np
import pytest

from gaitmodels.constants import G
from gaitmodels.errors import InsufficientDataError, InvalidParameterError
from gaitmodels.gait.com import com_from_grf, fill_gaps
from gaitmodels.gait.cycles import GaitCycle, steady_windows
from gaitmodels.gait.events import EventOptions, detect_stances, floor_contacts, moving_mean
from gaitmodels.gait.fourier import FourierSeries, fit_fourier

MASS = 70.0
BW = MASS * G


def half_sine_force(t, stances, peak=BW, baseline=0.0):
    f = np.full_like(t, baseline)
    for td, lo in stances:
        sel = (t > td) & (t < lo)
        f[sel] += peak * np.sin(np.pi * (t[sel] - td) / (lo - td))
    return f


def crossing(td, lo, level, peak=BW):
    """Exact crossings of the half sine at ``level`` above its baseline."""
    d = (lo - td) / np.pi * np.arcsin(level / peak)
    return td + d, lo - d


def test_one_percent_threshold_crossings_are_interpolated():
    t = np.arange(0, 5, 1 / 200)
    stances = [(0.3137, 0.9521), (1.4093, 2.0311), (2.5012, 3.1499)]
    st = detect_stances(t, half_sine_force(t, stances), BW)
    assert st.threshold_n == pytest.approx(0.01 * BW)  # 6.867 N at 70 kg (SPEC_NOTES §3.2)
    assert st.threshold_n == pytest.approx(6.867, abs=1e-3)
    for k, (td, lo) in enumerate(stances):
        a, b = crossing(td, lo, 0.01 * BW)
        # linear interpolation across the kink at contact, 200 Hz: well inside one sample (5 ms)
        assert st.touchdown_s[k] == pytest.approx(a, abs=1e-3)
        assert st.liftoff_s[k] == pytest.approx(b, abs=1e-3)


def test_offset_baseline_and_spikes_do_not_make_false_stances():
    rng = np.random.default_rng(1)
    t = np.arange(0, 5, 1 / 100)
    stances = [(0.5, 1.15), (1.7, 2.35), (2.9, 3.55)]
    baseline = 15.0  # an unloaded belt reading above 1% BW (see shared/data README, camargo belt 2)
    f = half_sine_force(t, stances, baseline=baseline) + rng.normal(0, 2.0, len(t))
    f[(t > 1.3) & (t < 1.33)] += 150.0  # a 30 ms spike in swing: not a stance
    st = detect_stances(t, f, BW)
    assert len(st) == 3
    assert st.baseline_n == pytest.approx(baseline, abs=1.0)
    for k, (td, lo) in enumerate(stances):
        a, b = crossing(td, lo, st.threshold_n - baseline)
        assert st.touchdown_s[k] == pytest.approx(a, abs=0.01)
        assert st.liftoff_s[k] == pytest.approx(b, abs=0.01)


def test_short_dip_is_debounced_and_edges_are_open():
    t = np.arange(0, 3, 1 / 1000)
    f = half_sine_force(t, [(-0.2, 0.4), (0.9, 1.6), (2.5, 3.2)])
    f[(t > 1.2) & (t < 1.21)] = 0.0  # 10 ms drop-out inside a stance (< min_gap_s = 20 ms)
    st = detect_stances(t, f, BW, EventOptions(min_stance_s=0.1))
    assert len(st) == 3
    assert np.isnan(st.touchdown_s[0]) and np.isfinite(st.liftoff_s[0])  # under way at the start
    assert np.isfinite(st.touchdown_s[2]) and np.isnan(st.liftoff_s[2])  # still under way at the end
    assert st.complete.tolist() == [False, True, False]


def test_moving_mean_narrows_symmetrically_at_the_ends():
    x = np.random.default_rng(2).normal(size=60)
    m = moving_mean(x, 20)  # movmean's even window: 10 samples before, 9 after
    assert m[[0, -1]] == pytest.approx(x[[0, -1]])  # the end samples as recorded
    assert m[3] == pytest.approx(x[:7].mean()) and m[-4] == pytest.approx(x[-7:].mean())  # centred, narrowed
    full = np.array([x[i - 10 : i + 10].mean() for i in range(10, 50)])
    np.testing.assert_allclose(m[10:50], full, rtol=0, atol=1e-12)  # movmean half a window from the ends
    np.testing.assert_allclose(moving_mean(np.arange(30.0), 7), np.arange(30.0), atol=1e-12)  # a ramp: no lead


def test_smoothing_keeps_a_touchdown_just_after_the_record_start():
    # swing at the start, touchdown 10 ms in (as addbio_subject4 walking4): a window truncated on the missing side
    # only (MATLAB's movmean) lifted the first sample above 1% BW and lost the touchdown and the cycle
    t = np.arange(0, 2.5, 1 / 300)
    stances = [(0.01, 0.65), (1.11, 1.75)]
    smooth = detect_stances(t, half_sine_force(t, stances), BW, EventOptions(smoothing_window_s=20 / 300))
    assert smooth.complete.tolist() == [True, True]
    first, second = (smooth.touchdown_s - [crossing(td, lo, 0.01 * BW)[0] for td, lo in stances]) * 1000
    assert -4 < first < -3 and -18 < second < -17  # moved less near the end, where the window is narrower


def test_no_walking_is_a_clear_error():
    t = np.arange(0, 2, 0.01)
    with pytest.raises(InsufficientDataError, match="no stance found"):
        detect_stances(t, np.full_like(t, 3.0), BW, label="flat.mot: plate 1")
    with pytest.raises(InvalidParameterError):
        EventOptions(threshold_fraction=0.2, core_fraction=0.1)


def test_floor_contacts_of_a_foot_marker():
    t = np.arange(0, 4, 1 / 100)
    period, stance = 1.0, 0.6
    phase = np.mod(t - 0.2, period)
    z = np.where(phase < stance, 0.05, 0.05 + 0.1 * np.sin(np.pi * (phase - stance) / (period - stance)))
    arrivals, departures = floor_contacts(t, z)
    # swings end at 1.2, 2.2, 3.2 s, start at 0.8, 1.8, 2.8 (and 3.8, too close to the end to be bracketed);
    # the arrival is where the descent ends (the contact itself), the departure where the 5 mm floor tolerance is
    # left (6.4 ms after lift for this swing shape)
    assert arrivals == pytest.approx([1.2, 2.2, 3.2], abs=1e-9)
    assert departures == pytest.approx(np.array([0.8, 1.8, 2.8]) + 0.0064, abs=1e-3)
    # a heel that sinks while loaded and rises again: the lowest point, between samples (parabola vertex)
    sink = z - 0.004 * np.exp(-(((phase - 0.03) / 0.03) ** 2)) * (phase < stance)
    assert floor_contacts(t, sink)[0] == pytest.approx([1.23, 2.23, 3.23], abs=2e-3)
    # a record that ends during the descent (3.22 s, still sinking): the entry into the 5 mm band instead
    assert 3.19 < floor_contacts(t[:323], sink[:323])[0][-1] < 3.2


def test_fourier_fit_recovers_coefficients_and_derivatives():
    period = 1.13
    truth = FourierSeries(period, a0=0.95, a=np.array([0.0, 0.012, 0.001]), b=np.array([0.003, -0.004, 0.0]),
                          slope=1.25)
    t = np.linspace(0, period, 400)
    fit = fit_fourier(t, truth(t), period, 8, linear=True)
    assert fit.a0 == pytest.approx(0.95) and fit.slope == pytest.approx(1.25)
    assert fit.a[:3] == pytest.approx(truth.a, abs=1e-12) and np.abs(fit.a[3:]).max() < 1e-12
    # derivatives against finite differences
    h = 1e-5
    assert fit(t, 1) == pytest.approx((fit(t + h) - fit(t - h)) / (2 * h), abs=1e-6)
    assert fit(t, 2) == pytest.approx((fit(t + h, 1) - fit(t - h, 1)) / (2 * h), abs=1e-4)
    amp, ph = fit.amplitudes_phases()
    assert amp[1] == pytest.approx(np.hypot(0.012, -0.004))
    assert ph[1] == pytest.approx(np.arctan2(0.012, -0.004))  # quadrant kept (Zhao eq. 7 with atan2)
    assert ph[1] > np.pi / 2


def test_grf_double_integration_recovers_a_known_com():
    period, v = 1.1, 1.3
    t = np.linspace(0, period, 1101)
    w = 2 * np.pi / period
    z = 0.95 + 0.02 * np.sin(2 * w * t + 0.3) + 0.004 * np.cos(w * t)
    x = v * t + 0.01 * np.sin(2 * w * t)
    zdd = -0.02 * (2 * w) ** 2 * np.sin(2 * w * t + 0.3) - 0.004 * w**2 * np.cos(w * t)
    xdd = -0.01 * (2 * w) ** 2 * np.sin(2 * w * t)
    force = np.column_stack([MASS * xdd, np.zeros_like(t), MASS * (zdd + G)])
    # a 2% mass error is absorbed by the periodic constraint and reported
    mean_z = float(np.trapezoid(z, t) / period)
    out = com_from_grf(t, force * 1.02, MASS, mean_forward_speed_m_s=v, mean_height_m=mean_z)
    assert out.mean_acceleration_removed[2] == pytest.approx(0.02 * G, rel=1e-3)
    assert np.abs(out.position[:, 2] - z).max() < 1e-3
    assert np.abs(out.position[:, 0] - (x - x[0])).max() < 1e-3


def test_gap_filling_bridges_short_gaps_and_refuses_long_ones():
    t = np.arange(0, 2, 0.01)
    xyz = np.column_stack([np.sin(t), np.cos(t), 0.9 + 0.02 * np.sin(5 * t)])
    gappy = xyz.copy()
    gappy[50:55] = np.nan
    filled, n = fill_gaps(t, gappy, 0.1, label="RASI")
    assert n == 5 and np.abs(filled - xyz).max() < 1e-5
    gappy[100:130] = np.nan
    with pytest.raises(InsufficientDataError, match=r"RASI has a gap of 0\.310 s"):
        fill_gaps(t, gappy, 0.1, label="RASI")
    with pytest.raises(InsufficientDataError, match="all or nearly all NaN"):
        fill_gaps(t, np.full_like(xyz, np.nan), 0.1, label="LASI")


def test_steady_windows_split_at_speed_changes():
    rng = np.random.default_rng(0)
    strides = np.concatenate([1.56 + rng.normal(0, 0.01, 20), np.linspace(1.5, 1.05, 6),
                              1.0 + rng.normal(0, 0.01, 18), [0.95], 0.9 + rng.normal(0, 0.01, 16)])
    ends = np.cumsum(strides)
    starts = ends - strides
    cycles = [GaitCycle(np.array([a, a + 0.1 * d, a + 0.5 * d, a + 0.6 * d, a + d])) for a, d in zip(starts, strides)]
    wins = steady_windows(cycles, min_cycles=12)
    assert [w.n_cycles for w in wins] == [20, 18, 16]
    assert [w.mean_stride_s for w in wins] == pytest.approx([1.56, 1.0, 0.9], abs=0.01)
