"""``gaitmodels data fetch DATASET DIR``: download a public walking data set (see :mod:`gaitmodels.io.fetch`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from gaitmodels.cli._common import console, err_console, print_json
from gaitmodels.io.fetch import API_ENV_VAR, DATASETS, DEFAULT_MAX_TIME_S, DEFAULT_TIMEOUT_S, FetchSummary, fetch

data_app = typer.Typer(help="Public data sets: download and unpack.", no_args_is_help=True)


def _print_summary(s: FetchSummary) -> None:
    counts = {status: sum(f.status == status for f in s.files) for status in ("downloaded", "resumed", "skipped")}
    console.print(Text.assemble(
        (s.dataset, "bold"), f" (DOI {s.doi}, {s.license}) in {s.directory}: {len(s.files)} file(s) — "
        f"{counts['downloaded']} downloaded, {counts['resumed']} resumed, {counts['skipped']} already complete; "
        f"{s.bytes_transferred:,} bytes transferred."), highlight=False, soft_wrap=True)
    for f in s.files:
        line = f"  {f.name}: {f.size:,} bytes, {f.status}, {'MD5 ok' if f.md5_verified else 'size ok (no MD5 given)'}"
        if f.extracted is not None:
            line += (
                f"; {f.extracted.n_members} member(s) in {f.extracted.directory} "
                f"({f.extracted.n_written} written)"
            )
        console.print(line, highlight=False, soft_wrap=True)
    info = ", ".join(str(p) for p in s.subject_info) or "not found (fetch it, e.g. --only 'WBDSinfo*')"
    console.print(f"Subject information: {info}", highlight=False, soft_wrap=True)
    console.print(f"Trial files: {s.n_marker_files} marker (*mkr.txt), {s.n_force_files} force (*grf.txt)",
                  highlight=False, soft_wrap=True)
    if s.cycles_command:
        console.print(f"Averaged gait cycle of one trial:\n  {s.cycles_command}", highlight=False, soft_wrap=True)
    if s.study_command:
        console.print(f"Every trial, every analysis (resumable):\n  {s.study_command}", highlight=False,
                      soft_wrap=True)


@data_app.command("fetch")
def fetch_command(
    dataset: Annotated[str, typer.Argument(help=f"Data set to fetch; known: {', '.join(sorted(DATASETS))}.")],
    directory: Annotated[Path, typer.Argument(help="Target folder (created); rerun to resume.")],
    only: Annotated[
        list[str] | None,
        typer.Option("--only", help="Fetch only files whose name matches this glob (repeatable, case-insensitive)."),
    ] = None,
    no_extract: Annotated[bool, typer.Option("--no-extract", help="Keep archives packed.")] = False,
    api: Annotated[
        str | None, typer.Option("--api", help=f"figshare API base URL (default ${API_ENV_VAR} or the public API).")
    ] = None,
    timeout: Annotated[
        float, typer.Option("--timeout", help="Network timeout per connect/read, s.")
    ] = DEFAULT_TIMEOUT_S,
    max_time: Annotated[
        float, typer.Option("--max-time", help="Wall-clock limit of the whole fetch, s (partial files resume).")
    ] = DEFAULT_MAX_TIME_S,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as one JSON document.")] = False,
) -> None:
    """Download a data set from figshare with progress, resume, size/MD5 checks and safe extraction."""
    summary = fetch(
        dataset, directory, only=only or (), extract=not no_extract, api=api, timeout_s=timeout,
        show_progress=not as_json, console=err_console, max_time_s=max_time,
    )
    if as_json:
        print_json(summary)
    else:
        _print_summary(summary)


def register(app: typer.Typer) -> None:
    """Add the ``data`` command group to the main app."""
    app.add_typer(data_app, name="data")
