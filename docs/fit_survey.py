"""The template fits on every shared recording and on SYNTHETIC gaits: the measurements behind the fit claims of
docs/methods.md ("Template models"). Run from the project root with ../shared beside it:

    python docs/fit_survey.py table                 # every variant on every target, both protocols (Markdown)
    python docs/fit_survey.py starts                # multi-start design against 20 random starts per fit
    python docs/fit_survey.py solves                # every IPOPT solve of the multi-start: iterations, CPU, inf_du
    python docs/fit_survey.py designs [CSV [NAME [PROTOCOL]]]  # start designs per fit: optimum, convergence, CPU
    python docs/fit_survey.py grf                   # ε_G of the varying fits against their constant twins, split

Targets (:func:`targets`): camargo_treadmill's steady windows (74.8 kg, L 0.95 m, GRF CoM), opensim_gait2354 walk1
(72.6 kg, L from the static trial), bmc_walk walk1/walk2 (mass ESTIMATED from walk1's force), addbio_subject4
walking1/2/4 (62.6 kg), c3d_gait Gait.c3d (mass ESTIMATED), and SYNTHETIC B-SLIP gaits made by the package.
A recording with no averageable cycle under a protocol is listed with the reason.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitmodels.constants import G
from gaitmodels.errors import GaitModelsError
from gaitmodels.gait.averaging import average_cycle
from gaitmodels.gait.cycles import CycleOptions, detect_gait_events, estimate_mass
from gaitmodels.io import read_trial
from gaitmodels.models.templates.fit import FitOptions, FitTarget, fit_template, protocol_cycle_options
from gaitmodels.trial import Trial

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def _with(trial: Trial, **subject: float) -> Trial:
    return trial.with_subject(replace(trial.subject, **subject))


def recordings() -> Iterator[tuple[str, Trial | str, dict]]:
    """(name, trial or why there is none, average_cycle kwargs) of every shared recording with a CoM."""
    camargo = _with(read_trial(DATA / "camargo_treadmill" / "treadmill_01_01_grf.mot"), mass_kg=74.8,
                    leg_length_m=0.95)
    n_windows = len(detect_gait_events(camargo, CycleOptions(min_cycles=12)).windows)
    for i in range(n_windows):
        yield f"camargo w{i + 1}", camargo, {"window": i, "min_cycles": 12}
    static = read_trial(DATA / "opensim_gait2354" / "subject01_static.trc")
    leg = float(np.mean([np.nanmean(static.markers.positions[n][:, 2]) for n in ("R.ASIS", "L.ASIS")]))
    yield "opensim walk1", _with(read_trial(DATA / "opensim_gait2354" / "subject01_walk1.trc"), mass_kg=72.6,
                                 leg_length_m=leg), {}
    bmc = DATA / "bmc_walk"
    walk1 = read_trial(bmc / "walk1.trc", forces=bmc / "walk1.forces")
    mass = estimate_mass(walk1, CycleOptions(min_cycles=1))[0]
    for k in (1, 2):
        yield f"bmc walk{k}", _with(read_trial(bmc / f"walk{k}.trc", forces=bmc / f"walk{k}.forces"),
                                    mass_kg=mass), {}
    for k in (1, 2, 4):
        yield f"addbio walking{k}", _with(read_trial(DATA / "addbio_subject4" / f"walking{k}.trc"),
                                          mass_kg=62.6), {}
    c3d = read_trial(DATA / "c3d_gait" / "Gait.c3d")
    c3d_mass = estimate_mass(c3d, CycleOptions(min_cycles=1))
    yield "c3d Gait", (_with(c3d, mass_kg=c3d_mass[0]) if c3d_mass is not None else
                       "no cycle: no body mass given or estimable from its force"), {}


def synthetic_targets() -> Iterator[tuple[str, FitTarget]]:
    """SYNTHETIC gaits (B-SLIP truth k, ℓ0 in the name) averaged as a recording is."""
    from gaitmodels.synthetic import SyntheticWalk, synthetic_trial

    for k, speed, angle in ((20.0, 1.1, 21.0), (15.0, 1.0, 19.0)):
        trial, _ = synthetic_trial(SyntheticWalk(stiffness_kn_per_m=k, speed_m_s=speed, touchdown_angle_deg=angle))
        yield f"SYNTHETIC k{k:.0f}", trial


def targets(protocol: str) -> Iterator[tuple[str, FitTarget | str]]:
    """(name, target) per recording under ``protocol``; the target is the reason text when none can be made."""
    for name, trial, kw in recordings():
        if isinstance(trial, str):
            yield name, trial
            continue
        kw = dict(kw)
        opts = protocol_cycle_options(protocol)
        if "min_cycles" in kw:
            opts = replace(opts, min_cycles=kw.pop("min_cycles"))
        else:
            opts = replace(opts, min_cycles=1)
        try:
            target = FitTarget.from_average_cycle(average_cycle(trial, options=opts, **kw))
            yield (f"{name} ({target.speed_m_s:.2f} m/s)" if name.startswith("camargo") else name), target
        except GaitModelsError as exc:
            yield name, f"no cycle: {exc}".splitlines()[0]
    for name, trial in synthetic_targets():
        opts = replace(protocol_cycle_options(protocol), min_cycles=1)
        yield name, FitTarget.from_average_cycle(average_cycle(trial, options=opts))


VARIANTS = (("bslip", "constant"), ("bslip", "varying"), ("vpp", "constant"), ("vpp", "varying"))


def table(protocols: tuple[str, ...] = ("gaitmodels", "kelly2024")) -> None:
    """Every variant on every target: status, metrics, stiffness (with its bound), bounds, multi-start."""
    from gaitmodels.models.templates.fit import fit_variants

    print("| target | protocol | variant | status | ε_C | ε_G | ε_tp [s] | k [kN/m] | ℓ0 [m] | Δk̇ at limit | "
          "\\|k̇\\| > 100 | starts (optima) | ε_C C→V |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for protocol in protocols:
        for name, t in targets(protocol):
            if isinstance(t, str):
                print(f"| {name} | {protocol} | — | {t[:80]} |" + " |" * 9)
                continue
            fits = {(f.model, f.stiffness): f for f in fit_variants(t, options=FitOptions(protocol=protocol))}
            for (model, law), f in fits.items():
                a = f.bounds_active
                red = ""
                if law == "varying":
                    red = f"{100 * (1 - f.eps_com / fits[model, 'constant'].eps_com):.0f}%"
                print(f"| {name} | {protocol} | {f.label} | {f.status} | {f.eps_com:.4f} | {f.eps_grf:.3f} | "
                      f"{f.eps_timing_s:.4f} | {f.stiffness_text()} | {f.rest_length_text()} | "
                      f"{100 * a['kdot_step_limit_fraction']:.0f}% | {100 * a['kdot_beyond_paper_fraction']:.0f}% | "
                      f"{f.n_starts} ({f.n_distinct_optima}) | {red} |", flush=True)


def starts(n_random: int = 20, protocols: tuple[str, ...] = ("gaitmodels",)) -> None:
    """Every fit's optimum against the best of ``n_random`` random starts (:func:`random_starts`): which starts of
    the design reach the best known optimum (within 1%), per fit, and the fewest that reach it everywhere."""
    from gaitmodels.models.templates.fit import START_DESIGN, fit_template, objectives_from, random_starts

    rows = []
    print("| target | protocol | variant | J fit | J best random | fit/best | starts within 1% of the best |")
    print("|---|---|---|---|---|---|---|")
    for protocol in protocols:
        opts = FitOptions(protocol=protocol, multistart=True)
        for name, t in targets(protocol):
            if isinstance(t, str):
                continue
            for model, law in VARIANTS:
                f = fit_template(t, model, law, opts)
                rand = objectives_from(t, model, law, random_starts(n_random, opts, seed=1), opts)
                ours = {k: v for k, v in f.start_objectives.items() if v is not None}
                theirs = [v for v in rand.values() if v is not None]
                known = min([*ours.values(), *theirs])
                found = [k for k, v in ours.items() if v <= known * 1.01]
                rows.append(found)
                best_random = min(theirs, default=float("nan"))
                print(f"| {name} | {protocol} | {f.label} | {min(ours.values()):.5g} | {best_random:.5g} | "
                      f"{min(ours.values()) / known:.4f} | {', '.join(found) or 'none'} |", flush=True)
    labels = ["guess", *(s.label for s in START_DESIGN), "twin"]
    print()
    print("| start | fits where it reaches the best known optimum |")
    print("|---|---|")
    for label in labels:
        print(f"| {label} | {sum(label in r for r in rows)} / {len(rows)} |")
    print(f"| any start of the design | {sum(bool(r) for r in rows)} / {len(rows)} |")


def solves(protocols: tuple[str, ...] = ("gaitmodels", "kelly2024"), out: str | None = None) -> None:
    """Every IPOPT solve of every multi-start fit (guess with its retries, the design, the twin) on every target:
    status, iterations, CPU and wall time, IPOPT's peak scaled dual infeasibility; then the distribution of the
    converged solves and of the others (the measurement behind the fail-fast limits of ``FitOptions``). ``out``: a
    CSV of the rows."""
    import pandas as pd

    from gaitmodels.models.templates.fit import clear_fit_cache

    rows = []
    for protocol in protocols:
        opts = FitOptions(protocol=protocol, multistart=True)
        for name, t in targets(protocol):
            if isinstance(t, str):
                continue
            clear_fit_cache()
            for model, law in VARIANTS:
                f = fit_template(t, model, law, opts)
                tm = f.timings_s
                for i, start in enumerate(tm["attempt_starts"]):
                    rows.append(dict(target=name, protocol=protocol, variant=f.label, start=start,
                                     status=tm["attempt_status"][i], iterations=tm["attempt_iterations"][i],
                                     cpu_s=tm["attempt_cpu"][i], wall_s=tm["attempts"][i],
                                     peak_inf_du=tm["attempt_peak_inf_du"][i]))
                    print(*rows[-1].values(), sep=" | ", flush=True)
    frame = pd.DataFrame(rows)
    if out:
        frame.to_csv(out, index=False)
    ok = frame.status.isin(("Solve_Succeeded", "Solved_To_Acceptable_Level"))
    for label, part in (("converged", frame[ok]), ("not converged", frame[~ok])):
        print(f"\n{label}: {len(part)} solves")
        print(part[["iterations", "cpu_s", "wall_s", "peak_inf_du"]].describe(percentiles=[0.5, 0.9, 0.99]).to_string())


def grf(protocol: str = "gaitmodels") -> None:
    """Where ε_G(V) > ε_G(C): ε_G per leg (the metric, both legs pooled) against the error of the summed vertical
    force (what the CoM objective constrains: m·z̈ = ΣF_z) and per phase group (double / single support), each as an
    RMSE / body weight over the points with a measured force."""
    from gaitmodels.models.templates.fit import fit_variants

    print("| target | model | ε_G C | ε_G V | summed C | summed V | DS C | DS V | SS C | SS V |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, t in targets(protocol):
        if isinstance(t, str) or t.force_z_n is None:
            continue
        fits = fit_variants(t, options=FitOptions(protocol=protocol))
        for model in ("bslip", "vpp"):
            c, v = (next(f for f in fits if f.model == model and f.stiffness == law) for law in ("constant", "varying"))
            cells = []
            for what in ("legs", "summed", "ds", "ss"):
                cells += [_grf_part(c, t, what), _grf_part(v, t, what)]
            flag = " **V > C**" if v.eps_grf > c.eps_grf else ""
            print(f"| {name} | {model}{flag} | " + " | ".join(f"{x:.3f}" for x in cells) + " |", flush=True)


def _grf_part(fit, target: FitTarget, what: str) -> float:
    """RMSE / body weight of the model's vertical force against the measured one at the model's points."""
    t = np.mod(fit.time_s, target.cycle_time_s)
    human = np.column_stack([np.interp(t, target.force_time_s, target.force_z_n[:, k]) for k in range(2)])
    model = fit.grf_z
    ds = np.isin(fit.phase_index, (0, 2))
    rows = {"legs": slice(None), "summed": slice(None), "ds": ds, "ss": ~ds}[what]
    if what == "summed":
        err = (model.sum(axis=1) - human.sum(axis=1))[:, None]
    else:
        err = (model - human)[rows]
    err = err[np.isfinite(err)]
    return float(np.sqrt(np.mean(err ** 2)) / (fit.mass_kg * G))


def _candidates():
    """The starts measured beside the current design: the previous design's stiff starts (θ_TD fixed) and a third
    stiff start with θ_TD from the hip height."""
    from gaitmodels.models.templates.fit import Start

    return (Start("k 35, ℓ0+8cm, θ 12°", k_kn_per_m=35.0, rest_length_shift_m=0.08, theta_deg=12.0, trunk_deg=8.0),
            Start("k 35, ℓ0−8cm, θ 28°", k_kn_per_m=35.0, rest_length_shift_m=-0.08, theta_deg=28.0, trunk_deg=0.0),
            Start("k 35, ℓ0+8cm, θ from hip", k_kn_per_m=35.0, rest_length_shift_m=0.08, trunk_deg=8.0))


def designs(protocol: str = "gaitmodels", out: str | None = None, only: str | None = None) -> None:
    """Start designs compared per fit (FitOptions(multistart=True, max_solve_s=10)): every solve of the current
    multi-start (guess with its retries, :data:`START_DESIGN`, the twin) and one solve from each candidate start
    (:func:`_candidates`: the previous design's stiff starts and one more), each with
    its status, CPU (``time.process_time``) and what IPOPT minimised. The best known optimum of a fit is the least
    over all of them; a start reaches it within 1%. ``only``: targets whose name contains it."""
    import pandas as pd

    from gaitmodels.models.templates.fit import CONVERGED, _initial_guess, _problem, clear_fit_cache

    opts = FitOptions(protocol=protocol, multistart=True, max_solve_s=10)
    cands = _candidates()
    rows = []
    for name, t in targets(protocol):
        if isinstance(t, str) or (only and only not in name):
            continue
        clear_fit_cache()
        for model, law in VARIANTS:
            f = fit_template(t, model, law, opts)
            tm = f.timings_s
            fit_rows = []
            for i, start in enumerate(tm["attempt_starts"]):
                label, status = start.split(", retry")[0], tm["attempt_status"][i]
                # a converged solve's objective: its start's best (a retry's own is not kept apart)
                fit_rows.append(dict(start=label, solve=start, status=status, cpu_s=tm["attempt_cpu"][i],
                                     J=f.start_objectives.get(label) if status in CONVERGED else None))
            if "twin" in f.start_objectives and "twin" not in tm["attempt_starts"]:  # kept only in the objectives
                fit_rows.append(dict(start="twin", solve="twin", status="Solve_Succeeded" if
                                     f.start_objectives["twin"] is not None else "unknown", cpu_s=float("nan"),
                                     J=f.start_objectives["twin"]))
            problem = _problem(t, model, law, opts)
            for s in cands:
                a = problem.solve(_initial_guess(problem.nlp, t, opts, s), s.label)
                fit_rows.append(dict(start=s.label, solve=s.label, status=a.status, cpu_s=a.cpu_s,
                                     J=a.nlp_objective if a.converged else None))
            best = min(r["J"] for r in fit_rows if r["J"] is not None)
            for r in fit_rows:
                r.update(target=name, variant=f.label, best=best,
                         converged=r["status"] in CONVERGED,
                         reached=r["J"] is not None and r["J"] <= best * 1.01)
                print(name, f.label, r["solve"], r["status"], f"{r['cpu_s']:.2f}", r["J"], r["reached"],
                      sep=" | ", flush=True)
            rows += fit_rows
            if out:
                pd.DataFrame(rows).to_csv(out, index=False)
    summarise_designs(pd.DataFrame(rows))


def summarise_designs(frame) -> None:
    """Per start: solves, converged, fits where it reaches the best known optimum, CPU; then per design (the guess
    with its retries, the design's starts, the twin as measured with the current design)."""
    from gaitmodels.models.templates.fit import START_DESIGN

    print("\n| start | solves | converged | reaches the best (fits) | CPU total [s] | CPU not converged [s] |")
    print("|---|---|---|---|---|---|")
    for label, part in frame.groupby("start", sort=False):
        reached = part.groupby(["target", "variant"]).reached.any()
        print(f"| {label} | {len(part)} | {int(part.converged.sum())} | {int(reached.sum())} / {len(reached)} | "
              f"{part.cpu_s.sum():.0f} | {part.cpu_s[~part.converged].sum():.0f} |")
    old = [s.label for s in _candidates()[:2]]
    new = [s.label for s in START_DESIGN]
    other = "other protocol's guess"
    designs = {"previous (θ 12° / 28°)": [*old, other], "current (START_DESIGN)": new,
               "without stiff starts": [other], "current without the other protocol's guess": new[:-1]}
    designs.update({f"{s.label}, other": [s.label, other] for s in START_DESIGN[:-1]})
    fits = list(frame.groupby(["target", "variant"], sort=False))
    print("\n| design (+ guess, twin) | solves | converged | reaches the best (fits) | CPU [s] | "
          "CPU not converged [s] |")
    print("|---|---|---|---|---|---|")
    for name, labels in designs.items():
        part = [g[g.start.isin(["guess", *labels, "twin"])] for _, g in fits]
        n, ok = sum(len(p) for p in part), sum(int(p.converged.sum()) for p in part)
        cpu = sum(p.cpu_s.sum() for p in part)
        cpu_failed = sum(p.cpu_s[~p.converged].sum() for p in part)
        print(f"| {name} | {n} | {ok} | {sum(bool(p.reached.any()) for p in part)} / {len(part)} | {cpu:.0f} | "
              f"{cpu_failed:.0f} |")


def main(argv: list[str]) -> None:
    what = argv[0] if argv else "table"
    if what == "list":
        for protocol in ("gaitmodels", "kelly2024"):
            for name, t in targets(protocol):
                print(protocol, name, t if isinstance(t, str) else f"T {t.cycle_time_s:.3f} s")
    elif what == "table":
        table()
    elif what == "starts":
        starts(int(argv[1]) if len(argv) > 1 else 20)
    elif what == "solves":
        solves(out=argv[1] if len(argv) > 1 else None)
    elif what == "grf":
        grf()
    elif what == "designs":
        designs(argv[3] if len(argv) > 3 else "gaitmodels", out=argv[1] if len(argv) > 1 else None,
                only=argv[2] if len(argv) > 2 and argv[2] else None)
    else:
        raise SystemExit(f"unknown command {what!r}: list, table, starts, solves or grf")


if __name__ == "__main__":
    main(sys.argv[1:])
