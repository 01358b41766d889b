"""The library as a notebook user meets it: imports leave matplotlib alone, the layers hold."""

from __future__ import annotations

import subprocess
import sys


def test_importing_gaitmodels_leaves_the_matplotlib_backend_alone():
    # a notebook's backend must survive `import gaitmodels...`: every module imported, the backend unchanged
    code = ("import importlib, pkgutil, matplotlib\n"
            "matplotlib.use('svg')\n"
            "import gaitmodels\n"
            "for m in pkgutil.walk_packages(gaitmodels.__path__, 'gaitmodels.'):\n"
            "    importlib.import_module(m.name)\n"
            "print(matplotlib.get_backend())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "svg", out.stderr


def test_layer_contracts_hold():
    # pyproject.toml [tool.importlinter]: io → gait → models → synthetic → study → report → cli; models never import
    # io; the core below all
    import shutil
    from pathlib import Path

    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([exe, "--no-cache"], capture_output=True, text=True, cwd=root)
    assert out.returncode == 0 and "0 broken" in out.stdout, out.stdout[-2000:] + out.stderr[-2000:]


def test_subject_validates_its_own_values():
    import pytest

    from gaitmodels import Subject
    from gaitmodels.errors import InvalidParameterError, UnitsError

    s = Subject(mass_kg=72, leg_length_m=0.95, height_m=1.78, foot_length_m=0.26, sex="male")
    assert s.mass_kg == 72.0 and isinstance(s.mass_kg, float) and s.weight_n == pytest.approx(72 * 9.81)
    with pytest.raises(InvalidParameterError, match="mass_kg must be a positive number of kg"):
        Subject(mass_kg=-5)
    with pytest.raises(UnitsError, match=r"leg_length_m = 900 m is outside the human range 0.3–1.5 m"):
        Subject(leg_length_m=900)  # millimetres
    with pytest.raises(UnitsError, match="height_m = 178 m"):
        Subject(height_m=178)  # centimetres
    with pytest.raises(InvalidParameterError, match="number of m"):
        Subject(foot_length_m="0.26")
    with pytest.raises(InvalidParameterError, match="sex"):
        Subject(sex="m")


def test_reprs_are_short():
    # a notebook prints results, not 12,000 characters of arrays
    from dataclasses import replace

    from conftest import shared_data
    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.io import read_trial
    from gaitmodels.models.mass_spring import universal_stiffness_profile
    from gaitmodels.models.templates.fit import FitOptions, FitTarget, fit_template

    trial = read_trial(shared_data("opensim_gait2354", "subject01_walk1.trc"))
    trial = trial.with_subject(replace(trial.subject, mass_kg=72.6, leg_length_m=1.067))
    avg = average_cycle(trial)
    target = FitTarget.from_average_cycle(avg)
    fit = fit_template(target, "bslip", "constant", FitOptions(max_retries=0))
    profile = universal_stiffness_profile(70.0, 0.9, 0.9)
    for obj in (trial, trial.markers, trial.plates[0], avg, target, fit, profile):
        text = repr(obj)
        assert len(text) < 1000 and text.startswith(type(obj).__name__ + "("), text[:200]
        assert "array(" in text or obj is trial  # arrays appear as their shapes
    assert "'subject01_walk1.trc'" in repr(trial) and "status='converged" in repr(fit)


def _readme_python_block() -> str:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    start = text.index("```python\n") + len("```python\n")
    return text[start:text.index("```", start)]


def test_readme_python_block_runs_as_written_and_matches_the_cli(capsys, monkeypatch):
    import json
    from pathlib import Path

    import gaitmodels as gm
    from conftest import shared_data
    from gaitmodels.cli import main

    path = str(shared_data("addbio_subject4", "walking4.trc"))  # fails under CI when the recording is absent
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    scope: dict = {}
    exec(compile(_readme_python_block(), "README.md", "exec"), scope)  # noqa: S102 - the README's own code
    scope["fit_templates_result"] = gm.fit_templates(scope["cycle"])
    printed = capsys.readouterr().out
    assert printed.count("eps_C") == 4 and "median roll factor" in printed and "pelvis E_pp" in printed
    # the same numbers whichever way they are asked for: the API against the CLI's JSON
    api_fit = gm.fit_templates(scope["cycle"], models=("bslip",), stiffness=("constant",))[0]
    assert main(["fit", path, "--mass", "62.6", "--leg-length", "0.89", "--stiffness", "constant", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["eps_com"] == api_fit.eps_com and cli["eps_grf"] == api_fit.eps_grf
    assert cli["status"] == api_fit.status
    # a varying fit does not depend on which other variants were asked for (the README fitted all four)
    readme_v = next(f for f in scope["fit_templates_result"] if f.model == "bslip" and f.stiffness == "varying")
    assert main(["fit", path, "--mass", "62.6", "--leg-length", "0.89", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["eps_com"] == readme_v.eps_com
    assert main(["stiffness", path, "--mass", "62.6", "--json"]) == 0
    stiff = json.loads(capsys.readouterr().out)
    assert stiff["pelvis_error_pp"]["subject"] == scope["knee_hip"].validation["subject"].e_pp


def test_public_api_is_documented_and_its_examples_run():
    import doctest

    import gaitmodels as gm
    from gaitmodels import api

    for name in gm._API:
        func = getattr(gm, name)
        assert name in gm.__doc__ and "Examples" in func.__doc__ and "Parameters" in func.__doc__, name
    result = doctest.testmod(api, extraglobs={"gm": gm}, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted >= 2


def test_quickstart_notebook_runs_as_written(monkeypatch):
    # docs/quickstart.ipynb: every code cell, in order, in one namespace, from docs/ (as Jupyter runs it)
    import json
    from pathlib import Path

    import matplotlib
    from matplotlib.figure import Figure

    from conftest import shared_data

    shared_data("addbio_subject4", "walking4.trc")  # fails under CI when the recording is absent
    docs = Path(__file__).resolve().parents[1] / "docs"
    cells = [c for c in json.loads((docs / "quickstart.ipynb").read_text(encoding="utf-8"))["cells"]
             if c["cell_type"] == "code"]
    assert len(cells) >= 8 and all(not c["outputs"] for c in cells)  # committed without outputs
    monkeypatch.chdir(docs)
    backend = matplotlib.get_backend()
    scope: dict = {}
    shown = []
    for cell in cells:
        *body, last = "".join(cell["source"]).rstrip().split("\n")
        exec(compile("\n".join(body), "quickstart.ipynb", "exec"), scope)  # noqa: S102 - the notebook's own code
        shown.append(eval(compile(last, "quickstart.ipynb", "eval"), scope)  # the cell's displayed value
                     if not last.startswith((" ", "print(", "for ", "import ")) else None)
    figures = [v for v in shown if isinstance(v, Figure)]
    assert len(figures) >= 5 and matplotlib.get_backend() == backend
    assert len(scope["fits"]) == 4 and all(f.checks["converged"] for f in scope["fits"])
    assert 1.2 < scope["rolling"].median_roll_factor < 2.0 and scope["cycle"].n_cycles >= 1
