"""``gaitmodels study run|status|report|export|analyses``: resumable studies over a data set (local pool or Dask).

``gaitmodels study run DATA --db FILE [--analyses a,b] [--workers N] [--scheduler ADDRESS] [--option a.k=v]``
runs every unfinished (trial, analysis) task of DATA (a WBDS-layout folder or a manifest CSV) and can be stopped
and rerun at any time; ``study status`` prints the counts, ``study report`` writes tables, figures and index.html,
``study export`` writes Parquet/CSV.
"""

from __future__ import annotations

import json as _json
import shlex
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Optional

import typer
from rich.table import Table
from rich.text import Text

from gaitmodels.cli._common import FormatOpt, console, err_console, print_json, progress_printer
from gaitmodels.errors import InvalidParameterError

DbOpt = Annotated[Path, typer.Option("--db", help="Study database (SQLite file; created by `study run`).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]


def parse_options(items: list[str]) -> dict[str, dict[str, Any]]:
    """``["cycles.min_cycles=10", "*.max_iter=300"]`` → ``{"cycles": {"min_cycles": 10}, "*": {"max_iter": 300}}``
    (values parsed as JSON when they are JSON, else kept as text)."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        name, sep, value = item.partition("=")
        analysis, dot, key = name.partition(".")
        if not sep or not dot or not analysis or not key:
            raise InvalidParameterError(f"--option {item!r}: write ANALYSIS.KEY=VALUE (ANALYSIS may be '*')")
        try:
            parsed = _json.loads(value)
        except _json.JSONDecodeError:
            parsed = value
        out.setdefault(analysis, {})[key] = parsed
    return out


def _status_report(db: Path) -> dict[str, Any]:
    from gaitmodels.study.store import RunnerLock, StudyStore

    with StudyStore(db, create=False) as store:
        tasks = store.tasks_frame()
        counts = store.status_counts()
        definition = store.meta("definition")
        runner = RunnerLock(store.path).holder()
    if runner is None and counts.get("running"):  # no live runner: those tasks were cut off by a killed run
        counts = {("interrupted" if k == "running" else k): v for k, v in counts.items()}
        tasks = tasks.assign(status=tasks["status"].replace("running", "interrupted"))
    by = tasks.groupby(["analysis", "status"]).size().unstack(fill_value=0) if len(tasks) else None
    problems = tasks[tasks["status"].isin(["failed", "unprocessable"])]
    return {
        "db": str(db), "definition": definition, "counts": counts, "total": int(len(tasks)), "runner": runner,
        "by_analysis": {} if by is None else {a: {s: int(n) for s, n in row.items()} for a, row in by.iterrows()},
        "problems": [{"trial_id": r.trial_id, "analysis": r.analysis, "status": r.status, "reason": r.reason}
                     for r in problems.itertuples()],
    }


def _print_status(rep: dict[str, Any]) -> None:
    t = Table(title=f"study {rep['db']}")
    statuses = list(rep["counts"])
    t.add_column("analysis")
    for s in statuses:
        t.add_column(s, justify="right")
    for a, row in rep["by_analysis"].items():
        t.add_row(a, *(str(row.get(s, 0)) for s in statuses))
    t.add_row(Text("all", style="bold"), *(Text(str(rep["counts"][s]), style="bold") for s in statuses))
    console.print(t)
    for p in rep["problems"][:20]:
        # reasons come from files and may hold brackets: plain text, only the status styled
        console.print(Text.assemble((p["status"], "yellow"), f" {p['trial_id']} {p['analysis']}: {p['reason']}"),
                      highlight=False)
    if len(rep["problems"]) > 20:
        console.print(f"... and {len(rep['problems']) - 20} more (see --json)")


class StudyProgress:
    """A rich progress bar on stderr for :func:`~gaitmodels.study.run_study`'s ``progress`` callback: done / failed /
    unprocessable / remaining counts, the rate (tasks/s since the run started) and the expected end (clock time)."""

    def __init__(self, *, enabled: bool) -> None:
        self.enabled, self.bar, self.task, self.t0 = enabled, None, None, None

    def __enter__(self) -> StudyProgress:
        return self

    def __call__(self, counts: Mapping[str, int], total: int) -> None:
        if not self.enabled or total == 0:
            return
        left = total - sum(counts.values())
        text = (f"done {counts.get('done', 0)} · failed {counts.get('failed', 0)} · unprocessable "
                f"{counts.get('unprocessable', 0)} · remaining {left}")
        text += self.rate_text(total - left, left)
        if self.bar is None:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self.bar = Progress(TextColumn("study"), BarColumn(), MofNCompleteColumn(),
                                TextColumn("{task.fields[counts]}"), TextColumn("ETA"), TimeRemainingColumn(),
                                console=err_console, transient=False)
            self.bar.start()
            self.task = self.bar.add_task("study", total=total, counts=text)
        self.bar.update(self.task, completed=total - left, counts=text)

    def rate_text(self, finished: int, left: int) -> str:
        """`` · R tasks/s · ends ≈ HH:MM:SS`` from the tasks finished since the first call (empty before one)."""
        import time

        now = time.time()
        if self.t0 is None:
            self.t0 = now
        if finished == 0 or now <= self.t0:
            return ""
        rate = finished / (now - self.t0)
        return f" · {rate:.2f} tasks/s · ends ≈ {time.strftime('%H:%M:%S', time.localtime(now + left / rate))}"

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()


def register(app: typer.Typer) -> None:
    study_app = typer.Typer(help="Resumable studies over a data set: run, status, report, export.",
                            no_args_is_help=True)
    app.add_typer(study_app, name="study")

    @study_app.command("run")
    def run(
        data: Annotated[Path, typer.Argument(help="WBDS-layout folder or manifest CSV.")],
        db: DbOpt,
        analyses: Annotated[Optional[str], typer.Option("--analyses", help="Comma-separated analyses (default all; "
                                                        "see `gaitmodels study analyses`).")] = None,
        workers: Annotated[Optional[int], typer.Option("--workers", help="Local worker processes (default: CPU "
                                                       "count; 0 = in this process).")] = None,
        scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="Dask scheduler address "
                                                         "(tcp://HOST:8786) instead of the local pool.")] = None,
        subjects: Annotated[Optional[Path], typer.Option("--subjects", help="Subjects table of a WBDS folder "
                                                         "(default: found by name, or WBDSinfo one up).")] = None,
        option: Annotated[Optional[list[str]], typer.Option(
            "--option", help="ANALYSIS.KEY=VALUE (repeatable; ANALYSIS '*' = every analysis with that option; "
                             "e.g. fit-bslip-v.max_iter=300).")] = None,
        retry_failed: Annotated[bool, typer.Option("--retry-failed",
                                                   help="Rerun failed/unprocessable tasks.")] = False,
        progress: Annotated[bool, typer.Option("--progress/--no-progress", help="Progress bar on stderr.")] = True,
        json: JsonOpt = False,
    ) -> None:
        """Run (or resume) a study: every unfinished (trial, analysis) task, results into the database."""
        from gaitmodels.study import load_definition, run_study

        names = [a.strip() for a in analyses.split(",") if a.strip()] if analyses else None
        defn = load_definition(data, analyses=names, options=parse_options(option or []), subjects_table=subjects)
        with StudyProgress(enabled=progress and not json) as bar:
            summary = run_study(defn, db, workers=workers, scheduler=scheduler, retry_failed=retry_failed,
                                progress=bar)
        if json:
            print_json(summary.to_dict() | {"db": str(db)})
            return
        c = summary.counts
        console.print(f"{summary.total} tasks: {summary.skipped} already finished, {summary.ran} run in "
                      f"{summary.elapsed_s:.1f} s → done {c['done']}, failed {c['failed']}, unprocessable "
                      f"{c['unprocessable']}, unfinished {c['pending'] + c['running']}")

    @study_app.command("status")
    def status(db: DbOpt, json: JsonOpt = False) -> None:
        """Counts of done / failed / unprocessable / pending tasks per analysis, and the reasons."""
        rep = _status_report(db)
        if json:
            print_json(rep)
        else:
            _print_status(rep)

    @study_app.command("report")
    def report(
        db: DbOpt,
        out: Annotated[Path, typer.Option("--out", help="Report folder (tables/, figures/, index.html).")],
        fmt: FormatOpt = None,
        progress: Annotated[bool, typer.Option("--progress/--no-progress", help="Each stage on stderr.")] = True,
        json: JsonOpt = False,
    ) -> None:
        """Tables (paper Tables 2, 3, 5, 6), figures (Figs. 3, 4, 6, 8; PNG 300 dpi, which the page embeds, + SVG,
        --format) and a self-contained index.html; each stage named on stderr (not with --json/--no-progress)."""
        from gaitmodels.report.figures import figure_formats
        from gaitmodels.report.study_report import build_study_report

        rep = build_study_report(db, out, command="gaitmodels " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
                                 formats=figure_formats(fmt), progress=progress_printer(json or not progress))
        if json:
            print_json(rep)
        else:
            console.print(f"wrote {rep['index']} (+ {len(rep['files']) - 1} tables/figures)")

    @study_app.command("export")
    def export(
        db: DbOpt,
        out: Annotated[Path, typer.Option("--out", help="Folder for tasks/metrics/solver tables.")],
        fmt: Annotated[str, typer.Option("--format", help="parquet, csv or parquet,csv.")] = "parquet,csv",
        json: JsonOpt = False,
    ) -> None:
        """Export the tasks, metrics (wide), solver and trajectories tables as Parquet and/or CSV."""
        from gaitmodels.study.store import StudyStore

        with StudyStore(db, create=False) as store:
            paths = store.export(out, [f.strip() for f in fmt.split(",") if f.strip()])
        if json:
            print_json({"files": [str(p) for p in paths]})
        else:
            console.print("wrote " + ", ".join(str(p) for p in paths))

    @study_app.command("analyses")
    def list_analyses(json: JsonOpt = False) -> None:
        """The registered analyses and their option defaults."""
        from gaitmodels.study.analyses import REGISTRY

        info = {n: {"description": a.description, "version": a.version, "defaults": dict(a.defaults)}
                for n, a in REGISTRY.items()}
        if json:
            print_json(info)
            return
        t = Table(title="study analyses")
        for c in ("name", "description", "options (defaults)"):
            t.add_column(c)
        for n, a in info.items():
            t.add_row(n, a["description"], ", ".join(f"{k}={v}" for k, v in a["defaults"].items()))
        console.print(t)
