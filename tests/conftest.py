"""Shared test fixtures: the real recordings in ../shared/data (never copied into this repository)."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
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


def chromium_screenshot(page: Path, shot: Path) -> str:
    """Render ``page`` in headless Chromium (1200 × 1600) to the PNG ``shot``; returns Chromium's stderr (console
    messages are logged there). Fails under CI=true, skips elsewhere, when Chromium is not installed."""
    browser = next((p for n in ("chromium", "chromium-browser", "google-chrome") if (p := shutil.which(n))), None)
    if browser is None:
        msg = "chromium not installed (apt-get update && apt-get install -y chromium)"
        if os.environ.get("CI"):
            pytest.fail(f"{msg}; CI needs it")
        pytest.skip(f"{msg}; CI is not set")
    profile = tempfile.mkdtemp()
    try:
        run = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                              "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
                              f"--user-data-dir={profile}", "--window-size=1200,1600", "--enable-logging=stderr",
                              "--v=0", f"--screenshot={shot}", page.resolve().as_uri()],
                             check=True, capture_output=True, text=True, timeout=60)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    return run.stderr
