"""Plain CSV of time [s] and vertical force [N] (e.g. GaitAnalysisToolKit's ``example_vertical_grf.csv``).

Comma separated, with or without a header row. With a header, the time column is the one named ``time``/``t``
(any case, optional unit suffix such as ``time_s``) and the force column the one whose name contains ``force``,
``grf``, ``fz`` or ``fy``; without one, the first two columns are time and force. Values are kept as they are —
a negative unloaded baseline (``gatk_vgrf`` dips to about −23 N) is the event detector's business. The result is
one force-only "plate" with the vertical force in its third component and NaN horizontal force and COP.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from gaitmodels.errors import DataFormatError
from gaitmodels.io._text import RawPlate, RawRecording, check_delimiter, numeric_table, read_text, time_and_rate

__all__ = ["read_vgrf_csv"]

_NUM = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*$")


def read_vgrf_csv(path: str | Path) -> RawRecording:
    """Read a time, vertical-force CSV into one force-only plate (N; horizontal force and COP NaN)."""
    path = Path(path)
    text = read_text(path)
    first = text.lstrip("\ufeff\n").split("\n", 1)[0]
    check_delimiter([first], path=path, sep=",", fmt="time,vertical-force CSV")
    tokens = [t.strip().strip('"') for t in first.split(",")]
    header = not all(_NUM.match(t) for t in tokens if t)
    table = numeric_table(text.lstrip("\ufeff"), path=path, what="time/force", sep=",", header=header)
    cols = [str(c).lower() for c in table.columns]
    if header:
        t_idx = next((i for i, c in enumerate(cols) if re.match(r"^(time|t)\b|^time", c)), None)
        f_idx = next((i for i, c in enumerate(cols) if re.search(r"force|grf|fz|fy|vertical", c)), None)
        if (t_idx is None or f_idx is None) and table.shape[1] == 2:
            t_idx, f_idx = 0, 1
        if t_idx is None or f_idx is None:
            raise DataFormatError(
                f"{path}: cannot tell the time and vertical-force columns from the header {list(table.columns)}; "
                "name them 'time' and 'vertical_force' (or keep just those two columns)"
            )
    else:
        if table.shape[1] < 2:
            raise DataFormatError(f"{path}: needs two comma-separated columns, time [s] and vertical force [N]")
        t_idx, f_idx = 0, 1
    data = table.to_numpy()
    time, rate = time_and_rate(data[:, t_idx], path=path, column="time (column 1)" if not header else cols[t_idx])
    force = np.full((time.size, 3), np.nan)
    force[:, 2] = data[:, f_idx]
    plate = RawPlate("vertical force", time, force, np.full((time.size, 3), np.nan), rate)
    notes = {
        "csv": f"{'header row' if header else 'no header'}; time in s, vertical force in N (values as in the file); "
        "no horizontal force or COP"
    }
    return RawRecording(plates=(plate,), notes=notes)
