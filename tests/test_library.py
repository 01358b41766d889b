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
