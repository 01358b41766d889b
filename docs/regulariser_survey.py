"""Trade-off of the varying-stiffness fits' Δk̇ regulariser (``FitOptions.kdot_change_penalty`` p) and double-support
k̇ bound (``kdot_max_ds_kn_per_m_s`` b) on every fit target of docs/fit_survey.py, gaitmodels protocol
(docs/methods.md, "Fit protocols", the Δk̇ regulariser paragraph). Run from the project root with ../shared beside it:

    python docs/regulariser_survey.py                 # p ∈ {1e-5, 1e-4, 1e-3, 1e-2} × b ∈ {500, 200, 100}
    python docs/regulariser_survey.py --p 1e-5,1e-4,2e-4,3e-4,5e-4,1e-3,3e-3,1e-2 --b 500,300,200,100  # extended

Both varying variants (B-SLIP V, VPP V) are fitted on every target for each (p, b); the constant twins once per target
with the default options (≈ 45 s per (p, b) on one core). Per element, k̇ is ``stiffness_rate_kn_per_m_s`` at the
element's first point (rows ``arange(4 N)·d + 1``); "Δk̇ on its limit" counts the pairs of neighbouring elements
inside a phase, per stance leg, whose |Δk̇| is within :data:`TOL` of ``kdot_step_limit_kn_per_m_s`` (10 kN/m/s). The
pre-swing k̇ is the trailing leg's (leg B, column 1) k̇ in DS1's first element. The recommended (p, b) meets, on every
target and for both variants, Δk̇ on its limit in ≤ 10% of the pairs, ε_C ≤ 0.004 and ε_C ≥ 70% below the constant
twin's, with the smallest median ε_C (then the smallest max ε_C). When none does, the survey lists the criteria a fit
fails at every (p, b) of the grid (out of the regulariser's reach: e.g. the SYNTHETIC gaits are constant-k B-SLIP
walks, whose constant twin is already near exact, so the 70% reduction cannot be had there) and names as the closest
the (p, b) with the smallest sum, over the other criteria of every fit, of the relative shortfall (share/0.10 − 1,
ε_C/0.004 − 1, 1 − reduction/0.70).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fit_survey import targets  # noqa: E402

from gaitmodels.models.templates.fit import FitOptions, TemplateFit, fit_template  # noqa: E402

TOL = 1e-3
"""kN/m/s: a |Δk̇| within this of the 10 kN/m/s limit (relative 1e-4) is on the limit; a |k̇| more than this above
100 kN/m/s is beyond the paper's printed bound."""
PAPER_KDOT = 100.0
MODELS = (("bslip", "B-SLIP (V)"), ("vpp", "VPP (V)"))
DEFAULT = (1e-5, 500.0)
MAX_LIMIT_SHARE, MAX_EPS_C, MIN_REDUCTION = 0.10, 0.004, 0.70


def metrics(fit: TemplateFit, twin: TemplateFit, opts: FitOptions) -> dict:
    n_el, d = opts.n_elements, opts.degree
    rows = np.arange(4 * n_el) * d + 1  # each element's first collocation point
    kdot, phase = fit.stiffness_rate_kn_per_m_s[rows], fit.phase_index[rows]
    assert np.array_equal(phase, np.repeat(np.arange(4), n_el))
    on = pairs = 0
    for ph in range(4):
        for leg in (0, 1):
            el = kdot[phase == ph, leg]
            if np.all(np.isfinite(el)):  # a stance leg of this phase
                step = np.abs(np.diff(el))
                on += int(np.sum(step >= opts.kdot_step_limit_kn_per_m_s - TOL))
                pairs += step.size
    stance = kdot[np.isfinite(kdot)]
    k_min, k_max = fit.stiffness_range_kn_per_m()
    return {
        "success": fit.success, "status": fit.status, "reasons": fit.reasons,
        "eps_c": fit.eps_com, "eps_g": fit.eps_grf, "eps_c_const": twin.eps_com,
        "reduction": 1 - fit.eps_com / twin.eps_com,
        "limit_share": on / pairs, "k_min": k_min, "k_max": k_max,
        "preswing": float(fit.stiffness_rate_kn_per_m_s[1, 1]),
        "beyond_paper": float(np.mean(np.abs(stance) > PAPER_KDOT + TOL)),
    }


def shortfalls(m: dict) -> dict[str, float]:
    """Relative shortfall per criterion (0 when met)."""
    return {"Δk̇": max(0.0, m["limit_share"] / MAX_LIMIT_SHARE - 1), "ε_C": max(0.0, m["eps_c"] / MAX_EPS_C - 1),
            "reduction": max(0.0, 1 - m["reduction"] / MIN_REDUCTION)}


def failures(m: dict, skip: frozenset[str] = frozenset()) -> list[str]:
    """The criteria ``m`` fails, but those in ``skip``."""
    text = {"Δk̇": f"Δk̇ {100 * m['limit_share']:.1f}%", "ε_C": f"ε_C {m['eps_c']:.4f}",
            "reduction": f"reduction {100 * m['reduction']:.0f}%"}
    return [text[c] for c, short in shortfalls(m).items() if short > 0 and c not in skip]


def meets(m: dict) -> bool:
    return not failures(m)


def nanmax(values: list[float]) -> float:
    a = np.asarray(values, float)
    return float(np.nanmax(a)) if np.isfinite(a).any() else float("nan")


def summary_row(p: float, b: float, ms: list[dict]) -> str:
    eps = [m["eps_c"] for m in ms]
    pre = max((m["preswing"] for m in ms), key=abs)
    return (f"| {p:g} | {b:g} | {max(eps):.4f} | {np.median(eps):.4f} | {nanmax([m['eps_g'] for m in ms]):.3f} | "
            f"{100 * max(m['limit_share'] for m in ms):.0f}% | {min(m['k_min'] for m in ms):.1f}–"
            f"{max(m['k_max'] for m in ms):.1f} | {pre:.0f} | {100 * max(m['beyond_paper'] for m in ms):.0f}% | "
            f"{100 * min(m['reduction'] for m in ms):.0f}% | {sum(not m['success'] for m in ms)} | "
            f"{sum(m['eps_c'] > MAX_EPS_C for m in ms)} | {sum(meets(m) for m in ms)}/{len(ms)} |")


def per_target_table(p: float, b: float, rows: list[tuple[str, str, dict]]) -> None:
    print(f"\n### Per target, p = {p:g}, b = {b:g}\n")
    print("| target | variant | ε_C | ε_C (C) | reduction | ε_G | Δk̇ on limit | k [kN/m] | pre-swing k̇ | "
          "\\|k̇\\| > 100 | status | fails |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, label, m in rows:
        status = m["status"] if m["success"] else "NOT success: " + "; ".join(m["reasons"])
        print(f"| {name} | {label} | {m['eps_c']:.4f} | {m['eps_c_const']:.4f} | {100 * m['reduction']:.0f}% | "
              f"{m['eps_g']:.3f} | {100 * m['limit_share']:.0f}% | {m['k_min']:.1f}–{m['k_max']:.1f} | "
              f"{m['preswing']:.0f} | {100 * m['beyond_paper']:.0f}% | {status} | "
              f"{', '.join(failures(m)) or '—'} |")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--p", default="1e-5,1e-4,1e-3,1e-2", help="penalties, comma-separated")
    parser.add_argument("--b", default="500,200,100", help="DS k̇ bounds [kN/m/s], comma-separated")
    args = parser.parse_args(argv)
    grid = [(float(p), float(b)) for p in args.p.split(",") for b in args.b.split(",")]
    if DEFAULT not in grid:
        grid.append(DEFAULT)
    fits = [(name, t) for name, t in targets("gaitmodels") if not isinstance(t, str)]
    twins = {(name, model): fit_template(t, model, "constant", FitOptions()) for name, t in fits
             for model, _ in MODELS}
    results: dict[tuple[float, float], list[tuple[str, str, dict]]] = {}
    for p, b in grid:
        opts = FitOptions(kdot_change_penalty=p, kdot_max_ds_kn_per_m_s=b)
        results[(p, b)] = [(name, label, metrics(fit_template(t, model, "varying", opts), twins[(name, model)], opts))
                           for name, t in fits for model, label in MODELS]
        print(f"done p = {p:g}, b = {b:g}", file=sys.stderr, flush=True)

    print(f"## Δk̇ regulariser p × DS k̇ bound b, gaitmodels protocol: {len(fits)} targets × 2 varying variants\n")
    print(f"Targets: {', '.join(name for name, _ in fits)}. On the limit: |Δk̇| ≥ 10 − {TOL:g} kN/m/s, pairs of "
          "neighbouring elements inside a phase per stance leg. Pre-swing k̇: the largest-magnitude (signed) "
          "trailing-leg k̇ in DS1's first element; reduction: the smallest 1 − ε_C(V)/ε_C(C) over the fits.\n")
    print("| p | b | ε_C max | ε_C median | ε_G max | Δk̇ on limit max | k range [kN/m] | pre-swing k̇ | "
          "\\|k̇\\| > 100 max | ε_C reduction min | not success | ε_C > 0.004 | meet all |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (p, b), rows in results.items():
        print(summary_row(p, b, [m for _, _, m in rows]))

    def key(pb: tuple[float, float]) -> tuple:
        eps = [m["eps_c"] for _, _, m in results[pb]]
        return float(np.median(eps)), max(eps)

    passing = [pb for pb, rows in results.items() if all(meets(m) for _, _, m in rows)]
    if passing:
        best = min(passing, key=key)
        print(f"\n**Met on every target by** {', '.join(f'({p:g}, {b:g})' for p, b in passing)}; **recommended** "
              f"(smallest median ε_C): p = {best[0]:g}, b = {best[1]:g}.")
    else:
        fits_vs = [(name, label) for name, label, _ in next(iter(results.values()))]
        out_of_reach = {fv: frozenset(c for c in ("Δk̇", "ε_C", "reduction")
                                      if all(shortfalls(rows[i][2])[c] > 0 for rows in results.values()))
                        for i, fv in enumerate(fits_vs)}

        def residual(pb: tuple[float, float]) -> float:
            return sum(short for (_, _, m), fv in zip(results[pb], fits_vs)
                       for c, short in shortfalls(m).items() if c not in out_of_reach[fv])

        best = min(results, key=lambda pb: (residual(pb), key(pb)))
        print("\n**No (p, b) meets every criterion on every target.** Failed at every (p, b) of the grid: "
              + "; ".join(f"{name} {label} ({', '.join(sorted(c))})" for (name, label), c in out_of_reach.items()
                          if c) + ".")
        print(f"\nThe other failures per (p, b) [sum of relative shortfalls]; **closest**: p = {best[0]:g}, "
              f"b = {best[1]:g}.\n")
        for pb, rows in results.items():
            fails = [f"{name} {label} ({', '.join(failures(m, out_of_reach[(name, label)]))})"
                     for name, label, m in rows if failures(m, out_of_reach[(name, label)])]
            print(f"- ({pb[0]:g}, {pb[1]:g}) [{residual(pb):.2f}]: " + ("; ".join(fails) or "none"))

    print("\n### Varying fits that are not `success`\n")
    bad = [f"- ({p:g}, {b:g}) {name} {label}: {'; '.join(m['reasons'])}" for (p, b), rows in results.items()
           for name, label, m in rows if not m["success"]]
    print("\n".join(bad) or "none")

    print("\n### Constant twins (default options)\n")
    print("| target | model | ε_C | k [kN/m] | attempts | status |")
    print("|---|---|---|---|---|---|")
    for (name, model), f in twins.items():
        k_min, k_max = f.stiffness_range_kn_per_m()
        print(f"| {name} | {model} | {f.eps_com:.4f} | {k_min:.1f} | {f.attempts} | "
              f"{f.status if f.success else 'NOT success: ' + '; '.join(f.reasons)} |")
    for pb in dict.fromkeys([best, DEFAULT]):
        per_target_table(*pb, results[pb])


if __name__ == "__main__":
    main(sys.argv[1:])
