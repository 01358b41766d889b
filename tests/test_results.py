"""The result protocol (gaitmodels._result) on a real recording, and the template variants defined once."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from conftest import shared_data

SRC = Path(__file__).resolve().parents[1] / "src" / "gaitmodels"
UNIT = re.compile(r"_(m|n|s|m_s|kg|rad|deg|hz|kn_per_m|kn_per_m_s|n_per_m|steps_per_s|steps_per_min|fraction|pct)$")
DIMENSIONLESS = {"cycle_fraction", "roll_factor", "phase", "model", "stiffness", "variant", "style", "step",
                 "side", "foot", "dynamics", "double_support_fraction", "step_to_foot_ratio", "index"}


@pytest.fixture(scope="module")
def results():
    import gaitmodels as gm
    from gaitmodels.models.templates.fit import FitOptions

    trial = gm.read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"), mass_kg=72.6, leg_length_m=1.067)
    cycle = gm.average_cycle(trial)
    fits = gm.fit_templates(cycle, models=("bslip",), options=FitOptions(max_retries=0))
    rolling = gm.roll_factor(cycle)
    prediction = gm.rocker_model(foot_length_m=0.26, leg_length_m=0.95, roll_factor=np.array([1.3, 1.5, 1.8]))
    universal = gm.universal_stiffness(mass_kg=72.6, leg_length_m=1.067, cadence_steps_per_min=120 / cycle.duration_s)
    walk = gm.read_trial(shared_data("addbio_subject4", "walking4.trc"), mass_kg=62.6, leg_length_m=0.89)
    own = gm.vertical_stiffness(gm.average_cycle(walk))  # gait2354 has no hip/knee markers while walking
    return {"cycle": cycle, "fit": fits[0], "fits": fits, "rolling": rolling, "prediction": prediction,
            "universal": universal, "own": own}


@pytest.mark.parametrize("name, panels", [("cycle", 3), ("fit", 4), ("fits", 4), ("rolling", 1),
                                          ("prediction", 4), ("universal", 3), ("own", 3)])
def test_every_result_has_the_protocol(results, name, panels):
    from gaitmodels._result import Result

    r = results[name]
    assert isinstance(r, Result)
    assert len(repr(r)) < 1000 and repr(r).startswith(type(r).__name__ + "(")
    d = r.to_dict()
    json.dumps(d, allow_nan=False)  # plain JSON: NaN and inf are None
    df = r.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) > 0
    for col in df.columns:  # tidy, the unit in every numeric column's name
        if pd.api.types.is_numeric_dtype(df[col]) and not pd.api.types.is_bool_dtype(df[col]) \
                and col not in DIMENSIONLESS:
            assert UNIT.search(col) or col.endswith("_sd_m") or col.startswith("steps_"), (name, col)
    fig = r.plot()
    assert isinstance(fig, Figure) and len([a for a in fig.axes if a.get_visible()]) == panels
    # drawn into the user's own axes: the same Figure comes back, with lines on those axes
    from gaitmodels.report.figures import subplots

    own, axes = subplots(panels, 1, figsize=(4, 2 * panels))
    back = r.plot(ax=axes)
    assert back is own and all(a.lines or a.patches or a.collections for a in np.atleast_1d(axes))


def test_plot_refuses_the_wrong_number_of_axes(results):
    from gaitmodels.errors import InvalidParameterError
    from gaitmodels.report.figures import subplots

    _, ax = subplots(1, 1, figsize=(3, 3))
    with pytest.raises(InvalidParameterError, match="3 panel"):
        results["cycle"].plot(ax=ax)


def test_result_numbers_agree_with_their_arrays(results):
    fit, fits, rolling = results["fit"], results["fits"], results["rolling"]
    df = fit.to_dataframe()
    assert np.array_equal(df["com_z_m"].to_numpy(), fit.com[:, 1])
    assert fits["B-SLIP (C)"] is fits[0] and fits["bslip-v"].stiffness == "varying"
    stacked = fits.to_dataframe()
    assert len(stacked) == sum(len(f.time_s) for f in fits) and set(stacked["variant"]) == {"B-SLIP (C)",
                                                                                             "B-SLIP (V)"}
    d = fits.to_dict()
    assert d["target"]["mass_kg"] == 72.6 and [f["eps_com"] for f in d["fits"]] == [f.eps_com for f in fits]
    steps = rolling.to_dataframe()
    assert len(steps) == rolling.steps.n_steps
    assert np.nanmedian(steps["roll_factor"]) == pytest.approx(rolling.median_roll_factor)
    pred = results["prediction"].to_dataframe()
    assert pred["roll_factor"].tolist() == [1.3, 1.5, 1.8] and (pred["leg_length_m"] == 0.95).all()
    cyc = results["cycle"].to_dict()
    assert cyc["n_cycles"] == results["cycle"].n_cycles and cyc["cycle_duration_s"] > 0.8


def test_variants_are_defined_once():
    from gaitmodels.models.templates import variants as v
    from gaitmodels.study.analyses import FIT_VARIANTS
    from gaitmodels.study.statistics import COMPARISONS, VARIANTS

    assert [x.label for x in v.VARIANTS] == ["B-SLIP (C)", "B-SLIP (V)", "VPP (C)", "VPP (V)"] == list(VARIANTS)
    assert list(FIT_VARIANTS) == ["fit-bslip-c", "fit-bslip-v", "fit-vpp-c", "fit-vpp-v"]
    # Kelly & Wensing 2024 Table 2 order
    assert COMPARISONS == (("B-SLIP (C)", "B-SLIP (V)"), ("VPP (C)", "VPP (V)"), ("B-SLIP (C)", "VPP (C)"),
                           ("B-SLIP (V)", "VPP (V)"))
    vpp = v.body("vpp")
    assert vpp.trunk and vpp.z_max_m(1.0, 0.1) == pytest.approx(1.65) and v.body("bslip").z_max_m(1.0, 0.1) == 2.0
    x, z = vpp.hip(0.0, 1.0, 0.1, 0.1)  # eq. 2
    assert x == pytest.approx(-0.1 * np.sin(0.1)) and z == pytest.approx(1 - 0.1 * np.cos(0.1))
    from gaitmodels.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="bslip, vpp"):
        v.variant("slip", "constant")
    # nothing outside the variant definitions and the equations switches on a template's or a law's name
    pattern = re.compile(r"""[!=]= *["'](bslip|vpp|constant|varying)["']|["'](bslip|vpp)["'] *[!=]=""")
    allowed = {SRC / "models" / "templates" / "dynamics.py", SRC / "models" / "templates" / "variants.py"}
    offenders = [f"{p.relative_to(SRC)}:{i}" for p in SRC.rglob("*.py") if p not in allowed
                 for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if pattern.search(line)]
    assert not offenders, offenders


def test_template_package_imports_without_casadi():
    import subprocess
    import sys

    code = ("import sys, gaitmodels.models.templates.variants, gaitmodels.cli\n"
            "print('casadi' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr


def test_a_fit_without_its_target_still_draws(results):
    fit = replace(results["fit"])
    fig = fit.plot()
    assert fig.legends and any(line.get_label() == "human" for line in fig.axes[0].lines)  # legend outside the data
    assert fig.axes[-1].get_xlabel().startswith("% gait cycle")
