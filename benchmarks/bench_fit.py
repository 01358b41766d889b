"""Benchmark: Kelly & Wensing 2024 template fits (B-SLIP/VPP × constant/varying) on one real gait cycle.

Per variant: the solver build time (first fit in this process), the median IPOPT solve time per fit over
``repeats`` fits after the build (all attempts of a fit; the cached solver reused, data-based initial guess), the
median wall time per fit (solve + result, metrics and the re-simulation), the median re-simulation time and its
path (``fast``: CVODES over the collocated phases, ``full``: event-driven ``solve_ivp``; docs/methods.md, "Study
speed"), and a same-run comparison
against a deliberately naive configuration of the same NLP: MX without expansion, a limited-memory Hessian and
IPOPT's default monotone barrier update, capped at ``naive_iter`` iterations. Other processes share the 2 cores:
the load average is printed before and after; run it several times and compare medians. Targets (issue 3): median
solve ≤ 0.3 s, build ≤ 2 s per variant.

Both protocols (``gaitmodels`` with the naive comparison, ``kelly2024`` with the authors' GRF smoothing before
the events and their retry rule: up to 5 solves while the objective exceeds 1e-4).

Run: ``python benchmarks/bench_fit.py [repeats] [naive_iter] [cycle]``. ``cycle`` is
``opensim`` (default: the ``opensim_gait2354`` cycle from ../shared/data, 72.6 kg, leg length 1.067 m = ASIS height
of the static trial, pelvis-marker CoM) or ``camargo`` (``camargo_treadmill``, 74.8 kg, leg length 0.95 m, CoM from
GRF integration); a synthetic periodic B-SLIP gait when the data are absent. On camargo the constant-stiffness optima
sit above the paper's 1e-4 retry threshold, so those fits take two attempts (the second confirms the optimum).

Last run (this machine, load ≈ 1, median of 5; solve s / iterations / attempts; builds 0.8–1.5 s), opensim:
gaitmodels B-SLIP C 0.094/13/1, B-SLIP V 0.128/18/1, VPP C 0.143/14/1, VPP V 0.248/21/1 (12–46× the naive set-up);
kelly2024 B-SLIP C 0.90/102/5, B-SLIP V 0.32/38/1, VPP C 1.05/83/5, VPP V 0.55/32/1 — the authors' retry rule
re-solves the constant fits from their own solution five times (their objectives stay above 1e-4), and their
formulation (element-end references, Δk̇ on its limit) needs 30–40 iterations where the gaitmodels one needs ~20.
Issue 13 (load ≈ 1.2, median of 3, opensim): gaitmodels wall 0.138 / 0.170 / 0.187 / 0.340 s per fit against solve
0.122 / 0.149 / 0.175 / 0.314 s (B-SLIP C/V, VPP C/V): the fast re-simulation takes 5–14 ms (kelly2024, full
``solve_ivp``: 30–35 ms constant, 340–390 ms varying). After the element-wise NLP (load ≈ 0.7, median of 3,
opensim): builds 0.18 / 0.19 / 0.27 / 0.29 s, solves 0.090 / 0.129 / 0.133 / 0.216 s, the same iterations and ε_C.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitmodels.models.templates.fit import FitOptions, FitTarget, fit_template, protocol_cycle_options

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
CYCLES = {  # name -> (recording, mass kg, leg length m, label)
    "opensim": (SHARED / "opensim_gait2354" / "subject01_walk1.trc", 72.6, 1.067,
                "opensim_gait2354 (real, pelvis CoM)"),
    "camargo": (SHARED / "camargo_treadmill" / "treadmill_01_01_grf.mot", 74.8, 0.95,
                "camargo_treadmill (real, CoM from GRF)"),
}
VARIANTS = (("bslip", "constant"), ("bslip", "varying"), ("vpp", "constant"), ("vpp", "varying"))


def _target(cycle: str = "opensim", protocol: str = "gaitmodels") -> tuple[FitTarget, str]:
    path, mass, leg, label = CYCLES[cycle]
    if path.exists():
        from gaitmodels.gait.averaging import average_cycle
        from gaitmodels.io import read_trial

        trial = read_trial(path)
        trial = trial.with_subject(replace(trial.subject, mass_kg=mass, leg_length_m=leg))
        return FitTarget.from_average_cycle(average_cycle(trial, options=protocol_cycle_options(protocol))), label
    from gaitmodels.models.templates import TemplateParams, find_periodic_gait, synthesize_recording

    gait = find_periodic_gait(TemplateParams(mass_kg=80.0, rest_length_m=1.0), 20.0, np.deg2rad(21.0),
                              speed_m_per_s=1.1)
    return FitTarget.from_recording(synthesize_recording(gait, com_noise_m=0.001, seed=1)), "synthetic B-SLIP"


def main(repeats: int = 5, naive_iter: int = 300, cycle: str = "opensim") -> None:
    print(f"{repeats} fits per variant after the build; load average {os.getloadavg()[0]:.2f}")
    head = (f"{'protocol':10s} {'variant':16s} {'build s':>8s} {'solve s':>8s} {'wall s':>7s} {'resim s':>7s} "
            f"{'path':>5s} {'iter':>5s} "
            f"{'att':>3s} {'ok':>3s} {'eps_C':>8s} {'at bounds':>9s} | {'naive solve':>11s} {'iter':>5s} "
            f"{'naive status':22s} {'ratio':>6s}")
    for protocol in ("gaitmodels", "kelly2024"):
        target, label = _target(cycle, protocol)
        options = FitOptions(protocol=protocol)
        print(f"cycle: {label}, protocol {protocol}, T = {target.cycle_time_s:.3f} s")
        print(head)
        print("-" * len(head))
        for model, stiffness in VARIANTS:
            first = fit_template(target, model, stiffness, options)
            solves, walls, resims = [], [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                fit = fit_template(target, model, stiffness, options)
                walls.append(time.perf_counter() - t0)
                solves.append(fit.solve_time_s)
                resims.append(fit.timings_s["resimulation"])
            solve = statistics.median(solves)
            line = (f"{protocol:10s} {model + ' ' + stiffness:16s} {first.build_time_s:8.2f} {solve:8.3f} "
                    f"{statistics.median(walls):7.3f} {statistics.median(resims):7.3f} "
                    f"{fit.timings_s['resimulation_path']:>5s} {fit.iterations:5d} {fit.attempts:3d} "
                    f"{'y' if fit.success else 'n':>3s} {fit.eps_com:8.5f} {'yes' if fit.at_bounds else 'no':>9s} | ")
            if protocol == "gaitmodels":  # the same NLP, naively configured, in the same run
                naive = replace(options, symbolic="MX", hessian="limited-memory", mu_strategy="monotone",
                                max_iter=naive_iter, max_retries=0)
                slow = fit_template(target, model, stiffness, naive)
                line += (f"{slow.solve_time_s:11.2f} {slow.iterations:5d} {slow.solver_status[:22]:22s} "
                         f"{slow.solve_time_s / (solve / fit.attempts):6.1f}")
            print(line)
    print("targets: median solve ≤ 0.3 s, build ≤ 2 s per variant; ratio = naive solve / median solve per attempt; "
          f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(*(int(a) for a in args[:2]), *args[2:3])
