"""Shared test fixtures: the real recordings in ../shared/data (never copied into this repository)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def shared_data(*parts: str) -> Path:
    """Path of a file under ../shared/data; fails under CI=true, skips elsewhere, when it is absent."""
    path = DATA.joinpath(*parts)
    if not path.exists():
        msg = f"shared recording {path} not found (expected ../shared/data beside the project root)"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return path


@pytest.fixture
def data_dir() -> Path:
    return shared_data()
