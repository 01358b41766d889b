"""Study speed (issue 13): every speed-up gives the same numbers as the path it replaces, on real shared cycles.

The default ``gaitmodels`` protocol re-simulates with CVODES over the collocated phases (``resimulation="fast"``)
and keeps an optimum IPOPT confirmed (``retry_rule="converged"``); ``FitOptions(resimulation="full",
retry_rule="paper")`` restores the event-driven ``solve_ivp`` check and the paper's retries (docs/methods.md,
"Study speed"). The study runs the longest trial first and prints its rate and expected end.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.models.templates.fit import FitOptions, FitTarget, fit_template, protocol_cycle_options

SLOW = FitOptions(resimulation="full", retry_rule="paper")


def _target(path, mass: float, leg: float) -> FitTarget:
    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.io import read_trial

    trial = read_trial(path)
    trial = trial.with_subject(replace(trial.subject, mass_kg=mass, leg_length_m=leg))
    return FitTarget.from_average_cycle(average_cycle(trial, options=protocol_cycle_options("gaitmodels")))


def _same_numbers(fast, slow) -> None:
    for name in ("eps_com", "eps_com_authors", "eps_grf", "eps_timing_s", "rest_length_m", "objective"):
        assert getattr(fast, name) == pytest.approx(getattr(slow, name), rel=1e-6, abs=1e-9), name
    np.testing.assert_allclose(fast.stiffness_range_kn_per_m(), slow.stiffness_range_kn_per_m(), rtol=1e-6)
    np.testing.assert_allclose(fast.stiffness_kn_per_m, slow.stiffness_kn_per_m, rtol=1e-6, atol=1e-6)
    assert fast.success and slow.success and fast.checks == slow.checks and fast.status == slow.status


@pytest.mark.parametrize("recording, model, stiffness",
                         [("camargo", "bslip", "constant"), ("opensim", "vpp", "varying")])
def test_speed_ups_give_the_same_numbers(recording, model, stiffness):
    if recording == "camargo":  # 38 cycles; its constant optimum sits above 1e-4, so the paper's rule retries
        target = _target(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), 74.8, 0.95)
    else:  # one cycle; varying: 100 k̇ breaks, where the event-driven solve_ivp is slowest
        target = _target(shared_data("opensim_gait2354", "subject01_walk1.trc"), 72.6, 1.067)
    fast = fit_template(target, model, stiffness)
    slow = fit_template(target, model, stiffness, SLOW)
    _same_numbers(fast, slow)
    assert fast.timings_s["resimulation_path"] == "fast" and slow.timings_s["resimulation_path"] == "full"
    # the two forward checks agree on the deviation to within 10 µm (both far inside the 5 mm tolerance) and on the
    # phase durations to 0.1 ms; the fast one integrates the collocated durations, the full one locates the events
    assert abs(fast.resim_max_deviation_m - slow.resim_max_deviation_m) < 1e-5
    np.testing.assert_allclose(fast.resim_phase_durations_s, slow.resim_phase_durations_s, atol=1e-4)
    if stiffness == "constant":  # the paper's rule re-solves IPOPT's optimum and finds it again
        assert fast.attempts == 1 and slow.attempts >= 2 and fast.objective > FitOptions().retry_threshold
        assert len(slow.timings_s["attempts"]) == slow.attempts


@pytest.mark.parametrize("model, stiffness", [("vpp", "varying"), ("bslip", "constant")])
def test_element_wise_derivatives_fit_as_casadi_own_derivatives_on_a_real_cycle(model, stiffness):
    # the solver's Jacobian and Hessian are sums of per-element SX derivatives (nlp.py); the MX configuration lets
    # CasADi differentiate the same NLP itself: the same iterations and the same fit
    target = _target(shared_data("opensim_gait2354", "subject01_walk1.trc"), 72.6, 1.067)
    ours = fit_template(target, model, stiffness)
    casadi_own = fit_template(target, model, stiffness, FitOptions(symbolic="MX"))
    _same_numbers(ours, casadi_own)
    assert ours.iterations == casadi_own.iterations


def test_fast_resimulation_hands_a_near_event_to_the_full_one():
    from gaitmodels.models.templates.fit import GUARD_MARGIN_M, _guard_fires_early

    t = np.linspace(0.0, 1.0, 101)
    assert not _guard_fires_early(t - 1.0, ends_phase=True)  # rises to 0 at the phase end: the expected event
    assert _guard_fires_early(t - 0.9, ends_phase=True)  # fires at 90% of the phase
    assert _guard_fires_early(t - 1.0 + 1e-3, ends_phase=True)  # not at 0 at the end (the full one decides)
    dip = -0.5 * GUARD_MARGIN_M - 0.1 * (t - 0.5) ** 2  # a near miss between the points, mid-phase
    assert _guard_fires_early(dip, ends_phase=False) and not _guard_fires_early(dip - 0.01, ends_phase=False)
    assert not _guard_fires_early(0.2 - t, ends_phase=False)  # moving away from its event
    assert _guard_fires_early(t - 0.5, ends_phase=False)  # a crossing of a guard that must not fire


def test_longest_trial_first_and_progress_rate(tmp_path):
    from gaitmodels.cli.study import StudyProgress
    from gaitmodels.study.definition import Task, TrialSpec
    from gaitmodels.study.execution import _chunks

    def spec(name: str, size: int) -> TrialSpec:
        path = tmp_path / f"{name}.mot"
        path.write_bytes(b"x" * size)
        return TrialSpec(name, path)

    small, big = spec("small", 10), spec("big", 3_000_000)
    pairs = [(small, "cycles"), (small, "fit-vpp-v"), (big, "cycles"), (big, "fit-vpp-v"), (big, "fit-bslip-c")]
    tasks = [Task(f"k{i}", trial, name, {}) for i, (trial, name) in enumerate(pairs, start=1)]
    chunks = _chunks(tasks)
    assert [c[0].trial.trial_id for c in chunks] == ["big", "small"]  # two fits before one, whatever the order
    assert [t.key for t in chunks[0]] == ["k3", "k4", "k5"]  # a trial's tasks stay together, in their order
    progress = StudyProgress(enabled=False)
    assert progress.rate_text(0, 10) == ""
    progress.t0 = time.time() - 10.0
    text = progress.rate_text(20, 40)  # 2 tasks/s, 40 left: ends 20 s from now
    assert " 2.00 tasks/s" in text
    assert text.endswith(time.strftime("%H:%M:%S", time.localtime(time.time() + 20)))
