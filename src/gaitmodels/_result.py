"""The result protocol every gaitmodels result follows, and its JSON helper.

A result (an :class:`~gaitmodels.gait.averaging.AverageCycle`, a template fit or a set of them, a stiffness profile,
a roll-factor analysis) has

- a short ``repr`` (:func:`gaitmodels._repr.short_repr`: names, scalars, array shapes; under 1,000 characters),
- ``to_dict()``: plain JSON values (numbers, strings, lists; NaN and ±inf as ``None``), the ``--json`` document,
- ``to_dataframe()``: a tidy :class:`pandas.DataFrame`, units in the column names (``_m``, ``_n``, ``_s``, …),
- ``plot(ax=None)``: a :class:`matplotlib.figure.Figure`.

The figures live in the report layer (:mod:`gaitmodels.report.plots`), above the models; ``plot`` reaches them the
way pandas reaches its plotting backend, by module name at call time, so the models never import the report layer
and nothing touches matplotlib until a figure is asked for.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from collections.abc import Mapping
from pathlib import PurePath
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

#: The report-layer module that draws every result (``plot(result, ax=None, **kwargs) -> Figure``).
PLOTS_MODULE = "gaitmodels.report.plots"


@runtime_checkable
class Result(Protocol):
    """What every result offers (see the module docstring)."""

    def to_dict(self) -> dict[str, Any]: ...

    def to_dataframe(self) -> pd.DataFrame: ...

    def plot(self, ax: Any = None, **kwargs: Any) -> Figure: ...


class Plottable:
    """Mixin: ``plot(ax=None, **kwargs)`` drawn by :data:`PLOTS_MODULE` for this result's type.

    ``ax`` is a matplotlib Axes (or, for a figure of several panels, a sequence of as many Axes) to draw into; None
    makes a new Figure. Returns the Figure drawn on.
    """

    __slots__ = ()

    def plot(self, ax: Any = None, **kwargs: Any) -> Figure:
        return importlib.import_module(PLOTS_MODULE).plot(self, ax=ax, **kwargs)


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON values: numpy scalars and arrays, dataclasses, mappings, paths; NaN and ±inf → None."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return jsonable(dataclasses.asdict(obj))
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, PurePath):
        return str(obj)
    return obj
