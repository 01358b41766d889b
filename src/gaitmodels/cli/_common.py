"""Helpers shared by the command modules: consoles and JSON output."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

# Piped output (files, CI logs) gets a width that fits the tables; a terminal keeps its own width. Markup is off:
# file names, marker labels and messages are printed as they are (a "[" in them is text); styles come from
# rich.text.Text.
console = Console(width=None if sys.stdout.isatty() else 120, markup=False)
err_console = Console(stderr=True, width=None if sys.stderr.isatty() else 120, markup=False)


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, dataclasses, paths and non-finite floats (→ None) into plain JSON values."""
    if is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(asdict(obj))
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def print_json(obj: Any) -> None:
    """Print ``obj`` as one JSON document on stdout (no rich markup, so it can be piped to ``jq``)."""
    print(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))
