"""Figures for a paper (issue 14): every command's ``--out`` writes PNG at 300 dpi + SVG (PDF with ``--format``),
the trial's name in each file name, every figure path in its summary; axis labels carry units; legends sit outside
the data; ``study report`` names its stages. Real shared recordings, real commands, no pixels compared."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import gaitmodels as gm
from gaitmodels.cli import main
from gaitmodels.errors import InvalidParameterError
from gaitmodels.report.figures import RASTER_DPI, average_cycle_figure, figure_formats, save_figure
from conftest import shared_data

ADDBIO = ("addbio_subject4", "walking4.trc")
ADDBIO_MASS = "62.6"
GAIT2354 = ("opensim_gait2354", "subject01_walk1.trc")


def _png_dpi(path: Path) -> tuple[float, float]:
    from PIL import Image

    with Image.open(path) as im:
        assert im.format == "PNG"
        return im.info["dpi"]


def _check_figure_files(paths: list[str], stem: str, formats: tuple[str, ...]) -> None:
    """Each figure written once per format, the trial's name in its file name, PNG at 300 dpi, SVG that parses as
    XML with an ``<svg>`` root, PDF that starts with ``%PDF``."""
    figs = [Path(p) for p in paths if Path(p).suffix in (".png", ".svg", ".pdf")]
    assert figs, paths
    assert {p.suffix[1:] for p in figs} == set(formats)
    assert all(p.name.startswith(stem + "_") for p in figs), figs
    by_stem: dict[str, set[str]] = {}
    for p in figs:
        by_stem.setdefault(p.with_suffix("").name, set()).add(p.suffix[1:])
    assert all(found == set(formats) for found in by_stem.values()), by_stem  # every figure in every format
    for p in figs:
        data = p.read_bytes()
        if p.suffix == ".png":
            assert _png_dpi(p) == pytest.approx((RASTER_DPI, RASTER_DPI), abs=0.01)
        elif p.suffix == ".svg":
            assert ET.fromstring(data).tag.endswith("}svg") or ET.fromstring(data).tag == "svg"
        else:
            assert data.startswith(b"%PDF")


def _run(argv: list[str], capsys) -> dict:
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_cycles_writes_png_svg_and_pdf_with_format(tmp_path, capsys):
    path = shared_data("bmc_walk", "walk1.trc")
    doc = _run(["cycles", str(path), "--mass", "72.5", "--out", str(tmp_path)], capsys)
    _check_figure_files(doc["outputs"], "walk1", ("png", "svg"))
    doc = _run(["cycles", str(path), "--mass", "72.5", "--out", str(tmp_path / "pdf"), "--format", "pdf,png"],
               capsys)
    _check_figure_files(doc["outputs"], "walk1", ("pdf", "png"))
    summary = json.loads((tmp_path / "pdf" / "walk1_cycles_summary.json").read_text())
    assert summary["outputs"] == doc["outputs"]  # the file lists the same paths as --json


def test_fit_stiffness_rollfactor_write_every_figure_in_every_format(tmp_path, capsys):
    walk = str(shared_data(*GAIT2354))
    doc = _run(["fit", walk, "--mass", "72.6", "--leg-length", "1.067", "--stiffness", "constant",
                "--out", str(tmp_path / "fit"), "--format", "png,svg,pdf"], capsys)
    _check_figure_files(doc["figures"], "subject01_walk1", ("png", "svg", "pdf"))
    addbio = str(shared_data(*ADDBIO))
    doc = _run(["rollfactor", addbio, "--mass", ADDBIO_MASS, "--out", str(tmp_path / "rf")], capsys)
    _check_figure_files(doc["outputs"], "walking4", ("png", "svg"))
    assert len([p for p in doc["outputs"] if p.endswith(".png")]) == 2  # steps and parameters
    # the universal equations: the stem is "universal"; PDF only when asked
    doc = _run(["stiffness", "--mass", ADDBIO_MASS, "--leg-length", "0.89", "--cadence", "108", "--out",
                str(tmp_path / "st"), "--format", "pdf"], capsys)
    _check_figure_files(doc["files"], "universal", ("pdf",))
    assert len(doc["files"]) == 1 + 3  # the profile CSV, knee, hip and pelvis


def test_unknown_format_fails_before_the_work(tmp_path, capsys):
    code = main(["cycles", str(shared_data("bmc_walk", "walk1.trc")), "--mass", "72.5", "--out", str(tmp_path / "x"),
                 "--format", "png,jpeg"])
    err = capsys.readouterr().err
    assert code == 2 and "'jpeg'" in err and "png, svg, pdf" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()
    with pytest.raises(InvalidParameterError, match="no figure format"):
        figure_formats(" , ")
    assert figure_formats("SVG, png,svg") == ("svg", "png") and figure_formats(None) == ("png", "svg")


def test_save_figure_keeps_dots_in_the_stem_and_writes_deterministic_vectors(tmp_path):
    fig = Figure()
    fig.subplots().plot([0, 1], [0, 1])
    a = save_figure(fig, tmp_path / "walk1.v2_cycle", ("svg", "pdf"))
    first = [p.read_bytes() for p in a]
    b = save_figure(fig, tmp_path / "walk1.v2_cycle", "svg,pdf")
    assert [p.name for p in a] == ["walk1.v2_cycle.svg", "walk1.v2_cycle.pdf"] and a == b
    assert [p.read_bytes() for p in b] == first  # no time stamp in SVG/PDF: the same figure, the same bytes


# --- units on the axes, legends outside the data -------------------------------------------------------------------


@pytest.fixture(scope="module")
def addbio_trial():
    return gm.read_trial(shared_data(*ADDBIO), mass_kg=float(ADDBIO_MASS))


@pytest.fixture(scope="module")
def figures(addbio_trial) -> dict[str, Figure]:
    """The stiffness, roll-factor and averaged-cycle figures of one real walk (and the universal profile's)."""
    from gaitmodels.gait.averaging import average_cycle
    from gaitmodels.models.mass_spring import universal_stiffness_profile
    from gaitmodels.models.mass_spring.recording import recording_stiffness
    from gaitmodels.models.rocker.recording import analyse_recording
    from gaitmodels.report import rocker_figures, stiffness_figures

    res = recording_stiffness(addbio_trial)
    rolling = analyse_recording(addbio_trial)
    uni = universal_stiffness_profile(62.6, 0.89, 0.9)
    figs = {f"stiffness_{k}": f for k, f in stiffness_figures.recording_figures(res).items()}
    figs |= {f"universal_{k}": f for k, f in stiffness_figures.profile_figures(uni).items()}
    figs["rollfactor_steps"] = rocker_figures.steps_figure(rolling, name="walking4")
    figs["rollfactor_parameters"] = rocker_figures.parameters_figure(rolling, name="walking4")
    figs["cycle"] = average_cycle_figure(average_cycle(addbio_trial, required_cycles=1))
    return figs


def test_a_one_cycle_band_says_it_has_no_sd(figures):
    # addbio walking4 averages one cycle: no SD band, and the legend says so instead of "± SD"
    texts = [t.get_text() for t in figures["cycle"].legends[0].get_texts()]
    assert "recording (one cycle: no SD)" in texts and not any("± SD" in t for t in texts)
    camargo = gm.read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), mass_kg=74.8,
                            leg_length_m=0.95)
    many = average_cycle_figure(gm.average_cycle(camargo))
    assert "recording ± SD" in [t.get_text() for t in many.legends[0].get_texts()]


#: Axes whose label is an ordinal, not a quantity (the steps in order of heel strike).
ORDINAL = {"step (in order of heel strike)"}


def _has_unit(label: str) -> bool:
    return ("[" in label and "]" in label[label.index("["):]) or "%" in label


def test_every_axis_label_carries_its_unit(figures):
    for name, fig in figures.items():
        labelled = 0
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                if label and label not in ORDINAL:
                    assert _has_unit(label), (name, label)
                    labelled += 1
        assert labelled >= len(fig.axes), name  # at least one labelled axis per panel
    assert "% gait cycle from" in figures["cycle"].axes[-1].get_xlabel()
    texts = {t.get_text() for t in figures["cycle"].axes[0].texts}
    assert {"right toe-off", "right heel strike", "left toe-off"} <= texts or \
        {"left toe-off", "left heel strike", "right toe-off"} <= texts  # the trial's own events, named by foot


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _draw(fig: Figure) -> None:
    """Lay the figure out as saving does (a bare Figure's ``canvas.draw()`` runs no layout engine)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()


def test_no_legend_overlaps_a_data_area(figures):
    with_legend = 0
    for name, fig in figures.items():
        _draw(fig)
        legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        with_legend += bool(legends)
        for leg in legends:
            box = leg.get_window_extent()
            assert box.width > 0 and box.height > 0
            for ax in fig.axes:
                assert not _overlaps(box, ax.get_window_extent()), (name, [t.get_text() for t in leg.texts][:3])
    # every figure with curves to tell apart has a legend (the bar charts name their bars on the axis)
    assert with_legend == len(figures) - 1, with_legend


def test_the_overlap_check_catches_a_legend_inside_the_axes(figures):
    """The check above can fail: a legend at the default place inside the axes overlaps its data area."""
    fig = Figure()
    ax = fig.subplots()
    ax.plot(np.arange(3), np.arange(3), label="line")
    leg = ax.legend(loc="upper left")
    _draw(fig)
    assert _overlaps(leg.get_window_extent(), ax.get_window_extent())


# --- the study report -----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def study_db(tmp_path_factory) -> Path:
    """A study of 4 subjects × 2 speeds × 4 fit variants with stored metrics (no solver run)."""
    from gaitmodels.study import StudyStore, load_definition
    from gaitmodels.study.analyses import FIT_VARIANTS
    from gaitmodels.study.store import TaskResult

    d = tmp_path_factory.mktemp("study")
    rows = ["trial,trial_id,subject,mass_kg,leg_m,speed_label,speed_m_s"]
    rows += [f"s{s}{sp}.trc,s{s}{sp},S{s},70,0.9,{sp},{v}" for s in range(4) for sp, v in (("T03", 1.0),
                                                                                             ("T05", 1.3))]
    (d / "m.csv").write_text("\n".join(rows) + "\n")
    defn = load_definition(d / "m.csv", analyses=tuple(FIT_VARIANTS))
    rng = np.random.default_rng(7)
    with StudyStore(d / "s.sqlite") as store:
        tasks = defn.tasks()
        store.register(defn, tasks)
        for t in tasks:
            m = {"eps_com": 0.01 + 0.05 * rng.random(), "eps_grf": 0.1 + 0.05 * rng.random(),
                 "eps_timing_s": 0.02 * rng.random(), "at_bounds": 0.0}
            store.write_result(TaskResult(t.key, "done", None, m, {"status": "Solve_Succeeded", "iterations": 9}))
    return d / "s.sqlite"


def test_study_report_names_its_stages_and_writes_png_beside_svg(study_db, tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["study", "report", "--db", str(study_db), "--out", str(out), "--format", "svg,pdf"]) == 0
    captured = capsys.readouterr()
    stages = [line.removeprefix("… ") for line in captured.err.splitlines() if line.startswith("… ")]
    assert stages[:2] == ["reading the study", "tables"] and stages[-1] == "page index.html"
    assert {"figure fig3 inclusion", "figure fig4 eps com", "figure fig6 eps grf",
            "figure fig8 eps timing"} <= set(stages)  # the printer shows "_" as a space
    figs = sorted((out / "figures").iterdir())
    assert {p.suffix for p in figs} == {".png", ".svg", ".pdf"}  # PNG always: the page embeds it
    for p in figs:
        if p.suffix == ".png":
            assert _png_dpi(p) == pytest.approx((RASTER_DPI, RASTER_DPI), abs=0.01)
            assert p.with_suffix(".svg").exists() and p.with_suffix(".pdf").exists()
    assert main(["study", "report", "--db", str(study_db), "--out", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # --json: stdout holds the document, stderr stays clean
    files = json.loads(captured.out)["files"]
    assert {str(p) for p in figs if p.suffix in (".png", ".svg")} <= set(files)
    assert main(["study", "report", "--db", str(study_db), "--out", str(out), "--no-progress"]) == 0
    assert "…" not in capsys.readouterr().err


def test_study_figure_legends_sit_beside_the_panels_and_the_axes_carry_units(study_db):
    from gaitmodels.report.study_figures import metric_by_speed_figure
    from gaitmodels.study import StudyStore
    from gaitmodels.study import statistics as st

    with StudyStore(study_db, create=False) as store:
        inc = st.inclusion_map(st.fit_table(store))
    fig = metric_by_speed_figure(inc, st.compare(inc), "eps_timing_s", speed_m_s={"T03": 1.0, "T05": 1.3})
    _draw(fig)
    shown = [ax for ax in fig.axes if ax.get_visible()]
    legends = [ax.get_legend() for ax in shown if ax.get_legend() is not None]
    assert len(legends) == len(shown) == 4  # B-SLIP vs VPP (C, V), C vs V (B-SLIP, VPP)
    for leg in legends:
        for ax in shown:
            assert not _overlaps(leg.get_window_extent(), ax.get_window_extent())
    assert all(ax.get_ylabel() == r"$\varepsilon_{tp}$ [s]" for ax in shown)
    assert fig.axes[-1].get_xlabel() == "mean walking speed [m/s] (speed label)"


def test_the_overview_figure_keeps_its_legend_off_every_panel(tmp_path):
    """The one-recording overview (templates, stiffness with its bootstrap band, roll factor): one legend beneath
    the six panels, naming the variants, the legs' stiffness and its interval, and the predicted parameters."""
    from gaitmodels.models.templates.fit import FitOptions
    from gaitmodels.report.recording import analyse, overview_figure
    from gaitmodels.synthetic import SyntheticWalk, write_synthetic_recording

    walk = SyntheticWalk()
    trc, _ = write_synthetic_recording(tmp_path, walk)
    trial = gm.read_trial(trc, mass_kg=walk.mass_kg, leg_length_m=walk.rest_length_m)
    fig = overview_figure(analyse(trial, fit_options=FitOptions(max_retries=0), bootstrap=2))
    _draw(fig)
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 1
    texts = {t.get_text() for t in legends[0].texts}
    assert {"B-SLIP (C)", "VPP (V)", "left, subject", "left, subject 95% CI", "model 2 − ρ"} <= texts, texts
    for ax in fig.axes:
        assert not _overlaps(legends[0].get_window_extent(), ax.get_window_extent())
