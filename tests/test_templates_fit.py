"""Template-model fits (Kelly & Wensing 2024): recovery, metrics, physical checks, bad input, real cycles, CLI."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError
from gaitmodels.gait.fourier import FourierSeries
from gaitmodels.metrics import com_error, grf_error, timing_error
from gaitmodels.models.templates import STATE_NAMES, TemplateParams, find_periodic_gait, synthesize_recording
from gaitmodels.models.templates.fit import (
    START_DESIGN,
    FitOptions,
    FitTarget,
    clear_fit_cache,
    fit_template,
    fit_variants,
)

PARAMS = TemplateParams(mass_kg=80.0, rest_length_m=1.0)
K_TRUE, THETA = 20.0, np.deg2rad(21.0)


@pytest.fixture(scope="module")
def synthetic():
    gait = find_periodic_gait(PARAMS, K_TRUE, THETA, speed_m_per_s=1.1)
    rec = synthesize_recording(gait, n_cycles=10, com_noise_m=0.001, seed=1)
    target = FitTarget.from_recording(rec)
    constant = fit_template(target, "bslip", "constant")
    varying = fit_template(target, "bslip", "varying", initial=constant)
    return gait, target, constant, varying


# --- recovery and the result object ---------------------------------------------------------------------------
def test_constant_bslip_recovers_stiffness_and_rest_length(synthetic):
    gait, target, constant, _ = synthetic
    assert constant.success, constant.reasons
    k_min, k_max = constant.stiffness_range_kn_per_m()
    assert k_min == pytest.approx(K_TRUE, rel=0.05) and k_max == pytest.approx(K_TRUE, rel=0.05)
    assert constant.rest_length_m == pytest.approx(1.0, rel=0.01)
    assert np.rad2deg(constant.touchdown_angles_rad) == pytest.approx([21.0, 21.0], abs=0.5)
    assert constant.phase_durations_s == pytest.approx(gait.durations.as_array(), abs=0.005)
    assert constant.eps_com < 0.001  # 1 mm noise is averaged away by the Fourier fit


def test_kelly2024_protocol_recovers_stiffness_and_rest_length(synthetic):
    _, target, _, _ = synthetic
    fit = fit_template(target, "bslip", "constant", FitOptions(protocol="kelly2024"))
    assert fit.success and fit.protocol == "kelly2024", fit.reasons
    k_min, k_max = fit.stiffness_range_kn_per_m()
    assert k_min == pytest.approx(K_TRUE, rel=0.05) and k_max == pytest.approx(K_TRUE, rel=0.05)
    assert fit.rest_length_m == pytest.approx(1.0, rel=0.01)


def test_varying_never_worse_than_constant(synthetic):
    _, target, constant, varying = synthetic
    assert varying.success, varying.reasons
    assert varying.objective <= constant.objective * (1 + 1e-6)
    # the gaitmodels protocol's small k̇-change regulariser may cost the varying fit a hair of ε_C on a gait whose
    # true stiffness is constant; without it the constant fit is a feasible point of the varying NLP
    assert varying.eps_com <= constant.eps_com * 1.02
    plain = fit_template(target, "bslip", "varying", FitOptions(kdot_change_penalty=0.0), initial=constant)
    assert plain.eps_com <= constant.eps_com * (1 + 1e-6)


def test_fit_is_physical_and_resimulates(synthetic):
    _, target, constant, varying = synthetic
    for fit in (constant, varying):
        assert all(fit.checks.values()), fit.checks
        stance = np.isfinite(fit.leg_length)
        assert np.all(fit.leg_length[stance] <= fit.rest_length_m + 1e-6)  # no tension
        assert np.all(fit.grf_z[~stance] == 0)
        k = fit.stiffness_kn_per_m[np.isfinite(fit.stiffness_kn_per_m)]
        assert k.min() >= 5 - 1e-6 and k.max() <= 50 + 1e-6
        assert fit.phase_durations_s.sum() == pytest.approx(target.cycle_time_s, abs=1e-8)
        assert fit.resim_status == "completed" and fit.resim_max_deviation_m < 1e-5
        # Newton: total vertical GRF = m (z̈ + g); z̈ from the collocated vertical velocity
        t, zdot = fit.time_s, fit.state[:, 3]
        inner = slice(5, -5)
        zdd = np.gradient(zdot, t)[inner]
        assert np.median(np.abs(fit.grf_z.sum(axis=1)[inner] - 80.0 * (zdd + 9.81))) < 5.0
    frame = varying.to_dataframe()
    assert len(frame) == 401 and {"com_x_m", "grf_A_z_n", "stiffness_B_kn_per_m"} <= set(frame.columns)
    d = varying.to_dict()
    assert d["success"] and d["stiffness_kn_per_m"]["min"] <= d["stiffness_kn_per_m"]["max"]
    json.dumps(d)


def test_stiffness_is_exactly_linear_in_each_element(synthetic):
    # k is written in closed form from its element-start value and the element's rate: Δk = k̇ Δt inside an element
    _, _, _, varying = synthetic
    k, kdot, t, phase = (varying.stiffness_kn_per_m, varying.stiffness_rate_kn_per_m_s, varying.time_s,
                         varying.phase_index)
    same = (phase[1:] == phase[:-1]) & (np.diff(t) > 0)
    for leg in (0, 1):
        ok = same & np.isfinite(k[1:, leg]) & np.isfinite(k[:-1, leg]) & (kdot[1:, leg] == kdot[:-1, leg])
        assert ok.sum() > 200
        assert np.diff(k[:, leg])[ok] == pytest.approx((kdot[1:, leg] * np.diff(t))[ok], abs=1e-9)


@pytest.mark.parametrize(("model", "stiffness", "weighting"),
                         [("vpp", "varying", "absolute"), ("bslip", "constant", "normalised")])
def test_element_derivatives_equal_automatic_ones_of_the_whole_nlp(synthetic, model, stiffness, weighting):
    # the solver sums per-element SX derivatives into its Jacobian and Hessian; CasADi's own AD of the same NLP
    # (the MX configuration) must give the same matrices at an arbitrary point
    from gaitmodels.models.templates import fit as fit_module
    from gaitmodels.models.templates.nlp import build_solver

    _, target, _, _ = synthetic
    opts = FitOptions(n_elements=4, degree=3, weighting=weighting, kdot_penalty=0.3, kdot_change_penalty=0.2)
    cfg = opts.nlp_config(model, stiffness)
    nlps = [build_solver(cfg), build_solver(replace(cfg, symbolic="MX"))]
    rng = np.random.default_rng(5)
    w = fit_module._initial_guess(nlps[0], target, opts) * (1 + 0.02 * rng.standard_normal(nlps[0].x.size))
    p = fit_module._parameters(nlps[0], target, opts)
    lam_g = rng.standard_normal(len(nlps[0].g_bounds[0]))

    def value(nlp, name, args):
        out = nlp.solver.get_function(name)(*args)
        return np.triu(np.asarray(out)) if name == "nlp_hess_l" else np.asarray(out[-1])  # (f, ∇f), (g, J)

    for name, args in (("nlp_hess_l", (w, p, 0.7, lam_g)), ("nlp_jac_g", (w, p)), ("nlp_grad_f", (w, p))):
        ours, auto = (value(nlp, name, args) for nlp in nlps)
        assert np.abs(auto).max() > 1.0, name
        assert ours == pytest.approx(auto, rel=1e-9, abs=1e-9 * np.abs(auto).max()), name


def test_same_input_same_numbers_whatever_ran_before(synthetic):
    # the cached solver keeps no state between fits: refitting after other fits gives bit-identical results
    _, target, constant, varying = synthetic
    shifted = replace(target, leg_length_m=target.leg_length_m * 1.02)
    fit_template(shifted, "bslip", "constant")
    clear_fit_cache()  # solve again (a fit of the same target and options is otherwise the cached one)
    again = fit_template(target, "bslip", "constant")
    assert again.build_time_s == 0.0  # the solver was reused
    assert again.objective == constant.objective and again.iterations == constant.iterations
    np.testing.assert_array_equal(again.com, constant.com)
    np.testing.assert_array_equal(again.stiffness_kn_per_m, constant.stiffness_kn_per_m)
    # the warm-started varying fit depends only on its (deterministic) seed
    np.testing.assert_array_equal(fit_template(target, "bslip", "varying", initial=constant).com, varying.com)


def test_failed_check_is_not_success(synthetic):
    _, target, _, _ = synthetic
    strict = fit_template(target, "bslip", "constant", FitOptions(resim_tolerance_m=0.0, max_retries=0))
    assert not strict.success and not strict.checks["resimulation"] and strict.checks["converged"]
    assert strict.status == "failed_checks" and strict.to_dict()["success"] is False
    assert any("re-simulation" in r for r in strict.reasons)


def test_iteration_cap_reports_failure(synthetic):
    _, target, _, _ = synthetic
    capped = fit_template(target, "bslip", "constant", FitOptions(max_iter=3, max_retries=1, multistart=False))
    assert not capped.success and capped.attempts == 2 and capped.status == "solver_failed"
    assert any("did not converge" in r for r in capped.reasons)
    # with the multi-start: the guess, its retry and the design, no twin (it did not converge either)
    every = fit_template(target, "bslip", "constant", FitOptions(max_iter=3, max_retries=1, multistart=True))
    assert every.attempts == 2 + len(START_DESIGN) and every.n_starts == 1 + len(START_DESIGN)
    assert every.status == "solver_failed" and not every.success


# --- metrics -----------------------------------------------------------------------------------------------------
def test_metrics_on_known_inputs():
    human = np.zeros((10, 2))
    model = human + [0.003, 0.004]  # 5 mm per point, Euclidean
    assert com_error(model, human, 0.5) == pytest.approx(0.01)
    t_h = np.linspace(0.0, 1.0, 101)
    f_h = np.column_stack([100 * t_h, 50 * np.ones_like(t_h)])
    t_m = np.array([0.25, 1.25])  # 1.25 wraps to 0.25
    f_m = np.array([[25.0 + 9.81 * 2, 50.0], [25.0, 50.0]])
    assert grf_error(t_m, f_m, t_h, f_h, 1.0, period_s=1.0) == pytest.approx(np.sqrt((2 * 9.81) ** 2 / 4) / 9.81)
    assert grf_error(np.array([1.0]), np.array([[100.0, 50.0]]), t_h, f_h, 1.0) == 0.0  # t = T is not wrapped
    # nor is a rounding past T (the model's last point; the durations sum to T ± 1e-14): the metric is continuous
    assert grf_error(np.array([1.0 + 4e-16]), np.array([[100.0, 50.0]]), t_h, f_h, 1.0) == 0.0
    assert timing_error([0.1, 0.4, 0.1, 0.4], [0.12, 0.4, 0.08, 0.4]) == pytest.approx(np.sqrt(2 * 0.02**2 / 4))
    with pytest.raises(InvalidParameterError):
        com_error(model, human[:5], 1.0)


# --- bad input ---------------------------------------------------------------------------------------------------
def _target(**changes):
    period = 1.0
    base = dict(
        com_fourier_x=FourierSeries(period, 0.0, np.zeros(8), np.r_[0.01, np.zeros(7)], slope=1.2),
        com_fourier_z=FourierSeries(period, 0.95, np.r_[0.0, -0.02, np.zeros(6)], np.zeros(8)),
        cycle_time_s=period, phase_durations_s=np.array([0.1, 0.4, 0.1, 0.4]), mass_kg=70.0, leg_length_m=0.95,
        speed_m_s=1.2)
    return FitTarget(**(base | changes))


def test_bad_input_gives_clear_errors():
    _target()  # valid
    with pytest.raises(InsufficientDataError, match="0.4–3 s"):
        _target(cycle_time_s=0.2, phase_durations_s=np.array([0.02, 0.08, 0.02, 0.08]))
    with pytest.raises(MissingDataError, match="--mass"):
        _target(mass_kg=None)
    with pytest.raises(MissingDataError, match="--leg-length"):
        _target(leg_length_m=None)
    flat = FourierSeries(1.0, 0.95, np.zeros(8), np.zeros(8))
    with pytest.raises(InsufficientDataError, match="vertical CoM excursion"):
        _target(com_fourier_z=flat)
    with pytest.raises(InsufficientDataError, match="double support"):
        _target(phase_durations_s=np.array([0.0, 0.5, 0.0, 0.5]))


def test_unfollowable_data_is_not_a_silent_success():
    # a pure 2nd-harmonic bounce at 15 cm amplitude with almost no double support: honest failure or clear error
    wild = FourierSeries(1.0, 0.95, np.r_[0.0, 0.15, np.zeros(6)], np.zeros(8))
    target = _target(com_fourier_z=wild, phase_durations_s=np.array([0.011, 0.489, 0.011, 0.489]))
    fit = fit_template(target, "bslip", "constant", FitOptions(max_retries=0, max_iter=200, max_solve_s=2.0))
    assert not fit.success or fit.eps_com > 0.02
    assert fit.success == (not fit.reasons)
    # here IPOPT diverges into ever slower MUMPS factorisations (~0.1–0.5 s of CPU each): the CPU limit ends it
    assert fit.status == "solver_failed" and fit.solver_status == "Maximum_CpuTime_Exceeded"
    assert "max_solve_s = 2 s of CPU" in fit.reasons[0]
    # the limit ended it, not max_iter; IPOPT checks it between iterations and one iteration can take 1–20 s of CPU
    # here (measured: 3.6 s in all on one run, 22 s on another), which the limit cannot cut (docs/methods.md)
    assert fit.timings_s["attempt_cpu"][0] >= 2.0 and fit.iterations < 200


# --- real cycles -------------------------------------------------------------------------------------------------
def _real_target(path, mass, leg=None, static=None, protocol="gaitmodels"):
    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.io import read_trial
    from gaitmodels.models.templates.fit import protocol_cycle_options

    trial = read_trial(path)
    if static is not None:  # leg length = ASIS height in the standing trial
        st = read_trial(static)
        leg = float(np.mean([np.nanmean(st.markers.positions[n][:, 2]) for n in ("R.ASIS", "L.ASIS")]))
    trial = trial.with_subject(replace(trial.subject, mass_kg=mass, leg_length_m=leg))
    return FitTarget.from_average_cycle(average_cycle(trial, options=protocol_cycle_options(protocol)))


@pytest.fixture(scope="module")
def real_targets():
    """Averaged cycle per (recording, protocol): kelly2024 smooths the force before the events, as the authors."""
    out = {}
    for protocol in ("gaitmodels", "kelly2024"):
        out["camargo", protocol] = _real_target(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), 74.8,
                                                leg=0.95, protocol=protocol)
        out["opensim", protocol] = _real_target(shared_data("opensim_gait2354", "subject01_walk1.trc"), 72.6,
                                                static=shared_data("opensim_gait2354", "subject01_static.trc"),
                                                protocol=protocol)
    return out


@pytest.fixture(scope="module")
def real_fits(real_targets):
    """(target, {(model, stiffness): fit}) per (recording, protocol)."""
    out = {}
    for (name, protocol), t in real_targets.items():
        fits = fit_variants(t, options=FitOptions(protocol=protocol))
        out[name, protocol] = (t, {(f.model, f.stiffness): f for f in fits})
    return out


def _kdot_per_element(fit, opts):
    """(k̇ per element, phase per element) of each stance leg, read off the solution's points."""
    d = opts.degree
    rows = np.arange(4 * opts.n_elements) * d + 1  # the first point of every element
    return fit.stiffness_rate_kn_per_m_s[rows], fit.phase_index[rows]


@pytest.mark.parametrize("protocol", ["gaitmodels", "kelly2024"])
@pytest.mark.parametrize("name", ["camargo", "opensim"])
def test_real_cycle_constraints_hold_on_the_solution(real_fits, name, protocol):
    # each of the authors' constraints, asserted on the optimised trajectories (not on the options)
    target, fits = real_fits[name, protocol]
    opts = FitOptions(protocol=protocol)
    d = target.phase_durations_s
    ds_lo, ds_hi = min(d[0], d[2]) - 0.02, max(d[0], d[2]) + 0.02
    ss_lo, ss_hi = min(d[1], d[3]) - 0.02, max(d[1], d[3]) + 0.02
    total_tol = 0.005 if protocol == "kelly2024" else 0.0
    for (model, stiffness), fit in fits.items():
        if protocol == "gaitmodels":
            assert fit.success, (fit.label, fit.reasons)
        else:  # the authors' formulation may yield a gait the forward simulation does not reproduce: said, not hidden
            assert all(ok for name, ok in fit.checks.items() if name != "resimulation"), (fit.label, fit.checks)
            assert fit.success == fit.checks["resimulation"] and fit.success == (not fit.reasons)
        assert fit.protocol == protocol and fit.status in ("converged", "converged_at_bounds", "failed_checks")
        assert fit.success == (fit.status != "failed_checks")
        assert fit.com[0, 0] == pytest.approx(0.0, abs=1e-9)  # x(0) = 0
        assert abs(fit.state[0, STATE_NAMES[model].index("xdot")] - target.speed_m_s) <= 0.2 + 1e-6
        zdot = fit.state[:, STATE_NAMES[model].index("zdot")]
        assert np.all(np.abs(zdot) <= 0.5 + 1e-6)
        starts = [0] + [int(np.flatnonzero(fit.phase_index == ph - 1)[-1]) for ph in (1, 2, 3)]
        for ph, row in enumerate(starts):  # ż sign windows: falling at DS starts, rising at SS starts
            if ph in (0, 2):
                assert -0.5 - 1e-6 <= zdot[row] <= -0.005 + 1e-6
            else:
                assert 0.005 - 1e-6 <= zdot[row] <= 0.5 + 1e-6
        dur = fit.phase_durations_s
        assert np.all((dur[[0, 2]] >= ds_lo - 1e-6) & (dur[[0, 2]] <= ds_hi + 1e-6))
        assert np.all((dur[[1, 3]] >= ss_lo - 1e-6) & (dur[[1, 3]] <= ss_hi + 1e-6))
        assert abs(dur.sum() - target.cycle_time_s) <= total_tol + 1e-7
        k = fit.stiffness_kn_per_m
        if stiffness == "constant":  # one stiffness for both legs, within the authors' 0.001 kN/m
            assert np.nanmax(k) - np.nanmin(k) <= 0.001 + 1e-7
            # kelly2024: the trailing leg's initial stiffness ≥ 10 kN/m (the tie: A within 1 N/m); gaitmodels: 5–50
            assert k[0, 1] >= (10.0 if protocol == "kelly2024" else 5.0) - 1e-6
        else:
            assert k[0, 1] >= 10.0 - 1e-6  # the trailing leg's initial stiffness
            kdot, phase = _kdot_per_element(fit, opts)
            for leg in (0, 1):
                for ph in range(4):
                    seq = kdot[phase == ph, leg]
                    if np.isfinite(seq).all():
                        assert np.max(np.abs(np.diff(seq))) <= 10.0 + 1e-6  # neighbour limit within a phase
                        bound = 500.0 if ph in (0, 2) else 100.0
                        assert np.max(np.abs(seq)) <= bound + 1e-6


@pytest.mark.parametrize("name", ["camargo", "opensim"])
@pytest.mark.parametrize("model", ["bslip", "vpp"])
def test_gaitmodels_protocol_varying_fits_are_smooth_and_better(real_fits, name, model):
    target, fits = real_fits[name, "gaitmodels"]
    constant, varying = fits[(model, "constant")], fits[(model, "varying")]
    opts = FitOptions()
    kdot, _ = _kdot_per_element(varying, opts)
    at_bound = varying.bounds_active["kdot_bound_fraction"]
    assert at_bound <= 0.10 and varying.bounds_active["kdot_step_limit_fraction"] <= 0.10
    assert np.max(np.abs(np.diff(kdot, axis=0))[np.isfinite(np.diff(kdot, axis=0))]) <= 10.0 + 1e-6  # no jumps
    assert varying.eps_com <= 0.004
    assert varying.eps_com <= 0.3 * constant.eps_com
    assert varying.eps_grf <= constant.eps_grf
    for fit in (constant, varying):
        assert fit.resim_max_deviation_m < 1e-4
        assert 0 < fit.eps_com < fit.eps_com_authors * 2  # both metrics on every fit


@pytest.mark.parametrize("name", ["camargo", "opensim"])
def test_kelly2024_protocol_lands_in_the_papers_table3_range(real_fits, name):
    # paper Table 3 (all trials, mean ± SD): varying fits 0.0087 ± 0.0031 (B-SLIP), 0.0083 ± 0.0027 (VPP); the
    # per-speed means span 0.0052–0.0129; the authors' metric pairs element starts with the human one element later
    _, fits = real_fits[name, "kelly2024"]
    for model in ("bslip", "vpp"):
        varying = fits[(model, "varying")]
        assert 0.004 <= varying.eps_com_authors <= 0.0150, (name, model, varying.eps_com_authors)
        assert varying.eps_com_authors < fits[(model, "constant")].eps_com_authors


def test_bound_diagnostics_agree_with_the_solution(real_fits):
    _, fits = real_fits["opensim", "gaitmodels"]
    for fit in fits.values():
        active = fit.bounds_active
        assert set(active) >= {"k_floor_fraction", "k_ceiling_fraction", "kdot_bound_fraction",
                               "kdot_step_limit_fraction", "timing_at_bound", "zdot_at_bound", "trunk_at_bound"}
        k = fit.stiffness_kn_per_m[np.isfinite(fit.stiffness_kn_per_m)]
        assert (active["k_floor_fraction"] > 0) == bool(np.any(k < 5.0 + 1e-3))
        assert (fit.status == "converged_at_bounds") == active["any"]
        if active["any"]:  # after "set by a bound, not by the data: …" when a parameter is
            assert fit.notes[int(bool(fit.bound_determined))].startswith("converged at bounds: ")
        d = fit.to_dict()
        assert d["bounds_active"] == active and d["status"] == fit.status and d["protocol"] == "gaitmodels"
        json.dumps(d)
    # the tied constant stiffness takes the whole 5–50 kN/m range (the trailing floor is the varying fits'): off it
    constant = fits[("bslip", "constant")]
    assert 5.0 < np.nanmin(constant.stiffness_kn_per_m) < 10.0 - 0.1
    assert not constant.bounds_active["trailing_k_at_floor"] and not constant.bound_determined


def test_cli_fit_json_and_missing_leg_length(capsys):
    from gaitmodels.cli import main

    path = str(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    assert main(["fit", path, "--mass", "72.6", "--leg-length", "1.067", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("model", "stiffness", "status", "success", "iterations", "solve_time_s", "build_time_s", "eps_com",
                "eps_grf", "eps_timing_s", "stiffness_kn_per_m", "rest_length_m"):
        assert key in out
    assert out["model"] == "bslip" and out["stiffness"] == "varying" and out["success"]
    assert out["eps_com"] < 0.004
    # no --leg-length: the hip-joint-centre height, the centres derived from the pelvis markers, and it says so
    assert main(["fit", path, "--mass", "72.6", "--stiffness", "constant", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert any(n.startswith("leg length 0.98") and "Harrington" in n for n in out["cycle_notes"]), out["cycle_notes"]


def test_cli_protocol_and_bound_warnings(capsys):
    # --protocol reaches the fit and the JSON; a fit on a bound never prints a plain "yes" and its note is shown
    from gaitmodels.cli import main

    path = str(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    args = ["fit", path, "--mass", "72.6", "--leg-length", "1.067", "--stiffness", "constant"]
    # kelly2024's B-SLIP (C): k on the authors' 10 kN/m trailing floor, and a gait its re-simulation leaves: exit 1
    assert main([*args, "--protocol", "kelly2024", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["protocol"] == "kelly2024" and out["status"] == "failed_checks" and out["success"] is False
    assert out["bound_determined"] == ["k"] and out["notes"][0].startswith("set by a bound, not by the data: k = 10.0")
    assert out["bounds_active"]["trailing_k_at_floor"] and out["notes"][1].startswith("converged at bounds")
    assert any("re-simulation" in r for r in out["reasons"])
    assert out["eps_com_authors"] > 0 and out["eps_grf_coverage"] == 1.0
    assert any("belt speed" in n for n in out["cycle_notes"])  # the notes the table prints are in the JSON too
    assert main([*args, "--protocol", "kelly2024"]) == 1
    text = capsys.readouterr().out
    assert "no: failed" in " ".join(text.split()) and "on its floor" in " ".join(text.split())
    assert "B-SLIP (C): converged at bounds: trailing leg's initial k" in text
    assert main(args) == 0
    assert "yes, at bounds" in capsys.readouterr().out
    assert main([*args, "--per-leg-stiffness", "--json"]) == 0
    untied = json.loads(capsys.readouterr().out)
    assert untied["stiffness_kn_per_m"]["max"] - untied["stiffness_kn_per_m"]["min"] > 0.01  # two stiffnesses


def test_retries_stop_at_a_repeated_optimum(real_fits, real_targets):
    # camargo's constant B-SLIP optimum sits above the 1e-4 threshold: the gaitmodels rule keeps IPOPT's confirmed
    # optimum (one attempt); under the paper's rule re-seeding returns the same point, so the retries stop there,
    # and running all of them finds nothing better
    target = real_targets["camargo", "gaitmodels"]
    fit = real_fits["camargo", "gaitmodels"][1][("bslip", "constant")]
    assert fit.objective > 1e-4 and fit.attempts == 1 and fit.solver_status == "Solve_Succeeded"
    paper = fit_template(target, "bslip", "constant", FitOptions(retry_rule="paper"))
    assert 1 < paper.attempts < 5 and abs(paper.objective - fit.objective) <= 1e-6 * fit.objective
    full = fit_template(target, "bslip", "constant", FitOptions(retry_rule="paper", stop_on_repeated_optimum=False))
    assert full.attempts == 5 and full.objective >= fit.objective * (1 - 1e-6)


def test_kelly2024_retries_resolve_from_the_previous_solution(real_fits):
    # the authors' rule: while the objective > 1e-4, re-solve from the previous solution, at most 5 runs
    for fit in real_fits["camargo", "kelly2024"][1].values():
        assert fit.attempts == (1 if fit.objective <= 1e-4 else 5)


def test_grf_metrics_over_the_measured_part_and_the_authors_forms():
    t_h = np.linspace(0.0, 1.0, 101)
    f_h = np.column_stack([100 * t_h, 50 * np.ones_like(t_h)])
    f_h[60:, 1] = np.nan  # the second foot's stance left the plates
    t_m = np.array([0.25, 0.5, 0.75])
    f_m = np.array([[25.0 + 9.81, 50.0], [50.0, 50.0 + 2 * 9.81], [75.0, 0.0]])
    value, coverage = grf_error(t_m, f_m, t_h, f_h, 1.0, period_s=1.0, return_coverage=True)
    assert coverage == pytest.approx(2 / 3)  # the point at 0.75 s has no measured force for foot B
    assert value == pytest.approx(np.sqrt((9.81**2 + (2 * 9.81) ** 2) / 4) / 9.81)
    assert np.isnan(grf_error(t_m[2:], f_m[2:], t_h, f_h, 1.0))  # nothing measured: NaN, never 0
    # the authors': per-leg RMSEs averaged, human force at the normalised model time, clipped at 0
    from gaitmodels.metrics import authors_reference_times, com_error_authors, grf_error_authors

    f_full = np.column_stack([100 * t_h - 10, 50 * np.ones_like(t_h)])
    t_long = np.array([0.5, 1.0, 2.0])  # model cycle of 2 s: compared at t/2 of the human cycle
    f_mod = np.array([[15.0, 50.0], [40.0, 50.0], [90.0, 50.0 + 9.81 * 3]])
    per_leg = [np.sqrt(np.mean(np.array([15 - 15, 40 - 40, 90 - 90]) ** 2)), np.sqrt(9.81**2 * 9 / 3)]
    assert grf_error_authors(t_long, f_mod, t_h, f_full, 1.0) == pytest.approx(np.mean(per_leg) / 9.81)
    assert grf_error_authors(np.array([0.0, 1.0]), np.array([[0.0, 50], [90, 50]]), t_h, f_full,
                             1.0) == pytest.approx(0.0)  # −10 N at t = 0 is clipped to 0
    # ε_C of the authors: L1 per point; reference grid one element late except the first phase
    assert com_error_authors(np.zeros((2, 2)), np.array([[0.003, 0.004], [0.003, 0.004]]), 0.5) == pytest.approx(
        0.007 / 0.5)
    ref = authors_reference_times([0.1, 0.4, 0.1, 0.4], 4)
    assert ref[:4] == pytest.approx(np.linspace(0, 0.1, 4)) and ref[4:8] == pytest.approx(0.1 + 0.1 * np.arange(1, 5))


def test_eps_grf_where_a_stance_was_off_the_plates():
    # addbio walking4: one stance of the averaged cycle no plate saw; ε_G over the rest, with its coverage noted
    target = _real_target(shared_data("addbio_subject4", "walking4.trc"), 62.6, leg=0.9)
    fit = fit_template(target, "bslip", "constant")
    assert 0.5 < fit.eps_grf_coverage < 1.0 and np.isfinite(fit.eps_grf) and 0 < fit.eps_grf < 0.5
    assert any(f"ε_G over the {100 * fit.eps_grf_coverage:.0f}% of the cycle" in n for n in fit.notes)
    t = np.mod(fit.time_s[1:], target.cycle_time_s)
    human = np.column_stack([np.interp(t, target.force_time_s, target.force_z_n[:, k]) for k in (0, 1)])
    keep = np.isfinite(human).all(axis=1)
    assert keep.mean() == pytest.approx(fit.eps_grf_coverage, abs=0.01)
    manual = np.sqrt(np.mean((fit.grf_z[1:][keep] - human[keep]) ** 2)) / target.weight_n
    assert fit.eps_grf == pytest.approx(manual, rel=0.02)
    assert fit.to_dict()["eps_grf"] == fit.eps_grf
