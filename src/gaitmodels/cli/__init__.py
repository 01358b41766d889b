"""The ``gaitmodels`` command line: one Typer app over the whole library.

Every command module defines ``register(app)``; :func:`main` turns any :class:`~gaitmodels.errors.GaitModelsError`
into its message on stderr and exit status 2, without a traceback.
"""

from __future__ import annotations

import sys

import typer
from rich.text import Text

from gaitmodels.cli._common import cli_advice, command_options, err_console, guard_output_options
from gaitmodels.constants import BLAS_THREAD_VARS
from gaitmodels.errors import GaitModelsError
from gaitmodels.io.files import os_failure

app = typer.Typer(
    name="gaitmodels",
    help=(
        "Template-model insight from real walking recordings (readers, gait cycles, B-SLIP/VPP, stiffness, "
        "roll factor)."
    ),
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

# --- command registration: one line per command module -------------------------------------------------------
from gaitmodels.cli import gait as _gait  # noqa: E402

_gait.register(app)
from gaitmodels.cli import data as _data; _data.register(app)  # noqa: E402, E702
from gaitmodels.cli import rollfactor as _rollfactor; _rollfactor.register(app)  # noqa: E402, E702
from gaitmodels.cli import stiffness as _stiffness; _stiffness.register(app)  # noqa: E402, E702
from gaitmodels.cli import demo as _demo; _demo.register(app)  # noqa: E402, E702
from gaitmodels.cli import study as _study; _study.register(app)  # noqa: E402, E702
from gaitmodels.cli import fit as _fit; _fit.register(app)  # noqa: E402, E702
from gaitmodels.cli import analyse as _analyse; _analyse.register(app)  # noqa: E402, E702
# (end of command registration)


def _blas_threads() -> int | None:
    """One BLAS thread for the CLI's small problems unless the user set a thread variable: the fits' and the
    Fourier fits' matrices are tens to thousands of rows, where a BLAS thread pool only busy-waits — on 2 loaded
    cores ``stiffness`` on bmc_walk/walk1 took 14.6 s with OpenBLAS's 2 threads and 1.4 s with one."""
    import os

    return None if any(os.environ.get(v) for v in BLAS_THREAD_VARS) else 1


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the process exit status (0 success, 1 a result not to be trusted, e.g. a template fit
    that failed its checks, 2 a gaitmodels error, click's codes otherwise)."""
    from threadpoolctl import threadpool_limits

    try:
        command = guard_output_options(typer.main.get_command(app))
        with threadpool_limits(limits=_blas_threads(), user_api="blas"):
            # click returns a typer.Exit's code itself when not standalone (a command's verdict, e.g. fit's 1)
            code = command.main(args=argv, prog_name="gaitmodels", standalone_mode=False)
    except (GaitModelsError, OSError) as exc:
        exc = os_failure(exc, action="read or write") if isinstance(exc, OSError) else exc  # unguarded I/O
        # the advice in this command's own options (no Python syntax); files and markers are named: plain text (a
        # '[' in a name must not be read as markup)
        text = cli_advice(str(exc), command_options(argv if argv is not None else sys.argv[1:]))
        err_console.print(Text.assemble(("error:", "bold red"), f" {text}"), highlight=False, soft_wrap=True)
        return 2
    except typer.Exit as exc:
        return int(exc.exit_code)
    except typer.Abort:
        err_console.print("aborted")
        return 1
    except typer.TyperException as exc:  # usage errors (bad option, missing argument): click-style message
        exc.show()
        return int(getattr(exc, "exit_code", 2))
    return code if isinstance(code, int) and not isinstance(code, bool) else 0
