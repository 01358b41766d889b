"""Template fits that are the optimum and say what shapes them: the multi-start against random starts, the one
status, numbers set by a bound, what a bound costs (IPOPT's multipliers and a relaxed re-solve)."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.gait.averaging import average_cycle
from gaitmodels.io import read_trial
from gaitmodels.models.templates.diagnostics import BOUND_TOLERANCE, PAPER_KDOT_MAX_KN_PER_M_S, _at_bound
from gaitmodels.models.templates.fit import (
    FitOptions,
    FitTarget,
    fit_template,
    objectives_from,
    protocol_cycle_options,
    random_starts,
)
from gaitmodels.models.templates.options import RELAXATIONS


def _target(path, mass, leg, protocol="gaitmodels"):
    trial = read_trial(path)
    trial = trial.with_subject(replace(trial.subject, mass_kg=mass, leg_length_m=leg))
    return FitTarget.from_average_cycle(average_cycle(trial, options=protocol_cycle_options(protocol)))


@pytest.fixture(scope="module")
def camargo():
    """camargo_treadmill's longest steady window (38 cycles, 1.52 m/s), GRF CoM."""
    return _target(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), 74.8, 0.95)


@pytest.fixture(scope="module")
def opensim():
    return _target(shared_data("opensim_gait2354", "subject01_walk1.trc"), 72.6, 1.067)


@pytest.mark.parametrize("name", ["camargo", pytest.param("opensim", marks=pytest.mark.skipif(
    not os.environ.get("GAITMODELS_SLOW_TESTS"), reason="2–3 min: GAITMODELS_SLOW_TESTS=1 runs it"))])
def test_multistart_equals_or_beats_twenty_random_starts(name, request):
    target = request.getfixturevalue(name)
    opts = FitOptions(multistart=True)
    fit = fit_template(target, "vpp", "constant", opts)
    assert fit.success and fit.n_starts == 5  # the guess, the three of the design, the twin
    best = min(v for v in fit.start_objectives.values() if v is not None)
    # the random starts with a tighter budget (an informative start converges in < 100 iterations, < 1 s)
    budget = replace(opts, max_iter=150, max_solve_s=3.0)
    others = [v for v in objectives_from(target, "vpp", "constant", random_starts(20, opts, seed=1), budget).values()
              if v is not None]
    # the random starts that converged within the budget: how many depends on the machine (the time limit); the
    # check is against the best of them
    assert len(others) >= 5
    assert best <= 1.01 * min(others)
    if name == "camargo":
        # the protocol's data guess alone stops in a poor basin (ε_C 0.185, k 16.9, ℓ0 1.058 m): the multi-start
        # finds the better one and says how far the guess was
        single = fit_template(target, "vpp", "constant", FitOptions())
        assert single.n_starts == 1 and single.eps_com > 0.15
        assert fit.eps_com <= 0.07 and fit.n_distinct_optima >= 2 and fit.guess_gap > 1.0
        assert fit.objective < 0.5 * single.objective
        assert any(n.startswith("multi-start: ") for n in fit.notes)


def test_default_constant_k_takes_the_whole_range_and_kelly2024_keeps_the_authors_floor(opensim):
    ours = fit_template(opensim, "bslip", "constant")
    assert 5.0 < ours.stiffness_range_kn_per_m()[0] < 9.9  # below the authors' 10 kN/m trailing floor
    assert "k" not in ours.bound_determined and "on its" not in ours.stiffness_text()
    kelly = _target(shared_data("opensim_gait2354", "subject01_walk1.trc"), 72.6, 1.067, "kelly2024")
    theirs = fit_template(kelly, "bslip", "constant", FitOptions(protocol="kelly2024",
                                                                relax=("trailing_k_floor",)))
    k = theirs.stiffness_range_kn_per_m()[0]
    assert k == pytest.approx(10.0, abs=2e-3) and theirs.bound_determined == {"k": "floor"}  # the tie: ±1 N/m
    assert theirs.stiffness_text() == "10.0, on its floor"
    assert theirs.to_dict()["bound_determined"] == ["k"]
    assert theirs.notes[0].startswith("set by a bound, not by the data: k = 10.0 kN/m, on its floor")
    # the floor costs: raising it raises the objective; relaxed, k leaves it and the objective falls, by no more
    # than the multiplier's first-order prediction (the objective is convex along k here)
    sens = theirs.bound_sensitivity["trailing_k_floor"]
    relaxed = theirs.relaxations["trailing_k_floor"]
    assert sens > 0 and relaxed["changed"] and relaxed["k_min_kn_per_m"] < 9.9
    drop = theirs.objective - relaxed["objective"]
    assert 0 < drop <= sens * (10.0 - relaxed["k_min_kn_per_m"]) * 1.05


def test_status_is_one_of_four_and_success_means_the_first_two(opensim):
    ok = fit_template(opensim, "bslip", "varying")
    assert ok.status == "converged_at_bounds" and ok.success
    failed = fit_template(opensim, "bslip", "varying", FitOptions(resim_tolerance_m=1e-9))
    assert failed.status == "failed_checks" and not failed.success and failed.checks["converged"]
    capped = fit_template(opensim, "bslip", "varying", FitOptions(max_iter=2, max_retries=0))
    assert capped.status == "solver_failed" and not capped.success


def test_one_tolerance_and_the_paper_kdot_share(opensim):
    # ±10 kN/m/s Δk̇ limit: 1e-3 from it is on it, 5e-3 is not (1e-4 of the 20 kN/m/s range)
    assert BOUND_TOLERANCE == 1e-4
    on = _at_bound(np.array([9.999, 9.995, -9.999]), np.full(3, -10.0), np.full(3, 10.0))
    assert on.tolist() == [True, False, True]
    fit = fit_template(opensim, "vpp", "varying", FitOptions(kdot_change_penalty=0.0))
    rows = np.arange(4 * 25) * 4 + 1  # the first point of every element
    kdot = fit.stiffness_rate_kn_per_m_s[rows]
    share = np.mean(np.abs(kdot[np.isfinite(kdot)]) > PAPER_KDOT_MAX_KN_PER_M_S)
    assert fit.bounds_active["kdot_beyond_paper_fraction"] == pytest.approx(share)
    # without the regulariser, k̇ ramps at the neighbour limit: the count sees the ramps
    assert fit.bounds_active["kdot_step_limit_fraction"] > 0.3


def test_the_cli_offers_every_relaxable_bound():
    from typer.testing import CliRunner

    from gaitmodels.cli import app

    text = " ".join(CliRunner().invoke(app, ["fit", "--help"], env={"COLUMNS": "400"}).output.split())
    assert "--relax-bound" in text and "--multistart" in text
    assert all(name in text for name in RELAXATIONS), [n for n in RELAXATIONS if n not in text]
    with pytest.raises(Exception, match="k_floor, k_ceiling"):
        FitOptions(relax=("floor",))


def test_a_varying_fit_above_its_twins_grf_error_says_so_and_one_below_does_not(opensim):
    """ε_G is not the objective: where the varying fit's ε_G exceeds its constant twin's (every SYNTHETIC constant-k
    gait, docs/fit_survey.py grf) its notes say so with both numbers; on opensim walk1 (V 0.069 < C 0.131) no note."""
    from gaitmodels.models.templates.fit import fit_variants
    from gaitmodels.synthetic import SyntheticWalk, synthetic_trial

    trial, _ = synthetic_trial(SyntheticWalk(stiffness_kn_per_m=15.0, speed_m_s=1.0, touchdown_angle_deg=19.0))
    target = FitTarget.from_average_cycle(average_cycle(trial, options=replace(protocol_cycle_options("gaitmodels"),
                                                                               min_cycles=1)))
    c, v = fit_variants(target, models=("bslip",))
    assert c.success and v.success and v.eps_grf > c.eps_grf
    note = [n for n in v.notes if "above the constant twin's" in n]
    assert len(note) == 1 and f"ε_G {v.eps_grf:.3f}" in note[0] and f"twin's {c.eps_grf:.3f}" in note[0]
    assert not any("twin's" in n for n in c.notes)
    c, v = fit_variants(opensim, models=("bslip",))
    assert v.eps_grf < c.eps_grf and not any("above the constant twin's" in n for n in v.notes)
