"""Helpers shared by the command modules: consoles, JSON output, the early check of ``--out`` folders."""

from __future__ import annotations

import functools
import json
import re
import sys
from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import Annotated, Any, Optional

import typer
from rich.console import Console

from gaitmodels._result import jsonable as to_jsonable
from gaitmodels.io.files import check_output_dir

# Piped output (files, CI logs) gets a width that fits the tables; a terminal keeps its own width. Markup is off:
# file names, marker labels and messages are printed as they are (a "[" in them is text); styles come from
# rich.text.Text.
console = Console(width=None if sys.stdout.isatty() else 120, markup=False)
err_console = Console(stderr=True, width=None if sys.stderr.isatty() else 120, markup=False)


def print_json(obj: Any) -> None:
    """Print ``obj`` as one JSON document on stdout (no rich markup, so it can be piped to ``jq``)."""
    print(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))


def plus_minus(sd: float | None, unit: str) -> str:
    """``± 0.012 s``, or ``(one cycle: no SD)`` where the SD is undefined (None in JSON, NaN in Python)."""
    return "(one cycle: no SD)" if sd is None or sd != sd else f"± {sd:.3f} {unit}"


def progress_printer(quiet: bool) -> Callable[[str], None] | None:
    """The progress callback of a long command: each step's name on stderr ("… templates"); None when ``quiet``
    (``--json``: stdout holds one JSON document, stderr stays clean)."""
    if quiet:
        return None
    return lambda step: err_console.print(f"… {step.replace('_', ' ')}", highlight=False)


def _figure_formats(ctx: Any, param: Any, value: str | None) -> str | None:
    """Parse-time check of ``--format`` (an unknown format fails before the work starts); matplotlib is imported
    only when the option is given."""
    if value is None:
        return None
    from gaitmodels.report.figures import figure_formats

    return ",".join(figure_formats(value))


#: ``--format`` of every command that writes figures (None: PNG at 300 dpi + SVG, see ``report.figures``).
FormatOpt = Annotated[Optional[str], typer.Option(
    "--format", callback=_figure_formats, help="Figure formats, comma-separated: png (300 dpi), svg, pdf "
                                               "(default png,svg).")]


def write_summary(out: Path, stem: str, command: str, doc: Any) -> Path:
    """Write ``doc`` — the object ``--json`` prints — as ``OUT/<stem>_<command>_summary.json`` (the trial's name in
    the file name, so a second trial in the same folder does not overwrite the first)."""
    path = out / f"{stem}_{command}_summary.json"
    path.write_text(json.dumps(to_jsonable(doc), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def guard_output_options(command: Any) -> Any:
    """Give every ``--out`` option of a click command tree a parse-time check (:func:`check_output_dir`): a file
    in the way, a read-only disk or a folder without write permission fails before the work starts, not after a
    fit. Returns ``command``."""
    stack = [command]
    while stack:
        cmd = stack.pop()
        stack.extend(getattr(cmd, "commands", {}).values())
        for param in cmd.params:
            if "--out" in getattr(param, "opts", ()) and not getattr(param, "_gm_guarded", False):
                param.callback = _checked(param.callback)
                param._gm_guarded = True
    return command


def _checked(previous: Any) -> Any:
    def callback(ctx: Any, param: Any, value: Any) -> Any:
        value = previous(ctx, param, value) if previous is not None else value
        if value is not None:
            check_output_dir(value, option="--out")
        return value

    return callback


# --- advice in the command line's terms --------------------------------------------------------------------------

#: A Python-syntax hint beside a command-line option: ``(Python: max_gap_s=0.13)``, ``(Python: f(..., x=H))``,
#: ``; Python: units=, vertical_axis=``, ``, Python: mirror=False,`` and ``--mirror / mirror=True`` (the CLI shows
#: only its own syntax).
_PYTHON_HINT = re.compile(r"\s*\((?:or )?Python: (?:[^()]|\([^()]*\))*\)"
                          r"|[;,]\s*Python: (?:[^;()]|\([^()]*\))*?(?=[;)]|, keeps)"
                          r"|\s*/\s*[a-z_]+=[^\s,;)]*")
_FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")


def command_options(argv: Sequence[str]) -> set[str]:
    """The options of the command ``argv`` runs (``["study", "run", ...]`` → ``study run``'s), from click's own
    parameters; the empty set when ``argv`` names no command."""
    command: Any = _root()
    for word in argv:
        sub = getattr(command, "commands", {}).get(word)
        if sub is None:
            break
        command = sub
    if getattr(command, "commands", None):  # a group, not a command
        return set()
    return {o for p in command.params for o in (*p.opts, *p.secondary_opts) if o.startswith("--")}


@functools.lru_cache(maxsize=1)
def _root() -> Any:
    from gaitmodels.cli import app

    return typer.main.get_command(app)


@functools.lru_cache(maxsize=None)
def _options_of(command: str) -> frozenset[str]:
    return frozenset(command_options(command.split()))


def advice_for(command: str, text: str) -> str:
    """:func:`cli_advice` for the command named ``command`` (``"rollfactor"``, ``"study run"``): how its notes
    and reasons are printed."""
    return cli_advice(text, _options_of(command))


def cli_advice(text: str, options: Collection[str]) -> str:
    """A library message as the command with ``options`` should print it: its Python-syntax hints removed, and each
    alternative of a ``"fix A; or fix B"`` list that names an option the command lacks left out (the stiffness
    model has no ``--com``: its pelvis CoM is the model's).

    >>> cli_advice("raise it with --max-gap 0.2 (Python: max_gap_s=0.2); or use --com grf", {"--max-gap"})
    'raise it with --max-gap 0.2'
    """
    text = _PYTHON_HINT.sub("", text)
    if not options:
        return text
    parts = text.split("; or ")
    kept = [parts[0], *(p for p in parts[1:] if set(_FLAG.findall(p)) <= set(options))]
    return "; or ".join(kept)
