"""Running a study: tasks on a local process pool (default), in this process, or on a Dask distributed cluster.

The unit of work sent to a worker is one trial's pending tasks (:func:`run_chunk`): the trial is read once, its
averaged cycle computed once (:func:`~gaitmodels.study.analyses.average_cycle_cached`) and each analysis run in turn;
each task still has its own result, status and timings. Template-fit solvers are built once per worker process and
reused (module-level cache in :mod:`gaitmodels.models.templates.fit`). Results are written by the calling process
only (single writer, one transaction per task) as they arrive, so a kill loses at most the tasks in flight (with
Dask: the chunks in flight) and a rerun skips every finished task. Pool workers send each result as soon as it is
made (:func:`run_chunk`), so a run killed every few seconds still progresses, and die with their runner, even when
it is SIGKILLed (:func:`_worker_init`: ``PR_SET_PDEATHSIG`` on Linux, a parent-PID poll everywhere).

Dask: ``run_study(defn, db, scheduler="tcp://host:8786")`` or ``client=`` / a cluster object. On an HPC system,
start the workers with dask-jobqueue and pass the cluster::

    from dask_jobqueue import SLURMCluster          # or PBSCluster
    cluster = SLURMCluster(cores=1, processes=1, memory="2GB", walltime="02:00:00")
    cluster.scale(jobs=32)
    run_study(load_definition("WBDS/"), "study.sqlite", client=cluster)

or from the shell ``gaitmodels study run WBDS/ --db study.sqlite --scheduler tcp://HOST:8786`` against a running
scheduler. Start Dask workers with ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`` (the local pool sets these
for its workers unless already set) and one thread per worker process (``threads_per_worker=1``): the solver cache
is per process, and chunks running in threads of one process are serialised by a lock. The workers must have
gaitmodels installed and see the data files at the same paths (a shared file system).
"""

from __future__ import annotations

import os
import socket
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from gaitmodels.constants import BLAS_THREAD_VARS
from gaitmodels.errors import (
    DataFormatError,
    FitFailedError,
    GaitModelsError,
    InsufficientDataError,
    InvalidParameterError,
    MissingDataError,
)
from gaitmodels.study.advice import study_advice
from gaitmodels.study.definition import StudyDefinition, Task, TrialSpec
from gaitmodels.study.store import FINAL_STATUSES, RunnerLock, StudyStore, TaskResult, pack_arrays

__all__ = ["run_study", "run_chunk", "iter_chunk", "RunSummary", "load_trial_spec", "trial_info"]

_DATA_ERRORS = (DataFormatError, MissingDataError, InsufficientDataError, OSError)
_RUN_LOCK = threading.Lock()


@dataclass(frozen=True)
class RunSummary:
    """Counts after a run (``skipped`` = already final before this run)."""

    total: int
    skipped: int
    ran: int
    counts: dict[str, int]
    elapsed_s: float

    def to_dict(self) -> dict[str, Any]:
        return {"total": self.total, "skipped": self.skipped, "ran": self.ran, "counts": self.counts,
                "elapsed_s": self.elapsed_s}


def load_trial_spec(spec: TrialSpec) -> Any:
    """Read a study trial with its subject values (they override the file's) and belt speed."""
    from gaitmodels.io import read_trial
    from gaitmodels.markers import with_canonical_names
    from gaitmodels.trial import Subject

    if spec.problem:
        raise MissingDataError(spec.problem)
    if not spec.path.is_file():
        raise DataFormatError(f"{spec.path}: trial file not found")
    src = "study definition"
    given = {k: v for k, v in (("mass_kg", spec.mass_kg), ("leg_length_m", spec.leg_length_m),
                               ("foot_length_m", spec.foot_length_m), ("height_m", spec.height_m), ("sex", spec.sex))
             if v is not None}  # fmt: skip
    named = {"subject_id": src} if spec.subject_id else {}
    subject = Subject(**given, subject_id=spec.subject_id or None, sources={k: src for k in given} | named)
    reader: dict[str, Any] = {k: (v == "true" if k in ("mirror", "treadmill") else v) for k, v in spec.reader}
    trial = with_canonical_names(
        read_trial(spec.path, forces=spec.forces, subject=subject, aliases={c: [n] for c, n in spec.aliases},
                   **reader), dict(spec.aliases))
    if spec.speed_m_s is not None:
        trial = replace(trial, belt_speed_m_s=float(spec.speed_m_s), notes=dict(trial.notes) | {
            "belt_speed": f"{spec.speed_m_s} m/s from the study definition"})
    return trial


def trial_info(trial: Any) -> dict[str, Any]:
    """What the reader found in a loaded trial, JSON-ready (stored per trial, shown in the report's details): the
    reader notes (:attr:`Trial.notes`: format, axes, units, renamed C3D labels, belt speed, ...; their advice in
    manifest columns, :func:`study_advice`), the subject fields and their sources, marker labels, force plates,
    rates, duration and files."""
    s, m = trial.subject, trial.markers
    fields = ("subject_id", "mass_kg", "leg_length_m", "height_m", "sex", "foot_length_m")
    return {
        "source": str(trial.source), "files": [str(f) for f in trial.files],
        "notes": {k: study_advice(str(v)) for k, v in trial.notes.items()},  # advice in manifest columns
        "subject": {f: getattr(s, f) for f in fields if getattr(s, f) is not None},
        "subject_sources": dict(s.sources), "treadmill": trial.treadmill, "belt_speed_m_s": trial.belt_speed_m_s,
        "duration_s": trial.duration_s, "markers": list(m.names) if m is not None else [],
        "marker_rate_hz": m.rate_hz if m is not None else None, "plates": [p.name for p in trial.plates],
        "force_rate_hz": trial.plates[0].rate_hz if trial.plates else None,
    }  # fmt: skip


def _reason(exc: BaseException) -> str:
    """A task's reason: the error's message, its command-line advice in manifest columns (:func:`study_advice`)."""
    if isinstance(exc, GaitModelsError):
        return study_advice(str(exc))
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _split(out: Any) -> tuple[dict[str, float], dict[str, Any] | None, bytes | None, str | None, tuple[str, ...]]:
    import numpy as np

    out = dict(out)
    arrays, solver, failure = out.pop("arrays", None), out.pop("solver", None), out.pop("failure", None)
    notes = tuple(study_advice(str(n)) for n in out.pop("notes", None) or ())
    metrics = {}
    for k, v in out.items():
        try:
            metrics[k] = float(v) if v is not None else float("nan")
        except (TypeError, ValueError) as exc:
            raise InvalidParameterError(f"analysis metric {k!r} is {v!r}, not a number; put non-scalars in "
                                        "'arrays' or 'solver'") from exc
    blob = pack_arrays({k: np.asarray(v) for k, v in arrays.items()}) if arrays else None
    return metrics, solver, blob, failure, notes


def iter_chunk(tasks: Sequence[Task]) -> Iterator[TaskResult]:
    """Run the tasks of ONE trial in this process, yielding each task's result as it finishes."""
    from gaitmodels.study.analyses import get_analysis

    worker = f"{socket.gethostname()}:{os.getpid()}"
    with _RUN_LOCK:
        t0 = time.time()
        try:
            trial, load_error = load_trial_spec(tasks[0].trial), None
            info = trial_info(trial)
        except Exception as exc:  # noqa: BLE001 - any read failure makes the trial unprocessable
            trial, load_error = None, exc
            info = {"source": str(tasks[0].trial.path), "load_error": _reason(exc)}
        load_s = time.time() - t0
        for i, task in enumerate(tasks):
            start = time.time()
            status, reason, metrics, solver, blob, notes = "done", None, {}, None, None, ()
            if load_error is not None:
                status, reason = "unprocessable", _reason(load_error)
            else:
                try:
                    out = get_analysis(task.analysis).func(trial, task.options)
                    metrics, solver, blob, failure, notes = _split(out)
                    if failure:
                        status, reason = "failed", study_advice(str(failure))
                except _DATA_ERRORS as exc:
                    status, reason = "unprocessable", _reason(exc)
                except FitFailedError as exc:
                    status, reason = "failed", _reason(exc)
                except Exception as exc:  # noqa: BLE001 - recorded as failed, the study carries on
                    status, reason = "failed", _reason(exc)
            end = time.time()
            yield TaskResult(task.key, status, reason, metrics, solver, blob, worker, start, end, load_s,
                             end - start, notes, info if i == 0 else None)


_STREAM: Any = None
"""In a pool worker: the queue on which :func:`run_chunk` sends each result as soon as it is made."""


def run_chunk(tasks: Sequence[Task]) -> list[TaskResult]:
    """Run the tasks of ONE trial (the worker function of every executor); in a pool worker each result is also
    sent to the runner as it finishes (:data:`_STREAM`), so a runner killed mid-chunk keeps the tasks done."""
    results = []
    for r in iter_chunk(tasks):
        if _STREAM is not None:
            _STREAM.put(r)
        results.append(r)
    return results


def _dask_chunk(tasks: Sequence[Task]) -> list[TaskResult]:
    """:func:`run_chunk` on a Dask worker, stopping between tasks once the scheduler has let go of this chunk (its
    runner died or cancelled it): a killed run's chunk holds a cluster worker for at most one more task, not the
    rest of its trial. The workers themselves belong to the cluster and stay."""
    from distributed import get_worker
    from distributed.worker import thread_state

    worker, key = get_worker(), thread_state.key
    results = []
    for r in iter_chunk(tasks):
        results.append(r)
        state = worker.state.tasks.get(key)
        if state is None or state.state in ("cancelled", "released", "forgotten"):
            break
    return results


def _worker_init(parent_pid: int, stream: Any) -> None:
    """Pool-worker initializer: send results on ``stream`` (:func:`run_chunk`), and end this worker when the runner
    that started it dies, even by SIGKILL (which runs no clean-up): ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` on Linux,
    and on every system a daemon thread that polls the parent PID once a second (a dead parent makes the worker an
    orphan with another parent)."""
    import signal

    global _STREAM
    _STREAM = stream

    if os.name == "posix" and os.uname().sysname == "Linux":
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl: the poll below still holds
            pass

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    if os.getppid() != parent_pid:  # the runner died while this worker started
        os._exit(1)
    threading.Thread(target=watch, name="gaitmodels-parent-watch", daemon=True).start()


def _chunks(tasks: Sequence[Task]) -> list[list[Task]]:
    """One chunk per trial (its analyses run on the worker that read it), the longest first (the pool's tail is
    then short chunks: :func:`_chunk_cost`)."""
    by_trial: dict[str, list[Task]] = {}
    for t in tasks:
        by_trial.setdefault(t.trial.trial_id, []).append(t)
    return sorted(by_trial.values(), key=_chunk_cost, reverse=True)


def _chunk_cost(chunk: Sequence[Task]) -> float:
    """Expected cost of a chunk, for ordering only: a template fit 1 (it fits the averaged cycle, whatever the
    trial's length), any other analysis 0.1, plus 0.1 per MB of the trial's files (reading and averaging)."""
    spec = chunk[0].trial
    size = 0
    for path in (spec.path, spec.forces):
        try:
            size += path.stat().st_size if path is not None else 0
        except OSError:  # a missing file: the task is unprocessable, and quick
            pass
    return sum(1.0 if t.analysis.startswith("fit-") else 0.1 for t in chunk) + 0.1 * size / 1e6


# --- executors: each yields lists of TaskResult as chunks complete, submitting at most `window` ahead ----------
def _serial(chunks: list[list[Task]], on_submit: Callable[[list[Task]], None]) -> Iterator[list[TaskResult]]:
    for c in chunks:
        on_submit(c)
        yield from ([r] for r in iter_chunk(c))


def _pool(chunks: list[list[Task]], on_submit: Callable[[list[Task]], None],
          workers: int) -> Iterator[list[TaskResult]]:
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")  # no fork of a parent holding threads/SQLite handles
    todo = list(reversed(chunks))
    # one BLAS/OpenMP thread per worker (unless the user set them): N busy-waiting thread pools per core are
    # ~3x slower
    saved = {v: os.environ.get(v) for v in BLAS_THREAD_VARS}
    for v in BLAS_THREAD_VARS:
        os.environ.setdefault(v, "1")
    try:
        yield from _pool_loop(todo, on_submit, workers, ctx)
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def _pool_loop(todo: list[list[Task]], on_submit: Callable[[list[Task]], None], workers: int,
               ctx: Any) -> Iterator[list[TaskResult]]:
    """Results as each task finishes (from the workers' stream); a chunk's returned list is the authority, so a
    result still in the stream when its chunk completes is not lost, and none is yielded twice."""
    import queue
    from concurrent.futures import ProcessPoolExecutor

    stream = ctx.Queue()
    sent: set[str] = set()

    def fresh(results: Sequence[TaskResult]) -> list[TaskResult]:
        new = [r for r in results if r.key not in sent]
        sent.update(r.key for r in new)
        return new

    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                             initargs=(os.getpid(), stream)) as ex:
        running: set[Any] = set()
        while todo or running:
            while todo and len(running) < 2 * workers:
                c = todo.pop()
                on_submit(c)
                running.add(ex.submit(run_chunk, c))
            try:
                first = stream.get(timeout=0.2)
            except queue.Empty:
                pass
            else:
                if new := fresh([first]):
                    yield new
            for f in [f for f in running if f.done()]:
                running.discard(f)
                if new := fresh(f.result()):
                    yield new
    stream.close()


def _dask(chunks: list[list[Task]], on_submit: Callable[[list[Task]], None], scheduler: Any,
          client: Any) -> Iterator[list[TaskResult]]:
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - dask is a dependency
        raise InvalidParameterError("--scheduler needs dask.distributed (pip install 'dask[distributed]')") from exc
    own = None
    if client is None or not isinstance(client, Client):
        own = client = Client(scheduler if client is None else client)
    try:
        n = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))
        todo = list(reversed(chunks))
        ac = as_completed()
        for _ in range(min(2 * n, len(todo))):
            c = todo.pop()
            on_submit(c)
            ac.add(client.submit(_dask_chunk, c, pure=False))
        for fut in ac:
            result = fut.result()
            if todo:
                c = todo.pop()
                on_submit(c)
                ac.add(client.submit(_dask_chunk, c, pure=False))
            yield result
    finally:
        if own is not None:
            own.close()


ProgressCallback = Callable[[Mapping[str, int], int], None]
"""``progress(counts, total)`` of :func:`run_study`."""


def run_study(
    definition: StudyDefinition,
    db: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    retry_failed: bool = False,
    progress: ProgressCallback | None = None,
) -> RunSummary:
    """Run every unfinished task of ``definition``, writing results to the SQLite file ``db``.

    Parameters
    ----------
    definition : StudyDefinition (:func:`~gaitmodels.study.definition.load_definition`)
    db : results database (created when absent; an existing one is resumed)
    workers : local worker processes (default ``os.cpu_count()``); ``0`` runs in this process (debugging)
    scheduler : Dask scheduler address (``tcp://host:8786``); client : a ``dask.distributed.Client`` or a cluster
        object (LocalCluster, dask-jobqueue SLURMCluster/PBSCluster); either one selects Dask instead of the pool
    retry_failed : also rerun tasks recorded as failed or unprocessable (default: only pending/interrupted ones)
    progress : ``progress(counts, total)``, called before the first result and after each: the counts of the
        finished statuses (done / failed / unprocessable) of this run so far and the number of tasks it runs
        (the CLI draws a progress bar with it)
    """
    if workers is not None and workers < 0:
        raise InvalidParameterError(f"--workers must be ≥ 0 (0 = in this process), got {workers}")
    tasks = definition.tasks()
    t_start = time.time()
    with StudyStore(db) as store, RunnerLock(store.path):
        store.register(definition, tasks)
        keys = set(store.to_run([t.key for t in tasks], retry_failed=retry_failed))
        todo = [t for t in tasks if t.key in keys]
        chunks = _chunks(todo)

        def on_submit(chunk: list[Task]) -> None:
            store.mark_running([t.key for t in chunk])

        if not chunks:
            stream: Iterator[list[TaskResult]] = iter(())
        elif scheduler is not None or client is not None:
            stream = _dask(chunks, on_submit, scheduler, client)
        elif workers == 0:
            stream = _serial(chunks, on_submit)
        else:
            stream = _pool(chunks, on_submit, min(workers or os.cpu_count() or 1, len(chunks)))
        done = {s: 0 for s in FINAL_STATUSES}
        if progress is not None:
            progress(dict(done), len(todo))
        for results in stream:
            for r in results:
                store.write_result(r)
                done[r.status] = done.get(r.status, 0) + 1
                if progress is not None:
                    progress(dict(done), len(todo))
        counts = store.status_counts()
    return RunSummary(len(tasks), len(tasks) - len(todo), len(todo), counts, time.time() - t_start)


