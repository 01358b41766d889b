"""A short ``repr`` for the data and result dataclasses: names, scalars, and shapes instead of array contents."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np

_LIMIT = 900


def _brief(value: Any, depth: int) -> str:
    if isinstance(value, np.ndarray):
        return f"array{value.shape}"
    if isinstance(value, (float, np.floating)):
        return f"{value:.6g}"
    if isinstance(value, (bool, int, np.integer, type(None))):
        return repr(value)
    if isinstance(value, PurePath):
        return repr(value.name)
    if isinstance(value, str):
        return repr(value if len(value) <= 60 else value[:57] + "...")
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return f"{type(value).__name__}(…)" if depth > 0 else short_repr(value, depth + 1)
    if isinstance(value, Mapping):
        keys = list(value)
        shown = ", ".join(map(str, keys[:4])) + (", …" if len(keys) > 4 else "")
        return f"{{{len(keys)} keys: {shown}}}"
    if isinstance(value, (tuple, list)):
        if len(value) > 3:
            return f"[{len(value)} items]"
        inner = ", ".join(_brief(v, depth + 1) for v in value)
        return f"({inner})" if isinstance(value, tuple) else f"[{inner}]"
    return type(value).__name__


def short_repr(obj: Any, depth: int = 0) -> str:
    """``ClassName(field=value, …)`` with arrays as shapes, under ~1,000 characters."""
    parts = [f"{f.name}={_brief(getattr(obj, f.name), depth)}" for f in dataclasses.fields(obj) if f.repr]
    text = f"{type(obj).__name__}({', '.join(parts)})"
    return text if len(text) <= _LIMIT else text[: _LIMIT - 4] + " …)"
