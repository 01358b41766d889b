"""``result.plot(ax=None)`` for every result type: one :func:`functools.singledispatch` function, one registration
per type (the figures are in :mod:`.figures`, :mod:`.template_figures`, :mod:`.stiffness_figures`,
:mod:`.rocker_figures`). The results reach this module by name (:mod:`gaitmodels._result`), so the models never
import the report layer.

Every figure is a :class:`matplotlib.figure.Figure` made without pyplot; ``ax`` is None (a new Figure) or the Axes
to draw into (a sequence of as many Axes as the figure has panels).
"""

from __future__ import annotations

from functools import singledispatch
from typing import Any

from matplotlib.figure import Figure

from gaitmodels.errors import InvalidParameterError
from gaitmodels.gait.averaging import AverageCycle
from gaitmodels.models.mass_spring import StiffnessProfile
from gaitmodels.models.mass_spring.recording import RecordingStiffness
from gaitmodels.models.rocker import RollFactorPrediction
from gaitmodels.models.rocker.recording import RecordingAnalysis
from gaitmodels.models.templates.fit import TemplateFit, TemplateFits
from gaitmodels.report import rocker_figures, stiffness_figures, template_figures
from gaitmodels.report.figures import average_cycle_figure
from gaitmodels.report.recording import RecordingReport, overview_figure


@singledispatch
def plot(result: Any, ax: Any = None, **kwargs: Any) -> Figure:
    """The figure of ``result`` (see the registered types)."""
    raise TypeError(f"no figure for {type(result).__name__}")


@plot.register
def _(result: AverageCycle, ax: Any = None, **kwargs: Any) -> Figure:
    return average_cycle_figure(result, ax, **kwargs)


@plot.register
def _(result: TemplateFit, ax: Any = None, **kwargs: Any) -> Figure:
    return template_figures.fits_figure(result, None, ax, **kwargs)


@plot.register
def _(result: TemplateFits, ax: Any = None, **kwargs: Any) -> Figure:
    return template_figures.fits_figure(result, None, ax, **kwargs)


@plot.register
def _(result: RecordingAnalysis, ax: Any = None, *, kind: str = "steps", **kwargs: Any) -> Figure:
    """``kind="steps"`` (ρ per step, default) or ``"parameters"`` (measured vs predicted)."""
    figures = {"steps": rocker_figures.steps_figure, "parameters": rocker_figures.parameters_figure}
    if kind not in figures:
        raise InvalidParameterError(f"kind must be one of {', '.join(figures)}, got {kind!r}")
    return figures[kind](result, ax, **kwargs)


@plot.register
def _(result: RollFactorPrediction, ax: Any = None, **kwargs: Any) -> Figure:
    return rocker_figures.prediction_figure(result, ax, **kwargs)


@plot.register
def _(result: StiffnessProfile, ax: Any = None, **kwargs: Any) -> Figure:
    """``kind="knee"`` (default), ``"hip"`` or ``"pelvis"``; ``events`` (cycle fractions) for the shading."""
    return stiffness_figures.profile_figure(result, ax, **kwargs)


@plot.register
def _(result: RecordingStiffness, ax: Any = None, **kwargs: Any) -> Figure:
    """``kind="knee"`` (default), ``"hip"``, ``"pelvis"``, ``"harmonic_fits"`` or ``"pelvis_strides"``."""
    return stiffness_figures.recording_figure(result, ax, **kwargs)


@plot.register
def _(result: RecordingReport, ax: Any = None, **kwargs: Any) -> Figure:
    """The three models side by side (:func:`~gaitmodels.report.recording.overview_figure`, 2 × 3 panels)."""
    return overview_figure(result, ax, **kwargs)
